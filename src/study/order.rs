//! Measured convergence order of the integrators.
//!
//! * Smooth case: the undamped linear oscillator of [`StabilityCase::Oscillator`] (a disc
//!   pressed between two walls, contacts never open), released from rest at x_eq + A. The
//!   position error after one period against the exact `x(t) = x_eq + A cos ωt` is measured at dt = r × 2/ω for
//!   r ∈ {0.02, 0.01, 0.005}; the order is the least-squares slope of log error against log dt.
//!   Theory: 1 for the Euler schemes, 2 for central difference and velocity Verlet.
//! * Hertz impact ([`Case::HertzImpact`]): the same slope for the errors of peak force and
//!   contact time. The force is not smooth at contact onset (`F ∝ δ^{3/2}`), so the order
//!   drops (Kruggel-Emden et al. 2008; Danby 2013).

use super::cases::Case;
use super::stability::StabilityCase;
use super::{StudyError, Variant};
use crate::pipeline::Integrator;

/// Least-squares slope of log y against log x.
pub fn log_slope(points: &[(f64, f64)]) -> f64 {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    num / den
}

/// Position error after one period of the smooth oscillator at each ratio: (dt [s], error [m]).
pub fn oscillator_errors(integ: Integrator, ratios: &[f64]) -> Result<Vec<(f64, f64)>, StudyError> {
    let mut out = Vec::new();
    for &r in ratios {
        let (mut sim, crit) = StabilityCase::Oscillator.build(integ, r)?;
        let w = 2.0 / crit;
        let dt = sim.dt();
        let n = (2.0 * std::f64::consts::PI / (w * dt)).round() as u64;
        sim.run_steps(n)
            .map_err(|e| StudyError::Reference(e.to_string()))?;
        let t = n as f64 * dt;
        let exact = 0.00099 + 6e-8 * (w * t).cos();
        out.push((dt, (sim.frame().position[0][0] - exact).abs()));
    }
    Ok(out)
}

/// Convergence order of a scheme on the smooth oscillator.
pub fn smooth_order(integ: Integrator) -> Result<f64, StudyError> {
    Ok(log_slope(&oscillator_errors(integ, &[0.02, 0.01, 0.005])?))
}

/// Convergence order of a scheme on the Hertz impact: (order of the peak-force error, order of
/// the contact-time error), from dt fractions {0.2, 0.1, 0.05, 0.025} of the critical step.
pub fn hertz_order(integ: Integrator) -> Result<(f64, f64), StudyError> {
    let mut f = Vec::new();
    let mut t = Vec::new();
    for frac in [0.2, 0.1, 0.05, 0.025] {
        let v = Variant {
            integrator: integ,
            dt_fraction: frac,
            ..Variant::DEFAULT
        };
        let r = Case::HertzImpact.run(&v, 1)?;
        let err = |name: &str| {
            r.observables
                .iter()
                .find(|o| o.0.starts_with(name))
                .map_or(f64::NAN, |(_, m, re)| ((m - re) / re).abs())
        };
        f.push((frac, err("F_max")));
        t.push((frac, err("t_c")));
    }
    Ok((log_slope(&f), log_slope(&t)))
}

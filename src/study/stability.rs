//! Where integrators fail: the largest stable step of each scheme, as a multiple of the
//! critical step the engine estimates.
//!
//! * [`StabilityCase::TwoDiscs`] — the seed's two discs between closing walls (linear springs,
//!   undamped); the analytic central-difference limit is `2/ω_max = 0.100 s`, which is also the
//!   engine's critical step there, so the limit found should be 1.00.
//! * [`StabilityCase::DenseBed`] — a compressed simple-cubic bed of 512 Hertz–Mindlin spheres
//!   (R = 1 mm, E = 1e7 Pa, e = 0.5, μ = 0.5) on a floor, periodic in x and y, under gravity;
//!   the critical step is the Rayleigh time, so the limit shows how conservative it is.
//! * [`StabilityCase::Oscillator`] — one disc pressed between two fixed walls (overlap 10 µm on
//!   each side, K = 0.002 N/m each, ω = √(2K/m)), released from rest 0.06 µm off its
//!   equilibrium so that neither contact ever opens: the textbook undamped linear oscillator. Explicit Euler
//!   multiplies its energy by exactly `1 + (ωΔt)²` every step, so it is unstable at every step
//!   size; the others keep it bounded below `2/ω`.
//!
//! A run *diverges* when the guard trips (overlap, non-finite state) or the energy the numerics
//! created exceeds the run's energy scale ([`crate::pipeline::EnergyLedger`]) within a fixed
//! simulated time (60 critical steps' worth of the case's time scale). The limit is found by
//! bisection to 0.1 %.

use super::StudyError;
use crate::pipeline::Integrator;
use crate::pipeline::Simulation;
use crate::scene::Scene;

/// Cases of the stability study.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StabilityCase {
    /// the seed's two discs between closing walls
    TwoDiscs,
    /// a dense Hertz bed
    DenseBed,
    /// one undamped linear oscillator
    Oscillator,
}

impl StabilityCase {
    /// Display name.
    pub fn name(self) -> &'static str {
        match self {
            StabilityCase::TwoDiscs => "two-discs",
            StabilityCase::DenseBed => "dense-bed",
            StabilityCase::Oscillator => "oscillator",
        }
    }

    /// Scene text of the case with the given scheme and `dt` [s] (`None`: "auto").
    pub fn scene_text(self, integ: Integrator, dt: Option<f64>) -> String {
        let dt_line = match dt {
            Some(dt) => format!("dt = {dt:e}\nallow_unstable_dt = true"),
            None => "dt = \"auto\"".to_string(),
        };
        let integ = integ.name();
        match self {
            StabilityCase::TwoDiscs => super::cases::Case::TwoDiscs
                .scene_text(
                    &super::Variant {
                        integrator: crate::pipeline::Integrator::CentralDifference,
                        ..super::Variant::DEFAULT
                    },
                    None,
                )
                .replace("dt = \"auto\"\ndt_fraction = 0.2", &dt_line)
                .replace(
                    "integrator = \"central_difference\"",
                    &format!("integrator = \"{integ}\""),
                ),
            StabilityCase::Oscillator => format!(
                r#"[simulation]
dimension = 2
duration = 10.0
{dt_line}
integrator = "{integ}"
gravity = [0.0, 0.0]
[guard]
snapshot_interval = 10
[contact]
normal = "linear"
kn = 0.002
tangential = "none"
damping = "none"
[[materials]]
name = "disc"
density = 1000.0
[[particles]]
kind = "list"
material = "disc"
entries = [ {{ position = [0.00099006, 0.0], radius = 0.001, mass = 1.5e-5 }} ]
[[walls]]
kind = "plane"
material = "disc"
point = [0.0, 0.0]
normal = [1.0, 0.0]
[[walls]]
kind = "plane"
material = "disc"
point = [0.00198, 0.0]
normal = [-1.0, 0.0]
"#
            ),
            StabilityCase::DenseBed => format!(
                r#"[simulation]
duration = 1.0
{dt_line}
integrator = "{integ}"
gravity = [0.0, 0.0, -9.81]
skin = 0.0004
[guard]
snapshot_interval = 20
[domain]
min = [0.0, 0.0, -0.01]
max = [0.016, 0.016, 0.1]
periodic = ["x", "y"]
[contact]
normal = "hertz"
[[materials]]
name = "bead"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "lattice"
material = "bead"
radius = 0.001
origin = [0.001, 0.001, 0.00098]
spacing = 0.00198
count = [8, 8, 8]
[[walls]]
kind = "plane"
material = "bead"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#
            ),
        }
    }

    /// The engine's critical step for the case [s].
    pub fn critical_step(self) -> Result<f64, StudyError> {
        let scene = Scene::from_str(
            &self.scene_text(Integrator::VelocityVerlet, None),
            self.name(),
        )?;
        Ok(scene.build_with_info()?.1.critical.dt)
    }

    /// Builds the case with `dt = ratio × critical step`.
    pub fn build(self, integ: Integrator, ratio: f64) -> Result<(Simulation, f64), StudyError> {
        let crit = self.critical_step()?;
        let scene = Scene::from_str(&self.scene_text(integ, Some(ratio * crit)), self.name())?;
        Ok((scene.build()?, crit))
    }

    /// Runs the case at `ratio` and returns the energy growth: the largest energy created by
    /// the numerics over the run, as a multiple of the run's energy scale (`f64::INFINITY` when
    /// the guard stopped it). The run covers 60 critical steps of simulated time (at least 20
    /// steps), checked every `max(1, steps/200)` steps.
    pub fn energy_growth(self, integ: Integrator, ratio: f64) -> Result<f64, StudyError> {
        let (mut sim, crit) = self.build(integ, ratio)?;
        let steps = ((60.0 * crit / sim.dt()).ceil() as u64).max(20);
        let every = (steps / 200).max(1);
        let mut worst = f64::NEG_INFINITY;
        let mut done = 0;
        while done < steps {
            let n = every.min(steps - done);
            if sim.run_steps(n).is_err() {
                return Ok(f64::INFINITY);
            }
            done += n;
            let (excess, scale) = sim.energy_excess();
            if !excess.is_finite() {
                return Ok(f64::INFINITY);
            }
            worst = worst.max(excess / scale);
        }
        Ok(worst)
    }

    /// True when the run at `ratio` diverges (see the module docs).
    pub fn diverges(self, integ: Integrator, ratio: f64) -> Result<bool, StudyError> {
        Ok(self.energy_growth(integ, ratio)? > 1.0)
    }
}

/// Energy ratio E(t)/E(0) of the undamped [`StabilityCase::Oscillator`] after `periods`
/// periods at `dt = ratio × 2/ω`, and the exact value for explicit Euler, `(1 + (ωΔt)²)^n`.
pub fn oscillator_energy_ratio(
    integ: Integrator,
    ratio: f64,
    periods: f64,
) -> Result<(f64, f64), StudyError> {
    let (mut sim, crit) = StabilityCase::Oscillator.build(integ, ratio)?;
    let w = 2.0 / crit;
    let dt = sim.dt();
    let n = (periods * 2.0 * std::f64::consts::PI / (w * dt)).round() as u64;
    // oscillation energy about the equilibrium x = 0.99 mm: ½ m v² + ½ (2K) (x − x_eq)²
    let energy = |s: &Simulation| {
        let f = s.frame();
        let (x, v) = (f.position[0][0] - 0.00099, f.velocity[0][0]);
        0.5 * 1.5e-5 * v * v + 0.5 * (2.0 * 0.002) * x * x
    };
    sim.initialise();
    let e0 = energy(&sim);
    let e = if sim.run_steps(n).is_ok() {
        energy(&sim)
    } else {
        f64::INFINITY
    };
    Ok((e / e0, (1.0 + (w * dt).powi(2)).powf(n as f64)))
}

/// The largest stable step of a scheme on a case, as a multiple of the critical step, or
/// `None` when the scheme is unstable at every step (explicit Euler on an undamped system:
/// detected by its energy growth on the oscillator at 1e-3 of the limit).
pub fn stability_limit(case: StabilityCase, integ: Integrator) -> Result<Option<f64>, StudyError> {
    if integ == Integrator::ExplicitEuler {
        let (ratio, _) = oscillator_energy_ratio(integ, 1e-3, 5.0)?;
        if ratio > 1.0 + 1e-6 {
            return Ok(None);
        }
    }
    let (mut lo, mut hi) = (0.05, 0.05);
    if case.diverges(integ, lo)? {
        return Ok(None);
    }
    // bracket
    loop {
        hi *= 2.0;
        if case.diverges(integ, hi)? {
            break;
        }
        lo = hi;
        if hi > 100.0 {
            return Ok(Some(hi));
        }
    }
    while (hi - lo) / lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if case.diverges(integ, mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(lo))
}

/// Energy growth against dt/dt_crit for one scheme on one case (the chart's series).
pub fn growth_series(
    case: StabilityCase,
    integ: Integrator,
    ratios: &[f64],
) -> Result<Vec<(f64, f64)>, StudyError> {
    ratios
        .iter()
        .map(|&r| Ok((r, case.energy_growth(integ, r)?)))
        .collect()
}

//! Studies of speed against accuracy and of stability (`demeter study`).
//!
//! A study runs *variants* of the numerical model — time step as a fraction of the critical
//! step, integrator, contact law (linear vs Hertz), stiffness softening (E scaled down) — on a
//! reference case with an analytic answer ([`cases::Case`]) or on a user's scene against a
//! fine-step run of the same scene ([`scene_study`]), and records for each its cost (wall time,
//! particle-steps) and its error. [`chart`] draws error against cost with the Pareto front;
//! [`stability`] finds where each integrator fails; [`advise`] picks the cheapest variant under
//! a tolerance.

pub mod cases;
pub mod chart;
pub mod order;
pub mod scene_study;
pub mod stability;

use crate::pipeline::Integrator;
use serde::Serialize;

/// The contact law of a variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Law {
    /// Hertz–Mindlin from E and ν
    Hertz,
    /// linear spring with the stiffness that gives the Hertz contact time at the case's
    /// characteristic impact speed: `K = m* (π / t_c)²`
    Linear,
}

impl Law {
    /// Name used in labels and scene fragments.
    pub fn name(self) -> &'static str {
        match self {
            Law::Hertz => "hertz",
            Law::Linear => "linear",
        }
    }
}

/// One variant of the numerical model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Variant {
    /// integration scheme
    pub integrator: Integrator,
    /// time step as a fraction of the critical step [-]
    pub dt_fraction: f64,
    /// contact law
    pub law: Law,
    /// Young's modulus multiplier (1 = as given; 0.01 = softened 100×) [-]
    pub softening: f64,
}

impl Variant {
    /// The default model: velocity Verlet at 0.2 of the critical step, Hertz, no softening.
    pub const DEFAULT: Variant = Variant {
        integrator: Integrator::VelocityVerlet,
        dt_fraction: 0.2,
        law: Law::Hertz,
        softening: 1.0,
    };

    /// Short label, e.g. `velocity_verlet dt=0.20 hertz E×1`.
    pub fn label(&self) -> String {
        format!(
            "{} dt={:.3} {} E×{}",
            self.integrator.name(),
            self.dt_fraction,
            self.law.name(),
            self.softening
        )
    }

    /// The sweep of [`accuracy`]: dt fractions × integrators × laws × softenings.
    pub fn sweep(
        fractions: &[f64],
        integrators: &[Integrator],
        laws: &[Law],
        softenings: &[f64],
    ) -> Vec<Variant> {
        let mut v = Vec::new();
        for &law in laws {
            for &softening in softenings {
                for &integrator in integrators {
                    for &dt_fraction in fractions {
                        v.push(Variant {
                            integrator,
                            dt_fraction,
                            law,
                            softening,
                        });
                    }
                }
            }
        }
        v
    }
}

/// What one variant cost and how far it was from the reference.
#[derive(Clone, Debug, Serialize)]
pub struct VariantResult {
    /// the variant
    pub variant: Variant,
    /// wall-clock time of the run [s] (best of the repeats)
    pub wall_seconds: f64,
    /// particle-steps of the run
    pub particle_steps: u64,
    /// particle-steps per second
    pub particle_steps_per_s: f64,
    /// each observable: (name, measured, reference)
    pub observables: Vec<(String, f64, f64)>,
    /// largest relative error over the observables [-] (infinite when the run diverged)
    pub error: f64,
    /// why the run failed, if it did (guard report)
    pub failure: Option<String>,
}

/// Error of a study.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// the case or scene could not be built
    #[error("study: {0}")]
    Scene(#[from] crate::scene::SceneError),
    /// bad options
    #[error("study: {0}")]
    Invalid(String),
    /// the reference run itself failed
    #[error("study: the reference run failed: {0}")]
    Reference(String),
    /// writing outputs
    #[error("study: {0}")]
    Io(#[from] std::io::Error),
    /// drawing a chart
    #[error("study: {0}")]
    Chart(String),
}

/// Largest relative error of measured against reference observables.
pub fn max_relative_error(obs: &[(String, f64, f64)]) -> f64 {
    obs.iter()
        .map(|(_, m, r)| {
            if m.is_finite() {
                (m - r).abs() / r.abs().max(f64::MIN_POSITIVE)
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max)
}

/// Writes study results as CSV: one row per variant and observable.
pub fn write_results_csv(
    results: &[VariantResult],
    path: &std::path::Path,
) -> Result<(), StudyError> {
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(
        f,
        "integrator,dt_fraction,law,softening,wall_s,particle_steps,particle_steps_per_s,error,observable,measured,reference,failure"
    )?;
    for r in results {
        for (name, m, re) in &r.observables {
            writeln!(
                f,
                "{},{},{},{},{:e},{},{:e},{:e},{},{:e},{:e},{}",
                r.variant.integrator.name(),
                r.variant.dt_fraction,
                r.variant.law.name(),
                r.variant.softening,
                r.wall_seconds,
                r.particle_steps,
                r.particle_steps_per_s,
                r.error,
                name,
                m,
                re,
                r.failure.as_deref().unwrap_or("").replace(',', ";")
            )?;
        }
    }
    Ok(())
}

/// Writes the outputs of an accuracy study into `dir`: `results.csv` (every variant and
/// observable), `points.csv` (cost, error, Pareto flag) and the chart `accuracy.png` /
/// `accuracy.svg` of error against wall time with the Pareto front. Diverged variants (infinite
/// error) are kept in the CSVs and left out of the chart.
pub fn write_accuracy_outputs(
    results: &[VariantResult],
    title: &str,
    dir: &std::path::Path,
    size: (u32, u32),
) -> Result<chart::ChartOutcome, StudyError> {
    std::fs::create_dir_all(dir)?;
    write_results_csv(results, &dir.join("results.csv"))?;
    let points: Vec<chart::StudyPoint> = results
        .iter()
        .map(|r| chart::StudyPoint {
            label: r.variant.label(),
            group: format!("{} {}", r.variant.integrator.name(), r.variant.law.name()),
            cost: r.wall_seconds,
            // an exact result would vanish on the log axis: floor at f64 round-off
            error: r.error.max(1e-16),
        })
        .collect();
    chart::write_points_csv(&points, &dir.join("points.csv"))
        .map_err(|e| StudyError::Chart(e.to_string()))?;
    let finite: Vec<chart::StudyPoint> =
        points.into_iter().filter(|p| p.error.is_finite()).collect();
    if finite.is_empty() {
        return Err(StudyError::Chart("every variant diverged".into()));
    }
    chart::error_cost_chart(
        &finite,
        title,
        "wall time [s]",
        "largest relative error [-]",
        &dir.join("accuracy.png"),
        &dir.join("accuracy.svg"),
        size,
    )
    .map_err(|e| StudyError::Chart(e.to_string()))
}

/// Result of [`stability_study`]: the largest stable dt/dt_crit per case and scheme
/// (`None`: unstable at every step).
#[derive(Clone, Debug)]
pub struct StabilityReport {
    /// (case, scheme, limit, engine critical step [s])
    pub limits: Vec<(stability::StabilityCase, Integrator, Option<f64>, f64)>,
}

impl std::fmt::Display for StabilityReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "largest stable step, as a multiple of the engine's critical step:"
        )?;
        for (case, integ, lim, crit) in &self.limits {
            match lim {
                Some(l) => writeln!(
                    f,
                    "  {:10} {:20} {:.3} × {:.4e} s = {:.4e} s",
                    case.name(),
                    integ.name(),
                    l,
                    crit,
                    l * crit
                )?,
                None => writeln!(
                    f,
                    "  {:10} {:20} none: unstable at every step (energy × (1 + (ωΔt)²) per step)",
                    case.name(),
                    integ.name()
                )?,
            }
        }
        Ok(())
    }
}

/// The stability study: limits by bisection on the two-disc example and the dense bed, and the
/// charts `stability_<case>.png/.svg` of energy growth against dt/dt_crit (`ratios`), written
/// into `dir` with `limits.csv`.
pub fn stability_study(
    dir: &std::path::Path,
    ratios: &[f64],
    size: (u32, u32),
) -> Result<StabilityReport, StudyError> {
    use stability::StabilityCase;
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let mut limits = Vec::new();
    let mut csv = std::io::BufWriter::new(std::fs::File::create(dir.join("limits.csv"))?);
    writeln!(csv, "case,integrator,limit_over_dt_crit,dt_crit_s")?;
    for case in [StabilityCase::TwoDiscs, StabilityCase::DenseBed] {
        let crit = case.critical_step()?;
        let mut series = Vec::new();
        for integ in Integrator::ALL {
            let lim = stability::stability_limit(case, integ)?;
            writeln!(
                csv,
                "{},{},{},{:e}",
                case.name(),
                integ.name(),
                lim.map_or("none".to_string(), |l| format!("{l}")),
                crit
            )?;
            limits.push((case, integ, lim, crit));
            let pts = stability::growth_series(case, integ, ratios)?
                .into_iter()
                // a diverged run is drawn at the top of the axis
                .map(|(r, g)| (r, if g.is_finite() { g.max(1e-16) } else { 1e6 }))
                .collect();
            series.push(chart::Series {
                name: integ.name().to_string(),
                points: pts,
            });
        }
        let opts = chart::LineChartOptions {
            title: format!("energy created by the numerics, {}", case.name()),
            x_label: "dt / dt_crit [-]".into(),
            y_label: "created energy / energy scale [-]".into(),
            log_x: true,
            log_y: true,
            size,
            markers: vec![(1.0, "dt = dt_crit".into())],
        };
        chart::line_chart(
            &series,
            &opts,
            &dir.join(format!("stability_{}.png", case.name())),
            &dir.join(format!("stability_{}.svg", case.name())),
        )
        .map_err(|e| StudyError::Chart(e.to_string()))?;
    }
    Ok(StabilityReport { limits })
}

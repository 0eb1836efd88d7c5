//! Studies of speed against accuracy and of stability (`demeter study`).
//!
//! A study runs *variants* of the numerical model — time step as a fraction of the critical
//! step, integrator, contact law (linear vs Hertz), stiffness softening (E scaled down) — on a
//! reference case with an analytic answer ([`cases::Case`]) or on a user's scene against a
//! fine-step run of the same scene ([`scene_study`]), and records for each its cost (wall time,
//! particle-steps) and its error. [`chart`] draws error against cost with the Pareto front;
//! [`stability`] finds where each integrator fails; [`advise`] picks the cheapest variant under
//! a tolerance and keeps the evidence (every run's cost and error per observable), and, with
//! the feature `cli`, `advised` writes the scene with the advice applied.

pub mod advise;
#[cfg(feature = "cli")]
pub mod advised;
pub mod cases;
#[cfg(feature = "cli")]
pub mod chart;
pub mod order;
#[cfg(feature = "cli")]
mod outputs;
pub mod scene_study;
pub mod stability;

#[cfg(feature = "cli")]
pub use outputs::*;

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
    /// coarse-graining factor on top of the scene's own (1 = the particles as written; see
    /// [`crate::scene::Scene::coarsened`]) [-]
    pub coarse: f64,
}

impl Variant {
    /// The default model: velocity Verlet at 0.2 of the critical step, Hertz, no softening.
    pub const DEFAULT: Variant = Variant {
        integrator: Integrator::VelocityVerlet,
        dt_fraction: 0.2,
        law: Law::Hertz,
        softening: 1.0,
        coarse: 1.0,
    };

    /// Short label, e.g. `velocity_verlet dt=0.20 hertz E×1` (and ` K×2` when coarse-grained).
    pub fn label(&self) -> String {
        format!(
            "{} dt={:.3} {} E×{}{}",
            self.integrator.name(),
            self.dt_fraction,
            self.law.name(),
            self.softening,
            if self.coarse == 1.0 {
                String::new()
            } else {
                format!(" K×{}", self.coarse)
            }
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
                            coarse: 1.0,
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

//! `[stop]` of a scene file: conditions that end a run before its duration (see
//! [`crate::pipeline::StopRule`]). The duration stays the upper bound.
//!
//! ```toml
//! [stop]
//! kinetic_energy = 1e-6      # [J]: stop when the kinetic energy falls below this …
//! min_time = 0.2             # [s]: … but not before this simulated time
//! particles_at_least = 5000  # stop when the model holds at least this many particles
//! particles_at_most = 10     # stop when it holds at most this many
//! left_at_least = 4000       # stop when this many left it (deletion regions, outlets)
//! plane = "orifice"          # a [[measure]] plane, with …
//! crossed_mass = 2.0         # [kg]: stop when this net mass crossed it along its normal
//! ```

use super::{Scene, SceneError};
use crate::pipeline::{Simulation, StopRule};
use serde::Deserialize;

/// `[stop]`: early-stop conditions of a run.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopSection {
    /// stop when the kinetic energy falls below this [J]
    pub kinetic_energy: Option<f64>,
    /// the kinetic-energy condition applies from this simulated time on [s] (default 0)
    pub min_time: Option<f64>,
    /// stop when the model holds at least this many particles
    pub particles_at_least: Option<u64>,
    /// stop when the model holds at most this many particles
    pub particles_at_most: Option<u64>,
    /// stop when at least this many particles left the model
    pub left_at_least: Option<u64>,
    /// name of the `[[measure]]` plane of `crossed_mass`
    pub plane: Option<String>,
    /// stop when the net mass through `plane` reaches this [kg]
    pub crossed_mass: Option<f64>,
}

impl Scene {
    /// The stop conditions of the scene (`[stop]`; none without it), checked against the
    /// built simulation `sim` (its measurement planes).
    pub fn stop_rule(&self, sim: &Simulation) -> Result<StopRule, SceneError> {
        let Some(s) = &self.file.stop else {
            return Ok(StopRule::default());
        };
        let mut rule = StopRule::default();
        if let Some(e) = s.kinetic_energy {
            rule.kinetic_energy_below = Some(self.positive("stop.kinetic_energy", e, "J")?);
        }
        if let Some(t) = s.min_time {
            if s.kinetic_energy.is_none() {
                return Err(self.err(
                    "stop.min_time",
                    "applies to stop.kinetic_energy, which is not given",
                ));
            }
            rule.min_time = self.range("stop.min_time", t, 0.0, f64::MAX, "[0, ∞) s")?;
        }
        let count = |key: &str, v: u64| -> Result<usize, SceneError> {
            usize::try_from(v).map_err(|_| self.err(key, format!("too large (got {v})")))
        };
        if let Some(n) = s.particles_at_least {
            rule.particles_at_least = Some(count("stop.particles_at_least", n)?);
        }
        if let Some(n) = s.particles_at_most {
            rule.particles_at_most = Some(count("stop.particles_at_most", n)?);
        }
        if let Some(n) = s.left_at_least {
            if n == 0 {
                return Err(self.err("stop.left_at_least", "must be ≥ 1 (got 0)"));
            }
            rule.left_at_least = Some(
                i64::try_from(n)
                    .map_err(|_| self.err("stop.left_at_least", format!("too large (got {n})")))?,
            );
        }
        match (&s.plane, s.crossed_mass) {
            (None, None) => {}
            (Some(name), Some(m)) => {
                let m = self.positive("stop.crossed_mass", m, "kg")?;
                let planes = sim.plane_crossings();
                let Some(k) = planes.iter().position(|(n, _)| n == name) else {
                    let names: Vec<_> = planes.iter().map(|(n, _)| n.as_str()).collect();
                    return Err(self.err(
                        "stop.plane",
                        format!(
                            "no [[measure]] plane named \"{name}\" (planes: {})",
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ),
                    ));
                };
                rule.crossed_mass = Some((k, name.clone(), m));
            }
            (None, Some(_)) => {
                return Err(self.err(
                    "stop.plane",
                    "missing: stop.crossed_mass needs the name of a [[measure]] plane",
                ));
            }
            (Some(_), None) => {
                return Err(self.err(
                    "stop.crossed_mass",
                    "missing: stop.plane needs the mass [kg] that stops the run",
                ));
            }
        }
        Ok(rule)
    }
}

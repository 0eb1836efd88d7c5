//! Stop conditions: a run ends when its duration is reached or, earlier, when one of the
//! conditions of a scene's `[stop]` section holds (see [`StopRule`]).
//!
//! The conditions are read after every whole step, on the state at the step's end (after the
//! flow stage: a particle poured, deleted or taken out by an outlet in that step is counted):
//!
//! - kinetic energy below a threshold [J], once the simulated time reached `min_time` [s]
//!   (a settling bed, a heap at rest; LIGGGHTS users stop on `ke` the same way);
//! - the particles in the model reaching at least, or falling to at most, a count (a fill
//!   complete, a silo emptied);
//! - the particles that left the model (deletion regions and outlets) reaching a count;
//! - the net mass through a measurement plane along its normal reaching a value [kg].
//!
//! The first condition that holds stops the run; [`StopReason`] says which (the duration when
//! none did).

use crate::pipeline::{Simulation, StepError};

/// The early-stop conditions of a run (all `None`: the run goes for its whole duration).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StopRule {
    /// stop when the kinetic energy falls below this [J]
    pub kinetic_energy_below: Option<f64>,
    /// the kinetic-energy condition applies from this simulated time on [s]
    pub min_time: f64,
    /// stop when the particles in the model reach at least this many
    pub particles_at_least: Option<usize>,
    /// stop when the particles in the model fall to at most this many
    pub particles_at_most: Option<usize>,
    /// stop when at least this many particles left the model (deleted or through outlets)
    pub left_at_least: Option<i64>,
    /// stop when the net mass through a measurement plane reaches a value: the plane's index
    /// (scene order), its name and the mass [kg]
    pub crossed_mass: Option<(usize, String, f64)>,
}

/// Why a run stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum StopReason {
    /// the scene's duration was reached
    Duration,
    /// the kinetic energy fell below the threshold
    KineticEnergy {
        /// kinetic energy at the stop [J]
        energy: f64,
        /// the threshold [J]
        threshold: f64,
    },
    /// the particles in the model reached the count
    ParticlesReached {
        /// particles in the model at the stop
        count: usize,
        /// the count asked for
        target: usize,
    },
    /// the particles in the model fell to the count
    ParticlesFell {
        /// particles in the model at the stop
        count: usize,
        /// the count asked for
        target: usize,
    },
    /// enough particles left the model
    ParticlesLeft {
        /// particles that left so far
        count: i64,
        /// the count asked for
        target: i64,
    },
    /// the net mass through a measurement plane reached the value
    CrossedMass {
        /// the plane's name
        plane: String,
        /// net mass through it at the stop [kg]
        mass: f64,
        /// the mass asked for [kg]
        target: f64,
    },
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Duration => write!(f, "duration reached"),
            StopReason::KineticEnergy { energy, threshold } => write!(
                f,
                "kinetic energy {energy:.4e} J below stop.kinetic_energy = {threshold:e} J"
            ),
            StopReason::ParticlesReached { count, target } => write!(
                f,
                "{count} particles in the model (stop.particles_at_least = {target})"
            ),
            StopReason::ParticlesFell { count, target } => write!(
                f,
                "{count} particles in the model (stop.particles_at_most = {target})"
            ),
            StopReason::ParticlesLeft { count, target } => write!(
                f,
                "{count} particles left the model (stop.left_at_least = {target})"
            ),
            StopReason::CrossedMass {
                plane,
                mass,
                target,
            } => write!(
                f,
                "{mass:.6e} kg through plane \"{plane}\" (stop.crossed_mass = {target:e} kg)"
            ),
        }
    }
}

impl StopRule {
    /// True when the rule has no condition (the run lasts its duration).
    pub fn is_empty(&self) -> bool {
        self.kinetic_energy_below.is_none()
            && self.particles_at_least.is_none()
            && self.particles_at_most.is_none()
            && self.left_at_least.is_none()
            && self.crossed_mass.is_none()
    }

    /// The first condition that holds for the state of `sim`, in the order of the fields.
    pub fn check(&self, sim: &Simulation) -> Option<StopReason> {
        if let Some(threshold) = self.kinetic_energy_below
            && sim.time() >= self.min_time
        {
            let energy = sim.kinetic_energy();
            if energy < threshold {
                return Some(StopReason::KineticEnergy { energy, threshold });
            }
        }
        let count = sim.particle_count();
        if let Some(target) = self.particles_at_least
            && count >= target
        {
            return Some(StopReason::ParticlesReached { count, target });
        }
        if let Some(target) = self.particles_at_most
            && count <= target
        {
            return Some(StopReason::ParticlesFell { count, target });
        }
        if let Some(target) = self.left_at_least {
            let left = sim.flow_state().left().count;
            if left >= target {
                return Some(StopReason::ParticlesLeft {
                    count: left,
                    target,
                });
            }
        }
        if let Some((k, plane, target)) = &self.crossed_mass {
            let mass = sim.plane_crossings().get(*k).map_or(0.0, |(_, mass)| *mass);
            if mass >= *target {
                return Some(StopReason::CrossedMass {
                    plane: plane.clone(),
                    mass,
                    target: *target,
                });
            }
        }
        None
    }

    /// Steps `sim` until step `total` or until a condition holds after a step; returns why it
    /// stopped. The state is checked after each step only (a condition that holds at the
    /// start does not stop a run before its first step).
    pub fn run(&self, sim: &mut Simulation, total: u64) -> Result<StopReason, StepError> {
        while sim.steps() < total {
            sim.step()?;
            if let Some(r) = self.check(sim) {
                return Ok(r);
            }
        }
        Ok(StopReason::Duration)
    }
}

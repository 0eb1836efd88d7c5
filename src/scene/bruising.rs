//! `[bruising]` of a scene file: which materials are fruit and the bruise model's constants
//! (see [`crate::features`]).

use super::{Scene, SceneError};
use crate::math::Space;
use crate::pipeline::World;

impl Scene {
    /// `[bruising]`: the fruit materials and the bruise model's constants, with the materials'
    /// compliances `(1 − ν²)/E` [1/Pa].
    pub(super) fn build_bruising<S: Space>(&self, world: &mut World<S>) -> Result<(), SceneError> {
        let f = &self.file;
        if let Some(b) = &f.bruising {
            if b.materials.is_empty() {
                return Err(self.err("bruising.materials", "name at least one fruit material"));
            }
            let mut ids = Vec::new();
            for (i, m) in b.materials.iter().enumerate() {
                ids.push(
                    self.material_id(&world.materials, &format!("bruising.materials[{i}]"), m)?
                        .0,
                );
            }
            world.bruising = crate::features::BruiseConfig {
                materials: ids,
                susceptibility: self.positive(
                    "bruising.susceptibility",
                    b.susceptibility.unwrap_or(3e-6),
                    "m³/J",
                )?,
                failure_stress: self.positive(
                    "bruising.failure_stress",
                    b.failure_stress.unwrap_or(2.9e5),
                    "Pa",
                )?,
                significant_volume: self.positive(
                    "bruising.significant_volume",
                    b.significant_volume.unwrap_or(5e-7),
                    "m³",
                )?,
                compliance: world
                    .materials
                    .iter()
                    .map(|m| (1.0 - m.poisson_ratio * m.poisson_ratio) / m.youngs_modulus)
                    .collect(),
            };
        }
        Ok(())
    }
}

//! `[bruising]` of a scene file: which materials are fruit and the bruise model's constants
//! (see [`crate::features`]).

use super::{Scene, SceneError};
use crate::data::MaterialSet;
use crate::features::BruiseConfig;

impl Scene {
    /// `[bruising]`: the fruit materials and the bruise model's constants, with the materials'
    /// compliances `(1 − ν²)/E` [1/Pa].
    pub(super) fn build_bruising(&self, mats: &MaterialSet) -> Result<BruiseConfig, SceneError> {
        let f = &self.file;
        let mut out = BruiseConfig::default();
        if let Some(b) = &f.bruising {
            if b.materials.is_empty() {
                return Err(self.err("bruising.materials", "name at least one fruit material"));
            }
            let mut ids = Vec::new();
            for (i, m) in b.materials.iter().enumerate() {
                ids.push(
                    self.material_id(mats, &format!("bruising.materials[{i}]"), m)?
                        .0,
                );
            }
            out = BruiseConfig {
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
                compliance: mats
                    .iter()
                    .map(|m| (1.0 - m.poisson_ratio * m.poisson_ratio) / m.youngs_modulus)
                    .collect(),
            };
        }
        Ok(out)
    }
}

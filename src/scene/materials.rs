//! `[[materials]]` of a scene file: each material's elastic, damping, friction and wet values
//! (see [`crate::data::Material`]).

use super::{BoundaryValues, Scene, SceneError};
use crate::contact::{Damping, NormalKind, TangentialKind};
use crate::data::{Material, MaterialSet};

impl Scene {
    /// `[[materials]]`: the material set and, per material, what its preset or boundary keys ask
    /// for its pairs with the wall materials (in material order).
    pub(super) fn build_materials(
        &self,
        normal: NormalKind,
        tangential: TangentialKind,
        damping: Damping,
    ) -> Result<(MaterialSet, Vec<BoundaryValues>), SceneError> {
        let f = &self.file;
        if f.materials.is_empty() {
            return Err(self.err("materials", "at least one material is required"));
        }
        let mut mats = MaterialSet::default();
        let mut boundary_values = Vec::with_capacity(f.materials.len());
        for (i, m) in f.materials.iter().enumerate() {
            let k = |s: &str| format!("materials[{i}].{s}");
            if mats.find(&m.name).is_some() {
                return Err(self.err(
                    k("name"),
                    format!("material \"{}\" is defined twice", m.name),
                ));
            }
            let e = match (m.youngs_modulus, normal) {
                (Some(e), _) => self.positive(&k("youngs_modulus"), e, "Pa")?,
                (None, NormalKind::Hertz) => {
                    return Err(self.err(k("youngs_modulus"), "required by the Hertz law [Pa]"));
                }
                (None, _) => 1.0,
            };
            let nu = self.range(
                &k("poisson_ratio"),
                m.poisson_ratio.unwrap_or(0.3),
                -0.999,
                0.5,
                "(-1, 0.5]",
            )?;
            let rho = self.positive(&k("density"), m.density, "kg/m³")?;
            let preset = match m.preset.as_deref() {
                None => None,
                Some(name) => Some(crate::features::preset(name).ok_or_else(|| {
                    self.err(
                        k("preset"),
                        format!("must be \"wet\" or \"dry\" (got \"{name}\")"),
                    )
                })?),
            };
            let e_rest = match (m.restitution.or(preset.map(|p| p.restitution)), damping) {
                (Some(r), _) => {
                    if !(r.is_finite() && r > 0.0 && r <= 1.0) {
                        return Err(
                            self.err(k("restitution"), format!("must be in (0, 1] (got {r})"))
                        );
                    }
                    r
                }
                (None, Damping::Restitution) => {
                    return Err(self.err(k("restitution"), "required by damping = \"restitution\""));
                }
                (None, _) => 1.0,
            };
            let mu = match (
                m.friction.or(preset.map(|p| p.particle_friction)),
                tangential,
            ) {
                (Some(mu), _) => self.range(&k("friction"), mu, 0.0, f64::MAX, "[0, ∞)")?,
                (None, TangentialKind::Spring) => {
                    return Err(self.err(k("friction"), "required by tangential = \"spring\""));
                }
                (None, _) => 0.0,
            };
            let coh = self.range(&k("cohesion"), m.cohesion, 0.0, f64::MAX, "[0, ∞) N")?;
            let mu_r = match (m.rolling_friction, m.rotational_damping) {
                (Some(_), Some(_)) => {
                    return Err(self.err(
                        k("rotational_damping"),
                        "give rolling_friction or rotational_damping, not both",
                    ));
                }
                (Some(r), None) => {
                    self.range(&k("rolling_friction"), r, 0.0, f64::MAX, "[0, ∞)")?
                }
                (None, d) => match d.or(preset.map(|p| p.rotational_damping)) {
                    Some(d) => crate::features::rolling_friction_of_rotational_damping(
                        self.range(&k("rotational_damping"), d, 0.0, f64::MAX, "[0, ∞)")?,
                    ),
                    None => 0.0,
                },
            };
            let (adhesion, boundary) = self.material_adhesion(i, m, preset)?;
            boundary_values.push(boundary);
            mats.insert(Material {
                name: m.name.clone(),
                youngs_modulus: e,
                poisson_ratio: nu,
                density: rho,
                restitution: e_rest,
                friction: mu,
                cohesion: coh,
                rolling_friction: mu_r,
                adhesion,
            });
        }
        Ok((mats, boundary_values))
    }
}

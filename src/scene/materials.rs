//! `[[materials]]` of a scene file: each material's elastic, damping, friction and wet values
//! (see [`crate::data::Material`]).

use super::{BoundaryValues, MaterialSection, Scene, SceneError};
use crate::contact::{Damping, NormalKind, TangentialKind};
use crate::data::Adhesion;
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

    /// `v` when it is absent or ≥ 0; the error names `key` and the value with its `unit`.
    fn non_negative(
        &self,
        key: String,
        v: Option<f64>,
        unit: &str,
    ) -> Result<Option<f64>, SceneError> {
        match v {
            Some(x) if !(x.is_finite() && x >= 0.0) => {
                Err(self.err(key, format!("must be ≥ 0 (got {x}{unit})")))
            }
            o => Ok(o),
        }
    }

    /// Cohesion of material `i` into `a` (energy density [J/m³] or factor, ratchet) and its
    /// boundary cohesion and friction into `b`; preset values where the keys are not given.
    pub(super) fn material_cohesion(
        &self,
        i: usize,
        m: &MaterialSection,
        preset: Option<crate::features::SeedParameters>,
        a: &mut Adhesion,
        b: &mut BoundaryValues,
    ) -> Result<(), SceneError> {
        let k = |s: &str| format!("materials[{i}].{s}");
        let nonneg = |key: &str, v: Option<f64>, unit: &str| self.non_negative(k(key), v, unit);
        // cohesion
        if m.cohesion_factor.is_some() && m.cohesion_energy_density.is_some() {
            return Err(self.err(
                k("cohesion_energy_density"),
                "give cohesion_factor or cohesion_energy_density, not both",
            ));
        }
        let factor = nonneg(
            "cohesion_factor",
            m.cohesion_factor
                .or(preset.and_then(|p| p.particle_cohesion_factor)),
            "",
        )?;
        let density = nonneg(
            "cohesion_energy_density",
            m.cohesion_energy_density,
            " J/m³",
        )?;
        a.cohesion_energy_density = density
            .or(factor.map(crate::features::cohesion_energy_density_of_factor))
            .unwrap_or(0.0);
        a.ratchet = m.ratchet.or(preset.map(|p| p.ratchet)).unwrap_or(false);
        b.cohesion_energy_density = nonneg(
            "boundary_cohesion_factor",
            m.boundary_cohesion_factor
                .or(preset.and_then(|p| p.boundary_cohesion_factor)),
            "",
        )?
        .map(crate::features::cohesion_energy_density_of_factor);
        b.friction = nonneg(
            "boundary_friction",
            m.boundary_friction.or(preset.map(|p| p.boundary_friction)),
            "",
        )?;
        Ok(())
    }

    /// The liquid bridge of material `i` into `a` (surface tension [N/m], water content,
    /// contact angle, viscosity [Pa·s], bridge fraction, size ratio) and its boundary surface
    /// tension into `b`; without `liquid_bridge` every bridge key is refused.
    pub(super) fn liquid_bridge(
        &self,
        i: usize,
        m: &MaterialSection,
        preset: Option<crate::features::SeedParameters>,
        a: &mut Adhesion,
        b: &mut BoundaryValues,
    ) -> Result<(), SceneError> {
        let k = |s: &str| format!("materials[{i}].{s}");
        let nonneg = |key: &str, v: Option<f64>, unit: &str| self.non_negative(k(key), v, unit);
        // liquid bridge
        let gamma = nonneg(
            "surface_tension",
            m.surface_tension.or(preset.and_then(|p| p.surface_tension)),
            " N/m",
        )?;
        let bridge = m
            .liquid_bridge
            .or(preset.map(|p| p.liquid_bridge))
            .unwrap_or(gamma.is_some());
        let water = m
            .water_content
            .or(preset.and_then(|p| p.water_content_percent));
        let multiplier = m
            .boundary_surface_tension_multiplier
            .or(preset.and_then(|p| p.boundary_surface_tension_multiplier));
        let ratio = m
            .equivalent_sphere_size_ratio
            .or(preset.and_then(|p| p.equivalent_sphere_size_ratio));
        if !bridge {
            let given = [
                ("surface_tension", m.surface_tension.is_some()),
                ("water_content", m.water_content.is_some()),
                (
                    "boundary_surface_tension_multiplier",
                    m.boundary_surface_tension_multiplier.is_some(),
                ),
                (
                    "equivalent_sphere_size_ratio",
                    m.equivalent_sphere_size_ratio.is_some(),
                ),
                ("contact_angle", m.contact_angle.is_some()),
                ("liquid_viscosity", m.liquid_viscosity.is_some()),
                ("bridge_fraction", m.bridge_fraction.is_some()),
            ];
            if let Some((key, _)) = given.iter().find(|(_, g)| *g) {
                return Err(self.err(k(key), "only used with liquid_bridge = true"));
            }
            return Ok(());
        }
        let gamma = gamma.ok_or_else(|| {
            self.err(
                k("surface_tension"),
                "required by liquid_bridge = true [N/m]",
            )
        })?;
        let water = water.ok_or_else(|| {
            self.err(
                k("water_content"),
                "required by liquid_bridge = true [% of the solid volume]",
            )
        })?;
        if !(water.is_finite() && (0.0..=100.0).contains(&water)) {
            return Err(self.err(
                k("water_content"),
                format!("must be in [0, 100] % of the solid volume (got {water})"),
            ));
        }
        let theta = m.contact_angle.unwrap_or(0.0);
        if !(theta.is_finite() && (0.0..90.0).contains(&theta)) {
            return Err(self.err(
                k("contact_angle"),
                format!("must be in [0, 90) ° (got {theta}): a bridge needs a wetting liquid"),
            ));
        }
        if let Some(r) = ratio {
            if !(r.is_finite() && r >= 1.0) {
                return Err(self.err(
                    k("equivalent_sphere_size_ratio"),
                    format!("must be ≥ 1 (got {r}): a model particle stands for ratio³ grains"),
                ));
            }
        }
        let multiplier = nonneg("boundary_surface_tension_multiplier", multiplier, "")?;
        let mu = nonneg("liquid_viscosity", m.liquid_viscosity, " Pa·s")?;
        let phi = m
            .bridge_fraction
            .unwrap_or(crate::data::DEFAULT_BRIDGE_FRACTION);
        if !(phi.is_finite() && phi > 0.0 && phi <= 0.5) {
            return Err(self.err(
                k("bridge_fraction"),
                format!("must be in (0, 0.5] (got {phi})"),
            ));
        }
        a.surface_tension = gamma;
        a.contact_angle = theta.to_radians();
        a.water_content = water / 100.0;
        a.bridge_fraction = phi;
        a.liquid_viscosity = mu.unwrap_or(0.0);
        a.size_ratio = ratio.unwrap_or(1.0);
        b.surface_tension = multiplier.map(|x| x * gamma);
        Ok(())
    }
}

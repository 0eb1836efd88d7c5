//! The `[contact]` section and the `[[pairs]]` overrides: the scene's contact model (one part per
//! key, see [`crate::contact`]) and the values it sets for material pairs.

use super::{Scene, SceneError};
use crate::contact::{
    AdhesionKind, ContactModel, Damping, MaterialPairTable, NormalKind, RollingKind, TangentialKind,
};
use crate::data::{MaterialSet, PairOverride};
use crate::scene::ContactSection;

impl Scene {
    /// The contact model of `[contact]` (adhesion still unset) and its `adhesion` key.
    pub(super) fn contact_model(&self) -> Result<(ContactModel, &str), SceneError> {
        let c = &self.file.contact;
        let tangential = match c.tangential.as_deref().unwrap_or("spring") {
            "spring" => TangentialKind::Spring,
            "none" => TangentialKind::None,
            o => {
                return Err(self.err(
                    "contact.tangential",
                    format!("must be \"spring\" or \"none\" (got \"{o}\")"),
                ));
            }
        };
        let normal = match c.normal.as_str() {
            "hertz" => {
                if c.kn.is_some() || c.ks.is_some() {
                    return Err(self.err(
                        "contact.kn",
                        "kn/ks belong to the linear law; Hertz takes E and ν from the materials",
                    ));
                }
                NormalKind::Hertz
            }
            "linear" => {
                let (kn, ks) = self.spring_stiffnesses(c, tangential, "the linear law")?;
                NormalKind::Linear { kn, ks }
            }
            "walton_braun" => {
                let (kn, ks) = self.spring_stiffnesses(c, tangential, "the Walton–Braun law")?;
                NormalKind::WaltonBraun { kn, ks }
            }
            o => {
                return Err(self.err(
                    "contact.normal",
                    format!("must be \"hertz\", \"linear\" or \"walton_braun\" (got \"{o}\")"),
                ));
            }
        };
        let damping = match c.damping.as_deref().unwrap_or("restitution") {
            "restitution" => Damping::Restitution,
            "stiffness" => {
                let beta = c.beta.ok_or_else(|| {
                    self.err("contact.beta", "required by damping = \"stiffness\" [s]")
                })?;
                if !(beta.is_finite() && beta >= 0.0) {
                    return Err(self.err("contact.beta", format!("must be ≥ 0 (got {beta} s)")));
                }
                Damping::StiffnessProportional { beta }
            }
            "none" => Damping::None,
            o => {
                return Err(self.err(
                    "contact.damping",
                    format!("must be \"restitution\", \"stiffness\" or \"none\" (got \"{o}\")"),
                ));
            }
        };
        if c.beta.is_some() && !matches!(damping, Damping::StiffnessProportional { .. }) {
            return Err(self.err("contact.beta", "only used with damping = \"stiffness\""));
        }
        let rolling = match c.rolling.as_deref().unwrap_or("none") {
            "none" => RollingKind::None,
            "constant_torque" => RollingKind::ConstantTorque,
            "elastic_plastic_spring" => RollingKind::ElasticPlasticSpring,
            o => {
                return Err(self.err(
                    "contact.rolling",
                    format!(
                        "must be \"none\", \"constant_torque\" or \"elastic_plastic_spring\" (got \"{o}\")"
                    ),
                ));
            }
        };
        let adhesion_key = c.adhesion.as_deref().unwrap_or("auto");
        if !matches!(adhesion_key, "auto" | "none" | "wet_cohesive") {
            return Err(self.err(
                "contact.adhesion",
                format!("must be \"auto\", \"none\" or \"wet_cohesive\" (got \"{adhesion_key}\")"),
            ));
        }
        let model = ContactModel {
            normal,
            tangential,
            rolling,
            damping,
            adhesion: AdhesionKind::None,
        };
        Ok((model, adhesion_key))
    }

    /// `kn` (loading stiffness) and `ks` of a spring law [N/m], checked.
    fn spring_stiffnesses(
        &self,
        c: &ContactSection,
        tangential: TangentialKind,
        law: &str,
    ) -> Result<(f64, f64), SceneError> {
        let kn =
            c.kn.ok_or_else(|| self.err("contact.kn", format!("required by {law} [N/m]")))?;
        let kn = self.positive("contact.kn", kn, "N/m")?;
        let ks = match (c.ks, tangential) {
            (Some(ks), _) if ks.is_finite() && ks >= 0.0 => ks,
            (Some(ks), _) => {
                return Err(self.err("contact.ks", format!("must be ≥ 0 (got {ks} N/m)")));
            }
            (None, TangentialKind::None) => 0.0,
            (None, TangentialKind::Spring) => {
                return Err(self.err(
                    "contact.ks",
                    format!("required by {law} with tangential = \"spring\" [N/m]"),
                ));
            }
        };
        Ok((kn, ks))
    }

    /// The rolling spring's stiffness rule and dashpot ratio of a `[contact]` or `[[pairs]]`
    /// entry (`key` names its `rolling_stiffness`), checked: only with the elastic–plastic
    /// spring.
    fn rolling_spring(
        &self,
        key: &str,
        rule: Option<&str>,
        damping: Option<f64>,
    ) -> Result<(Option<crate::contact::RollingStiffness>, Option<f64>), SceneError> {
        use crate::contact::RollingStiffness;
        if (rule.is_some() || damping.is_some())
            && self.file.contact.rolling.as_deref() != Some("elastic_plastic_spring")
        {
            return Err(self.err(
                key,
                "rolling_stiffness and rolling_damping belong to contact.rolling = \"elastic_plastic_spring\"",
            ));
        }
        let rule = match rule {
            None => None,
            Some("ai2011") => Some(RollingStiffness::Ai2011),
            Some("epsd2") => Some(RollingStiffness::Epsd2),
            Some(o) => {
                return Err(self.err(
                    key,
                    format!("must be \"ai2011\" or \"epsd2\" (got \"{o}\")"),
                ));
            }
        };
        let damping = match damping {
            Some(d) => {
                let dk = key.replace("rolling_stiffness", "rolling_damping");
                Some(self.range(&dk, d, 0.0, f64::MAX, "[0, ∞)")?)
            }
            None => None,
        };
        Ok((rule, damping))
    }

    /// The `[[pairs]]` overrides, checked; the `[contact]` rolling-spring values come first,
    /// for every pair of materials, so a `[[pairs]]` entry wins.
    pub(super) fn pair_overrides(
        &self,
        mats: &MaterialSet,
    ) -> Result<Vec<PairOverride>, SceneError> {
        let mut overrides = Vec::new();
        let c = &self.file.contact;
        let (rule, damping) = self.rolling_spring(
            "contact.rolling_stiffness",
            c.rolling_stiffness.as_deref(),
            c.rolling_damping,
        )?;
        if rule.is_some() || damping.is_some() {
            let n = mats.len() as u16;
            for a in 0..n {
                for b in a..n {
                    overrides.push(PairOverride {
                        a: crate::data::MaterialId(a),
                        b: crate::data::MaterialId(b),
                        rolling_stiffness: rule,
                        rolling_damping: damping,
                        ..PairOverride::default()
                    });
                }
            }
        }
        for (i, p) in self.file.pairs.iter().enumerate() {
            let k = |s: &str| format!("pairs[{i}].{s}");
            let a = self.material_id(mats, &k("materials"), &p.materials[0])?;
            let b = self.material_id(mats, &k("materials"), &p.materials[1])?;
            if let Some(r) = p.restitution {
                if !(r.is_finite() && r > 0.0 && r <= 1.0) {
                    return Err(self.err(k("restitution"), format!("must be in (0, 1] (got {r})")));
                }
            }
            if let Some(mu) = p.friction {
                self.range(&k("friction"), mu, 0.0, f64::MAX, "[0, ∞)")?;
            }
            if let Some(c) = p.cohesion {
                self.range(&k("cohesion"), c, 0.0, f64::MAX, "[0, ∞) N")?;
            }
            if let Some(c) = p.rolling_friction {
                self.range(&k("rolling_friction"), c, 0.0, f64::MAX, "[0, ∞)")?;
            }
            if let Some(c) = p.cohesion_energy_density {
                self.range(
                    &k("cohesion_energy_density"),
                    c,
                    0.0,
                    f64::MAX,
                    "[0, ∞) J/m³",
                )?;
            }
            if let Some(c) = p.surface_tension {
                self.range(&k("surface_tension"), c, 0.0, f64::MAX, "[0, ∞) N/m")?;
            }
            let (rolling_stiffness, rolling_damping) = self.rolling_spring(
                &k("rolling_stiffness"),
                p.rolling_stiffness.as_deref(),
                p.rolling_damping,
            )?;
            overrides.push(PairOverride {
                a,
                b,
                rolling_stiffness,
                rolling_damping,
                restitution: p.restitution,
                friction: p.friction,
                cohesion: p.cohesion,
                rolling_friction: p.rolling_friction,
                cohesion_energy_density: p.cohesion_energy_density,
                surface_tension: p.surface_tension,
                ratchet: p.ratchet,
            });
        }
        Ok(overrides)
    }

    /// The adhesion part for the `adhesion` key: "auto" turns it on when a pair of the table is
    /// cohesive or wet; "none" refuses a scene whose materials are.
    pub(super) fn adhesion_kind(
        &self,
        adhesion_key: &str,
        table: &MaterialPairTable,
    ) -> Result<AdhesionKind, SceneError> {
        Ok(match adhesion_key {
            "wet_cohesive" => AdhesionKind::WetCohesive,
            "none" => {
                if table.any_adhesive() {
                    return Err(self.err(
                        "contact.adhesion",
                        "\"none\", but a material or pair is cohesive or wet; remove their adhesion keys or use \"auto\"",
                    ));
                }
                AdhesionKind::None
            }
            _ if table.any_adhesive() => AdhesionKind::WetCohesive,
            _ => AdhesionKind::None,
        })
    }
}

//! Materials and the per-pair parameter table.
//!
//! A [`MaterialSet`] holds the user's materials; the [`MaterialPairTable`] holds, for every
//! ordered pair of materials, everything a contact law needs (effective moduli, friction,
//! cohesion, calibrated damping, adhesion: cohesion energy density and liquid bridge), computed
//! once when the scene is built.

use crate::contact::{ContactModel, Damping, NormalKind};
use serde::{Deserialize, Serialize};

/// Handle of a material in a [`MaterialSet`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct MaterialId(pub u16);

/// A solid material.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// name used by scenes to refer to the material
    pub name: String,
    /// Young's modulus E [Pa]
    pub youngs_modulus: f64,
    /// Poisson's ratio ν [-]
    pub poisson_ratio: f64,
    /// density ρ [kg/m³]
    pub density: f64,
    /// coefficient of restitution e [-], 0 < e ≤ 1
    pub restitution: f64,
    /// Coulomb friction coefficient μ = tan φ [-]
    pub friction: f64,
    /// contact cohesion c [N] in the shear cap `Fs_max = Fn tanφ + c` (Cundall & Strack 1979)
    pub cohesion: f64,
    /// rolling friction coefficient μ_r [-] of the rolling-resistance torque `μ_r R* F_n`
    pub rolling_friction: f64,
    /// adhesion: cohesion energy density and surface liquid (all zero: a dry material)
    #[serde(default)]
    pub adhesion: Adhesion,
}

/// Adhesive properties of a material: simplified JKR cohesion and surface liquid (see
/// [`crate::contact::WetCohesive`] for the force laws). All zero is a dry, non-cohesive
/// material; a scene whose materials are all dry runs the adhesion-free kernel.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Adhesion {
    /// cohesion energy density k [J/m³] of the simplified JKR force `F = k A`
    pub cohesion_energy_density: f64,
    /// ratchet effect: the cohesive contact area follows the largest overlap the contact has
    /// reached (`A = π R* δ_max`) instead of the current one
    pub ratchet: bool,
    /// surface tension γ of the surface liquid [N/m] (0: no liquid bridge)
    pub surface_tension: f64,
    /// contact angle θ of the liquid on the solid [rad], 0 ≤ θ < π/2
    pub contact_angle: f64,
    /// surface liquid per particle as a fraction of the particle's solid volume [-]
    /// (the seed's water content, 15 % → 0.15)
    pub water_content: f64,
    /// fraction of each particle's free liquid a new bridge draws [-], 0 < φ ≤ 0.5
    pub bridge_fraction: f64,
    /// dynamic viscosity μ of the liquid [Pa·s] for the bridge's viscous force (0: none)
    pub liquid_viscosity: f64,
    /// coarse-graining ratio K ≥ 1 [-]: one model particle stands for K³ real grains (the
    /// seed's equivalent sphere size ratio); scales the capillary force (see
    /// [`crate::contact::WetCohesive`])
    pub size_ratio: f64,
}

impl Default for Adhesion {
    fn default() -> Self {
        Self {
            cohesion_energy_density: 0.0,
            ratchet: false,
            surface_tension: 0.0,
            contact_angle: 0.0,
            water_content: 0.0,
            bridge_fraction: DEFAULT_BRIDGE_FRACTION,
            liquid_viscosity: 0.0,
            size_ratio: 1.0,
        }
    }
}

/// Default fraction of each particle's free liquid that a new bridge draws [-] (the value of
/// the project's physics notes: a bridge takes 5 % of the two particles' liquid).
pub const DEFAULT_BRIDGE_FRACTION: f64 = 0.05;

impl Adhesion {
    /// True when the material forms liquid bridges (γ > 0 and some surface liquid).
    pub fn wet(&self) -> bool {
        self.surface_tension > 0.0 && self.water_content > 0.0
    }
    /// True when the material is cohesive or wet at all.
    pub fn active(&self) -> bool {
        self.cohesion_energy_density > 0.0 || self.surface_tension > 0.0
    }
}

impl Material {
    /// Shear modulus G = E / (2(1+ν)) [Pa].
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }
}

/// The materials of a scene.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MaterialSet {
    materials: Vec<Material>,
}

impl MaterialSet {
    /// Adds a material and returns its handle.
    pub fn insert(&mut self, m: Material) -> MaterialId {
        self.materials.push(m);
        MaterialId((self.materials.len() - 1) as u16)
    }
    /// The material behind a handle.
    pub fn get(&self, id: MaterialId) -> Option<&Material> {
        self.materials.get(id.0 as usize)
    }
    /// Looks a material up by name.
    pub fn find(&self, name: &str) -> Option<MaterialId> {
        self.materials
            .iter()
            .position(|m| m.name == name)
            .map(|i| MaterialId(i as u16))
    }
    /// Number of materials.
    pub fn len(&self) -> usize {
        self.materials.len()
    }
    /// True when there is no material.
    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }
    /// All materials in handle order.
    pub fn iter(&self) -> impl Iterator<Item = &Material> {
        self.materials.iter()
    }
}

/// Values a scene sets for one material pair instead of the mixing rules.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairOverride {
    /// the two materials
    pub a: MaterialId,
    /// the two materials
    pub b: MaterialId,
    /// restitution [-]
    pub restitution: Option<f64>,
    /// friction coefficient [-]
    pub friction: Option<f64>,
    /// cohesion [N]
    pub cohesion: Option<f64>,
    /// rolling friction [-]
    pub rolling_friction: Option<f64>,
    /// cohesion energy density [J/m³]
    #[serde(default)]
    pub cohesion_energy_density: Option<f64>,
    /// surface tension of the pair's liquid bridges [N/m]
    #[serde(default)]
    pub surface_tension: Option<f64>,
    /// ratchet effect on or off
    #[serde(default)]
    pub ratchet: Option<bool>,
}

/// Everything a contact law needs for one material pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairParams {
    /// effective modulus E* = [(1−ν1²)/E1 + (1−ν2²)/E2]⁻¹ [Pa]
    pub e_star: f64,
    /// effective shear modulus G* = [(2−ν1)/G1 + (2−ν2)/G2]⁻¹ [Pa] (Mindlin)
    pub g_star: f64,
    /// friction coefficient μ [-]
    pub friction: f64,
    /// cohesion c [N]
    pub cohesion: f64,
    /// rolling friction μ_r [-]
    pub rolling_friction: f64,
    /// restitution e [-]
    pub restitution: f64,
    /// dimensionless viscous damping η: c = η √(m* k) with k the tangent stiffness [-]
    pub eta: f64,
    /// stiffness-proportional damping β: c = β k (Cundall & Strack) [s]
    pub beta: f64,
    /// linear normal stiffness K_n [N/m] (linear law only)
    pub kn: f64,
    /// linear shear stiffness K_s [N/m] (linear law only)
    pub ks: f64,
    /// √(k_t / k_n) [-]: constant per pair in both laws (linear √(K_s/K_n), Hertz–Mindlin
    /// √(8G*/2E*)), so the shear dashpot η √(m* k_t) needs no square root of its own
    pub sqrt_kt_kn: f64,
    /// cohesion energy density k [J/m³] of the simplified JKR cohesion `F = k A`
    pub cohesion_density: f64,
    /// ratchet effect: the cohesive area follows the largest overlap reached
    pub ratchet: bool,
    /// capillary force per effective radius at contact, `4π γ cosθ · K` [N/m] (so that
    /// `F_0 = bridge_force · R*`; Willett et al. 2000, with the coarse-graining factor K); 0: no
    /// liquid bridge
    pub bridge_force: f64,
    /// Lian et al. (1993) rupture factor `1 + θ/2` [-] of `S_c = (1 + θ/2) V^{1/3}`
    pub rupture_factor: f64,
    /// liquid viscosity μ [Pa·s] of the bridge's viscous force
    pub bridge_viscosity: f64,
    /// fraction of each particle's free liquid a new bridge draws [-]
    pub bridge_fraction: f64,
}

impl PairParams {
    /// True when the pair has any adhesion (cohesion or a liquid bridge).
    #[inline(always)]
    pub fn adhesive(&self) -> bool {
        self.cohesion_density > 0.0 || self.bridge_force > 0.0
    }
}

/// Per-pair parameters for every ordered pair of materials, computed once.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MaterialPairTable {
    n: usize,
    pairs: Vec<PairParams>,
}

impl MaterialPairTable {
    /// Builds the table.
    ///
    /// Mixing rules where no override is given: E* and G* after Hertz and Mindlin (see
    /// [`PairParams`]); restitution, friction and cohesion are the geometric mean of the two
    /// materials' values. Adhesion: the cohesion energy density is the geometric mean (so a
    /// cohesive material against a non-cohesive one has none unless a pair value is given), the
    /// ratchet is on when either material has it; the liquid of a bridge (surface tension,
    /// contact angle, viscosity, bridge fraction, coarse-graining ratio) is that of the wetter
    /// material (the larger γ; the first on a tie), since a dry partner brings no liquid. A pair
    /// `surface_tension` replaces γ (the scene writes the boundary surface-tension multiplier
    /// this way). The damping coefficient is calibrated for the chosen normal law so that
    /// a binary collision gives exactly the pair's restitution (see
    /// [`crate::contact::damping_for_restitution`]).
    pub fn build(set: &MaterialSet, overrides: &[PairOverride], model: &ContactModel) -> Self {
        let n = set.len();
        let mut pairs = Vec::with_capacity(n * n);
        let mut cache: Vec<(f64, f64)> = Vec::new();
        for a in set.iter() {
            for b in set.iter() {
                let e_star = 1.0
                    / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus
                        + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus);
                let g_star = 1.0
                    / ((2.0 - a.poisson_ratio) / a.shear_modulus()
                        + (2.0 - b.poisson_ratio) / b.shear_modulus());
                let liquid = if b.adhesion.surface_tension > a.adhesion.surface_tension {
                    &b.adhesion
                } else {
                    &a.adhesion
                };
                let (ad_a, ad_b) = (&a.adhesion, &b.adhesion);
                pairs.push(PairParams {
                    e_star,
                    g_star,
                    cohesion_density: (ad_a.cohesion_energy_density * ad_b.cohesion_energy_density)
                        .sqrt(),
                    ratchet: ad_a.ratchet || ad_b.ratchet,
                    bridge_force: crate::contact::bridge_force_coefficient(
                        liquid.surface_tension,
                        liquid.contact_angle,
                        liquid.size_ratio,
                    ),
                    rupture_factor: 1.0 + 0.5 * liquid.contact_angle,
                    bridge_viscosity: liquid.liquid_viscosity,
                    bridge_fraction: liquid.bridge_fraction,
                    friction: (a.friction * b.friction).sqrt(),
                    cohesion: (a.cohesion * b.cohesion).sqrt(),
                    rolling_friction: (a.rolling_friction * b.rolling_friction).sqrt(),
                    restitution: (a.restitution * b.restitution).sqrt(),
                    ..PairParams::default()
                });
            }
        }
        for o in overrides {
            for (x, y) in [
                (o.a.0 as usize, o.b.0 as usize),
                (o.b.0 as usize, o.a.0 as usize),
            ] {
                let p = &mut pairs[x * n + y];
                if let Some(v) = o.restitution {
                    p.restitution = v;
                }
                if let Some(v) = o.friction {
                    p.friction = v;
                }
                if let Some(v) = o.cohesion {
                    p.cohesion = v;
                }
                if let Some(v) = o.rolling_friction {
                    p.rolling_friction = v;
                }
                if let Some(v) = o.cohesion_energy_density {
                    p.cohesion_density = v;
                }
                if let Some(v) = o.ratchet {
                    p.ratchet = v;
                }
                if let Some(gamma) = o.surface_tension {
                    // the liquid's other properties stay the wetter material's
                    let (ma, mb) = (&set.materials[x], &set.materials[y]);
                    let liquid = if mb.adhesion.surface_tension > ma.adhesion.surface_tension {
                        &mb.adhesion
                    } else {
                        &ma.adhesion
                    };
                    p.bridge_force = crate::contact::bridge_force_coefficient(
                        gamma,
                        liquid.contact_angle,
                        liquid.size_ratio,
                    );
                }
            }
        }
        for p in &mut pairs {
            match model.normal {
                NormalKind::Linear { kn, ks } => {
                    p.kn = kn;
                    p.ks = ks;
                    p.sqrt_kt_kn = (ks / kn).sqrt();
                }
                NormalKind::Hertz => p.sqrt_kt_kn = (4.0 * p.g_star / p.e_star).sqrt(),
            }
            match model.damping {
                Damping::Restitution => {
                    let hit = cache.iter().find(|(e, _)| *e == p.restitution).map(|c| c.1);
                    p.eta = hit.unwrap_or_else(|| {
                        let eta = crate::contact::damping_for_restitution(
                            model.normal.kind_tag(),
                            p.restitution,
                        );
                        cache.push((p.restitution, eta));
                        eta
                    });
                }
                Damping::StiffnessProportional { beta } => p.beta = beta,
                Damping::None => {}
            }
        }
        Self { n, pairs }
    }

    /// Parameters of the pair (a, b).
    #[inline(always)]
    pub fn get(&self, a: u16, b: u16) -> &PairParams {
        &self.pairs[a as usize * self.n + b as usize]
    }

    /// Number of materials the table covers.
    pub fn materials(&self) -> usize {
        self.n
    }

    /// All pair entries, row-major.
    pub fn entries(&self) -> &[PairParams] {
        &self.pairs
    }

    /// True when any pair is adhesive (cohesion or liquid bridge): the scene then runs the
    /// adhesive kernel, otherwise the adhesion-free one.
    pub fn any_adhesive(&self) -> bool {
        self.pairs.iter().any(PairParams::adhesive)
    }
}

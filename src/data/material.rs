//! Materials and the values a scene sets for material pairs.
//!
//! A [`MaterialSet`] holds the user's materials; the contact layer mixes them into its pair
//! table ([`crate::contact::MaterialPairTable`]), which holds everything a contact law needs for
//! every ordered pair.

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
    /// stiffness rule of the elastic–plastic rolling spring
    #[serde(default)]
    pub rolling_stiffness: Option<crate::contact::RollingStiffness>,
    /// dashpot ratio of the rolling spring [-]
    #[serde(default)]
    pub rolling_damping: Option<f64>,
}

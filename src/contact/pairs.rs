//! The material pair table: everything a contact law needs for each ordered pair of
//! materials, mixed from the two materials and the scene's pair values, and calibrated once
//! per law (stiffnesses, damping from restitution).

use super::{ContactModel, Damping};
use crate::data::{MaterialSet, PairOverride};
use serde::{Deserialize, Serialize};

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
    /// stiffness rule of the elastic–plastic rolling spring
    #[serde(default)]
    pub rolling_stiffness: super::RollingStiffness,
    /// dashpot ratio η_r of the rolling spring [-] (`None`: the rule's default)
    #[serde(default)]
    pub rolling_damping: Option<f64>,
    /// restitution e [-]
    pub restitution: f64,
    /// dimensionless viscous damping η: c = η √(m* k) with k the tangent stiffness [-]
    pub eta: f64,
    /// stiffness-proportional damping β: c = β k (Cundall & Strack) [s]
    pub beta: f64,
    /// linear normal stiffness K_n [N/m] (linear law; the loading stiffness K_1 of Walton–Braun)
    pub kn: f64,
    /// linear shear stiffness K_s [N/m] (linear and Walton–Braun laws)
    pub ks: f64,
    /// unloading stiffness K_2 [N/m] of the Walton–Braun law (`K_1/e²`; 0 for other laws)
    #[serde(default)]
    pub kn_unload: f64,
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
    /// [`super::damping_for_restitution`]).
    pub fn build(set: &MaterialSet, overrides: &[PairOverride], model: &ContactModel) -> Self {
        let n = set.len();
        let mats: Vec<_> = set.iter().collect();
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
                    bridge_force: super::bridge_force_coefficient(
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
                if let Some(v) = o.rolling_stiffness {
                    p.rolling_stiffness = v;
                }
                if let Some(v) = o.rolling_damping {
                    p.rolling_damping = Some(v);
                }
                if let Some(v) = o.cohesion_energy_density {
                    p.cohesion_density = v;
                }
                if let Some(v) = o.ratchet {
                    p.ratchet = v;
                }
                if let Some(gamma) = o.surface_tension {
                    // the liquid's other properties stay the wetter material's
                    let (ma, mb) = (mats[x], mats[y]);
                    let liquid = if mb.adhesion.surface_tension > ma.adhesion.surface_tension {
                        &mb.adhesion
                    } else {
                        &ma.adhesion
                    };
                    p.bridge_force = super::bridge_force_coefficient(
                        gamma,
                        liquid.contact_angle,
                        liquid.size_ratio,
                    );
                }
            }
        }
        for p in &mut pairs {
            model.normal.calibrate(p);
            match model.damping {
                Damping::Restitution => {
                    let hit = cache.iter().find(|(e, _)| *e == p.restitution).map(|c| c.1);
                    p.eta = hit.unwrap_or_else(|| {
                        let eta = model.normal.damping_for_restitution(p.restitution);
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

//! Adhesion part of a contact law: none, or cohesion with the ratchet and liquid bridges
//! ([`WetCohesive`]). Its history per contact is a [`Bond`]; its reach is the rupture
//! distance of the bridges.

use super::PairParams;
use serde::{Deserialize, Serialize};

/// The adhesive state of one contact (contact history, carried across neighbour rebuilds by pair
/// identity like the shear spring): the liquid of its bridge and the largest overlap it reached.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    /// liquid volume held in the pair's bridge [m³] (0: no bridge)
    pub liquid: f64,
    /// largest overlap of the current contact [m] (for the ratchet; 0 once separated)
    pub max_overlap: f64,
}

/// Smallest gap of the bridge's viscous force as a fraction of R* [-]: the lubrication force
/// `6π μ R*² v_n / S` diverges at contact, so the gap is taken as at least `0.01 R*` (an
/// asperity height; the touching contact's own damping takes over below it).
pub const VISCOUS_MIN_GAP_RATIO: f64 = 0.01;

/// Coarse-graining exponent p of the capillary force `F_model = K^p F(R)` [-] (see
/// [`WetCohesive`]).
pub const COARSE_GRAINING_EXPONENT: i32 = 1;

/// Capillary force per effective radius at contact [N/m]: `4π γ cosθ · K^p`, so that
/// `F_0 = bridge_force_coefficient · R*` (Willett et al. 2000 at zero gap, with `R = 2R*`;
/// `K` the coarse-graining ratio, see [`WetCohesive`]); γ [N/m], θ [rad].
pub fn bridge_force_coefficient(gamma: f64, theta: f64, size_ratio: f64) -> f64 {
    if gamma <= 0.0 {
        return 0.0;
    }
    4.0 * std::f64::consts::PI * gamma * theta.cos() * size_ratio.powi(COARSE_GRAINING_EXPONENT)
}

/// Capillary force [N] of a pendular bridge of volume `volume` [m³] across the gap `gap` [m]
/// (≤ 0: touching) between bodies of effective radius `r_eff` [m], with the pair's force
/// coefficient `coef` [N/m] (see [`bridge_force_coefficient`]).
///
/// Willett, Adans, Johnson & Seville (2000), *Capillary bridges between two spherical bodies*,
/// Langmuir 16, 9396–9405, closed form for equal spheres:
/// `F = 2π R γ cosθ / (1 + 2.1 S⁺ + 10.0 S⁺²)`, `S⁺ = (S/2) √(R/V)`. Unequal spheres and a
/// sphere on a wall use `R = 2R*` (Derjaguin: the force depends on the harmonic radius;
/// equal spheres give R exactly; a sphere on a plane gives `4π R γ cosθ` at contact).
#[inline(always)]
pub fn capillary_force(coef: f64, r_eff: f64, volume: f64, gap: f64) -> f64 {
    let f0 = coef * r_eff;
    if gap <= 0.0 {
        return f0;
    }
    let sp = 0.5 * gap * (2.0 * r_eff / volume).sqrt();
    f0 / (1.0 + 2.1 * sp + 10.0 * sp * sp)
}

/// Rupture distance of a bridge [m]: `S_c = (1 + θ/2) V^{1/3}` (Lian, Thornton & Adams 1993,
/// *A theoretical study of the liquid bridge forces between two rigid spherical bodies*,
/// J. Colloid Interface Sci. 161, 138–147), with `rupture_factor = 1 + θ/2`, V [m³].
#[inline(always)]
pub fn rupture_distance(rupture_factor: f64, volume: f64) -> f64 {
    rupture_factor * volume.cbrt()
}

/// The adhesion part of a contact law.
pub trait AdhesionLaw: Copy + Send + Sync + 'static {
    /// Whether the law acts at all (false: the kernel compiles without it).
    const ACTIVE: bool;
    /// Attractive normal force [N] (> 0 pulls the bodies together) of a touching contact at
    /// overlap `delta` > 0 [m], effective radius `r_eff` [m]; updates the bond's largest overlap.
    fn touching(&self, p: &PairParams, delta: f64, r_eff: f64, bond: &mut Bond) -> f64;
    /// Attractive normal force [N] of a bridged pair across the gap `gap` > 0 [m] with normal
    /// approach speed `vn` [m/s] (> 0 approaching), or `None` when the bridge ruptures.
    fn bridged(&self, p: &PairParams, gap: f64, r_eff: f64, vn: f64, bond: &Bond) -> Option<f64>;
    /// The part's reach [m]: the largest gap across which it still acts, for bridges of at most
    /// `volume` [m³] with the rupture factor `rupture_factor` [-] (0: it acts only on touching
    /// contacts).
    fn reach(&self, rupture_factor: f64, volume: f64) -> f64;
}

/// No adhesion.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoAdhesion;

impl AdhesionLaw for NoAdhesion {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn touching(&self, _: &PairParams, _: f64, _: f64, _: &mut Bond) -> f64 {
        0.0
    }
    #[inline(always)]
    fn bridged(&self, _: &PairParams, _: f64, _: f64, _: f64, _: &Bond) -> Option<f64> {
        None
    }
    fn reach(&self, _: f64, _: f64) -> f64 {
        0.0
    }
}

/// Cohesion and liquid bridges: wet and cohesive material.
///
/// **Cohesion** (simplified JKR, the energy-density form of EDEM's "JKR cohesion" and of
/// LIGGGHTS' `cohesion sjkr`): a touching contact attracts with `F_c = k A`, k the pair's
/// cohesion energy density [J/m³] and `A = π a² = π R* δ` the Hertzian contact area. With a
/// Hertz spring the net force `4/3 E*√R* δ^{3/2} − k π R* δ` has its largest pull, the pull-off
/// force, at `δ* = R* (k π / (2E*))²`: `F_po = k π R* δ* / 3`.
///
/// **Ratchet effect** (the seed's name; here defined as elasto-plastic adhesion after Luding
/// 2008, *Cohesive, frictional powders: contact models for tension*, Granular Matter 10,
/// 235–246, and Thakur et al. 2014, *Micromechanical analysis of cohesive granular materials
/// using the discrete element method with an adhesive elasto-plastic contact model*, Granular
/// Matter 16, 383–400): the contact patch flattened at the largest overlap δ_max keeps its
/// area while the contact lasts, `A = π R* max(δ, δ_max)`, so the pull-off `k π R* δ_max`
/// grows with the deepest compression the contact has seen; δ_max is forgotten when the
/// bodies separate.
///
/// **Liquid bridge**: a bridge forms when two bodies touch and at least one carries free
/// liquid; it draws the fraction φ of each particle's free liquid (a wall has none). Its
/// capillary force is [`capillary_force`] (Willett et al. 2000), constant `F_0 = 4π R* γ cosθ`
/// while touching, falling with the gap, until it ruptures at [`rupture_distance`] (Lian et
/// al. 1993); its liquid then goes back to the two particles, half each (all of it to the
/// particle for a wall), and no force acts until they touch again. Across the gap the
/// optional viscous force of the liquid, `F_v = 6π μ R*² v_n / S` (Pitois, Moucheront &
/// Chateau 2000, J. Colloid Interface Sci. 231, 26–31; Adams & Perchard 1985, Inst. Chem. Eng.
/// Symp. Ser. 91, 147–160), resists the normal relative motion, with S at least
/// [`VISCOUS_MIN_GAP_RATIO`] R*.
///
/// **Coarse graining** (the seed's equivalent sphere size ratio K): a model sphere of radius R
/// stands for K³ real grains of radius R/K. Under stress similarity (Bierwisch, Kraft, Riedel
/// & Moseler 2009, *Three-dimensional discrete element models for the granular statics and
/// dynamics of powders in cavity filling*, J. Mech. Phys. Solids 57, 10–31), a model contact
/// carries the forces of the K² real contacts across its share of a cross-section; the real
/// grains' capillary force is linear in their radius, `F(R/K) = F(R)/K`, so a model contact
/// carries `K² F(R/K) = K F(R)`: the capillary force is scaled by K
/// ([`COARSE_GRAINING_EXPONENT`] = 1), which keeps the cohesive strength of the bulk
/// (≈ capillary force / grain size²) that of the fine material. The bridge geometry (gap,
/// volume, rupture distance) stays at the model scale.
///
/// The repulsive contact force, friction cap and rolling resistance are those of the dry
/// contact (the cap sees the repulsive force); the adhesive force is added along the normal.
/// Cohesion and capillary force only pull; the viscous force resists the normal relative
/// motion either way.
#[derive(Clone, Copy, Debug, Default)]
pub struct WetCohesive;

impl AdhesionLaw for WetCohesive {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn touching(&self, p: &PairParams, delta: f64, r_eff: f64, bond: &mut Bond) -> f64 {
        let mut f = 0.0;
        if p.cohesion_density > 0.0 {
            let d = if p.ratchet {
                if delta > bond.max_overlap {
                    bond.max_overlap = delta;
                }
                bond.max_overlap
            } else {
                delta
            };
            f += p.cohesion_density * std::f64::consts::PI * r_eff * d;
        }
        if bond.liquid > 0.0 {
            f += p.bridge_force * r_eff;
        }
        f
    }
    #[inline(always)]
    fn bridged(&self, p: &PairParams, gap: f64, r_eff: f64, vn: f64, bond: &Bond) -> Option<f64> {
        if gap >= rupture_distance(p.rupture_factor, bond.liquid) {
            return None;
        }
        let mut f = capillary_force(p.bridge_force, r_eff, bond.liquid, gap);
        if p.bridge_viscosity > 0.0 {
            let s = gap.max(VISCOUS_MIN_GAP_RATIO * r_eff);
            f -= 6.0 * std::f64::consts::PI * p.bridge_viscosity * r_eff * r_eff * vn / s;
        }
        Some(f)
    }
    /// A bridge acts until it ruptures at [`rupture_distance`].
    fn reach(&self, rupture_factor: f64, volume: f64) -> f64 {
        rupture_distance(rupture_factor, volume)
    }
}

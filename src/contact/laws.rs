//! Contact laws, composed from parts: a normal law × a tangential law × a rolling law × an
//! adhesion law.
//!
//! * Normal: [`LinearNormal`] (Cundall & Strack 1979: `F_n = K_n δ`, the total form of the
//!   incremental `ΔF_n = K_n Δn`) or [`HertzNormal`] (Hertz 1882: `F_n = 4/3 E* √R* δ^{3/2}`).
//! * Damping: viscous, `c = η √(m* k)` with `k` the tangent stiffness and `η` calibrated from the
//!   restitution (see [`damping_for_restitution`]), or stiffness-proportional `C = βK`
//!   (Cundall & Strack's contact damping).
//! * Tangential: [`NoFriction`] or [`ShearSpring`], the incremental shear spring with history and
//!   the Coulomb cap `Fs_max = Fn tanφ + c`. With the linear law its stiffness is `K_s`; with
//!   Hertz it is Mindlin's `k_t = 8 G* √(R* δ)` (Hertz–Mindlin no-slip, as in LIGGGHTS/EDEM).
//!
//! * Adhesion: [`NoAdhesion`] or [`WetCohesive`], simplified JKR cohesion `F = k A` with the
//!   ratchet effect, plus the liquid bridge after Willett et al. (2000) with rupture after
//!   Lian et al. (1993); its state per contact is a [`Bond`].
//!
//! The repulsive normal force is never attractive (it is limited to ≥ 0; adhesion adds its
//! attraction separately), and the damping calibration
//! accounts for that limit, so a binary collision returns the input restitution exactly.
//! The hot loop ([`crate::pipeline`]) is generic over the two parts, so a scene pays only for the
//! parts it turns on.

use crate::data::PairParams;
use crate::math::Linear;
use serde::{Deserialize, Serialize};

/// Which normal law a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum NormalKind {
    /// linear spring: normal stiffness `kn` [N/m], shear stiffness `ks` [N/m]
    Linear {
        /// normal stiffness K_n [N/m]
        kn: f64,
        /// shear stiffness K_s [N/m]
        ks: f64,
    },
    /// Hertz (normal) and Mindlin (tangential) from the materials' E, ν
    Hertz,
}

/// A normal law without its parameters, for calibration.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalTag {
    /// linear spring
    Linear,
    /// Hertz
    Hertz,
}

impl NormalKind {
    /// The law without its parameters.
    pub fn kind_tag(&self) -> NormalTag {
        match self {
            NormalKind::Linear { .. } => NormalTag::Linear,
            NormalKind::Hertz => NormalTag::Hertz,
        }
    }
}

/// Which tangential law a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TangentialKind {
    /// frictionless contacts
    None,
    /// shear spring with history and Coulomb cap
    Spring,
}

/// Which rolling-resistance law a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RollingKind {
    /// none: spheres roll freely
    None,
    /// constant directional torque (see [`ConstantTorque`])
    ConstantTorque,
    /// elastic–plastic spring (see [`ElasticPlasticSpring`])
    ElasticPlasticSpring,
}

/// Which adhesion law a scene uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum AdhesionKind {
    /// none: the adhesion-free kernel (a dry scene runs exactly the code it ran before)
    None,
    /// simplified JKR cohesion with ratchet and liquid bridges (see [`WetCohesive`]), with the
    /// per-pair values of the material table (a pair with all zero has no adhesion)
    WetCohesive,
}

/// How contacts dissipate energy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Damping {
    /// viscous damping calibrated from each pair's restitution
    Restitution,
    /// `C = β K` [s] (Cundall & Strack 1979)
    StiffnessProportional {
        /// β [s]
        beta: f64,
    },
    /// no contact damping (elastic)
    None,
}

/// The contact model of a scene: one normal and one tangential part plus damping.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactModel {
    /// normal law
    pub normal: NormalKind,
    /// tangential law
    pub tangential: TangentialKind,
    /// rolling resistance
    pub rolling: RollingKind,
    /// contact damping
    pub damping: Damping,
    /// adhesion (cohesion and liquid bridges)
    pub adhesion: AdhesionKind,
}

/// The normal part of a contact law.
pub trait NormalLaw: Copy + Send + Sync + 'static {
    /// Elastic normal force [N] and tangent stiffness dF/dδ [N/m] at overlap `delta` [m]
    /// for effective radius `r_eff` [m]; also `√(R* δ)` [m] for the shear law.
    fn elastic(&self, p: &PairParams, delta: f64, r_eff: f64) -> (f64, f64, f64);
    /// Shear stiffness [N/m] at this contact; `sqrt_rd` = √(R* δ) [m].
    fn shear_stiffness(&self, p: &PairParams, sqrt_rd: f64) -> f64;
    /// Elastic energy [J] stored at overlap `delta` [m].
    fn energy(&self, p: &PairParams, delta: f64, r_eff: f64) -> f64;
}

/// Linear normal spring (Cundall & Strack 1979).
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearNormal;

impl NormalLaw for LinearNormal {
    #[inline(always)]
    fn elastic(&self, p: &PairParams, delta: f64, _r_eff: f64) -> (f64, f64, f64) {
        (p.kn * delta, p.kn, 0.0)
    }
    #[inline(always)]
    fn shear_stiffness(&self, p: &PairParams, _sqrt_rd: f64) -> f64 {
        p.ks
    }
    fn energy(&self, p: &PairParams, delta: f64, _r_eff: f64) -> f64 {
        0.5 * p.kn * delta * delta
    }
}

/// Hertz normal contact with Mindlin no-slip shear stiffness.
///
/// `F = 4/3 E* √R* δ^{3/2}`, `k_n = dF/dδ = 2 E* √(R* δ)`, `k_t = 8 G* √(R* δ)`
/// (Hertz 1882; Mindlin 1949; as used in LIGGGHTS and EDEM).
#[derive(Clone, Copy, Debug, Default)]
pub struct HertzNormal;

impl NormalLaw for HertzNormal {
    #[inline(always)]
    fn elastic(&self, p: &PairParams, delta: f64, r_eff: f64) -> (f64, f64, f64) {
        let s = (r_eff * delta).sqrt();
        let k = 2.0 * p.e_star * s;
        (k * delta * (2.0 / 3.0), k, s)
    }
    #[inline(always)]
    fn shear_stiffness(&self, p: &PairParams, sqrt_rd: f64) -> f64 {
        8.0 * p.g_star * sqrt_rd
    }
    fn energy(&self, p: &PairParams, delta: f64, r_eff: f64) -> f64 {
        // ∫ 4/3 E* √R* δ^{3/2} dδ = 8/15 E* √R* δ^{5/2}
        8.0 / 15.0 * p.e_star * r_eff.sqrt() * delta.powf(2.5)
    }
}

/// The tangential part of a contact law.
pub trait TangentialLaw: Copy + Send + Sync + 'static {
    /// Whether the law uses the history column at all.
    const ACTIVE: bool;
    /// Tangential force [N] on the first body, given the shear stiffness `kt` [N/m], shear damping
    /// `ct` [N·s/m], normal force `fn_` [N], relative tangential velocity `vt` [m/s], contact
    /// normal `n`, time step `dt` [s]; updates the stored shear displacement `hist` [m].
    #[allow(clippy::too_many_arguments)]
    fn force<V: Linear>(
        &self,
        p: &PairParams,
        kt: f64,
        ct: f64,
        fn_: f64,
        vt: V,
        n: V,
        hist: &mut V,
        dt: f64,
    ) -> V;
}

/// Frictionless contacts.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoFriction;

impl TangentialLaw for NoFriction {
    const ACTIVE: bool = false;
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn force<V: Linear>(
        &self,
        _p: &PairParams,
        _kt: f64,
        _ct: f64,
        _fn: f64,
        _vt: V,
        _n: V,
        _hist: &mut V,
        _dt: f64,
    ) -> V {
        V::zero()
    }
}

/// Incremental shear spring with Coulomb cap `Fs_max = μ F_n + c` (Cundall & Strack 1979).
///
/// The stored displacement is first projected onto the current tangent plane (as LAMMPS and
/// LIGGGHTS do; the magnitude lost is second order in the rotation per step), then incremented
/// by `v_t Δt`; the trial force `−k_t ξ − c_t v_t` is capped at
/// `Fs_max`, and on sliding the spring is reset to the capped force (as in LAMMPS/LIGGGHTS).
#[derive(Clone, Copy, Debug, Default)]
pub struct ShearSpring;

impl TangentialLaw for ShearSpring {
    const ACTIVE: bool = true;
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn force<V: Linear>(
        &self,
        p: &PairParams,
        kt: f64,
        ct: f64,
        fn_: f64,
        vt: V,
        n: V,
        hist: &mut V,
        dt: f64,
    ) -> V {
        let mut h = *hist;
        h -= n * h.inner(n);
        h += vt * dt;
        let mut ft = -(h * kt) - vt * ct;
        let cap = p.friction * fn_ + p.cohesion;
        let f2 = ft.norm2();
        if f2 > cap * cap {
            let scale = if f2 > 0.0 { cap / f2.sqrt() } else { 0.0 };
            ft *= scale;
            if kt > 0.0 {
                h = -(ft + vt * ct) * (1.0 / kt);
            }
        }
        *hist = h;
        ft
    }
}

/// The rolling-resistance part of a contact law.
pub trait RollingLaw: Copy + Send + Sync + 'static {
    /// Whether the law acts at all.
    const ACTIVE: bool;
    /// Whether the law keeps a rolling moment per contact (history column).
    const HISTORY: bool;
    /// Rolling-resistance torque [N·m] on the first body for the rolling part `w_roll` [rad/s]
    /// of the relative spin, normal force `fn_` [N] and normal stiffness `kn` [N/m], effective
    /// radius `r_eff` [m] and moment of inertia `i_eff` [kg·m²] over the step `dt` [s]; `hist`
    /// is the contact's stored rolling moment [N·m] (already in the current tangent plane).
    #[allow(clippy::too_many_arguments)]
    fn torque<A: Linear>(
        &self,
        mu_r: f64,
        fn_: f64,
        kn: f64,
        r_eff: f64,
        w_roll: A,
        i_eff: f64,
        hist: &mut A,
        dt: f64,
    ) -> A;
}

/// No rolling resistance.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoRolling;

impl RollingLaw for NoRolling {
    const ACTIVE: bool = false;
    const HISTORY: bool = false;
    #[inline(always)]
    fn torque<A: Linear>(
        &self,
        _: f64,
        _: f64,
        _: f64,
        _: f64,
        _: A,
        _: f64,
        _: &mut A,
        _: f64,
    ) -> A {
        A::zero()
    }
}

/// Constant directional torque (model A of Ai, Chen, Rotter & Ooi 2011; as in LIGGGHTS' `cdt`):
/// `M_r = −μ_r R* F_n ŵ_r`, opposing the relative rolling spin. So that it cannot reverse the
/// spin within one step (the chatter of the plain model at rest), its magnitude is limited to
/// `I* |w_r| / Δt`, the torque that stops the relative rolling in one step. A sphere then rests
/// on an incline for tan θ ≤ μ_r (and μ ≥ tan θ) and rolls above.
#[derive(Clone, Copy, Debug, Default)]
pub struct ConstantTorque;

impl RollingLaw for ConstantTorque {
    const ACTIVE: bool = true;
    const HISTORY: bool = false;
    #[inline(always)]
    fn torque<A: Linear>(
        &self,
        mu_r: f64,
        fn_: f64,
        _kn: f64,
        r_eff: f64,
        w_roll: A,
        i_eff: f64,
        _hist: &mut A,
        dt: f64,
    ) -> A {
        let w2 = w_roll.norm2();
        if w2 == 0.0 || mu_r == 0.0 {
            return A::zero();
        }
        let w = w2.sqrt();
        let m = (mu_r * r_eff * fn_).min(i_eff * w / dt);
        w_roll * (-m / w)
    }
}

/// Damping ratio η_r of the rolling dashpot of [`ElasticPlasticSpring`] [-] (Ai et al. 2011
/// recommend 0.3).
pub const ROLLING_DAMPING_RATIO: f64 = 0.3;

/// Elastic–plastic spring–dashpot rolling resistance (model C of Ai, Chen, Rotter & Ooi 2011,
/// after Iwashita & Oda 1998): the rolling moment grows with the relative rolling rotation,
/// `M ← M − k_r w_r Δt`, with `k_r = 2.25 k_n μ_r² R*²`, and is capped at `μ_r R* F_n` (full
/// mobilisation, then it acts as the constant torque); below the cap a dashpot
/// `−2 η_r √(I* k_r) w_r` damps the spring. It holds a sphere at rest elastically, without the
/// creep of [`ConstantTorque`].
#[derive(Clone, Copy, Debug, Default)]
pub struct ElasticPlasticSpring;

impl RollingLaw for ElasticPlasticSpring {
    const ACTIVE: bool = true;
    const HISTORY: bool = true;
    #[inline(always)]
    fn torque<A: Linear>(
        &self,
        mu_r: f64,
        fn_: f64,
        kn: f64,
        r_eff: f64,
        w_roll: A,
        i_eff: f64,
        hist: &mut A,
        dt: f64,
    ) -> A {
        if mu_r == 0.0 {
            *hist = A::zero();
            return A::zero();
        }
        let kr = 2.25 * kn * mu_r * mu_r * r_eff * r_eff;
        let mut m = *hist - w_roll * (kr * dt);
        let cap = mu_r * r_eff * fn_;
        let m2 = m.norm2();
        if m2 > cap * cap {
            // fully mobilised: the spring slips at the cap, no damping (model C, f = 0)
            m *= cap / m2.sqrt();
            *hist = m;
            return m;
        }
        *hist = m;
        // elastic phase: viscous damping C_r = 2 η_r √(I* k_r), η_r = 0.3 (Ai et al. 2011)
        m - w_roll * (2.0 * ROLLING_DAMPING_RATIO * (i_eff * kr).sqrt())
    }
}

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
}

/// Dimensionless damping coefficient η of `c = η √(m* k)` that makes a binary collision of the
/// given normal law rebound with restitution `e` [-], with the normal force limited to ≥ 0.
///
/// The collision is velocity-independent in both laws once `c` scales with √k, so one
/// dimensionless ODE decides e(η): linear, `ξ'' = −ξ − η ξ'`; Hertz (with `k = 2E*√(R*δ)`),
/// `ξ'' = −ξ^{3/2} − η √1.5 ξ^{1/4} ξ'`, with `ξ(0) = 0`, `ξ'(0) = 1`. It is integrated with RK4
/// and e(η) is inverted by bisection to 1e-10. Without the force limit the linear case has the
/// closed form η = 2ζ, ζ = −ln e / √(π² + ln² e); the Hertz case is LIGGGHTS' Tsuji-type
/// `γ = −2√(5/6) β √(S_n m*)`, β = ln e/√(ln² e + π²) — neither is exact under the limit,
/// which is why the engine calibrates.
pub fn damping_for_restitution(law: NormalTag, e: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let e = e.max(1e-6);
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while collision_restitution(law, hi) > e && hi < 1e4 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if collision_restitution(law, mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-10 * hi.max(1e-3) {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Restitution of the dimensionless collision of [`damping_for_restitution`] for damping `eta`.
pub fn collision_restitution(law: NormalTag, eta: f64) -> f64 {
    let accel = |x: f64, v: f64| -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let f = match law {
            NormalTag::Linear => x + eta * v,
            NormalTag::Hertz => x * x.sqrt() + eta * 1.5_f64.sqrt() * x.sqrt().sqrt() * v,
        };
        -f.max(0.0)
    };
    let h = 2e-4;
    let (mut x, mut v) = (0.0_f64, 1.0_f64);
    let mut t = 0.0;
    loop {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (
            v + 0.5 * h * k1v,
            accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v),
        );
        let (k3x, k3v) = (
            v + 0.5 * h * k2v,
            accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v),
        );
        let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
        let nx = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let nv = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        t += h;
        if nx <= 0.0 && t > h {
            return (-nv).max(0.0);
        }
        // once the force has vanished on the way out the motion is free: exit speed is final
        if nv < 0.0 && accel(nx, nv) == 0.0 {
            return -nv;
        }
        if v > 0.0 && nv <= 0.0 && nx <= 0.0 {
            return 0.0;
        }
        x = nx;
        v = nv;
        if t > 1e3 {
            return 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibrated_linear_damping_gives_the_input_restitution() {
        for e in [0.1, 0.3, 0.5, 0.8, 0.95] {
            let eta = damping_for_restitution(NormalTag::Linear, e);
            let got = collision_restitution(NormalTag::Linear, eta);
            assert!((got - e).abs() < 1e-7, "e {e}: got {got}");
        }
    }

    #[test]
    fn closed_form_linear_damping_overshoots_restitution_under_the_force_limit() {
        // The closed form assumes the dashpot may pull at the end of contact; with the force
        // limited to ≥ 0 the particle leaves as soon as the force vanishes, faster, so the
        // closed-form η gives a larger e than asked and the calibrated η is larger.
        let e: f64 = 0.5;
        let zeta = -e.ln() / (std::f64::consts::PI.powi(2) + e.ln().powi(2)).sqrt();
        let closed = collision_restitution(NormalTag::Linear, 2.0 * zeta);
        assert!(closed > e + 0.01, "closed form gives {closed}");
        assert!(damping_for_restitution(NormalTag::Linear, e) > 2.0 * zeta);
    }

    #[test]
    fn elastic_hertz_collision_returns_unit_restitution() {
        assert!((collision_restitution(NormalTag::Hertz, 0.0) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn shear_spring_caps_at_coulomb_plus_cohesion() {
        let p = PairParams {
            friction: 0.5,
            cohesion: 0.1,
            ..Default::default()
        };
        let mut h = nalgebra::Vector3::zeros();
        let n = nalgebra::Vector3::new(0.0, 0.0, 1.0);
        let vt = nalgebra::Vector3::new(1.0, 0.0, 0.0);
        let f = ShearSpring.force(&p, 1e3, 0.0, 2.0, vt, n, &mut h, 1.0);
        assert!((f.norm() - (0.5 * 2.0 + 0.1)).abs() < 1e-12);
        assert!((h.norm() * 1e3 - 1.1).abs() < 1e-9);
    }
}

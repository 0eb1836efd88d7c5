//! Rolling-resistance part of a contact law: none, the constant directional torque, or the
//! elastic–plastic spring (Ai, Chen, Rotter & Ooi 2011). The spring's history is the rolling
//! moment [N·m] of each contact.

use crate::math::Linear;
use serde::{Deserialize, Serialize};

/// How the elastic–plastic rolling spring's stiffness `k_r` [N·m/rad] follows from the contact
/// (per material pair).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RollingStiffness {
    /// `k_r = 2.25 k_n μ_r² R*²` (Ai, Chen, Rotter & Ooi 2011, eq. 13, after Iwashita & Oda
    /// 1998), `k_n` the normal tangent stiffness [N/m]; dashpot ratio 0.3 by default
    #[default]
    Ai2011,
    /// `k_r = k_t R*²` (LIGGGHTS `rolling_friction epsd2`, after Wensrich & Katterfeld 2012),
    /// `k_t` the tangential stiffness [N/m]; no dashpot by default, as in LIGGGHTS
    Epsd2,
}

impl RollingStiffness {
    /// The dashpot ratio η_r [-] of the rule when a pair sets none: 0.3 for
    /// [`RollingStiffness::Ai2011`] (Ai et al. 2011), 0 for [`RollingStiffness::Epsd2`].
    pub fn default_damping(self) -> f64 {
        match self {
            RollingStiffness::Ai2011 => ROLLING_DAMPING_RATIO,
            RollingStiffness::Epsd2 => 0.0,
        }
    }

    /// The rolling stiffness `k_r` [N·m/rad] from the normal and tangential stiffnesses `kn`,
    /// `kt` [N/m], the rolling friction `mu_r` [-] and the effective radius `r_eff` [m].
    #[inline(always)]
    pub fn stiffness(self, kn: f64, kt: f64, mu_r: f64, r_eff: f64) -> f64 {
        match self {
            RollingStiffness::Ai2011 => 2.25 * kn * mu_r * mu_r * r_eff * r_eff,
            RollingStiffness::Epsd2 => kt * r_eff * r_eff,
        }
    }
}

/// The rolling-resistance part of a contact law.
pub trait RollingLaw: Copy + Send + Sync + 'static {
    /// Whether the law acts at all.
    const ACTIVE: bool;
    /// Whether the law keeps a rolling moment per contact (history column).
    const HISTORY: bool;
    /// Rolling-resistance torque [N·m] on the first body for the rolling part `w_roll` [rad/s]
    /// of the relative spin, normal force `fn_` [N], rolling spring `(k_r [N·m/rad], η_r [-])`
    /// (stiffness and dashpot ratio, see [`RollingStiffness`]), effective radius `r_eff` [m]
    /// and moment of inertia `i_eff` [kg·m²] over the step `dt` [s]; `hist` is the contact's
    /// stored rolling moment [N·m] (already in the current tangent plane).
    #[allow(clippy::too_many_arguments)]
    fn torque<A: Linear>(
        &self,
        mu_r: f64,
        fn_: f64,
        spring: (f64, f64),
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
        _: (f64, f64),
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
        _spring: (f64, f64),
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
/// `M ← M − k_r w_r Δt`, and is capped at `μ_r R* F_n` (full mobilisation, then it acts as the
/// constant torque); below the cap a dashpot `−2 η_r √(I* k_r) w_r` damps the spring. It holds a
/// sphere at rest elastically, without the creep of [`ConstantTorque`]. The stiffness rule and
/// the dashpot ratio are per material pair ([`RollingStiffness`]): Ai et al.'s
/// `k_r = 2.25 k_n μ_r² R*²` with `η_r = 0.3` by default, or LIGGGHTS' `epsd2`
/// `k_r = k_t R*²` (LIGGGHTS 3.x documentation of `rolling_friction epsd2`), with no dashpot
/// by default. Under a steady torque `M` below the cap the spring deflects by `M / k_r`.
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
        (kr, eta_r): (f64, f64),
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
        // elastic phase: viscous damping C_r = 2 η_r √(I* k_r) (Ai et al. 2011: η_r = 0.3)
        if eta_r == 0.0 {
            return m;
        }
        m - w_roll * (2.0 * eta_r * (i_eff * kr).sqrt())
    }
}

//! A contact law composed of its parts, and the one evaluation every caller uses.
//!
//! [`Law`] holds a normal, a tangential, a rolling and an adhesion part. [`Law::touching`] is
//! the force–displacement law of one touching contact, seen from body i: the normal law's
//! elastic force plus the dashpot `c = η √(m* k) + β k` on the tangent stiffness k (limited to a
//! repulsive total), the adhesive pull, the tangential spring with its Coulomb cap, and the
//! rolling torque. The pair kernel and the wall loop call it (with the geometry of a sphere
//! pair or of a sphere on a wall), the bruise observer calls [`Law::normal_force`], the energy
//! ledger [`Law::stored_energy`] and the critical step [`Law::stiffness_bound`]: no formula of
//! the law is written twice.

use super::{AdhesionLaw, Elastic, HistoryMut, NormalLaw, PairParams, RollingLaw, TangentialLaw};
use crate::math::{Linear, Space};

/// A contact law: its normal, tangential, rolling and adhesion parts.
#[derive(Clone, Copy, Debug, Default)]
pub struct Law<N, T, R, A> {
    /// normal part
    pub normal: N,
    /// tangential part
    pub tangential: T,
    /// rolling-resistance part
    pub rolling: R,
    /// adhesion part
    pub adhesion: A,
}

/// The kinematics of one touching contact, seen from body i (the partner is body j or a wall).
#[derive(Clone, Copy, Debug)]
pub struct Touch<S: Space> {
    /// unit contact normal, from i towards the partner
    pub normal: S::V,
    /// overlap δ > 0 [m]
    pub delta: f64,
    /// effective radius R* of the normal, rolling and shear laws [m]
    pub r_eff: f64,
    /// radius the adhesion sees [m] (R* for a pair; the particle's radius on a wall)
    pub r_adhesion: f64,
    /// effective mass m* [kg]
    pub m_eff: f64,
    /// effective moment of inertia I* [kg·m²] (rolling resistance only)
    pub i_eff: f64,
    /// velocity of i's contact point relative to the partner's [m/s]
    pub v_rel: S::V,
    /// normal approach speed the dashpot uses [m/s] (> 0 approaching)
    pub vn_damp: f64,
    /// rolling part of i's spin relative to the partner's [rad/s]
    pub w_roll: S::A,
}

/// What one contact's law gives, on body i.
#[derive(Clone, Copy, Debug)]
pub struct Response<S: Space> {
    /// total force on i [N]: normal, adhesive and tangential
    pub force: S::V,
    /// tangential part of `force` [N] (its moment arms are the caller's)
    pub tangential: S::V,
    /// rolling-resistance torque on i [N·m]
    pub rolling: S::A,
    /// repulsive normal force magnitude (elastic plus dashpot, ≥ 0) [N]
    pub normal_force: f64,
    /// adhesive normal force [N] (> 0 pulls)
    pub adhesion: f64,
    /// normal approach speed of the contact points [m/s] (> 0 approaching)
    pub vn: f64,
}

/// The normal response the bruise observer needs: the force as the kernel computes it.
#[derive(Clone, Copy, Debug)]
pub struct NormalResponse {
    /// repulsive normal force (elastic plus dashpot, ≥ 0) [N]
    pub force: f64,
    /// elastic part [N]
    pub elastic: f64,
}

impl<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw> Law<N, T, R, A> {
    /// The law of these parts.
    pub fn new(normal: N, tangential: T, rolling: R, adhesion: A) -> Self {
        Self {
            normal,
            tangential,
            rolling,
            adhesion,
        }
    }

    /// The contact law of one touching contact (see the module docs) over the step `dt` [s];
    /// updates the contact's history `h`.
    #[inline(always)]
    pub fn touching<S: Space>(
        &self,
        pp: &PairParams,
        c: &Touch<S>,
        h: HistoryMut<'_, S>,
        dt: f64,
    ) -> Response<S> {
        let nrm = c.normal;
        let vn = c.v_rel.inner(nrm);
        let (el, visc, fnm) = normal_response(
            self.normal,
            pp,
            c.delta,
            c.r_eff,
            c.m_eff,
            c.vn_damp,
            h.normal,
        );
        let kn = el.stiffness;
        let mut f = nrm * (-fnm);
        let mut fa = 0.0;
        if A::ACTIVE {
            fa = self.adhesion.touching(pp, c.delta, c.r_adhesion, h.bond);
            f += nrm * fa;
        }
        let mut ft = S::V::zero();
        if T::ACTIVE {
            let vt = c.v_rel - nrm * vn;
            let kt = self.normal.shear_stiffness(pp, el.sqrt_rd);
            // η √(m* k_t) = η √(m* k_n) √(k_t/k_n), the ratio being a pair constant
            let ct = visc * pp.sqrt_kt_kn + pp.beta * kt;
            ft = self.tangential.force(pp, kt, ct, fnm, vt, nrm, h.shear, dt);
            f += ft;
        }
        let mut mr = S::A::zero();
        if R::ACTIVE {
            if R::HISTORY {
                *h.rolling = S::roll_part(*h.rolling, nrm);
            }
            let spring = if R::HISTORY {
                let rule = pp.rolling_stiffness;
                let kt = match rule {
                    crate::contact::RollingStiffness::Ai2011 => 0.0,
                    crate::contact::RollingStiffness::Epsd2 => {
                        self.normal.shear_stiffness(pp, el.sqrt_rd)
                    }
                };
                let eta = pp.rolling_damping.unwrap_or(rule.default_damping());
                (rule.stiffness(kn, kt, pp.rolling_friction, c.r_eff), eta)
            } else {
                (0.0, 0.0)
            };
            mr = self.rolling.torque(
                pp.rolling_friction,
                fnm,
                spring,
                c.r_eff,
                c.w_roll,
                c.i_eff,
                h.rolling,
                dt,
            );
        }
        Response {
            force: f,
            tangential: ft,
            rolling: mr,
            normal_force: fnm,
            adhesion: fa,
            vn,
        }
    }

    /// Forgets the springs of a contact that no longer touches: the shear displacement, the
    /// rolling moment, the normal law's history and the adhesion's largest overlap. A liquid
    /// bridge is not a spring and stays (its rupture is the adhesion part's, see
    /// [`AdhesionLaw::bridged`]). Values already zero are not written, so the cache lines of
    /// the many candidates that do not touch stay clean.
    #[inline(always)]
    pub fn forget_springs<S: Space>(&self, h: &mut HistoryMut<'_, S>) {
        if T::ACTIVE && *h.shear != S::V::zero() {
            *h.shear = S::V::zero();
        }
        if R::HISTORY {
            *h.rolling = S::A::zero();
        }
        if N::HISTORY && *h.normal != 0.0 {
            *h.normal = 0.0;
        }
        if A::ACTIVE && h.bond.max_overlap != 0.0 {
            h.bond.max_overlap = 0.0;
        }
    }

    /// Energy stored in a touching contact [J]: (normal, shear `½ k_t |ξ|²`), for overlap
    /// `delta` [m], effective radius `r_eff` [m], normal history `hist` [m] and shear
    /// displacement `shear` [m].
    pub fn stored_energy<V: Linear>(
        &self,
        pp: &PairParams,
        delta: f64,
        r_eff: f64,
        hist: f64,
        shear: V,
    ) -> (f64, f64) {
        let normal = self.normal.energy(pp, delta, r_eff, hist);
        let mut h = hist;
        let Elastic { sqrt_rd, .. } = self.normal.elastic(pp, delta, r_eff, &mut h);
        (
            normal,
            0.5 * self.normal.shear_stiffness(pp, sqrt_rd) * shear.norm2(),
        )
    }

    /// Largest (normal, shear) stiffnesses [N/m] a contact can present at overlap `delta` [m]
    /// (the critical step's bound); the shear one is 0 without friction.
    pub fn stiffness_bound(&self, pp: &PairParams, delta: f64, r_eff: f64) -> (f64, f64) {
        let kn = self.normal.max_stiffness(pp, delta, r_eff);
        let ks = if T::ACTIVE {
            self.normal.shear_stiffness(pp, (r_eff * delta).sqrt())
        } else {
            0.0
        };
        (kn, ks)
    }
}

/// The normal part of [`Law::touching`]: the normal law's response, the viscous coefficient
/// `η √(m* k)` [N·s/m] and the repulsive force `max(F_el + (η √(m* k) + β k) v_n, 0)` [N].
#[inline(always)]
fn normal_response<N: NormalLaw>(
    normal: N,
    pp: &PairParams,
    delta: f64,
    r_eff: f64,
    m_eff: f64,
    vn_damp: f64,
    hist: &mut f64,
) -> (Elastic, f64, f64) {
    let el = normal.elastic(pp, delta, r_eff, hist);
    let kn = el.stiffness;
    let visc = pp.eta * (m_eff * kn).sqrt();
    let cn = visc + pp.beta * kn;
    (el, visc, (el.force + cn * vn_damp).max(0.0))
}

/// The repulsive normal force of a touching contact exactly as [`Law::touching`] computes it,
/// for overlap `delta` [m], effective radius `r_eff` [m] and mass `m_eff` [kg], dashpot speed
/// `vn_damp` [m/s], without changing the contact's normal history `hist` [m] (the bruise
/// observer's view of a contact).
#[inline]
pub fn normal_force<N: NormalLaw>(
    normal: N,
    pp: &PairParams,
    delta: f64,
    r_eff: f64,
    m_eff: f64,
    vn_damp: f64,
    hist: f64,
) -> NormalResponse {
    let mut h = hist;
    let (el, _, force) = normal_response(normal, pp, delta, r_eff, m_eff, vn_damp, &mut h);
    NormalResponse {
        force,
        elastic: el.force,
    }
}

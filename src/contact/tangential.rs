//! Tangential part of a contact law: frictionless, or the incremental shear spring with the
//! Coulomb cap `Fs_max = μ F_n + c` (Cundall & Strack 1979). Its history is the shear
//! displacement ξ [m] of each contact.

use super::PairParams;
use crate::math::Linear;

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

//! Contact laws, composed from parts: a normal law × damping × a tangential law × a rolling law
//! × an adhesion law, with the material pair table they read and the history they keep.
//!
//! * Normal ([`NormalLaw`], one file each): [`LinearNormal`] (Cundall & Strack 1979:
//!   `F_n = K_n δ`), [`HertzNormal`] (Hertz 1882: `F_n = 4/3 E* √R* δ^{3/2}`) and the
//!   elasto-plastic [`WaltonBraun`] (Walton & Braun 1986: loading `K_1`, unloading `K_2`, plastic
//!   overlap kept as history).
//! * Damping: viscous, `c = η √(m* k)` with `k` the tangent stiffness and `η` calibrated from the
//!   restitution (see [`damping_for_restitution`]), or stiffness-proportional `C = βK`
//!   (Cundall & Strack's contact damping).
//! * Tangential ([`TangentialLaw`]): [`NoFriction`] or [`ShearSpring`], the incremental shear
//!   spring with history and the Coulomb cap `Fs_max = Fn tanφ + c`. With the linear laws its
//!   stiffness is `K_s`; with Hertz it is Mindlin's `k_t = 8 G* √(R* δ)`.
//! * Rolling ([`RollingLaw`]): [`NoRolling`], [`ConstantTorque`], [`ElasticPlasticSpring`].
//! * Adhesion ([`AdhesionLaw`]): [`NoAdhesion`] or [`WetCohesive`], simplified JKR cohesion
//!   `F = k A` with the ratchet effect, plus the liquid bridge after Willett et al. (2000) with
//!   rupture after Lian et al. (1993); its state per contact is a [`Bond`].
//!
//! [`Law`] composes the parts and evaluates one contact for every caller; [`ContactModel`]
//! (the scene's choice) reaches the generic code through the one dispatch
//! ([`ContactModel::dispatch`]). Each part declares its history ([`HistoryLayout`]), carried as
//! one unit ([`ContactHistory`]). The repulsive normal force is never attractive (it is limited
//! to ≥ 0; adhesion adds its attraction separately), and the damping calibration accounts for
//! that limit, so a binary collision returns the input restitution exactly.
//!
//! Adding a normal law: one file implementing [`NormalLaw`] (with its pair calibration), one
//! variant of [`NormalKind`] with its arms in `model.rs` and `dispatch.rs` (the registration),
//! and the conformance suite (`tests/tests/contact_laws.rs`) run over it.

mod adhesion;
mod damping;
mod dispatch;
mod hertz;
mod history;
mod law;
mod linear;
mod model;
mod normal;
mod pairs;
mod rolling;
mod tangential;
mod walton_braun;

pub use adhesion::*;
pub use damping::*;
pub use dispatch::*;
pub use hertz::*;
pub use history::*;
pub use law::*;
pub use linear::*;
pub use model::*;
pub use normal::*;
pub use pairs::*;
pub use rolling::*;
pub use tangential::*;
pub use walton_braun::*;

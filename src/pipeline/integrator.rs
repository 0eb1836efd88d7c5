//! Time integrators over the particle columns.
//!
//! Every scheme is split around the force evaluation: [`Integrator::pre_force`] runs before the
//! forces at the new positions are computed (it may use the forces of the previous evaluation,
//! still in the force column), [`Integrator::post_force`] after.
//!
//! | scheme | before forces | after forces | order | stable for ω Δt < |
//! |---|---|---|---|---|
//! | central difference (leapfrog, Cundall) | x += v_{n+½} Δt | v_{n+3/2} = v_{n+½} + a Δt | 2 | 2 |
//! | velocity Verlet | v += a Δt/2; x += v Δt | v += a Δt/2 | 2 | 2 |
//! | symplectic Euler | v += a Δt; x += v Δt | – | 1 | 2 |
//! | explicit Euler | x += v Δt; v += a Δt (old a) | – | 1 | never (undamped) |
//!
//! Central difference keeps velocities at half steps, as in Cundall & Strack (1979); its first
//! step is a half kick from the initial velocity, which keeps it second order. Global damping
//! `C = αm`, `C* = αI` is applied inside its kick in Cundall's centred form
//! `v_{n+½} = [v_{n−½}(1 − αΔt/2) + (F/m)Δt] / (1 + αΔt/2)`; the other schemes take it as a force.

use crate::data::ParticleSet;
use crate::math::{Linear, Space};
use serde::{Deserialize, Serialize};

/// The time-integration scheme of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Cundall's central difference (leapfrog), velocities at half steps
    CentralDifference,
    /// velocity Verlet
    VelocityVerlet,
    /// symplectic (semi-implicit) Euler
    SymplecticEuler,
    /// explicit (forward) Euler, kept as the textbook case that fails
    ExplicitEuler,
}

impl Integrator {
    /// All schemes, for studies.
    pub const ALL: [Integrator; 4] = [
        Integrator::CentralDifference,
        Integrator::VelocityVerlet,
        Integrator::SymplecticEuler,
        Integrator::ExplicitEuler,
    ];

    /// The scene-file name of the scheme.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::CentralDifference => "central_difference",
            Integrator::VelocityVerlet => "velocity_verlet",
            Integrator::SymplecticEuler => "symplectic_euler",
            Integrator::ExplicitEuler => "explicit_euler",
        }
    }

    /// True when the stored velocity lags the force time by half a step (velocity Verlet and
    /// central difference hold v_{n+½} when forces at x_{n+1} are evaluated); the pipeline then
    /// evaluates velocity-dependent forces with `v_{n+½} + (F_n/m)Δt/2`, which is second-order
    /// accurate, instead of the lagging v_{n+½} (first order in the damping force).
    pub fn predicts_velocity(self) -> bool {
        matches!(
            self,
            Integrator::CentralDifference | Integrator::VelocityVerlet
        )
    }

    /// How the scheme applies a force evaluated in one step, as fractions of `dt`: the part
    /// applied in that step's final kick (after the evaluation), the part applied in the next
    /// step's kick before its drift, and the part applied at start-up by
    /// [`Integrator::initialise`] to the first evaluation. The pipeline weights the walls'
    /// impulse sums the same way, so a coupled body receives exactly the momentum the
    /// particles lose through it.
    pub fn kick_weights(self) -> KickWeights {
        match self {
            Integrator::CentralDifference => KickWeights {
                after: 1.0,
                next: 0.0,
                start: 0.5,
            },
            Integrator::VelocityVerlet => KickWeights {
                after: 0.5,
                next: 0.5,
                start: 0.0,
            },
            Integrator::SymplecticEuler | Integrator::ExplicitEuler => KickWeights {
                after: 0.0,
                next: 1.0,
                start: 0.0,
            },
        }
    }

    /// True when global damping is applied inside the kick rather than as a force.
    pub fn damps_in_kick(self) -> bool {
        matches!(self, Integrator::CentralDifference)
    }

    /// Start of the run, after the first force evaluation: central difference moves its
    /// velocities to the half step.
    pub fn initialise<S: Space>(self, p: &mut ParticleSet<S>, dt: f64, alpha: f64) {
        if self == Integrator::CentralDifference {
            kick(p, 0.5 * dt, alpha);
        }
    }

    /// Kick/drift before the force evaluation, fused with the two other per-particle passes
    /// that must happen before it: the velocities predicted to the force time (into `vpred`,
    /// for the half-step schemes, see [`Integrator::predicts_velocity`]) and the reset of the
    /// force and torque accumulators to gravity `m g` [N] and zero. One pass over the columns
    /// instead of four keeps the step memory-light at large N.
    ///
    /// Returns the largest squared displacement [m²], the sum of squared displacements
    /// (non-finite when the state is) and the work gravity did over the drift, `Σ m g·Δx` [J].
    pub fn pre_force<S: Space>(
        self,
        p: &mut ParticleSet<S>,
        dt: f64,
        gravity: S::V,
        vpred: &mut Vec<S::V>,
    ) -> (f64, f64, f64) {
        let n = p.len();
        if self.predicts_velocity() {
            vpred.resize(n, S::V::zero());
        } else {
            vpred.clear();
        }
        let h = 0.5 * dt;
        let mut max2 = 0.0f64;
        let mut sum2 = 0.0f64;
        let mut work = 0.0f64;
        macro_rules! pass {
            (|$f:ident, $t:ident, $im:ident, $ii:ident, $v:ident, $w:ident, $i:ident| $body:block) => {
                for $i in 0..n {
                    let $f = p.force[$i];
                    let $t = p.torque[$i];
                    let $im = p.inv_mass[$i];
                    let $ii = p.inv_inertia[$i];
                    #[allow(unused_mut)]
                    let mut $v = p.velocity[$i];
                    #[allow(unused_mut)]
                    let mut $w = p.angular_velocity[$i];
                    let dx: S::V = $body;
                    p.position[$i] += dx;
                    p.velocity[$i] = $v;
                    p.angular_velocity[$i] = $w;
                    let fg = gravity * p.mass[$i];
                    work += fg.inner(dx);
                    p.force[$i] = fg;
                    p.torque[$i] = S::A::zero();
                    let d2 = dx.norm2();
                    sum2 += d2;
                    if d2 > max2 {
                        max2 = d2;
                    }
                }
            };
        }
        match self {
            Integrator::CentralDifference => pass!(|f, _t, im, _ii, v, _w, i| {
                vpred[i] = v + f * (im * h);
                v * dt
            }),
            Integrator::VelocityVerlet => pass!(|f, t, im, ii, v, w, i| {
                v += f * (im * h);
                w += t * (ii * h);
                vpred[i] = v + f * (im * h);
                v * dt
            }),
            Integrator::SymplecticEuler => pass!(|f, t, im, ii, v, w, i| {
                v += f * (im * dt);
                w += t * (ii * dt);
                v * dt
            }),
            Integrator::ExplicitEuler => pass!(|f, t, im, ii, v, w, i| {
                let dx = v * dt;
                v += f * (im * dt);
                w += t * (ii * dt);
                dx
            }),
        }
        (max2, sum2, work)
    }

    /// Kick after the force evaluation; `alpha` is the global damping [1/s] (used only by
    /// central difference, see the module docs).
    pub fn post_force<S: Space>(self, p: &mut ParticleSet<S>, dt: f64, alpha: f64) {
        match self {
            Integrator::CentralDifference => kick(p, dt, alpha),
            Integrator::VelocityVerlet => kick(p, 0.5 * dt, 0.0),
            Integrator::SymplecticEuler | Integrator::ExplicitEuler => {}
        }
    }
}

/// Fractions of `dt` with which a force reaches the velocities (see
/// [`Integrator::kick_weights`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KickWeights {
    /// in the final kick of the step that evaluated it [-]
    pub after: f64,
    /// in the next step's kick before the drift [-]
    pub next: f64,
    /// at start-up, for the first evaluation [-]
    pub start: f64,
}

/// v += (F/m) h, ω += (T/I) h, with Cundall's centred global damping when `alpha` > 0.
fn kick<S: Space>(p: &mut ParticleSet<S>, h: f64, alpha: f64) {
    let n = p.len();
    let (vel, omg) = (&mut p.velocity, &mut p.angular_velocity);
    let (f, t) = (&p.force, &p.torque);
    let (im, ii) = (&p.inv_mass, &p.inv_inertia);
    if alpha > 0.0 {
        // Cundall's centred form over the kick length h (Δt, or Δt/2 for the first half kick)
        let a = 1.0 - 0.5 * alpha * h;
        let b = 1.0 / (1.0 + 0.5 * alpha * h);
        for i in 0..n {
            vel[i] = (vel[i] * a + f[i] * (im[i] * h)) * b;
            omg[i] = (omg[i] * a + t[i] * (ii[i] * h)) * b;
        }
    } else {
        for i in 0..n {
            vel[i] += f[i] * (im[i] * h);
            omg[i] += t[i] * (ii[i] * h);
        }
    }
}

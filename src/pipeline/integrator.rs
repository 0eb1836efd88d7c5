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
use crate::math::{Linear, Space, for_blocks, row_blocks, split_blocks};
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
            kick(p, 0.5 * dt, alpha, 1);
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
    ///
    /// With `threads` > 1 (and at least [`crate::math::PARALLEL_ROWS`] particles) the rows run in fixed
    /// blocks ([`crate::math::block_bounds`]); the columns come out bit-identical to the serial
    /// pass, and the two sums are added block by block in block order (the same bits for a
    /// given thread count, the serial sums to round-off).
    pub fn pre_force<S: Space>(
        self,
        p: &mut ParticleSet<S>,
        dt: f64,
        gravity: S::V,
        vpred: &mut Vec<S::V>,
        threads: usize,
    ) -> (f64, f64, f64) {
        let n = p.len();
        if self.predicts_velocity() {
            vpred.resize(n, S::V::zero());
        } else {
            vpred.clear();
        }
        let h = 0.5 * dt;
        match self {
            Integrator::CentralDifference => {
                drift_pass(p, vpred, gravity, threads, |f, _t, im, _ii, v, _w, vp| {
                    *vp = *v + f * (im * h);
                    *v * dt
                })
            }
            Integrator::VelocityVerlet => {
                drift_pass(p, vpred, gravity, threads, |f, t, im, ii, v, w, vp| {
                    *v += f * (im * h);
                    *w += t * (ii * h);
                    *vp = *v + f * (im * h);
                    *v * dt
                })
            }
            Integrator::SymplecticEuler => {
                drift_pass(p, vpred, gravity, threads, |f, t, im, ii, v, w, _vp| {
                    *v += f * (im * dt);
                    *w += t * (ii * dt);
                    *v * dt
                })
            }
            Integrator::ExplicitEuler => {
                drift_pass(p, vpred, gravity, threads, |f, t, im, ii, v, w, _vp| {
                    let dx = *v * dt;
                    *v += f * (im * dt);
                    *w += t * (ii * dt);
                    dx
                })
            }
        }
    }

    /// Kick after the force evaluation; `alpha` is the global damping [1/s] (used only by
    /// central difference, see the module docs).
    pub fn post_force<S: Space>(self, p: &mut ParticleSet<S>, dt: f64, alpha: f64, threads: usize) {
        match self {
            Integrator::CentralDifference => kick(p, dt, alpha, threads),
            Integrator::VelocityVerlet => kick(p, 0.5 * dt, 0.0, threads),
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

/// Blocks of a pass over `n` rows on `threads` threads.
fn pass_blocks(n: usize, threads: usize) -> Vec<usize> {
    row_blocks(n, threads, crate::math::PARALLEL_ROWS)
}

/// The columns one block of the drift pass updates (rows `start..start + position.len()`) and
/// its sums: largest squared displacement [m²], sum of squared displacements [m²], gravity
/// work [J].
struct DriftRows<'a, S: Space> {
    start: usize,
    position: &'a mut [S::V],
    velocity: &'a mut [S::V],
    angular_velocity: &'a mut [S::A],
    force: &'a mut [S::V],
    torque: &'a mut [S::A],
    /// predicted velocities (empty when the scheme predicts none)
    vpred: &'a mut [S::V],
    sums: (f64, f64, f64),
}

/// The kick/drift pass: `update(F, T, 1/m, 1/I, v, ω, v_pred)` updates the velocities (and the
/// prediction) and returns the displacement; the pass moves the particle, resets its force to
/// `m g` and its torque to zero, and sums as [`Integrator::pre_force`] returns.
fn drift_pass<S: Space>(
    p: &mut ParticleSet<S>,
    vpred: &mut [S::V],
    gravity: S::V,
    threads: usize,
    update: impl Fn(S::V, S::A, f64, f64, &mut S::V, &mut S::A, &mut S::V) -> S::V + Sync,
) -> (f64, f64, f64) {
    // ghost rows (copies of other ranks' particles) are their owners' to move
    let bounds = pass_blocks(p.owned(), threads);
    let predicted = !vpred.is_empty();
    let mut vp_chunks = if predicted {
        split_blocks(vpred, &bounds)
    } else {
        (1..bounds.len())
            .map(|_| <&mut [S::V]>::default())
            .collect()
    };
    let mut rows: Vec<DriftRows<S>> = split_blocks(&mut p.position, &bounds)
        .into_iter()
        .zip(split_blocks(&mut p.velocity, &bounds))
        .zip(split_blocks(&mut p.angular_velocity, &bounds))
        .zip(split_blocks(&mut p.force, &bounds))
        .zip(split_blocks(&mut p.torque, &bounds))
        .zip(vp_chunks.drain(..))
        .zip(&bounds)
        .map(
            |((((((position, velocity), angular_velocity), force), torque), vpred), &start)| {
                DriftRows {
                    start,
                    position,
                    velocity,
                    angular_velocity,
                    force,
                    torque,
                    vpred,
                    sums: (0.0, 0.0, 0.0),
                }
            },
        )
        .collect();
    let (mass, inv_mass, inv_inertia) = (&p.mass, &p.inv_mass, &p.inv_inertia);
    for_blocks(&bounds, &mut rows, |range, r| {
        let mut spare = S::V::zero();
        let (mut max2, mut sum2, mut work) = (0.0f64, 0.0f64, 0.0f64);
        for i in range {
            let k = i - r.start;
            let vp = if predicted {
                &mut r.vpred[k]
            } else {
                &mut spare
            };
            let dx = update(
                r.force[k],
                r.torque[k],
                inv_mass[i],
                inv_inertia[i],
                &mut r.velocity[k],
                &mut r.angular_velocity[k],
                vp,
            );
            r.position[k] += dx;
            let fg = gravity * mass[i];
            work += fg.inner(dx);
            r.force[k] = fg;
            r.torque[k] = S::A::zero();
            let d2 = dx.norm2();
            sum2 += d2;
            if d2 > max2 {
                max2 = d2;
            }
        }
        r.sums = (max2, sum2, work);
    });
    rows.iter().fold((0.0f64, 0.0, 0.0), |acc, r| {
        (acc.0.max(r.sums.0), acc.1 + r.sums.1, acc.2 + r.sums.2)
    })
}

/// v += (F/m) h, ω += (T/I) h, with Cundall's centred global damping when `alpha` > 0; in
/// fixed blocks on `threads` threads (rows are independent: the serial bits).
fn kick<S: Space>(p: &mut ParticleSet<S>, h: f64, alpha: f64, threads: usize) {
    // ghost rows (copies of other ranks' particles) are their owners' to move
    let bounds = pass_blocks(p.owned(), threads);
    let mut rows: Vec<_> = split_blocks(&mut p.velocity, &bounds)
        .into_iter()
        .zip(split_blocks(&mut p.angular_velocity, &bounds))
        .collect();
    let (f, t) = (&p.force, &p.torque);
    let (im, ii) = (&p.inv_mass, &p.inv_inertia);
    // Cundall's centred form over the kick length h (Δt, or Δt/2 for the first half kick)
    let (a, b) = (1.0 - 0.5 * alpha * h, 1.0 / (1.0 + 0.5 * alpha * h));
    for_blocks(&bounds, &mut rows, |range, (vel, omg)| {
        let start = range.start;
        for i in range {
            let k = i - start;
            if alpha > 0.0 {
                vel[k] = (vel[k] * a + f[i] * (im[i] * h)) * b;
                omg[k] = (omg[k] * a + t[i] * (ii[i] * h)) * b;
            } else {
                vel[k] += f[i] * (im[i] * h);
                omg[k] += t[i] * (ii[i] * h);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::{MaterialId, ParticleDesc};
    use crate::math::Spatial;
    use nalgebra::Vector3;

    /// 5000 particles (above [`crate::math::PARALLEL_ROWS`]) with scattered velocities,
    /// spins and forces.
    fn particles() -> ParticleSet<Spatial> {
        let mut p = ParticleSet::default();
        for k in 0..5000 {
            let x = k as f64;
            p.push(ParticleDesc {
                position: Vector3::new(x.sin(), x.cos(), 1e-3 * x),
                velocity: Vector3::new((3.0 * x).sin(), (5.0 * x).cos(), 0.1),
                angular_velocity: Vector3::new(x.cos(), 0.5, (7.0 * x).sin()),
                radius: 1e-3,
                mass: 1e-5 * (1.0 + 0.5 * x.sin()),
                inertia: 4e-12,
                material: MaterialId(0),
            });
            p.force[k] = Vector3::new((11.0 * x).sin(), 1e-3, (13.0 * x).cos()) * 1e-3;
            p.torque[k] = Vector3::new(1e-9, (17.0 * x).sin() * 1e-9, 0.0);
        }
        p
    }

    #[test]
    fn threaded_integrator_passes_give_the_serial_columns_bit_for_bit() {
        let g = Vector3::new(0.0, 0.0, -9.81);
        for scheme in Integrator::ALL {
            let run = |threads: usize| {
                let mut p = particles();
                let mut vpred = Vec::new();
                let sums = scheme.pre_force(&mut p, 1e-5, g, &mut vpred, threads);
                scheme.post_force(&mut p, 1e-5, 20.0, threads);
                (p, vpred, sums)
            };
            let (p1, v1, s1) = run(1);
            for threads in [2, 3] {
                let (p2, v2, s2) = run(threads);
                let name = scheme.name();
                assert!(
                    p2.position == p1.position,
                    "{name}, {threads} threads: positions"
                );
                assert!(p2.velocity == p1.velocity, "{name}: velocities");
                assert!(p2.angular_velocity == p1.angular_velocity, "{name}: spins");
                assert!(
                    p2.force == p1.force && p2.torque == p1.torque,
                    "{name}: reset"
                );
                assert!(v2 == v1, "{name}: predicted velocities");
                // the largest displacement is exact; the sums only regroup
                assert_eq!(s2.0, s1.0, "{name}: largest displacement");
                assert!(
                    (s2.1 - s1.1).abs() <= 1e-12 * s1.1.abs(),
                    "{name}: {s2:?} {s1:?}"
                );
                assert!(
                    (s2.2 - s1.2).abs() <= 1e-12 * s1.2.abs(),
                    "{name}: {s2:?} {s1:?}"
                );
            }
            assert!(s1.0 > 0.0 && s1.2 != 0.0, "the pass moved the particles");
        }
    }
}

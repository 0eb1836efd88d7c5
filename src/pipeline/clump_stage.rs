//! The clumps' part of the step: rigid multi-sphere bodies integrated as bodies, their member
//! particles following (see [`crate::pipeline::ClumpHook`]).

use crate::math::{Linear, Space};
use crate::pipeline::{Integrator, World};

impl<S: Space> World<S> {
    /// Sums the member forces and torques of every clump into `state.clump_loads` (the arm
    /// from the centre of mass by the minimum image on periodic axes). On several ranks each
    /// rank sums its owned members and the sums are added over the ranks in rank order, so
    /// every rank holds the same loads of every clump (the clump bodies are on every rank).
    pub(super) fn clump_loads(&mut self) {
        let periods = self.config.domain.periods();
        let periodic = self.config.domain.any_periodic();
        let st = &mut self.state;
        let p = &st.particles;
        st.clump_loads.clear();
        st.clump_loads
            .resize(st.clumps.len(), [nalgebra::Vector3::zeros(); 2]);
        if !p.body.is_on() {
            return;
        }
        for i in 0..p.owned() {
            let Some(place) = p.clump_member(i) else {
                continue;
            };
            let c = place.clump.0 as usize;
            let Some(cl) = st.clumps.get(c) else {
                continue;
            };
            let f = S::to_3(p.force[i]);
            let mut arm = p.position[i] - S::from_3(cl.position);
            if periodic {
                nearest_image::<S>(&mut arm, &periods);
            }
            let arm = S::to_3(arm);
            st.clump_loads[c][0] += f;
            st.clump_loads[c][1] += arm.cross(&f) + S::ang_to_3(p.torque[i]);
        }
        if let Some(r) = &self.ranks {
            let mine: Vec<f64> = st
                .clump_loads
                .iter()
                .flat_map(|[f, t]| [f.x, f.y, f.z, t.x, t.y, t.z])
                .collect();
            let all = r.comm.all_gather(&mine);
            let mut sum = vec![0.0; mine.len()];
            for part in all.chunks_exact(mine.len().max(1)) {
                for (s, v) in sum.iter_mut().zip(part) {
                    *s += v;
                }
            }
            for (l, c) in st.clump_loads.iter_mut().zip(sum.chunks_exact(6)) {
                l[0] = nalgebra::Vector3::new(c[0], c[1], c[2]);
                l[1] = nalgebra::Vector3::new(c[3], c[4], c[5]);
            }
        }
    }

    /// Writes the clumps' rigid motion onto their owned member particles (positions too when
    /// `positions`, each kept in its periodic image: the member moves by the minimum image of
    /// its displacement); returns the largest member displacement [m]. Ghost members follow
    /// with the ghost refresh.
    pub(super) fn write_members(&mut self, positions: bool) -> f64 {
        let periods = self.config.domain.periods();
        let periodic = self.config.domain.any_periodic();
        let st = &mut self.state;
        let p = &mut st.particles;
        let mut max_d: f64 = 0.0;
        if !p.body.is_on() {
            return 0.0;
        }
        for i in 0..p.owned() {
            let Some(place) = p.clump_member(i) else {
                continue;
            };
            let (c, k) = (place.clump.0 as usize, place.member.0 as usize);
            let Some(cl) = st.clumps.get(c) else {
                continue;
            };
            if positions && let Some(x) = cl.member_position(k) {
                let mut d = S::from_3(x) - p.position[i];
                if periodic {
                    nearest_image::<S>(&mut d, &periods);
                    max_d = max_d.max(d.norm2().sqrt());
                    p.position[i] += d;
                } else {
                    let x = S::from_3(x);
                    max_d = max_d.max((x - p.position[i]).norm2().sqrt());
                    p.position[i] = x;
                }
            }
            if let Some(v) = cl.member_velocity(k) {
                p.velocity[i] = S::from_3(v);
            }
            p.angular_velocity[i] = S::ang_from_3(cl.angular_velocity());
        }
        max_d
    }

    /// The clumps' part of the integrator before the force evaluation: kick (velocity Verlet:
    /// half, symplectic Euler: whole) and drift, then the members follow. Returns the largest
    /// member displacement [m].
    pub(super) fn clumps_pre_force(&mut self, dt: f64) -> f64 {
        let h = match self.config.integrator {
            Integrator::VelocityVerlet => 0.5 * dt,
            Integrator::SymplecticEuler => dt,
            _ => 0.0,
        };
        let st = &mut self.state;
        for (c, cl) in st.clumps.iter_mut().enumerate() {
            if h > 0.0
                && let Some([f, t]) = st.clump_loads.get(c)
            {
                cl.kick(*f, *t, h);
            }
            cl.drift(dt);
        }
        self.write_members(true)
    }

    /// The clumps' part of the integrator after the force evaluation: the loads, and the kick
    /// (central difference: whole, velocity Verlet: half), global damping `−α m v`, `−α L`.
    pub(super) fn clumps_post_force(&mut self, dt: f64) {
        self.clump_loads();
        let h = match self.config.integrator {
            Integrator::CentralDifference => dt,
            Integrator::VelocityVerlet => 0.5 * dt,
            _ => 0.0,
        };
        // the other schemes damp in the body-force stage, which acts on the members already
        let alpha = if self.config.integrator.damps_in_kick() {
            self.config.global_damping
        } else {
            0.0
        };
        let st = &mut self.state;
        for (cl, [f, t]) in st.clumps.iter_mut().zip(st.clump_loads.iter_mut()) {
            if alpha > 0.0 {
                *f -= cl.velocity * (alpha * cl.mass);
                *t -= cl.angular_momentum * alpha;
            }
            if h > 0.0 {
                cl.kick(*f, *t, h);
            }
        }
        self.write_members(false);
    }
}

/// `d` [m] shifted by whole periods `periods` [m] (0 on open axes) to its nearest image: a
/// clump's centre of mass is never wrapped into the box while its members are, so the two may
/// be any number of periods apart.
fn nearest_image<S: Space>(d: &mut S::V, periods: &[f64; 3]) {
    for (k, &lk) in periods.iter().enumerate().take(S::DIM) {
        if lk > 0.0 {
            let c = S::get_mut(d, k);
            *c -= lk * (*c / lk).round();
        }
    }
}

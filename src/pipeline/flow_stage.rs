//! The material-flow feature's part of the step: measurement planes, deletion, insertion.
//!
//! Runs only in a scene with a flow section (see [`crate::pipeline::FlowHook`]).

use crate::data::ClumpMember;
use crate::features::{
    FeedRamp, FeedRateError, InsertSpec, Packer, Rate, Tally, owed, owed_unrounded, sides,
};
use crate::math::{Linear, Space};
use crate::pipeline::World;

/// A sphere the pouring placed: position [m], radius [m], mass [kg], moment of inertia [kg·m²].
type Placed<V> = (V, f64, f64, f64);

impl<S: Space> World<S> {
    /// Sets up the flow ledger: the initial tally and the measurement planes' side bits.
    pub(super) fn start_flow(&mut self) {
        if self.flow.is_empty() || self.state.flow.started {
            return;
        }
        let cfg = &self.flow;
        let p = &mut self.state.particles;
        let fs = &mut self.state.flow;
        // each rank books its own particles (the ledgers are summed when reported)
        fs.initial = Tally {
            count: p.owned() as i64,
            mass: p.mass[..p.owned()].iter().sum(),
        };
        fs.inserted = vec![Tally::default(); cfg.inserts.len()];
        fs.events = vec![0; cfg.inserts.len()];
        fs.shortfall = vec![0; cfg.inserts.len()];
        fs.deleted = vec![Tally::default(); cfg.deletes.len()];
        fs.crossed = vec![Tally::default(); cfg.planes.len()];
        fs.removed = vec![Tally::default(); cfg.planes.len()];
        fs.started = true;
        if !cfg.planes.is_empty() {
            self.place_planes();
            let p = &mut self.state.particles;
            let now = &self.pipeline.planes_now;
            let side = p.position.iter().map(|&x| sides(now, x)).collect();
            p.side = crate::data::OptionalColumn::on(side);
        }
    }

    /// Sets the measurement planes where they are now (planes that follow a wall move with
    /// it): the pipeline's `planes_now`.
    fn place_planes(&mut self) {
        let now = &mut self.pipeline.planes_now;
        now.clear();
        now.extend(self.flow.planes.iter().map(|pl| pl.now(&self.state.walls)));
    }

    /// The flow stage: counts plane crossings, removes what left the model through an outlet
    /// or into a deletion region, and pours in what the sources owe by now.
    pub(super) fn flow_stage(&mut self) {
        let n = self.state.particles.len();
        // slots leaving the model, in increasing order (no allocation while none leaves)
        let mut gone: Vec<usize> = Vec::new();
        self.place_planes();
        self.count_crossings(&mut gone);
        self.find_deleted(&mut gone);
        // the kinetic energy leaving with them leaves the guard's budget (on every rank: the
        // budget is global; a ghost leaves on its owner's rank, which books it)
        let p = &self.state.particles;
        let owned = p.owned();
        let ke: f64 = gone
            .iter()
            .filter(|&&i| i < owned)
            .map(|&i| p.kinetic_energy_of(i))
            .sum();
        let ke = self.summed_over_ranks(ke);
        self.state.ledger.start_free -= ke;
        if !gone.is_empty() {
            self.remove_particles(&gone, n);
        }
        let mut added = 0usize;
        for k in 0..self.flow.inserts.len() {
            added += self.pour(k);
        }
        if self.ranks.is_some() {
            // every rank placed the same spheres and keeps those in its box as pending rows:
            // a rebuild (on every rank alike) takes them in before the ghosts
            if added > 0 {
                self.rebuild_on_ranks();
            }
        } else if added > 0 {
            self.state.neighbors.append_rows(added);
            self.pipeline.min_radius = None;
        }
    }

    /// Updates the side bits and the crossing tallies of the measurement planes; particles
    /// that went forward through a removing plane join `gone`.
    fn count_crossings(&mut self, gone: &mut Vec<usize>) {
        let cfg = &self.flow;
        let planes = &self.pipeline.planes_now;
        let n = self.state.particles.len();
        let p = &mut self.state.particles;
        // ghosts cross (their copies move as their owners do) but are booked by their owners
        let owned = p.owned();
        let fs = &mut self.state.flow;
        let Some(sides_of) = p.side.values_mut().filter(|_| !cfg.planes.is_empty()) else {
            return;
        };
        for (i, side) in sides_of.iter_mut().enumerate().take(n) {
            let x = p.position[i];
            let now = sides(planes, x);
            let old = *side;
            if now == old {
                continue;
            }
            *side = now;
            let mut diff = now ^ old;
            while diff != 0 {
                let k = diff.trailing_zeros() as usize;
                diff &= diff - 1;
                let pl = &cfg.planes[k];
                if !planes[k].counts(x) {
                    continue;
                }
                let forward = now & (1 << k) != 0;
                if i < owned {
                    fs.crossed[k].add(if forward { 1 } else { -1 }, p.mass[i]);
                }
                // clump members stay (a clump leaves as a whole or not at all)
                let member = p.body.get(i).and_then(ClumpMember::from_word).is_some();
                if pl.remove && forward && gone.last() != Some(&i) && !member {
                    if i < owned {
                        fs.removed[k].add(1, p.mass[i]);
                    }
                    gone.push(i);
                }
            }
        }
    }

    /// Adds the free particles inside a deletion region to `gone` (kept in increasing order).
    fn find_deleted(&mut self, gone: &mut Vec<usize>) {
        let cfg = &self.flow;
        if cfg.deletes.is_empty() {
            return;
        }
        let p = &self.state.particles;
        let fs = &mut self.state.flow;
        let through_planes = gone.len();
        for i in 0..p.len() {
            let member = p.clump_member(i).is_some();
            if member || gone[..through_planes].binary_search(&i).is_ok() {
                continue;
            }
            if let Some(k) = cfg.deletes.iter().position(|d| d.contains(p.position[i])) {
                if i < p.owned() {
                    fs.deleted[k].add(1, p.mass[i]);
                }
                gone.push(i);
            }
        }
    }

    /// Removes the slots `gone` of the `n` particles, with their contacts (and, on several
    /// ranks, from the ghost refresh lists).
    fn remove_particles(&mut self, gone: &[usize], n: usize) {
        let mut keep = vec![true; n];
        for &i in gone {
            keep[i] = false;
        }
        if let Some(r) = &mut self.ranks {
            r.drop_rows(&keep);
        }
        // bridges of leaving particles give their liquid back first (it leaves with them)
        let st = &mut self.state;
        if let Some(liquid) = st.particles.liquid.values_mut() {
            st.neighbors.release_bonds(&keep, liquid);
        }
        self.state.particles.retain(&keep);
        self.state.neighbors.compact(&keep);
        if self.pipeline.vel_eval.len() == n {
            let mut k = keep.iter();
            self.pipeline
                .vel_eval
                .retain(|_| k.next().copied().unwrap_or(true));
        }
        self.pipeline.min_radius = None;
    }

    /// Sets the feed rate of source `k` from now on to `rate + slope · (t − now)` (particles/s
    /// or kg/s as the source's rate; slope per second): the amount owed so far is kept, so the
    /// ledger books `∫ rate dt` exactly (see [`FeedRamp`]).
    pub fn set_feed_rate(&mut self, k: usize, rate: f64, slope: f64) -> Result<(), FeedRateError> {
        let spec = self
            .flow
            .inserts
            .get(k)
            .ok_or(FeedRateError::UnknownSource(k))?;
        if !(rate.is_finite() && slope.is_finite() && rate >= 0.0) {
            return Err(FeedRateError::BadRate { rate, slope });
        }
        let t = self.state.time;
        let feed = &mut self.state.flow.feed;
        if feed.len() < self.flow.inserts.len() {
            feed.resize(self.flow.inserts.len(), None);
        }
        let owed0 = owed_unrounded(spec, feed[k].as_ref(), t);
        feed[k] = Some(FeedRamp {
            t0: t,
            owed0,
            rate,
            slope,
        });
        Ok(())
    }

    /// Pours what source `k` owes at an event due by now; returns the particles added.
    fn pour(&mut self, k: usize) -> usize {
        let t = self.state.time;
        let spec = &self.flow.inserts[k];
        let next = spec.start + self.state.flow.events[k] as f64 * spec.interval;
        if t + 1e-12 * spec.interval < next || next > spec.stop + spec.interval {
            return 0;
        }
        self.state.flow.events[k] += 1;
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(
            spec.seed ^ self.state.flow.events[k].wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let ramp = self.state.flow.feed.get(k).and_then(Option::as_ref);
        let (placed, short) = self.place_spheres(k, owed(spec, ramp, t), &mut rng);
        self.state.flow.shortfall[k] = short;
        self.push_placed(k, &placed);
        placed.len()
    }

    /// Places the spheres source `k` owes up to `goal` (a count or a mass [kg]) in its
    /// region, clear of the particles and walls; returns them and the shortfall (spheres
    /// owed that found no room).
    fn place_spheres(
        &self,
        k: usize,
        goal: f64,
        rng: &mut rand_chacha::ChaCha8Rng,
    ) -> (Vec<Placed<S::V>>, u64) {
        let spec = &self.flow.inserts[k];
        let (_, rmax) = spec.sizes.bounds();
        let blockers = self.blockers(spec, rmax);
        let mut placed: Vec<Placed<S::V>> = Vec::new();
        let inserted = self.state.flow.inserted[k];
        let (mut count, mut mass) = (inserted.count, inserted.mass);
        let mut short = 0u64;
        let walls = &self.state.walls;
        let mut packer = Packer::<S>::new(spec.min, spec.max, rmax, &blockers);
        while (count as u64) < spec.limit {
            let r = spec.sizes.sample(rng);
            let (m, inertia) =
                crate::data::mass_and_inertia(S::DIM, r, spec.density, spec.thickness);
            let more = match spec.rate {
                Rate::Particles(_) => (count as f64) < goal,
                Rate::Mass(_) => mass + m <= goal,
            };
            if !more {
                break;
            }
            let region = spec.region.as_ref();
            let spot = packer.as_mut().and_then(|pk| {
                pk.try_place(r, &mut *rng, 50, |x| {
                    region.is_none_or(|g| g.contains_sphere(S::to_3(x), r))
                        && walls.clear_of(S::to_3(x), r)
                })
            });
            let Some(x) = spot else {
                // the region is full for now: what is owed waits for the next event
                short = match spec.rate {
                    Rate::Particles(_) => (goal - count as f64).max(1.0) as u64,
                    Rate::Mass(_) => ((goal - mass) / m).ceil().max(1.0) as u64,
                };
                break;
            };
            placed.push((x, r, m, inertia));
            count += 1;
            mass += m;
        }
        (placed, short)
    }

    /// Particles near the region of `spec` (within their radius plus `rmax` [m]), which may
    /// block a placement: positions [m] and radii [m].
    fn blockers(&self, spec: &InsertSpec<S>, rmax: f64) -> Vec<(S::V, f64)> {
        let p = &self.state.particles;
        let mut blockers: Vec<(S::V, f64)> = Vec::new();
        // on several ranks: every rank's own particles, gathered on every rank
        let rows = if self.ranks.is_some() {
            p.owned()
        } else {
            p.len()
        };
        for i in 0..rows {
            let x = p.position[i];
            let reach = p.radius[i] + rmax;
            let near = (0..S::DIM).all(|d| {
                let c = S::get(&x, d);
                c >= S::get(&spec.min, d) - reach && c <= S::get(&spec.max, d) + reach
            });
            if near {
                blockers.push((x, p.radius[i]));
            }
        }
        if let Some(r) = &self.ranks {
            let mine: Vec<f64> = blockers
                .iter()
                .flat_map(|&(x, rad)| {
                    let v = S::to_3(x);
                    [v.x, v.y, v.z, rad]
                })
                .collect();
            let all = r.comm.exchange_floats(vec![mine; r.comm.size()]);
            blockers = all
                .iter()
                .flat_map(|b| b.chunks_exact(4))
                .map(|c| (S::from_3(nalgebra::Vector3::new(c[0], c[1], c[2])), c[3]))
                .collect();
        }
        blockers
    }

    /// Surface liquid [m³] of a sphere of mass `m` [kg] poured by source `k` in a wet scene
    /// (it has a reach): the material's water content × solid volume; `None` when dry.
    fn poured_liquid(&self, k: usize, m: f64) -> Option<f64> {
        let spec = &self.flow.inserts[k];
        if self.state.neighbors.reach <= 0.0 {
            return None;
        }
        let a = self
            .materials
            .get(crate::data::MaterialId(spec.material))
            .map(|m| m.adhesion)
            .unwrap_or_default();
        a.wet().then(|| a.water_content * m / spec.density)
    }

    /// Appends the spheres source `k` placed as particles (with the optional columns the
    /// scene has) and books them in the ledgers.
    fn push_placed(&mut self, k: usize, placed: &[Placed<S::V>]) {
        let g = self.config.gravity;
        let cfg = &self.flow;
        let spec = &cfg.inserts[k];
        let mut ke = 0.0;
        // on several ranks every rank books every sphere (the ids and the ledger of the
        // source stay global) and keeps the ones in its box, as pending rows
        let mut own = self
            .ranks
            .as_ref()
            .map(|_| self.state.particles.clone_empty());
        for &(x, r, m, inertia) in placed {
            if let (Some(rk), Some(pending)) = (&self.ranks, own.as_mut()) {
                let v = S::to_3(x);
                let mine = rk.boxes.owner([v.x, v.y, v.z]) == rk.comm.rank();
                let p = &mut self.state.particles;
                let desc = crate::data::ParticleDesc {
                    position: x,
                    velocity: spec.velocity,
                    angular_velocity: S::A::zero(),
                    radius: r,
                    mass: m,
                    inertia,
                    material: crate::data::MaterialId(spec.material),
                };
                let id = p.take_id();
                if mine {
                    let slot = pending.push_with_id(desc, id);
                    pending.force[slot] = g * m;
                    if let Some(side) = pending.side.values_mut() {
                        side[slot] = sides(&self.pipeline.planes_now, x);
                    }
                    if let (Some(liquid), Some(l)) =
                        (pending.liquid.values_mut(), self.poured_liquid(k, m))
                    {
                        liquid[slot] = l;
                    }
                }
                ke += 0.5 * m * spec.velocity.norm2();
                self.state.flow.inserted[k].add(1, m);
                continue;
            }
            let p = &mut self.state.particles;
            let slot = p.push(crate::data::ParticleDesc {
                position: x,
                velocity: spec.velocity,
                angular_velocity: S::A::zero(),
                radius: r,
                mass: m,
                inertia,
                material: crate::data::MaterialId(spec.material),
            });
            p.force[slot] = g * m;
            // the optional columns got their new particle's default (side 0, free, dry)
            if let Some(side) = p.side.values_mut() {
                side[slot] = sides(&self.pipeline.planes_now, x);
            }
            let poured = self.poured_liquid(k, m);
            let p = &mut self.state.particles;
            if let (Some(liquid), Some(l)) = (p.liquid.values_mut(), poured) {
                liquid[slot] = l;
            }
            if self.pipeline.vel_eval.len() + 1 == p.len() {
                self.pipeline.vel_eval.push(spec.velocity);
            }
            ke += 0.5 * m * spec.velocity.norm2();
            self.state.flow.inserted[k].add(1, m);
        }
        self.state.ledger.start_free += ke;
        if let (Some(rk), Some(pending)) = (self.ranks.as_mut(), own) {
            rk.add_pending(pending, spec.velocity);
        }
    }
}

//! The DEM world: state, model and the pipeline that advances them.
//!
//! [`World`] owns the state ([`WorldState`]: particles, walls, neighbour list with contact
//! history, time), the model (materials, pair table, contact law, configuration) and a
//! [`DemPipeline`] that holds only scratch and stage timings. [`World::step`] advances one time
//! step through the stages of [`Stage`], in that order.

use crate::collision::{Domain, GridScratch, NeighborList};
use crate::contact::{
    AdhesionLaw, ContactModel, Law, LawVisitor, MaterialPairTable, NormalLaw, NormalVisitor,
    RollingLaw, TangentialLaw,
};
use crate::data::MaterialSet;
use crate::data::ParticleSet;
use crate::features::{FlowConfig, FlowState};
use crate::math::{Linear, Space};
use crate::pipeline::Integrator;
use crate::pipeline::{ContactStats, contact_forces, elastic_energy};
use crate::pipeline::{EnergyLedger, GuardConfig, InstabilityCause, StepError};
use crate::pipeline::{Features, Stage, StageLap, StageTimers, StepHooks};
use crate::walls::WallSet;
use serde::{Deserialize, Serialize};

/// Global settings of a world.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct SimConfig<S: Space> {
    /// time step [s]
    pub dt: f64,
    /// integration scheme
    pub integrator: Integrator,
    /// gravity [m/s²]
    pub gravity: S::V,
    /// global damping α [1/s]: `C = α m`, `C* = α I` (Cundall & Strack 1979)
    pub global_damping: f64,
    /// Cundall's local non-viscous damping coefficient [-], 0 ≤ α < 1
    /// (`F_d = −α |F| sgn(v)` per component; Cundall 1987, as in PFC)
    pub local_damping: f64,
    /// box, periodicity
    pub domain: Domain<S>,
    /// reorder particles by cell at each neighbour rebuild
    pub sort_particles: bool,
    /// stability guard limits
    pub guard: GuardConfig,
    /// threads of the parallel stages (1: serial); results are bit-identical for a given count
    pub threads: usize,
    /// how the critical step finds the characteristic impact speed of Hertz contacts
    #[serde(default)]
    pub impact: crate::pipeline::ImpactSpeed,
}

/// Everything that evolves in time; what a checkpoint stores.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct WorldState<S: Space> {
    /// particle columns
    pub particles: ParticleSet<S>,
    /// walls
    pub walls: WallSet,
    /// neighbour list with contact history
    pub neighbors: NeighborList<S>,
    /// simulated time [s]
    pub time: f64,
    /// steps taken
    pub step: u64,
    /// true once the first force evaluation has run
    pub initialised: bool,
    /// contacts seen by the last force evaluation
    pub last_contacts: (u32, u32),
    /// energy bookkeeping of the guard
    pub ledger: EnergyLedger,
    /// material-flow ledger (inserted, deleted, through measurement planes)
    #[serde(default)]
    pub flow: FlowState,
    /// rigid multi-sphere bodies (3-D); their members are particles tagged in `particles.body`
    #[serde(default)]
    pub clumps: Vec<crate::data::ClumpBody>,
    /// force [N] and torque about the centre of mass [N·m] on each clump at the last force
    /// evaluation
    #[serde(default)]
    pub clump_loads: Vec<[nalgebra::Vector3<f64>; 2]>,
    /// the rigid-body machine beside the material (rapier bodies coupled as walls), 3-D only
    #[serde(default)]
    pub machine: Option<crate::coupling::Machine>,
    /// impacts and bruise records of fruit (scenes with `[bruising]`)
    #[serde(default)]
    pub bruise: crate::features::BruiseState,
    /// name of each material, by index (so that another scene can read the state and match
    /// its materials by name, see [`crate::pipeline::read_checkpoint_state_file`])
    #[serde(default)]
    pub material_names: Vec<String>,
}

impl<S: Space> WorldState<S> {
    /// Checks that the columns and lists are consistent (same lengths, indices in range), so
    /// that a state read from a file cannot make the step index out of bounds.
    pub fn validate(&self, materials: usize) -> Result<(), String> {
        let p = &self.particles;
        let n = p.len();
        let lens = [
            p.id.len(),
            p.velocity.len(),
            p.angular_velocity.len(),
            p.force.len(),
            p.torque.len(),
            p.radius.len(),
            p.mass.len(),
            p.inv_mass.len(),
            p.inv_inertia.len(),
            p.material.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(format!(
                "particle columns of unequal length ({n} positions, {lens:?})"
            ));
        }
        if let Some(m) = p.material.iter().find(|&&m| m as usize >= materials) {
            return Err(format!(
                "material index {m} out of range ({materials} materials)"
            ));
        }
        let l = &self.neighbors;
        if l.valid {
            if l.offsets.len() != n + 1 || l.offsets.windows(2).any(|w| w[0] > w[1]) {
                return Err("neighbour list offsets do not match the particles".into());
            }
            if l.offsets.last().copied().unwrap_or(0) as usize != l.partner.len()
                || l.partner.iter().any(|&j| j as usize >= n)
            {
                return Err("neighbour list partners out of range".into());
            }
            l.history.validate(l.partner.len())?;
            l.wall_history.validate(l.wall_pairs.len())?;
            if l.history.layout() != l.wall_history.layout() {
                return Err("pair and wall contact histories have different layouts".into());
            }
            let prims = self.walls.prims.len();
            if l.wall_pairs
                .iter()
                .any(|&(i, pi)| pi as usize >= prims || i as usize >= n)
                || l.wall_pairs.windows(2).any(|w| w[0] >= w[1])
            {
                return Err("wall candidate list out of range".into());
            }
        }
        if p.side.is_on() && p.side.len() != n {
            return Err("measurement-plane side column does not match the particles".into());
        }
        if p.body.is_on() && p.body.len() != n {
            return Err("clump membership column does not match the particles".into());
        }
        if p.liquid.is_on() && p.liquid.len() != n {
            return Err("liquid column does not match the particles".into());
        }
        if self.clump_loads.len() != self.clumps.len() {
            return Err("clump loads do not match the clumps".into());
        }
        if let Some(w) = self
            .walls
            .prims
            .iter()
            .find(|pl| pl.wall as usize >= self.walls.walls.len())
        {
            return Err(format!("wall primitive of unknown wall {}", w.wall));
        }
        for (pe, k) in self.walls.prims.iter().zip(0u32..) {
            if let crate::walls::Prim::Triangle { mesh, tri } = pe.prim {
                let ok = self.walls.meshes.get(mesh as usize).is_some_and(|m| {
                    (tri as usize) < m.triangles.len()
                        && m.first_prim + tri == k
                        && m.triangles
                            .iter()
                            .flatten()
                            .all(|&v| (v as usize) < m.vertices.len())
                        && m.tri_edges
                            .iter()
                            .flatten()
                            .all(|&e| (e as usize) < m.edge_uses.len())
                });
                if !ok {
                    return Err(format!(
                        "wall primitive {k} refers to a mesh triangle that does not exist"
                    ));
                }
            }
        }
        if let Some(w) = self
            .walls
            .walls
            .iter()
            .find(|w| w.material as usize >= materials)
        {
            return Err(format!("wall \"{}\" has an unknown material", w.name));
        }
        Ok(())
    }
}

/// Scratch and timings of the pipeline; never part of the state.
#[derive(Clone, Debug)]
pub struct DemPipeline<S: Space> {
    pub(super) grid: GridScratch,
    /// velocities the force evaluation uses [m/s] (predicted to the force time, see
    /// [`Integrator::predicts_velocity`])
    pub(super) vel_eval: Vec<S::V>,
    /// accumulated wall-clock time per stage [s]
    pub stage_seconds: StageTimers,
    /// contact statistics of the last evaluation
    pub last_stats: ContactStats,
    /// total particle–particle contact evaluations so far
    pub contact_evaluations: u64,
    /// smallest radius [m], cached (radii do not change during a run)
    pub(super) min_radius: Option<f64>,
    /// per-thread force accumulators of the parallel contact loop
    thread_buffers: crate::pipeline::ThreadBuffers<S>,
    /// the measurement planes where they are this step (planes may follow walls)
    pub(super) planes_now: Vec<crate::features::PlaneNow<S>>,
}

impl<S: Space> Default for DemPipeline<S> {
    fn default() -> Self {
        Self {
            grid: GridScratch::default(),
            vel_eval: Vec::new(),
            stage_seconds: StageTimers::default(),
            last_stats: ContactStats::default(),
            contact_evaluations: 0,
            min_radius: None,
            thread_buffers: Default::default(),
            planes_now: Vec::new(),
        }
    }
}

/// A DEM world in space `S`.
#[derive(Clone, Debug)]
pub struct World<S: Space> {
    /// materials of the scene
    pub materials: MaterialSet,
    /// per-pair parameters
    pub pairs: MaterialPairTable,
    /// the contact law
    pub contact: ContactModel,
    /// global settings
    pub config: SimConfig<S>,
    /// the evolving state
    pub state: WorldState<S>,
    /// critical step used by the guard's reports [s]
    pub dt_critical: f64,
    /// pipeline scratch and timings
    pub pipeline: DemPipeline<S>,
    /// pouring sources, deletion regions and measurement planes of the scene
    pub flow: FlowConfig<S>,
    /// which materials are fruit and how they bruise (off unless the scene has `[bruising]`)
    pub bruising: crate::features::BruiseConfig,
    /// the guard's last good state
    pub(crate) snapshot: crate::pipeline::LastGood,
    /// the domain decomposition when the world runs on several ranks (see
    /// [`crate::pipeline::ranks`]); `None` on one rank
    pub ranks: Option<crate::pipeline::Ranks<S>>,
    /// contact histories by stable ids for the next rebuild (a resume from another rank
    /// count's checkpoint, see [`crate::pipeline::ranks`])
    pub(crate) carry: Option<crate::collision::RankRows<S>>,
}

impl<S: Space> World<S> {
    /// Assembles a world without optional features ([`crate::pipeline::WorldBuilder`] adds
    /// them); the material pair table is computed here.
    pub fn new(
        materials: MaterialSet,
        overrides: &[crate::data::PairOverride],
        contact: ContactModel,
        config: SimConfig<S>,
        particles: ParticleSet<S>,
        walls: WallSet,
        skin: f64,
    ) -> Self {
        crate::pipeline::WorldBuilder::new(materials, contact, config, particles, walls, skin)
            .pair_overrides(overrides.to_vec())
            .build()
    }

    /// Sets the time step `dt` [s] and the critical step `dt_critical` [s] it was chosen
    /// against (reported when the run becomes unstable).
    pub fn set_time_step(&mut self, dt: f64, dt_critical: f64) {
        self.config.dt = dt;
        self.dt_critical = dt_critical;
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.state.particles.len()
    }

    /// True when there is no particle.
    pub fn is_empty(&self) -> bool {
        self.state.particles.is_empty()
    }

    /// Replaces the state (resume from a checkpoint); it becomes the last good state.
    pub fn set_state(&mut self, state: WorldState<S>) {
        self.state = state;
        self.pipeline.min_radius = None;
        self.snapshot.keep(&self.state);
    }

    /// Slot of the particle with stable id `id`.
    pub fn slot_of(&self, id: u64) -> Option<usize> {
        self.state.particles.id.iter().position(|&x| x == id)
    }

    fn evaluate_forces(&mut self, predicted: bool) -> ContactStats {
        let dt = self.config.dt;
        let periods = self.config.domain.periods();
        let periodic = self.config.domain.any_periodic();
        let st = &mut self.state;
        let (p, l, w, tb) = (
            &mut st.particles,
            &mut st.neighbors,
            &mut st.walls,
            &self.pairs,
        );
        let ev = predicted.then_some(&self.pipeline.vel_eval[..]);
        let threads = self.config.threads;
        let bufs = &mut self.pipeline.thread_buffers;
        struct Forces<'a, S: Space> {
            p: &'a mut ParticleSet<S>,
            ev: Option<&'a [S::V]>,
            l: &'a mut NeighborList<S>,
            w: &'a mut WallSet,
            tb: &'a MaterialPairTable,
            periods: [f64; 3],
            periodic: bool,
            dt: f64,
            threads: usize,
            bufs: &'a mut crate::pipeline::ThreadBuffers<S>,
        }
        impl<S: Space> LawVisitor for Forces<'_, S> {
            type Output = ContactStats;
            fn visit<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
                self,
                law: Law<N, T, R, A>,
            ) -> ContactStats {
                let f = if self.periodic {
                    contact_forces::<S, N, T, R, A, true>
                } else {
                    contact_forces::<S, N, T, R, A, false>
                };
                f(
                    law,
                    self.p,
                    self.ev,
                    self.l,
                    self.w,
                    self.tb,
                    &self.periods,
                    self.dt,
                    self.threads,
                    self.bufs,
                )
            }
        }
        self.contact.dispatch(Forces {
            p,
            ev,
            l,
            w,
            tb,
            periods,
            periodic,
            dt,
            threads,
            bufs,
        })
    }

    /// On several ranks: the walls' forces and torques and the power sums of the force
    /// evaluation `st`, summed over the ranks (in rank order), so every rank holds the
    /// whole domain's wall loads.
    fn reduce_wall_loads(&mut self, st: &mut ContactStats) {
        let Some(r) = &self.ranks else { return };
        let walls = &mut self.state.walls.walls;
        let mut mine = Vec::with_capacity(2 + 6 * walls.len());
        mine.extend_from_slice(&[st.wall_power, st.adhesion_power]);
        for w in walls.iter() {
            mine.extend_from_slice(&[w.force.x, w.force.y, w.force.z]);
            mine.extend_from_slice(&[w.torque.x, w.torque.y, w.torque.z]);
        }
        let all = r.comm.all_gather(&mine);
        let mut sum = vec![0.0; mine.len()];
        for row in all.chunks_exact(mine.len()) {
            for (s, v) in sum.iter_mut().zip(row) {
                *s += v;
            }
        }
        st.wall_power = sum[0];
        st.adhesion_power = sum[1];
        for (w, c) in walls.iter_mut().zip(sum[2..].chunks_exact(6)) {
            w.force = nalgebra::Vector3::new(c[0], c[1], c[2]);
            w.torque = nalgebra::Vector3::new(c[3], c[4], c[5]);
        }
    }

    /// Impacts of fruit in the last force evaluation at time `t` [s] (see [`crate::features`]).
    /// On several ranks every rank samples the fruit it owns and the samples of all ranks are
    /// combined in rank order, so every rank holds the same bruise state.
    pub(super) fn observe_impacts(&mut self, predicted: bool, t: f64) {
        let periods = self.config.domain.periods();
        let per = self.config.domain.any_periodic().then_some(&periods);
        struct Observe<'a, S: Space> {
            world: &'a World<S>,
            ev: Option<&'a [S::V]>,
            per: Option<&'a [f64; 3]>,
        }
        impl<S: Space> NormalVisitor for Observe<'_, S> {
            type Output = crate::features::Samples;
            fn visit<N: NormalLaw>(self, normal: N) -> Self::Output {
                let (w, st) = (self.world, &self.world.state);
                crate::features::sample::<S, N>(
                    normal,
                    &w.bruising,
                    &st.particles,
                    self.ev,
                    &st.neighbors,
                    &w.pipeline.thread_buffers,
                    &st.walls,
                    &w.pairs,
                    self.per,
                    w.config.dt,
                )
            }
        }
        let ev = (predicted && self.pipeline.vel_eval.len() == self.state.particles.len())
            .then_some(&self.pipeline.vel_eval[..]);
        let mut samples = self.contact.dispatch_normal(Observe {
            world: self,
            ev,
            per,
        });
        if let Some(r) = &mut self.ranks {
            let mine = postcard::to_stdvec(&samples).unwrap_or_default();
            let all = r.comm.exchange_bytes(vec![mine; r.comm.size()]);
            samples = crate::features::Samples::default();
            for b in &all {
                match postcard::from_bytes::<crate::features::Samples>(b) {
                    Ok(s) => samples.combine(s),
                    // a defect of the build or the transport, not of the scene: the guard
                    // stops the run at the step's end, on every rank
                    Err(_) => r.undecoded = Some("the fruit's impact samples"),
                }
            }
        }
        crate::features::merge(&self.bruising, &mut self.state.bruise, samples, t);
    }

    /// Evaluates the contact forces at the current state without advancing time (rebuilding
    /// the neighbour list first when it is out of date), so a test or a probe can read the
    /// forces [N] of prescribed positions from `state.particles.force` (gravity included).
    /// Adhesive state changes as in a step: bridges form and rupture.
    pub fn probe_forces(&mut self) -> ContactStats {
        if self.needs_rebuild() {
            self.rebuild_neighbors();
        }
        let g = self.config.gravity;
        let p = &mut self.state.particles;
        for i in 0..p.len() {
            p.force[i] = g * p.mass[i];
            p.torque[i] = S::A::zero();
        }
        self.evaluate_forces(false)
    }

    /// Velocity-dependent body forces, after the contacts (gravity is the accumulators'
    /// initial value, written by [`Stage::KickDrift`]): global damping `−α m v`, `−α I ω` for the schemes
    /// that do not damp in their kick, and Cundall's local damping.
    fn body_forces(&mut self, predicted: bool) {
        let p = &mut self.state.particles;
        let vel = if predicted && self.pipeline.vel_eval.len() == p.len() {
            &self.pipeline.vel_eval[..]
        } else {
            &p.velocity[..]
        };
        let omg = &p.angular_velocity;
        let alpha = if self.config.integrator.damps_in_kick() {
            0.0
        } else {
            self.config.global_damping
        };
        if alpha > 0.0 {
            for i in 0..p.len() {
                p.force[i] -= vel[i] * (alpha * p.mass[i]);
                p.torque[i] -= omg[i] * (alpha / p.inv_inertia[i]);
            }
        }
        let al = self.config.local_damping;
        if al > 0.0 {
            for i in 0..p.len() {
                let f = p.force[i];
                p.force[i] -= signed_abs(f, vel[i], al);
                let t = p.torque[i];
                p.torque[i] -= signed_abs(t, omg[i], al);
            }
        }
    }

    /// Whether the neighbour list must be rebuilt now (see
    /// [`NeighborList::needs_rebuild`]); on several ranks every rank gets the answer of the
    /// whole domain (the two largest displacements over all ranks).
    fn needs_rebuild(&self) -> bool {
        let l = &self.state.neighbors;
        let p = &self.state.particles;
        let Some(r) = &self.ranks else {
            return l.needs_rebuild(&p.position, &self.state.walls, self.config.threads);
        };
        let owned = p.owned();
        let local = match l.rebuild_bound(&p.position, &self.state.walls) {
            crate::collision::RebuildBound::Now => [f64::INFINITY, 0.0],
            crate::collision::RebuildBound::Free => [0.0, 0.0],
            crate::collision::RebuildBound::Measure => {
                let (a, b) = l.largest_displacements(&p.position[..owned], self.config.threads);
                [a, b]
            }
        };
        let all = r.comm.all_gather(&local);
        let (mut d1, mut d2) = (0.0f64, 0.0f64);
        for &d in &all {
            if d > d1 {
                d2 = d1;
                d1 = d;
            } else if d > d2 {
                d2 = d;
            }
        }
        l.exceeds_skin(d1, d2, &self.state.walls)
    }

    fn rebuild_neighbors(&mut self) {
        if self.ranks.is_some() {
            self.rebuild_on_ranks();
            return;
        }
        let mut carry = self.carry.take();
        if let Some(c) = &mut carry {
            // a joined state: no row was in the (empty) list being replaced
            c.origin = vec![crate::collision::NEW_ORIGIN; self.state.particles.len()];
        }
        let st = &mut self.state;
        crate::collision::rebuild_on_rank(
            &mut st.particles,
            &st.walls,
            &self.config.domain,
            &mut st.neighbors,
            &mut self.pipeline.grid,
            self.config.sort_particles,
            self.config.threads,
            carry.as_ref(),
        );
        // the predicted velocities follow the particles' new order
        let order = self.pipeline.grid.last_order();
        if self.config.sort_particles && self.pipeline.vel_eval.len() == order.len() {
            let old = std::mem::take(&mut self.pipeline.vel_eval);
            self.pipeline
                .vel_eval
                .extend(order.iter().map(|&o| old[o as usize]));
        }
    }

    /// First force evaluation at t = 0 (called by the first [`World::step`]).
    pub fn initialise(&mut self) {
        if self.state.initialised {
            return;
        }
        self.rebuild_neighbors();
        let g = self.config.gravity;
        let p = &mut self.state.particles;
        for i in 0..p.len() {
            p.force[i] = g * p.mass[i];
            p.torque[i] = S::A::zero();
        }
        let mut st = self.evaluate_forces(false);
        if self.ranks.is_some() {
            self.reduce_wall_loads(&mut st);
        }
        self.body_forces(false);
        let w = self.config.integrator.kick_weights();
        if w.start != 0.0 {
            self.state
                .walls
                .accumulate_impulses(w.start * self.config.dt);
        }
        self.state.last_contacts = (st.particle_contacts, st.wall_contacts);
        self.pipeline.last_stats = st;
        self.config.integrator.initialise(
            &mut self.state.particles,
            self.config.dt,
            self.config.global_damping,
        );
        let features = self.features();
        features.initialise(self);
        self.state.initialised = true;
        self.state.ledger = EnergyLedger {
            start_free: self.kinetic_energy() + self.elastic_energy(),
            ..EnergyLedger::default()
        };
        self.snapshot.keep(&self.state);
    }

    /// Advances one time step through the stages of [`Stage`], calling the hooks of the
    /// world's [`Features`] at their points (see [`crate::pipeline::StepHooks`]).
    pub fn step(&mut self) -> Result<(), StepError> {
        let dt = self.config.dt;
        let features = self.features();
        let mut lap = StageLap::start();
        features.begin_step(self, &mut lap);
        if !self.state.initialised {
            self.initialise();
        }
        let kicks = self.config.integrator.kick_weights();
        // (the neighbour check bounds the walls' motion from their poses at the last build)
        self.state
            .walls
            .advance((self.state.step + 1) as f64 * dt, dt);
        lap.lap(&mut self.pipeline.stage_seconds, Stage::WallKinematics);
        let (mut max_dx2, sum_dx2, gravity_work) = self.config.integrator.pre_force(
            &mut self.state.particles,
            dt,
            self.config.gravity,
            &mut self.pipeline.vel_eval,
            self.config.threads,
        );
        features.after_drift(self, dt, &mut max_dx2);
        if kicks.next != 0.0 {
            self.state.walls.accumulate_impulses(kicks.next * dt);
        }
        lap.lap(&mut self.pipeline.stage_seconds, Stage::KickDrift);
        let (max_dx2, sum_dx2, gravity_work) = match &self.ranks {
            // every rank takes the same global figures, so all decide alike
            Some(r) => {
                let all = r.comm.all_gather(&[max_dx2, sum_dx2, gravity_work]);
                let (mut m, mut s, mut g) = (0.0f64, 0.0, 0.0);
                for c in all.chunks_exact(3) {
                    (m, s, g) = (m.max(c[0]), s + c[1], g + c[2]);
                }
                (m, s, g)
            }
            None => (max_dx2, sum_dx2, gravity_work),
        };
        let l = &mut self.state.ledger;
        l.gravity_work += gravity_work;
        l.released = l.released.max(l.gravity_work);
        self.state.neighbors.add_motion(max_dx2.sqrt());
        if !sum_dx2.is_finite() {
            return Err(self.trip(InstabilityCause::NonFinite));
        }
        if self.needs_rebuild() {
            self.rebuild_neighbors();
        } else {
            self.refresh_ghosts();
        }
        lap.lap(&mut self.pipeline.stage_seconds, Stage::NeighborCheck);
        let predicted = self.config.integrator.predicts_velocity();
        let mut st = self.evaluate_forces(predicted);
        if self.ranks.is_some() {
            self.reduce_wall_loads(&mut st);
        }
        self.pipeline.contact_evaluations += st.particle_contacts as u64;
        features.after_forces(self, predicted);
        // walls (and belt surfaces) do work on the particles
        self.state.ledger.wall_work += st.wall_power * dt;
        self.state.ledger.adhesion_work += st.adhesion_power * dt;
        lap.lap(&mut self.pipeline.stage_seconds, Stage::ContactForces);
        self.body_forces(predicted);
        lap.lap(&mut self.pipeline.stage_seconds, Stage::BodyForces);
        self.final_kick(&features, dt);
        features.end_step(self, &mut lap);
        self.state.last_contacts = (st.particle_contacts, st.wall_contacts);
        self.pipeline.last_stats = st;
        lap.lap(&mut self.pipeline.stage_seconds, Stage::FinalKick);
        features.after_step(self, &mut lap);
        // a migration of this step (at the neighbour check or a pour) that lost particles:
        // every rank sees the same counts and trips alike
        if let Some((before, after)) = self.ranks.as_mut().and_then(|r| r.take_lost()) {
            return Err(self.trip(InstabilityCause::LostParticles { before, after }));
        }
        // an impact sample that did not decode on some rank (every rank exchanged them this
        // step): every rank trips, the one that saw it with the cause
        if features.bruising.is_some()
            && let Some(r) = self.ranks.as_mut()
        {
            let mine = r.undecoded.take();
            let flags = r.comm.all_gather(&[f64::from(u8::from(mine.is_some()))]);
            if let Some(what) = mine {
                return Err(self.trip(InstabilityCause::UndecodedMessage { what }));
            }
            if let Some(rank) = flags.iter().position(|&f| f > 0.0) {
                return Err(self.trip(InstabilityCause::OnRank { rank }));
            }
        }
        let out = features.check(self, max_dx2);
        lap.lap(&mut self.pipeline.stage_seconds, Stage::Guard);
        out
    }

    /// The integrator's kick after the force evaluation (with the features' share), the
    /// walls' impulses, and the clock to the step's end.
    fn final_kick(&mut self, features: &Features, dt: f64) {
        self.config.integrator.post_force(
            &mut self.state.particles,
            dt,
            self.config.global_damping,
            self.config.threads,
        );
        features.after_kick(self, dt);
        let kicks = self.config.integrator.kick_weights();
        if kicks.after != 0.0 {
            self.state.walls.accumulate_impulses(kicks.after * dt);
        }
        self.state.time = (self.state.step + 1) as f64 * dt;
        self.state.step += 1;
    }

    /// Advances `n` steps, stopping at the first instability.
    pub fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Kinetic energy of the particles at the time of their positions [J].
    ///
    /// Central difference (Cundall's leapfrog) keeps the velocities half a step ahead of the
    /// positions (v at t + Δt/2 beside x at t); the energy of those velocities is off by
    /// O(Δt) and made a stable run look as if it created energy. The velocity at t is taken
    /// as v − a Δt/2 with a = F/m of the force evaluation at t (the mean of the two half-step
    /// velocities, exact without global damping; clump bodies keep their own half-step
    /// velocities).
    pub fn kinetic_energy(&self) -> f64 {
        let e = self.local_kinetic_energy();
        self.summed_over_ranks(e)
    }

    /// The sum over every rank of this rank's share `x` (added in rank order), or `x` itself
    /// on one rank. Collective on several ranks: every rank must call it.
    pub fn summed_over_ranks(&self, x: f64) -> f64 {
        match &self.ranks {
            Some(r) => crate::pipeline::ranks::sum_over(&*r.comm, x),
            None => x,
        }
    }

    /// [`World::kinetic_energy`] of this rank's particles [J].
    fn local_kinetic_energy(&self) -> f64 {
        let p = &self.state.particles;
        if self.config.integrator == Integrator::CentralDifference && self.state.initialised {
            return self.synchronised_kinetic_energy();
        }
        if self.state.clumps.is_empty() || !p.body.is_on() {
            return p.kinetic_energy();
        }
        let mut e = self.clumps_kinetic_energy();
        for i in (0..p.owned()).filter(|&i| p.clump_member(i).is_none()) {
            e += p.kinetic_energy_of(i);
        }
        e
    }

    /// This rank's share of the clump bodies' kinetic energy [J]: all of it on rank 0, none on
    /// the others (every rank holds every clump body).
    fn clumps_kinetic_energy(&self) -> f64 {
        if self.ranks.as_ref().is_some_and(|r| r.comm.rank() != 0) {
            return 0.0;
        }
        self.state.clumps.iter().map(|c| c.kinetic_energy()).sum()
    }

    /// [`World::kinetic_energy`] of a central-difference run: the velocities taken back half a
    /// step with the last forces and torques.
    fn synchronised_kinetic_energy(&self) -> f64 {
        let p = &self.state.particles;
        let h = 0.5 * self.config.dt;
        let mut e = self.clumps_kinetic_energy();
        for i in 0..p.owned() {
            if p.clump_member(i).is_some() {
                continue;
            }
            let v = p.velocity[i] - p.force[i] * (p.inv_mass[i] * h);
            let w = p.angular_velocity[i] - p.torque[i] * (p.inv_inertia[i] * h);
            e += 0.5 * p.mass[i] * v.norm2() + 0.5 * w.norm2() / p.inv_inertia[i];
        }
        e
    }

    /// Elastic energy stored in contacts [J]. Before the first step (no neighbour list yet) a
    /// temporary list is built for the purpose.
    pub fn elastic_energy(&self) -> f64 {
        if !self.state.neighbors.valid {
            let mut tmp = self.clone();
            tmp.rebuild_neighbors();
            return tmp.elastic_energy();
        }
        let periods = self.config.domain.periods();
        let periodic = self.config.domain.any_periodic();
        struct Energy<'a, S: Space>(&'a World<S>, [f64; 3], bool);
        impl<S: Space> LawVisitor for Energy<'_, S> {
            type Output = f64;
            fn visit<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
                self,
                law: Law<N, T, R, A>,
            ) -> f64 {
                let (w, st) = (self.0, &self.0.state);
                elastic_energy(
                    &law,
                    &st.particles,
                    &st.neighbors,
                    &st.walls,
                    &w.pairs,
                    &self.1,
                    self.2,
                )
            }
        }
        let e = self.contact.dispatch(Energy(self, periods, periodic));
        self.summed_over_ranks(e)
    }

    /// Gravitational potential energy −Σ m g·x [J].
    pub fn potential_energy(&self) -> f64 {
        let g = self.config.gravity;
        let p = &self.state.particles;
        let e = (0..p.owned())
            .map(|i| -p.mass[i] * g.inner(p.position[i]))
            .sum();
        self.summed_over_ranks(e)
    }
}

/// Cundall's local damping term `α |f_k| sgn(v_k)` per component.
#[inline]
fn signed_abs<V: Linear>(f: V, v: V, alpha: f64) -> V {
    v.signum_scaled(alpha)
        .hadamard(f.hadamard(f.signum_scaled(1.0)))
}

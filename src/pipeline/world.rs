//! The DEM world: state, model and the pipeline that advances them.
//!
//! [`World`] owns the state ([`WorldState`]: particles, walls, neighbour list with contact
//! history, time), the model (materials, pair table, contact law, configuration) and a
//! [`DemPipeline`] that holds only scratch and stage timings. [`World::step`] advances one time
//! step through the stages of [`Stage`], in that order.

use crate::collision::{Domain, GridScratch, NeighborList, rebuild};
use crate::contact::{
    AdhesionKind, ConstantTorque, ContactModel, ElasticPlasticSpring, HertzNormal, LinearNormal,
    NoAdhesion, NoFriction, NoRolling, NormalKind, RollingKind, ShearSpring, TangentialKind,
    WetCohesive,
};
use crate::data::ParticleSet;
use crate::data::{MaterialPairTable, MaterialSet};
use crate::features::{FlowConfig, FlowState, Tally};
use crate::math::{Linear, Space};
use crate::pipeline::Integrator;
use crate::pipeline::{ContactStats, contact_forces, elastic_energy};
use crate::pipeline::{Stage, StageTimers};
use crate::walls::WallSet;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Limits of the stability guard.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GuardConfig {
    /// largest allowed overlap as a fraction of the smaller radius [-]
    pub max_overlap_ratio: f64,
    /// largest allowed displacement in one step as a fraction of the smallest radius [-]:
    /// beyond one radius per step a particle can pass through another between two force
    /// evaluations (tunnelling), so contacts are no longer resolved
    pub max_step_displacement_ratio: f64,
    /// steps between snapshots of the last good state (and energy checks)
    pub snapshot_interval: u64,
    /// largest allowed energy created by the numerics, as a multiple of the energy scale of
    /// the run [-] (see [`EnergyLedger`])
    pub max_energy_growth: f64,
}

impl Default for GuardConfig {
    fn default() -> Self {
        Self {
            max_overlap_ratio: 0.5,
            max_step_displacement_ratio: 1.0,
            snapshot_interval: 100,
            max_energy_growth: 10.0,
        }
    }
}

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
    /// threads of the contact loop (1: serial); results are bit-identical for a given count
    pub threads: usize,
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
                || l.history.len() != l.partner.len()
                || l.partner.iter().any(|&j| j as usize >= n)
            {
                return Err("neighbour list partners out of range".into());
            }
            if l.keeps_roll_history
                && (l.roll_history.len() != l.partner.len()
                    || l.wall_roll_history.len() != l.wall_pairs.len())
            {
                return Err("rolling history does not match the neighbour list".into());
            }
            let prims = self.walls.prims.len();
            if l.wall_history.len() != l.wall_pairs.len()
                || l.wall_pairs
                    .iter()
                    .any(|&(i, pi)| pi as usize >= prims || i as usize >= n)
                || l.wall_pairs.windows(2).any(|w| w[0] >= w[1])
            {
                return Err("wall candidate list out of range".into());
            }
        }
        if !p.side.is_empty() && p.side.len() != n {
            return Err("measurement-plane side column does not match the particles".into());
        }
        if !p.body.is_empty() && p.body.len() != n {
            return Err("clump membership column does not match the particles".into());
        }
        if !p.liquid.is_empty() && p.liquid.len() != n {
            return Err("liquid column does not match the particles".into());
        }
        if l.valid
            && l.keeps_bonds
            && ((!l.bonds.is_empty() && l.bonds.len() != l.partner.len())
                || (!l.wall_bonds.is_empty() && l.wall_bonds.len() != l.wall_pairs.len()))
        {
            return Err("bond columns do not match the neighbour list".into());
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

/// Energy bookkeeping of the guard.
///
/// Without numerical error the kinetic + elastic energy can only grow by the work gravity, the
/// moving walls and the adhesive forces do on the particles:
/// `KE + E_el ≤ E_0 + W_gravity + W_walls + W_adhesion` (adhesion's work `Σ F_a·v_rel Δt`; its
/// hysteresis, a bridge formed at contact and broken at a gap, only takes energy out). Gravity's work
/// is summed from the actual displacements (`Σ m g·Δx` each step), so it stays right when
/// particles wrap across a periodic axis along which gravity acts (a periodic chute), where
/// `−Σ m g·x` of the wrapped positions would jump. The guard trips when the excess exceeds
/// `max_energy_growth` times the run's energy scale (the largest of E_0, the largest gravity
/// work so far and |W_walls|). The factor is generous (10 by default) because a stable
/// central-difference run near its limit shows apparent energy errors of a few times (its
/// velocities are half a step off); a diverging run grows exponentially and passes any factor
/// within a few periods.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// E_0: kinetic + elastic energy at the first force evaluation [J]
    pub start_free: f64,
    /// work done by gravity on the particles so far [J]
    pub gravity_work: f64,
    /// largest gravity work so far [J]
    pub released: f64,
    /// work done by walls on the particles so far [J]
    pub wall_work: f64,
    /// work done by the adhesive forces (cohesion, liquid bridges) so far [J]: their potential
    /// energy is not in the elastic energy, so the budget counts their work instead
    #[serde(default)]
    pub adhesion_work: f64,
}

/// Why the guard stopped a run.
#[derive(Clone, Debug, PartialEq)]
pub enum InstabilityCause {
    /// a position or velocity became NaN or infinite
    NonFinite,
    /// two bodies overlap by more than the allowed fraction of the smaller radius
    ExcessiveOverlap {
        /// stable id of the first particle
        a: u64,
        /// stable id of the second particle, or `None` for a wall
        b: Option<u64>,
        /// overlap / min radius [-]
        ratio: f64,
    },
    /// a particle moved more than the allowed fraction of the smallest radius in one step
    ExcessiveDisplacement {
        /// displacement / smallest radius [-]
        ratio: f64,
    },
    /// the numerics created energy (see [`EnergyLedger`])
    EnergyGrowth {
        /// energy created beyond the budget [J]
        excess: f64,
        /// energy scale of the run [J]
        scale: f64,
        /// kinetic energy now [J]
        kinetic: f64,
    },
}

/// The guard's report of a diverging run.
#[derive(Clone, Debug, PartialEq)]
pub struct InstabilityReport {
    /// step at which the guard tripped
    pub step: u64,
    /// time at which it tripped [s]
    pub time: f64,
    /// time step [s]
    pub dt: f64,
    /// critical step of the scene [s]
    pub dt_critical: f64,
    /// what was seen
    pub cause: InstabilityCause,
    /// step of the last good state the world was reset to
    pub restored_step: u64,
    /// time of the last good state [s]
    pub restored_time: f64,
}

impl std::fmt::Display for InstabilityReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "unstable at step {} (t = {:.6e} s, dt = {:.4e} s, critical step {:.4e} s): ",
            self.step, self.time, self.dt, self.dt_critical
        )?;
        match &self.cause {
            InstabilityCause::NonFinite => write!(f, "non-finite positions or velocities")?,
            InstabilityCause::ExcessiveOverlap { a, b, ratio } => match b {
                Some(b) => write!(
                    f,
                    "particles {a} and {b} overlap by {ratio:.3} of the smaller radius"
                )?,
                None => write!(
                    f,
                    "particle {a} overlaps a wall by {ratio:.3} of its radius"
                )?,
            },
            InstabilityCause::ExcessiveDisplacement { ratio } => write!(
                f,
                "a particle moved {ratio:.3} × the smallest radius in one step, so contacts can no longer be resolved (lower dt, or raise guard.max_step_displacement_ratio for fast free flight)"
            )?,
            InstabilityCause::EnergyGrowth {
                excess,
                scale,
                kinetic,
            } => write!(
                f,
                "the numerics created {excess:.3e} J of energy ({:.1} × the run's energy scale {scale:.3e} J; kinetic energy {kinetic:.3e} J)",
                excess / scale
            )?,
        }
        write!(
            f,
            "; state reset to the last good step {} (t = {:.6e} s)",
            self.restored_step, self.restored_time
        )
    }
}

/// Error of [`World::step`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// the guard detected a diverging run; the world holds its last good state
    #[error("{0}")]
    Unstable(Box<InstabilityReport>),
}

/// Scratch and timings of the pipeline; never part of the state.
#[derive(Clone, Debug)]
pub struct DemPipeline<S: Space> {
    grid: GridScratch,
    /// velocities the force evaluation uses [m/s] (predicted to the force time, see
    /// [`Integrator::predicts_velocity`])
    vel_eval: Vec<S::V>,
    /// accumulated wall-clock time per stage [s]
    pub stage_seconds: StageTimers,
    /// contact statistics of the last evaluation
    pub last_stats: ContactStats,
    /// total particle–particle contact evaluations so far
    pub contact_evaluations: u64,
    /// smallest radius [m], cached (radii do not change during a run)
    min_radius: Option<f64>,
    /// per-thread force accumulators of the parallel contact loop
    thread_buffers: crate::pipeline::ThreadBuffers<S>,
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
    snapshot: Option<WorldState<S>>,
}

impl<S: Space> World<S> {
    /// Assembles a world; the material pair table is computed here.
    pub fn new(
        materials: MaterialSet,
        overrides: &[crate::data::PairOverride],
        contact: ContactModel,
        config: SimConfig<S>,
        particles: ParticleSet<S>,
        walls: WallSet,
        skin: f64,
    ) -> Self {
        let pairs = MaterialPairTable::build(&materials, overrides, &contact);
        Self {
            materials,
            pairs,
            contact,
            config,
            state: WorldState {
                particles,
                walls,
                neighbors: {
                    let mut l = NeighborList::new(skin);
                    l.keeps_roll_history = contact.rolling == RollingKind::ElasticPlasticSpring;
                    l
                },
                time: 0.0,
                step: 0,
                initialised: false,
                last_contacts: (0, 0),
                ledger: EnergyLedger::default(),
                flow: FlowState::default(),
                clumps: Vec::new(),
                clump_loads: Vec::new(),
                machine: None,
                bruise: crate::features::BruiseState::default(),
            },
            dt_critical: f64::INFINITY,
            pipeline: DemPipeline::default(),
            flow: FlowConfig::default(),
            bruising: crate::features::BruiseConfig::default(),
            snapshot: None,
        }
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
        self.snapshot = Some(self.state.clone());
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
        macro_rules! go_a {
            ($n:expr, $t:expr, $r:expr, $a:expr) => {
                if periodic {
                    contact_forces::<S, _, _, _, _, true>(
                        ($n, $t, $r, $a),
                        p,
                        ev,
                        l,
                        w,
                        tb,
                        &periods,
                        dt,
                        threads,
                        bufs,
                    )
                } else {
                    contact_forces::<S, _, _, _, _, false>(
                        ($n, $t, $r, $a),
                        p,
                        ev,
                        l,
                        w,
                        tb,
                        &periods,
                        dt,
                        threads,
                        bufs,
                    )
                }
            };
        }
        macro_rules! go {
            ($n:expr, $t:expr, $r:expr) => {
                match self.contact.adhesion {
                    AdhesionKind::None => go_a!($n, $t, $r, NoAdhesion),
                    AdhesionKind::WetCohesive => go_a!($n, $t, $r, WetCohesive),
                }
            };
        }
        macro_rules! with_rolling {
            ($n:expr, $t:expr) => {
                match self.contact.rolling {
                    RollingKind::None => go!($n, $t, NoRolling),
                    RollingKind::ConstantTorque => go!($n, $t, ConstantTorque),
                    RollingKind::ElasticPlasticSpring => go!($n, $t, ElasticPlasticSpring),
                }
            };
        }
        match (self.contact.normal, self.contact.tangential) {
            (NormalKind::Linear { .. }, TangentialKind::None) => {
                with_rolling!(LinearNormal, NoFriction)
            }
            (NormalKind::Linear { .. }, TangentialKind::Spring) => {
                with_rolling!(LinearNormal, ShearSpring)
            }
            (NormalKind::Hertz, TangentialKind::None) => with_rolling!(HertzNormal, NoFriction),
            (NormalKind::Hertz, TangentialKind::Spring) => {
                with_rolling!(HertzNormal, ShearSpring)
            }
        }
    }

    /// Impacts of fruit in the last force evaluation at time `t` [s] (see [`crate::features`]).
    fn observe_impacts(&mut self, predicted: bool, t: f64) {
        let periods = self.config.domain.periods();
        let per = self.config.domain.any_periodic().then_some(&periods);
        let ev = (predicted && self.pipeline.vel_eval.len() == self.state.particles.len())
            .then_some(&self.pipeline.vel_eval[..]);
        let st = &mut self.state;
        macro_rules! go {
            ($n:expr) => {
                crate::features::observe::<S, _>(
                    $n,
                    &self.bruising,
                    &mut st.bruise,
                    &st.particles,
                    ev,
                    &st.neighbors,
                    &self.pipeline.thread_buffers,
                    &st.walls,
                    &self.pairs,
                    per,
                    t,
                    self.config.dt,
                )
            };
        }
        match self.contact.normal {
            NormalKind::Linear { .. } => go!(LinearNormal),
            NormalKind::Hertz => go!(HertzNormal),
        }
    }

    /// Evaluates the contact forces at the current state without advancing time (rebuilding
    /// the neighbour list first when it is out of date), so a test or a probe can read the
    /// forces [N] of prescribed positions from `state.particles.force` (gravity included).
    /// Adhesive state changes as in a step: bridges form and rupture.
    pub fn probe_forces(&mut self) -> ContactStats {
        if !self.state.neighbors.valid || self.state.neighbors.needs_rebuild() {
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

    fn rebuild_neighbors(&mut self) {
        let st = &mut self.state;
        rebuild(
            &mut st.particles,
            &st.walls,
            &self.config.domain,
            &mut st.neighbors,
            &mut self.pipeline.grid,
            self.config.sort_particles,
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

    /// Sets up the flow ledger: the initial tally and the measurement planes' side bits.
    fn start_flow(&mut self) {
        if self.flow.is_empty() || self.state.flow.started {
            return;
        }
        let cfg = &self.flow;
        let p = &mut self.state.particles;
        let fs = &mut self.state.flow;
        fs.initial = Tally {
            count: p.len() as i64,
            mass: p.mass.iter().sum(),
        };
        fs.inserted = vec![Tally::default(); cfg.inserts.len()];
        fs.events = vec![0; cfg.inserts.len()];
        fs.shortfall = vec![0; cfg.inserts.len()];
        fs.deleted = vec![Tally::default(); cfg.deletes.len()];
        fs.crossed = vec![Tally::default(); cfg.planes.len()];
        fs.removed = vec![Tally::default(); cfg.planes.len()];
        if !cfg.planes.is_empty() {
            p.side = p
                .position
                .iter()
                .map(|&x| crate::features::sides(&cfg.planes, x))
                .collect();
        }
        fs.started = true;
    }

    /// The flow stage: counts plane crossings, removes what left the model through an outlet
    /// or into a deletion region, and pours in what the sources owe by now.
    fn flow_stage(&mut self) {
        use crate::features::{Rate, in_box, sides, target};
        let cfg = &self.flow;
        let n = self.state.particles.len();
        // slots leaving the model, in increasing order (no allocation while none leaves)
        let mut gone: Vec<usize> = Vec::new();
        {
            let p = &mut self.state.particles;
            let fs = &mut self.state.flow;
            if !cfg.planes.is_empty() && p.side.len() == n {
                for i in 0..n {
                    let x = p.position[i];
                    let now = sides(&cfg.planes, x);
                    let old = p.side[i];
                    if now == old {
                        continue;
                    }
                    p.side[i] = now;
                    let mut diff = now ^ old;
                    while diff != 0 {
                        let k = diff.trailing_zeros() as usize;
                        diff &= diff - 1;
                        let pl = &cfg.planes[k];
                        let d = x - pl.point;
                        let dn = d.inner(pl.normal);
                        if d.norm2() - dn * dn > pl.radius * pl.radius {
                            continue;
                        }
                        let forward = now & (1 << k) != 0;
                        fs.crossed[k].add(if forward { 1 } else { -1 }, p.mass[i]);
                        // clump members stay (a clump leaves as a whole or not at all)
                        let member = p.clump_member(i).is_some();
                        if pl.remove && forward && gone.last() != Some(&i) && !member {
                            fs.removed[k].add(1, p.mass[i]);
                            gone.push(i);
                        }
                    }
                }
            }
            if !cfg.deletes.is_empty() {
                let through_planes = gone.len();
                for i in 0..n {
                    let member = p.clump_member(i).is_some();
                    if member || gone[..through_planes].binary_search(&i).is_ok() {
                        continue;
                    }
                    if let Some(k) = cfg
                        .deletes
                        .iter()
                        .position(|d| in_box::<S>(p.position[i], d.min, d.max))
                    {
                        fs.deleted[k].add(1, p.mass[i]);
                        gone.push(i);
                    }
                }
            }
        }
        if !gone.is_empty() {
            let p = &self.state.particles;
            let ke: f64 = gone.iter().map(|&i| p.kinetic_energy_of(i)).sum();
            let mut keep = vec![true; n];
            for &i in &gone {
                keep[i] = false;
            }
            self.state.ledger.start_free -= ke;
            // bridges of leaving particles give their liquid back first (it leaves with them)
            let st = &mut self.state;
            st.neighbors.release_bonds(&keep, &mut st.particles.liquid);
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
        // pouring
        let t = self.state.time;
        let g = self.config.gravity;
        let mut added = 0usize;
        for (k, spec) in cfg.inserts.iter().enumerate() {
            let next = spec.start + self.state.flow.events[k] as f64 * spec.interval;
            if t + 1e-12 * spec.interval < next || next > spec.stop + spec.interval {
                continue;
            }
            self.state.flow.events[k] += 1;
            let goal = target(spec, t);
            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(
                spec.seed ^ self.state.flow.events[k].wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let (_, rmax) = spec.sizes.bounds();
            // particles near the region (they may block a placement)
            let p = &self.state.particles;
            let mut blockers: Vec<(S::V, f64)> = Vec::new();
            for i in 0..p.len() {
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
            let mut placed: Vec<(S::V, f64, f64, f64)> = Vec::new();
            let (mut count, mut mass) = (
                self.state.flow.inserted[k].count,
                self.state.flow.inserted[k].mass,
            );
            let mut short = 0u64;
            let walls = &self.state.walls;
            let mut packer = crate::features::Packer::<S>::new(spec.min, spec.max, rmax, &blockers);
            while (count as u64) < spec.limit {
                let r = spec.sizes.sample(&mut rng);
                let (m, inertia) =
                    crate::data::mass_and_inertia(S::DIM, r, spec.density, spec.thickness);
                let more = match spec.rate {
                    Rate::Particles(_) => (count as f64) < goal,
                    Rate::Mass(_) => mass + m <= goal,
                };
                if !more {
                    break;
                }
                let spot = packer.as_mut().and_then(|pk| {
                    pk.try_place(r, &mut rng, 50, |x| walls.clear_of(S::to_3(x), r))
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
            self.state.flow.shortfall[k] = short;
            let mut ke = 0.0;
            for &(x, r, m, inertia) in &placed {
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
                if !cfg.planes.is_empty() {
                    p.side.push(sides(&cfg.planes, x));
                }
                if !p.body.is_empty() {
                    p.body.push(crate::data::ClumpMember::FREE);
                }
                if self.state.neighbors.reach > 0.0 && p.liquid.len() + 1 == p.len() {
                    // a wet scene (it has a reach): the material's surface liquid, water
                    // content × solid volume
                    let a = self
                        .materials
                        .get(crate::data::MaterialId(spec.material))
                        .map(|m| m.adhesion)
                        .unwrap_or_default();
                    p.liquid.push(if a.wet() {
                        a.water_content * m / spec.density
                    } else {
                        0.0
                    });
                }
                if self.pipeline.vel_eval.len() + 1 == p.len() {
                    self.pipeline.vel_eval.push(spec.velocity);
                }
                ke += 0.5 * m * spec.velocity.norm2();
                self.state.flow.inserted[k].add(1, m);
            }
            self.state.ledger.start_free += ke;
            added += placed.len();
        }
        if added > 0 {
            self.state.neighbors.append_rows(added);
            self.pipeline.min_radius = None;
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
        let st = self.evaluate_forces(false);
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
        if !self.state.clumps.is_empty() {
            self.clump_loads();
            if self.config.integrator == Integrator::CentralDifference {
                // leapfrog: from the velocity at t = 0 to the one at the half step, as the
                // integrator does for free particles
                let dt = self.config.dt;
                for (cl, [f, t]) in self.state.clumps.iter_mut().zip(&self.state.clump_loads) {
                    cl.kick(*f, *t, 0.5 * dt);
                }
            }
            self.write_members(false);
        }
        self.state.initialised = true;
        self.state.ledger = EnergyLedger {
            start_free: self.kinetic_energy() + self.elastic_energy(),
            ..EnergyLedger::default()
        };
        self.start_flow();
        self.snapshot = Some(self.state.clone());
    }

    /// Advances one time step through the stages of [`Stage`].
    pub fn step(&mut self) -> Result<(), StepError> {
        let dt = self.config.dt;
        let mut t0 = Instant::now();
        let mut lap = |pipe: &mut DemPipeline<S>, s: Stage| {
            let t1 = Instant::now();
            pipe.stage_seconds.add(s, (t1 - t0).as_secs_f64());
            t0 = t1;
        };
        if let Some(m) = &mut self.state.machine
            && self.state.step % m.substeps == 0
        {
            // a coupling window begins: body poses and twists into their walls
            let jump = m.begin_window(&mut self.state.walls, self.state.time, dt);
            self.state.neighbors.travelled += jump;
            lap(&mut self.pipeline, Stage::Coupling);
        }
        if !self.state.initialised {
            self.initialise();
        }
        let kicks = self.config.integrator.kick_weights();
        let wall_dx = self
            .state
            .walls
            .advance((self.state.step + 1) as f64 * dt, dt);
        lap(&mut self.pipeline, Stage::WallKinematics);
        let (max_dx2, sum_dx2, gravity_work) = self.config.integrator.pre_force(
            &mut self.state.particles,
            dt,
            self.config.gravity,
            &mut self.pipeline.vel_eval,
        );
        let max_dx2 = if self.state.clumps.is_empty() {
            max_dx2
        } else {
            let d = self.clumps_pre_force(dt);
            max_dx2.max(d * d)
        };
        if kicks.next != 0.0 {
            self.state.walls.accumulate_impulses(kicks.next * dt);
        }
        lap(&mut self.pipeline, Stage::KickDrift);
        let l = &mut self.state.ledger;
        l.gravity_work += gravity_work;
        l.released = l.released.max(l.gravity_work);
        self.state.neighbors.travelled += max_dx2.sqrt() + wall_dx;
        if !sum_dx2.is_finite() {
            return Err(self.trip(InstabilityCause::NonFinite));
        }
        if self.state.neighbors.needs_rebuild() {
            self.rebuild_neighbors();
        }
        lap(&mut self.pipeline, Stage::NeighborCheck);
        let predicted = self.config.integrator.predicts_velocity();
        let st = self.evaluate_forces(predicted);
        self.pipeline.contact_evaluations += st.particle_contacts as u64;
        if self.bruising.is_on() {
            self.observe_impacts(predicted, (self.state.step + 1) as f64 * dt);
        }
        // walls (and belt surfaces) do work on the particles
        self.state.ledger.wall_work += st.wall_power * dt;
        self.state.ledger.adhesion_work += st.adhesion_power * dt;
        lap(&mut self.pipeline, Stage::ContactForces);
        self.body_forces(predicted);
        lap(&mut self.pipeline, Stage::BodyForces);
        self.config.integrator.post_force(
            &mut self.state.particles,
            dt,
            self.config.global_damping,
        );
        if !self.state.clumps.is_empty() {
            self.clumps_post_force(dt);
        }
        if kicks.after != 0.0 {
            self.state.walls.accumulate_impulses(kicks.after * dt);
        }
        self.state.time = (self.state.step + 1) as f64 * dt;
        self.state.step += 1;
        if let Some(m) = &mut self.state.machine
            && self.state.step % m.substeps == 0
        {
            // the window ends: mean particle wrench into rapier, rapier steps
            lap(&mut self.pipeline, Stage::FinalKick);
            m.end_window(&mut self.state.walls, dt);
            lap(&mut self.pipeline, Stage::Coupling);
        }
        self.state.last_contacts = (st.particle_contacts, st.wall_contacts);
        self.pipeline.last_stats = st;
        lap(&mut self.pipeline, Stage::FinalKick);
        if !self.flow.is_empty() {
            self.flow_stage();
            lap(&mut self.pipeline, Stage::Flow);
        }
        let g = self.config.guard;
        if self.pipeline.min_radius.is_none() {
            self.pipeline.min_radius = self.state.particles.min_radius();
        }
        let rmin = self.pipeline.min_radius.unwrap_or(1.0);
        let result = if st.max_overlap_ratio > g.max_overlap_ratio {
            let (a, b) = st.max_overlap_pair;
            let ids = &self.state.particles.id;
            Err(InstabilityCause::ExcessiveOverlap {
                a: ids[a as usize],
                b: (b != u32::MAX).then(|| ids[b as usize]),
                ratio: st.max_overlap_ratio,
            })
        } else if max_dx2.sqrt() > g.max_step_displacement_ratio * rmin {
            Err(InstabilityCause::ExcessiveDisplacement {
                ratio: max_dx2.sqrt() / rmin,
            })
        } else {
            Ok(())
        };
        let check = g.snapshot_interval > 0 && self.state.step % g.snapshot_interval == 0;
        let result = match result {
            Ok(()) if check => self.energy_check(),
            r => r,
        };
        let out = match result {
            Err(c) => Err(self.trip(c)),
            Ok(()) => {
                if check {
                    match &mut self.snapshot {
                        Some(s) => s.clone_from(&self.state),
                        None => self.snapshot = Some(self.state.clone()),
                    }
                }
                Ok(())
            }
        };
        lap(&mut self.pipeline, Stage::Guard);
        out
    }

    /// Energy the numerics created so far and the run's energy scale [J] (see
    /// [`EnergyLedger`]).
    pub fn energy_excess(&mut self) -> (f64, f64) {
        let (ke, el) = (self.kinetic_energy(), self.elastic_energy());
        let l = &self.state.ledger;
        let scale = l
            .start_free
            .max(l.released)
            .max(l.wall_work.abs())
            .max(l.adhesion_work.abs())
            .max(f64::MIN_POSITIVE);
        (
            ke + el - l.start_free - l.gravity_work - l.wall_work - l.adhesion_work,
            scale,
        )
    }

    fn energy_check(&mut self) -> Result<(), InstabilityCause> {
        let (excess, scale) = self.energy_excess();
        if !excess.is_finite() {
            return Err(InstabilityCause::NonFinite);
        }
        if excess > self.config.guard.max_energy_growth * scale {
            return Err(InstabilityCause::EnergyGrowth {
                excess,
                scale,
                kinetic: self.kinetic_energy(),
            });
        }
        Ok(())
    }

    fn trip(&mut self, cause: InstabilityCause) -> StepError {
        let (step, time) = (self.state.step, self.state.time);
        if let Some(s) = &self.snapshot {
            self.state = s.clone();
        }
        StepError::Unstable(Box::new(InstabilityReport {
            step,
            time,
            dt: self.config.dt,
            dt_critical: self.dt_critical,
            cause,
            restored_step: self.state.step,
            restored_time: self.state.time,
        }))
    }

    /// Advances `n` steps, stopping at the first instability.
    pub fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Kinetic energy of the particles [J].
    ///
    /// With central difference the velocities are half a step old (Cundall's scheme).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.state.particles;
        if self.state.clumps.is_empty() || p.body.len() != p.len() {
            return p.kinetic_energy();
        }
        let mut e: f64 = self.state.clumps.iter().map(|c| c.kinetic_energy()).sum();
        for i in (0..p.len()).filter(|&i| p.clump_member(i).is_none()) {
            e += p.kinetic_energy_of(i);
        }
        e
    }

    /// Sums the member forces and torques of every clump into `state.clump_loads`.
    fn clump_loads(&mut self) {
        let st = &mut self.state;
        let p = &st.particles;
        st.clump_loads.clear();
        st.clump_loads
            .resize(st.clumps.len(), [nalgebra::Vector3::zeros(); 2]);
        if p.body.len() != p.len() {
            return;
        }
        for i in 0..p.len() {
            let Some(place) = p.clump_member(i) else {
                continue;
            };
            let c = place.clump.0 as usize;
            let Some(cl) = st.clumps.get(c) else {
                continue;
            };
            let f = S::to_3(p.force[i]);
            let arm = S::to_3(p.position[i]) - cl.position;
            st.clump_loads[c][0] += f;
            st.clump_loads[c][1] += arm.cross(&f) + S::ang_to_3(p.torque[i]);
        }
    }

    /// Writes the clumps' rigid motion onto their member particles (positions too when
    /// `positions`); returns the largest member displacement [m].
    fn write_members(&mut self, positions: bool) -> f64 {
        let st = &mut self.state;
        let p = &mut st.particles;
        let mut max_d: f64 = 0.0;
        if p.body.len() != p.len() {
            return 0.0;
        }
        for i in 0..p.len() {
            let Some(place) = p.clump_member(i) else {
                continue;
            };
            let (c, k) = (place.clump.0 as usize, place.member.0 as usize);
            let Some(cl) = st.clumps.get(c) else {
                continue;
            };
            if positions && let Some(x) = cl.member_position(k) {
                let x = S::from_3(x);
                max_d = max_d.max((x - p.position[i]).norm2().sqrt());
                p.position[i] = x;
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
    fn clumps_pre_force(&mut self, dt: f64) -> f64 {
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
    fn clumps_post_force(&mut self, dt: f64) {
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
        let st = &self.state;
        match self.contact.normal {
            NormalKind::Linear { .. } => elastic_energy(
                LinearNormal,
                &st.particles,
                &st.neighbors,
                &st.walls,
                &self.pairs,
                &periods,
                periodic,
            ),
            NormalKind::Hertz => elastic_energy(
                HertzNormal,
                &st.particles,
                &st.neighbors,
                &st.walls,
                &self.pairs,
                &periods,
                periodic,
            ),
        }
    }

    /// Gravitational potential energy −Σ m g·x [J].
    pub fn potential_energy(&self) -> f64 {
        let g = self.config.gravity;
        let p = &self.state.particles;
        (0..p.len())
            .map(|i| -p.mass[i] * g.inner(p.position[i]))
            .sum()
    }
}

/// Cundall's local damping term `α |f_k| sgn(v_k)` per component.
#[inline]
fn signed_abs<V: Linear>(f: V, v: V, alpha: f64) -> V {
    v.signum_scaled(alpha)
        .hadamard(f.hadamard(f.signum_scaled(1.0)))
}

//! [`Simulation`]: a world of either dimension behind one type, for the CLI, outputs and the
//! outer shells (FMU, ROS node), plus checkpoints.

use crate::io::{CHECKPOINT_LIMIT, FrameError, FramedWriter, ReadError, read_bounded, unframe};
use crate::math::{Planar, Space, Spatial};
use crate::pipeline::{CriticalStep, critical_step};
use crate::pipeline::{Stage, StepError, World, WorldState};
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use std::path::Path;

/// A world in 2-D or 3-D.
#[derive(Clone, Debug)]
pub enum Simulation {
    /// discs in the x–y plane
    Planar(World<Planar>),
    /// spheres in 3-D
    Spatial(World<Spatial>),
}

macro_rules! dispatch {
    ($s:expr, $w:ident => $e:expr) => {
        match $s {
            Simulation::Planar($w) => $e,
            Simulation::Spatial($w) => $e,
        }
    };
}

/// One particle's state in 3-D components, for outputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ParticleFrame {
    /// stable ids
    pub id: Vec<u64>,
    /// positions [m]
    pub position: Vec<[f64; 3]>,
    /// velocities [m/s]
    pub velocity: Vec<[f64; 3]>,
    /// angular velocities [rad/s]
    pub angular_velocity: Vec<[f64; 3]>,
    /// contact + body forces of the last evaluation [N]
    pub force: Vec<[f64; 3]>,
    /// radii [m]
    pub radius: Vec<f64>,
    /// masses [kg]
    pub mass: Vec<f64>,
    /// material indices
    pub material: Vec<u16>,
}

impl ParticleFrame {
    /// The particles of `p` in 3-D components (its owned rows), ordered by stable id.
    pub fn of<S: Space>(p: &crate::data::ParticleSet<S>) -> ParticleFrame {
        // a rank's ghost rows are other ranks' particles
        let mut idx: Vec<usize> = (0..p.owned()).collect();
        idx.sort_by_key(|&i| p.id[i]);
        let mut f = ParticleFrame::default();
        for i in idx {
            f.id.push(p.id[i]);
            f.position.push(to3(S::to_3(p.position[i])));
            f.velocity.push(to3(S::to_3(p.velocity[i])));
            f.angular_velocity
                .push(to3(S::ang_to_3(p.angular_velocity[i])));
            f.force.push(to3(S::to_3(p.force[i])));
            f.radius.push(p.radius[i]);
            f.mass.push(p.mass[i]);
            f.material.push(p.material[i]);
        }
        f
    }
}

/// The wall surfaces of one output frame (see [`Simulation::wall_frame`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallFrame {
    /// triangle corners [m]
    pub triangles: Vec<[[f64; 3]; 3]>,
    /// wall handle of each triangle
    pub wall: Vec<u16>,
    /// force the particles exert on the triangle's wall [N]
    pub force: Vec<[f64; 3]>,
}

/// One particle–wall contact of the last force evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord {
    /// stable particle id
    pub particle_id: u64,
    /// wall handle
    pub wall: u16,
    /// contact point, world frame [m]
    pub point: nalgebra::Vector3<f64>,
    /// force of the particle on the wall, world frame [N]
    pub force: nalgebra::Vector3<f64>,
    /// normal overlap [m]
    pub overlap: f64,
}

/// Error reading or writing a checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// the file could not be read or written
    #[error("checkpoint I/O: {0}")]
    Io(#[from] std::io::Error),
    /// the bytes are not a Demeter checkpoint of this version
    #[error("not a Demeter checkpoint (or another version): {0}")]
    Format(String),
    /// the file could not be read within the size limit (a device, pipe or huge file)
    #[error("{0}")]
    Read(#[from] ReadError),
    /// the envelope is damaged, truncated, of another format version or not a checkpoint
    #[error("not a valid Demeter checkpoint: {0}")]
    Damaged(#[from] FrameError),
    /// the checkpoint belongs to another scene
    #[error("checkpoint was written by another scene ({})", if *same_dim { "the scene file differs".to_string() } else { format!("a {found_dim}-D scene; this one is {dim}-D") })]
    SceneMismatch {
        /// dimension stored in the checkpoint
        found_dim: usize,
        /// dimension of the scene
        dim: usize,
        /// true when only the scene text differs
        same_dim: bool,
    },
}

/// First bytes of every checkpoint (see [`crate::io::unframe`] for the envelope).
const MAGIC: &[u8; 8] = b"DEMETERC";
/// Format version of the state inside the envelope; bump it when [`WorldState`] changes shape.
const FORMAT_VERSION: u32 = 6;

/// The state bytes of a checkpoint file, after its envelope (magic, version, length, CRC-32)
/// has been checked: a damaged or foreign file is an error, never a state.
fn checkpoint_payload(bytes: &[u8]) -> Result<&[u8], CheckpointError> {
    if bytes.starts_with(b"DEMETER") && !bytes.starts_with(MAGIC) {
        return Err(CheckpointError::Format(
            "written by an older Demeter (checkpoint format 3 or earlier, without a checksum); re-run the scene to write a new one".into(),
        ));
    }
    unframe(bytes, MAGIC, FORMAT_VERSION).map_err(CheckpointError::Damaged)
}

#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
struct Checkpoint<S: Space> {
    dim: usize,
    fingerprint: u64,
    state: WorldState<S>,
    /// a decomposed run's pieces, one per rank (its state and decomposition; empty for a run
    /// on one rank, whose `state` is the whole checkpoint)
    pieces: Vec<Vec<u8>>,
}

/// [`Checkpoint`] borrowing the state, for writing without a copy of the world (the same
/// bytes: serde writes a reference as its value).
#[derive(Serialize)]
#[serde(bound = "")]
struct CheckpointRef<'a, S: Space> {
    dim: usize,
    fingerprint: u64,
    state: &'a WorldState<S>,
    pieces: &'a [Vec<u8>],
}

impl Simulation {
    /// Spatial dimension (2 or 3).
    pub fn dim(&self) -> usize {
        match self {
            Simulation::Planar(_) => 2,
            Simulation::Spatial(_) => 3,
        }
    }

    /// Runs the first force evaluation (t = 0) if it has not run yet, so outputs at t = 0 see
    /// the initial forces; [`Simulation::step`] calls it itself.
    pub fn initialise(&mut self) {
        dispatch!(self, w => w.initialise())
    }

    /// The materials of the scene.
    pub fn materials(&self) -> &crate::data::MaterialSet {
        dispatch!(self, w => &w.materials)
    }

    /// The integration scheme.
    pub fn integrator(&self) -> crate::pipeline::Integrator {
        dispatch!(self, w => w.config.integrator)
    }

    /// The contact model.
    pub fn contact_model(&self) -> crate::contact::ContactModel {
        dispatch!(self, w => w.contact)
    }

    /// Number of walls.
    pub fn wall_count(&self) -> usize {
        dispatch!(self, w => w.state.walls.len())
    }

    /// Advances one step.
    pub fn step(&mut self) -> Result<(), StepError> {
        dispatch!(self, w => w.step())
    }

    /// Advances `n` steps, stopping at the first instability.
    pub fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        dispatch!(self, w => w.run_steps(n))
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        dispatch!(self, w => w.state.time)
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        dispatch!(self, w => w.state.step)
    }

    /// Time step [s].
    pub fn dt(&self) -> f64 {
        dispatch!(self, w => w.config.dt)
    }

    /// Number of particles.
    pub fn particle_count(&self) -> usize {
        dispatch!(self, w => match &w.ranks {
            // every rank's owned particles (collective)
            Some(_) => w.summed_over_ranks(w.state.particles.owned() as f64) as usize,
            None => w.len(),
        })
    }

    /// (particle–particle, particle–wall) contacts of the last force evaluation.
    pub fn contact_count(&self) -> (u32, u32) {
        dispatch!(self, w => w.contact_count())
    }

    /// Kinetic energy [J].
    pub fn kinetic_energy(&self) -> f64 {
        dispatch!(self, w => w.kinetic_energy())
    }

    /// Elastic energy in contacts [J].
    pub fn elastic_energy(&self) -> f64 {
        dispatch!(self, w => w.elastic_energy())
    }

    /// Gravitational potential energy [J].
    pub fn potential_energy(&self) -> f64 {
        dispatch!(self, w => w.potential_energy())
    }

    /// Energy created by the numerics so far and the run's energy scale [J]
    /// (see [`crate::pipeline::EnergyLedger`]).
    pub fn energy_excess(&mut self) -> (f64, f64) {
        dispatch!(self, w => w.energy_excess())
    }

    /// Named figures of the rigid bodies for outputs: per body the mean force [N] and torque
    /// about its centre of mass [N·m] the particles exerted over the last window, and its
    /// centre of mass [m] and velocity [m/s] (`<body>_Fx_N`, `<body>_Tx_Nm`, `<body>_x_m`,
    /// `<body>_vx_m_s`, …).
    pub fn body_columns(&self) -> Vec<(String, f64)> {
        let Some(m) = self.machine() else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (i, l) in m.links.iter().enumerate() {
            let Some(b) = m.body_state(i) else {
                continue;
            };
            for (c, k) in ["x", "y", "z"].iter().enumerate() {
                out.push((format!("{}_F{k}_N", l.name), l.force[c]));
            }
            for (c, k) in ["x", "y", "z"].iter().enumerate() {
                out.push((format!("{}_T{k}_Nm", l.name), l.torque[c]));
            }
            for (c, k) in ["x", "y", "z"].iter().enumerate() {
                out.push((format!("{}_{k}_m", l.name), b.center_of_mass[c]));
            }
            for (c, k) in ["x", "y", "z"].iter().enumerate() {
                out.push((format!("{}_v{k}_m_s", l.name), b.velocity[c]));
            }
        }
        out
    }

    /// Named bruise figures for outputs (scenes with `[bruising]`): impacts so far, total
    /// absorbed energy [J], total and largest bruise volume [m³], and the share of fruit whose
    /// bruise exceeds the significant volume [-].
    pub fn bruise_columns(&self) -> Vec<(String, f64)> {
        let cfg = self.bruising();
        if !cfg.is_on() {
            return Vec::new();
        }
        let r = self.bruise_report();
        let fruit = self.fruit_count().max(1) as f64;
        let bruised = r
            .iter()
            .filter(|f| f.bruise_volume > cfg.significant_volume)
            .count() as f64;
        vec![
            (
                "impacts".to_string(),
                r.iter().map(|f| f.impacts as f64).sum(),
            ),
            (
                "absorbed_energy_J".to_string(),
                r.iter().map(|f| f.absorbed).sum(),
            ),
            (
                "bruise_volume_m3".to_string(),
                r.iter().map(|f| f.bruise_volume).sum(),
            ),
            (
                "max_bruise_volume_m3".to_string(),
                r.iter().map(|f| f.bruise_volume).fold(0.0, f64::max),
            ),
            ("bruised_share".to_string(), bruised / fruit),
        ]
    }

    /// Number of fruit in the model (particles of a fruit material, a clump counted once).
    pub fn fruit_count(&self) -> usize {
        fn get<S: Space>(w: &World<S>) -> usize {
            let p = &w.state.particles;
            // one flag per clump (a clump's members may be on several ranks)
            let mut clumps = vec![0.0; w.state.clumps.len()];
            let mut n = 0;
            for i in 0..p.owned() {
                if !w.bruising.materials.contains(&p.material[i]) {
                    continue;
                }
                match p.clump_member(i) {
                    Some(c) => {
                        if let Some(f) = clumps.get_mut(c.clump.0 as usize) {
                            *f = 1.0;
                        }
                    }
                    None => n += 1,
                }
            }
            let Some(r) = &w.ranks else {
                return n + clumps.iter().filter(|&&f| f > 0.0).count();
            };
            let free = crate::pipeline::ranks::sum_over(&*r.comm, n as f64) as usize;
            let mut any = vec![false; clumps.len()];
            for part in r.comm.all_gather(&clumps).chunks_exact(clumps.len().max(1)) {
                for (a, f) in any.iter_mut().zip(part) {
                    *a |= *f > 0.0;
                }
            }
            free + any.iter().filter(|&&a| a).count()
        }
        dispatch!(self, w => get(w))
    }

    /// Per-fruit bruise figures, open impacts included (empty without `[bruising]`).
    pub fn bruise_report(&self) -> Vec<crate::features::FruitReport> {
        dispatch!(self, w => w.state.bruise.report(&w.bruising))
    }

    /// Every closed impact so far (fruit, partner, figures).
    pub fn impacts(
        &self,
    ) -> &[(
        crate::features::Fruit,
        crate::features::Partner,
        crate::features::Impact,
    )] {
        dispatch!(self, w => &w.state.bruise.log)
    }

    /// The bruising settings (off without `[bruising]`).
    pub fn bruising(&self) -> &crate::features::BruiseConfig {
        dispatch!(self, w => &w.bruising)
    }

    /// Wall names in handle order.
    pub fn wall_names(&self) -> Vec<String> {
        dispatch!(self, w => w.state.walls.walls.iter().map(|x| x.name.clone()).collect())
    }

    /// Belt velocity of each wall in its reference frame [m/s], in handle order.
    pub fn surface_velocities(&self) -> Vec<nalgebra::Vector3<f64>> {
        dispatch!(self, w => w.state.walls.walls.iter().map(|x| x.surface_velocity).collect())
    }

    /// Sets the belt velocity of wall `h` (reference frame) [m/s]; unknown handles are
    /// ignored.
    pub fn set_surface_velocity(&mut self, h: u16, v: nalgebra::Vector3<f64>) {
        dispatch!(self, w => if let Some(x) = w.state.walls.walls.get_mut(h as usize) {
            x.surface_velocity = v;
        })
    }

    /// Turns the per-contact log of particle–wall contacts on or off (off by default: a
    /// run that does not publish contacts does not pay for the list).
    pub fn set_contact_log(&mut self, on: bool) {
        dispatch!(self, w => {
            let log = &mut w.state.walls.contact_log;
            match (on, log.is_some()) {
                (true, false) => *log = Some(Vec::new()),
                (false, true) => *log = None,
                _ => {}
            }
        })
    }

    /// Particle–wall contacts of the last force evaluation, in evaluation order, with stable
    /// particle ids (empty unless [`Simulation::set_contact_log`] is on).
    pub fn wall_contacts(&self) -> Vec<ContactRecord> {
        dispatch!(self, w => {
            let ids = &w.state.particles.id;
            w.state.walls.contact_log.as_deref().unwrap_or(&[]).iter().map(|c| ContactRecord {
                particle_id: ids.get(c.particle as usize).copied().unwrap_or(u64::MAX),
                wall: c.wall,
                point: c.point,
                force: c.force,
                overlap: c.overlap,
            }).collect()
        })
    }

    /// The rigid-body machine (rapier) of a 3-D scene with `[[bodies]]`.
    pub fn machine(&self) -> Option<&crate::coupling::Machine> {
        match self {
            Simulation::Planar(_) => None,
            Simulation::Spatial(w) => w.state.machine.as_ref(),
        }
    }

    /// The machine, for inputs between windows (see [`crate::coupling::Machine::drive`]).
    pub fn machine_mut(&mut self) -> Option<&mut crate::coupling::Machine> {
        match self {
            Simulation::Planar(_) => None,
            Simulation::Spatial(w) => w.state.machine.as_mut(),
        }
    }

    /// The wall surfaces as triangles for output (empty without walls): infinite planes are
    /// drawn as squares twice the size of the particles' bounding box, centred under the
    /// particles' centroid; each triangle carries its wall's handle and force [N]. Collective
    /// on several ranks (the view covers every rank's particles).
    pub fn wall_frame(&self) -> WallFrame {
        fn get<S: Space>(w: &World<S>) -> WallFrame {
            let walls = &w.state.walls;
            let mut f = WallFrame::default();
            if walls.is_empty() {
                return f;
            }
            let p = &w.state.particles;
            let p_rows = p.owned();
            let (mut lo, mut hi) = (
                nalgebra::Vector3::repeat(f64::INFINITY),
                nalgebra::Vector3::repeat(f64::NEG_INFINITY),
            );
            for (&x, &r) in p.position[..p_rows].iter().zip(&p.radius) {
                let x = S::to_3(x);
                lo = lo.inf(&(x.add_scalar(-r)));
                hi = hi.sup(&(x.add_scalar(r)));
            }
            // the view: what the particles and the pouring regions occupy, a quarter of its
            // size around it, and the domain on the axes the scene bounds
            for s in &w.flow.inserts {
                lo = lo.inf(&S::to_3(s.min));
                hi = hi.sup(&S::to_3(s.max));
            }
            if let Some(r) = &w.ranks {
                // the view of every rank's particles (collective)
                let all = r.comm.all_gather(&[-lo.x, -lo.y, -lo.z, hi.x, hi.y, hi.z]);
                for c in all.chunks_exact(6) {
                    lo = lo.inf(&nalgebra::Vector3::new(-c[0], -c[1], -c[2]));
                    hi = hi.sup(&nalgebra::Vector3::new(c[3], c[4], c[5]));
                }
            }
            if lo.x > hi.x || lo.x.is_nan() {
                (lo, hi) = (
                    nalgebra::Vector3::repeat(-0.5),
                    nalgebra::Vector3::repeat(0.5),
                );
            }
            let margin = (0.25 * (hi - lo).norm()).max(1e-9);
            let (mut lo, mut hi) = (lo.add_scalar(-margin), hi.add_scalar(margin));
            let d = &w.config.domain;
            let (dlo, dhi) = (S::to_3(d.lo), S::to_3(d.hi));
            for k in 0..S::DIM {
                if dhi[k] > dlo[k] {
                    (lo[k], hi[k]) = (dlo[k], dhi[k]);
                }
            }
            for (h, t) in walls.surface_triangles((lo, hi), 48) {
                f.triangles.push(t.map(|v| [v.x, v.y, v.z]));
                f.wall.push(h);
                let force = walls.walls[h as usize].force;
                f.force.push([force.x, force.y, force.z]);
            }
            f
        }
        dispatch!(self, w => get(w))
    }

    /// The flow ledger (inserted, deleted, through measurement planes).
    pub fn flow_state(&self) -> crate::features::FlowState {
        dispatch!(self, w => w.state.flow.clone())
    }

    /// Sets the feed rate of pouring source `k` (scene order) from now on to
    /// `rate + slope · (t − now)`, in the source's unit (particles/s or kg/s; slope per
    /// second), keeping what it owes so far: the ledger then books `∫ rate dt` exactly.
    pub fn set_feed_rate(
        &mut self,
        k: usize,
        rate: f64,
        slope: f64,
    ) -> Result<(), crate::features::FeedRateError> {
        dispatch!(self, w => w.set_feed_rate(k, rate, slope))
    }

    /// Name of each pouring source and the particles it could not place at its last event
    /// (its region was full).
    pub fn insert_shortfalls(&self) -> Vec<(String, u64)> {
        fn get<S: Space>(w: &World<S>) -> Vec<(String, u64)> {
            let short = &w.state.flow.shortfall;
            (w.flow.inserts.iter().enumerate())
                .map(|(k, s)| (s.name.clone(), short.get(k).copied().unwrap_or(0)))
                .collect()
        }
        dispatch!(self, w => get(w))
    }

    /// Name of each measurement plane and the mass that crossed it along its normal so far
    /// (net) [kg].
    pub fn plane_crossings(&self) -> Vec<(String, f64)> {
        fn get<S: Space>(w: &World<S>) -> Vec<(String, f64)> {
            let crossed = &w.state.flow.crossed;
            let mut out: Vec<(String, f64)> = (w.flow.planes.iter().enumerate())
                .map(|(k, s)| (s.name.clone(), crossed.get(k).map_or(0.0, |t| t.mass)))
                .collect();
            if let Some(r) = &w.ranks {
                let mine: Vec<f64> = out.iter().map(|(_, v)| *v).collect();
                let all = r.comm.all_gather(&mine);
                for (k, (_, v)) in out.iter_mut().enumerate() {
                    *v = all.chunks_exact(mine.len().max(1)).map(|c| c[k]).sum();
                }
            }
            out
        }
        dispatch!(self, w => get(w))
    }

    /// Named flow figures for outputs: particles in the model, and per source, deletion region
    /// and measurement plane its running count and mass [kg] (`<name>_count`, `<name>_mass_kg`;
    /// a plane's count is its net crossings along its normal).
    pub fn flow_columns(&self) -> Vec<(String, f64)> {
        fn get<S: Space>(w: &World<S>) -> Vec<(String, f64)> {
            let cfg = &w.flow;
            if cfg.is_empty() {
                return Vec::new();
            }
            let fs = &w.state.flow;
            let p = &w.state.particles;
            let mut out = vec![
                ("particles_in_model".to_string(), p.owned() as f64),
                (
                    "mass_in_model_kg".to_string(),
                    p.mass[..p.owned()].iter().sum(),
                ),
            ];
            let tally =
                |v: &[crate::features::Tally], k: usize| v.get(k).copied().unwrap_or_default();
            for (k, s) in cfg.inserts.iter().enumerate() {
                let t = tally(&fs.inserted, k);
                out.push((format!("{}_inserted_count", s.name), t.count as f64));
                out.push((format!("{}_inserted_mass_kg", s.name), t.mass));
            }
            for (k, s) in cfg.deletes.iter().enumerate() {
                let t = tally(&fs.deleted, k);
                out.push((format!("{}_deleted_count", s.name), t.count as f64));
                out.push((format!("{}_deleted_mass_kg", s.name), t.mass));
            }
            for (k, s) in cfg.planes.iter().enumerate() {
                let t = tally(&fs.crossed, k);
                out.push((format!("{}_crossed_count", s.name), t.count as f64));
                out.push((format!("{}_crossed_mass_kg", s.name), t.mass));
            }
            if let Some(r) = &w.ranks {
                // the ledgers of deletion and planes are kept per rank (each books its own
                // particles): sum them; every rank books every poured sphere (the sources'
                // columns, after the first two, are global already)
                let global = 2..2 + 2 * cfg.inserts.len();
                let mine: Vec<f64> = out.iter().map(|(_, v)| *v).collect();
                let all = r.comm.all_gather(&mine);
                for (k, (_, v)) in out.iter_mut().enumerate() {
                    if !global.contains(&k) {
                        *v = all.chunks_exact(mine.len()).map(|c| c[k]).sum();
                    }
                }
            }
            for s in &cfg.regions {
                let c = region_contents(w, &s.region, s.follows);
                out.push((format!("{}_count", s.name), c.count as f64));
                out.push((format!("{}_mass_kg", s.name), c.mass));
                out.push((format!("{}_packing_fraction", s.name), c.packing_fraction));
            }
            out
        }
        dispatch!(self, w => get(w))
    }

    /// What of the particles lies in `region` (by centre): count, mass [kg], solid volume
    /// [m³] (2-D: area [m²]) and packing fraction [-] (see [`crate::features::Region`]).
    pub fn region_contents(
        &self,
        region: &crate::features::Region,
    ) -> crate::features::RegionContents {
        dispatch!(self, w => region_contents(w, region, None))
    }

    /// Largest and mean x of the particle centres [m] (the runout front on a decline that
    /// descends along +x), or NaN without particles.
    pub fn front_x(&self) -> (f64, f64) {
        fn get<S: Space>(w: &World<S>) -> (f64, f64) {
            let p = &w.state.particles;
            let xs = p.position[..p.owned()].iter().map(|&x| S::get(&x, 0));
            let (mut mx, mut sum) = (f64::NEG_INFINITY, 0.0);
            for x in xs {
                mx = mx.max(x);
                sum += x;
            }
            let mut n = p.owned() as f64;
            if let Some(r) = &w.ranks {
                let all = r.comm.all_gather(&[mx, sum, n]);
                (mx, sum, n) = (f64::NEG_INFINITY, 0.0, 0.0);
                for c in all.chunks_exact(3) {
                    (mx, sum, n) = (mx.max(c[0]), sum + c[1], n + c[2]);
                }
            }
            if n == 0.0 {
                return (f64::NAN, f64::NAN);
            }
            (mx, sum / n)
        }
        dispatch!(self, w => get(w))
    }

    /// Name and force [N] of each wall (from the last force evaluation).
    pub fn wall_forces(&self) -> Vec<(String, [f64; 3])> {
        fn get<S: Space>(w: &World<S>) -> Vec<(String, [f64; 3])> {
            w.state
                .walls
                .walls
                .iter()
                .map(|x| (x.name.clone(), [x.force.x, x.force.y, x.force.z]))
                .collect()
        }
        dispatch!(self, w => get(w))
    }

    /// Splits the world over `comm`'s ranks (see [`World::decompose`]); every rank calls it
    /// on the same freshly built world.
    pub fn decompose(
        &mut self,
        comm: std::sync::Arc<dyn crate::pipeline::Comm>,
    ) -> Result<(), crate::pipeline::RanksError> {
        dispatch!(self, w => w.decompose(comm))
    }

    /// Triangle entries in each mesh wall's bucket index on this rank, in mesh order (a
    /// decomposed run keeps only the buckets about the rank's box for fixed meshes).
    pub fn mesh_index_entries(&self) -> Vec<usize> {
        dispatch!(self, w => w.state.walls.meshes.iter().map(|m| m.index_entries()).collect())
    }

    /// Particles owned by this rank (all of them on one rank).
    pub fn owned_count(&self) -> usize {
        dispatch!(self, w => w.state.particles.owned())
    }

    /// The decomposition's traffic counts on this rank (`None` on one rank).
    pub fn rank_traffic(&self) -> Option<crate::pipeline::ranks::Traffic> {
        dispatch!(self, w => w.ranks.as_ref().map(|r| r.traffic()))
    }

    /// Sum over the ranks of this rank's `x` (in rank order; `x` on one rank). Collective.
    pub fn summed_over_ranks(&self, x: f64) -> f64 {
        dispatch!(self, w => w.summed_over_ranks(x))
    }

    /// Critical step of the current configuration.
    pub fn critical_step(&self) -> CriticalStep {
        dispatch!(self, w => critical_step(w))
    }

    /// Sets the critical step the guard quotes in its reports [s].
    pub fn set_dt_critical(&mut self, dt: f64) {
        dispatch!(self, w => w.dt_critical = dt)
    }

    /// Threads of the parallel stages (at least 1). Results are bit-identical for a given
    /// count and equal to the serial run to round-off.
    pub fn set_threads(&mut self, threads: usize) {
        dispatch!(self, w => w.config.threads = threads.max(1))
    }

    /// Accumulated wall-clock seconds per pipeline stage.
    pub fn stage_seconds(&self) -> Vec<(Stage, f64)> {
        dispatch!(self, w => w.pipeline.stage_seconds.iter().collect())
    }

    /// Particle–particle contact evaluations so far.
    pub fn contact_evaluations(&self) -> u64 {
        dispatch!(self, w => w.pipeline.contact_evaluations)
    }

    /// Neighbour list builds so far.
    pub fn neighbor_builds(&self) -> u64 {
        dispatch!(self, w => w.state.neighbors.builds)
    }

    /// The particles in 3-D components, ordered by stable id.
    pub fn frame(&self) -> ParticleFrame {
        dispatch!(self, w => ParticleFrame::of(&w.state.particles))
    }

    /// A bit-exact digest of the state (see [`crate::io`]).
    pub fn state_digest(&self) -> u64 {
        dispatch!(self, w => crate::io::world_digest(w))
    }

    /// Writes the state as a checkpoint; `fingerprint` identifies the scene.
    pub fn save_checkpoint(
        &self,
        out: &mut impl Write,
        fingerprint: u64,
    ) -> Result<(), CheckpointError> {
        self.save_checkpoint_with(out, fingerprint, &[])
    }

    /// [`Simulation::save_checkpoint`] with a decomposed run's `pieces`.
    fn save_checkpoint_with(
        &self,
        out: &mut impl Write,
        fingerprint: u64,
        pieces: &[Vec<u8>],
    ) -> Result<(), CheckpointError> {
        // streamed through the checksummed envelope: no copy of the state and no buffer of
        // the whole checkpoint
        let mut framed = FramedWriter::new(&mut *out, MAGIC, FORMAT_VERSION)?;
        dispatch!(self, w => postcard::to_io(&CheckpointRef {
            dim: self.dim(),
            fingerprint,
            state: &w.state,
            pieces,
        }, &mut framed))
        .map_err(|e| CheckpointError::Format(e.to_string()))?;
        framed.finish()?;
        Ok(())
    }

    /// Writes a checkpoint file atomically ([`crate::io::write_atomic`]: a temporary file,
    /// `fsync`, rename), so that a crash at any moment leaves either the old file or the new
    /// one, never a torn one.
    pub fn save_checkpoint_file(
        &self,
        path: &Path,
        fingerprint: u64,
    ) -> Result<(), CheckpointError> {
        use crate::pipeline::ranks::PieceRole;
        // on several ranks (collective): rank 0 writes every rank's piece and tells the others
        // whether it could
        let role = dispatch!(self, w => w.checkpoint_pieces());
        let result = match &role {
            PieceRole::Single => {
                return crate::io::write_atomic(path, |w| self.save_checkpoint(w, fingerprint));
            }
            PieceRole::Root(pieces) => {
                crate::io::write_atomic(path, |w| self.save_checkpoint_with(w, fingerprint, pieces))
            }
            PieceRole::Other => Ok(()),
        };
        let ok = dispatch!(self, w => w.summed_over_ranks(if result.is_ok() { 0.0 } else { 1.0 }));
        match result {
            Err(e) => Err(e),
            Ok(()) if ok > 0.0 => Err(CheckpointError::Format(format!(
                "rank 0 could not write the checkpoint {}",
                path.display()
            ))),
            Ok(()) => Ok(()),
        }
    }

    /// Loads a checkpoint file written by [`Simulation::save_checkpoint_file`] for the same
    /// scene; the file is read through a size limit and refused when it is not a regular file.
    pub fn load_checkpoint_file(
        &mut self,
        path: &Path,
        fingerprint: u64,
    ) -> Result<(), CheckpointError> {
        let bytes = read_bounded(path, CHECKPOINT_LIMIT)?;
        self.load_checkpoint_bytes(&bytes, fingerprint)
    }

    /// Replaces the state with a checkpoint written by [`Simulation::save_checkpoint`] for the
    /// same scene; the run then continues bit for bit.
    pub fn load_checkpoint(
        &mut self,
        input: &mut impl Read,
        fingerprint: u64,
    ) -> Result<(), CheckpointError> {
        let mut bytes = Vec::new();
        input.read_to_end(&mut bytes)?;
        self.load_checkpoint_bytes(&bytes, fingerprint)
    }

    /// [`Simulation::load_checkpoint`] from the bytes of a checkpoint file.
    pub fn load_checkpoint_bytes(
        &mut self,
        bytes: &[u8],
        fingerprint: u64,
    ) -> Result<(), CheckpointError> {
        let payload = checkpoint_payload(bytes)?;
        let dim = self.dim();
        // the header (dimension, fingerprint) decodes without knowing the dimension
        let ((found_dim, found_fp), _) = postcard::take_from_bytes::<(usize, u64)>(payload)
            .map_err(|e| CheckpointError::Format(e.to_string()))?;
        if found_dim != dim || found_fp != fingerprint {
            return Err(CheckpointError::SceneMismatch {
                found_dim,
                dim,
                same_dim: found_dim == dim,
            });
        }
        fn load<S: Space>(w: &mut World<S>, b: &[u8]) -> Result<(), CheckpointError> {
            let c: Checkpoint<S> =
                postcard::from_bytes(b).map_err(|e| CheckpointError::Format(e.to_string()))?;
            c.state
                .validate(w.materials.len())
                .map_err(CheckpointError::Format)?;
            if c.state.neighbors.history.layout() != w.contact.history_layout() {
                return Err(CheckpointError::Format(
                    "the checkpoint's contact history does not match the scene's contact law"
                        .into(),
                ));
            }
            let (f, cfg) = (&c.state.flow, &w.flow);
            let (ni, nd, np) = (cfg.inserts.len(), cfg.deletes.len(), cfg.planes.len());
            let flow_ok = !f.started
                || (f.inserted.len() == ni
                    && f.events.len() == ni
                    && f.shortfall.len() == ni
                    && f.deleted.len() == nd
                    && f.crossed.len() == np
                    && f.removed.len() == np
                    && (np == 0 || c.state.particles.side.is_on()));
            if !flow_ok {
                return Err(CheckpointError::Format(
                    "the checkpoint's flow ledger does not match the scene's inserts, deletes and measurement planes".into(),
                ));
            }
            if c.state.walls.walls.len() != w.state.walls.walls.len() {
                return Err(CheckpointError::Format(
                    "the checkpoint has another number of walls than the scene".into(),
                ));
            }
            if !c.pieces.is_empty() {
                // written by a decomposed run
                return w
                    .resume_from_pieces(&c.pieces)
                    .map_err(CheckpointError::Format);
            }
            w.set_state(c.state);
            if let Some(r) = w.ranks.take() {
                // a one-rank checkpoint on several ranks: split it
                w.decompose(r.comm_inner())
                    .map_err(|e| CheckpointError::Format(e.to_string()))?;
            }
            Ok(())
        }
        dispatch!(self, w => load(w, payload))
    }
}

/// The state of a checkpoint of any scene, in its dimension (see [`read_checkpoint_state_file`]).
#[derive(Clone, Debug)]
pub enum CheckpointState {
    /// a 2-D state
    Planar(Box<WorldState<Planar>>),
    /// a 3-D state
    Spatial(Box<WorldState<Spatial>>),
}

/// Reads the state of a checkpoint written by [`Simulation::save_checkpoint`] for any scene:
/// the decoding of [`Simulation::load_checkpoint`] without its check that the checkpoint
/// belongs to the same scene (for `[[particles]] kind = "state"` and `demeter export`; the
/// caller checks the state against its own scene).
/// The file is read through the size limit (a device or a pipe is refused before it is read).
pub fn read_checkpoint_state_file(path: &Path) -> Result<CheckpointState, CheckpointError> {
    read_checkpoint_state_bytes(&read_bounded(path, CHECKPOINT_LIMIT)?)
}

/// [`read_checkpoint_state_file`] of the bytes of a checkpoint file (the envelope checked first).
pub fn read_checkpoint_state_bytes(bytes: &[u8]) -> Result<CheckpointState, CheckpointError> {
    let payload = checkpoint_payload(bytes)?;
    let ((dim, _), _) = postcard::take_from_bytes::<(usize, u64)>(payload)
        .map_err(|e| CheckpointError::Format(e.to_string()))?;
    let format = |e: postcard::Error| CheckpointError::Format(e.to_string());
    // a decomposed run's checkpoint: its pieces joined into one state
    fn whole<S: Space>(c: Checkpoint<S>) -> Result<WorldState<S>, CheckpointError> {
        if c.pieces.is_empty() {
            Ok(c.state)
        } else {
            crate::pipeline::ranks::joined_state(&c.pieces).map_err(CheckpointError::Format)
        }
    }
    match dim {
        2 => postcard::from_bytes::<Checkpoint<Planar>>(payload)
            .map_err(format)
            .and_then(whole)
            .map(|s| CheckpointState::Planar(Box::new(s))),
        3 => postcard::from_bytes::<Checkpoint<Spatial>>(payload)
            .map_err(format)
            .and_then(whole)
            .map(|s| CheckpointState::Spatial(Box::new(s))),
        d => Err(CheckpointError::Format(format!("dimension {d}"))),
    }
}

/// [`Simulation::region_contents`] of a world.
/// A region that follows a wall is given where it was at t = 0: each centre is taken back
/// to the wall's frame of t = 0 (the inverse of its pose since) before the test.
fn region_contents<S: Space>(
    w: &World<S>,
    region: &crate::features::Region,
    follows: Option<u16>,
) -> crate::features::RegionContents {
    let p = &w.state.particles;
    let pose = follows
        .and_then(|h| w.state.walls.walls.get(h as usize))
        .map(|wall| wall.pose);
    let at = |x: S::V| match &pose {
        Some(q) => q.to_body(S::to_3(x)),
        None => S::to_3(x),
    };
    let solid = |r: f64| {
        if S::DIM == 3 {
            4.0 / 3.0 * std::f64::consts::PI * r * r * r
        } else {
            std::f64::consts::PI * r * r
        }
    };
    let mut c = region.contents(
        S::DIM,
        (0..p.owned()).map(|i| (at(p.position[i]), p.mass[i], solid(p.radius[i]))),
    );
    if let Some(r) = &w.ranks {
        // every rank's share (the fraction is linear in the solid volume)
        let [count, mass, solid, fraction] = crate::pipeline::ranks::sums_over(
            &*r.comm,
            [c.count as f64, c.mass, c.solid, c.packing_fraction],
        );
        c = crate::features::RegionContents {
            count: count as usize,
            mass,
            solid,
            packing_fraction: fraction,
        };
    }
    c
}

fn to3(v: nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

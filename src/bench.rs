//! The reference benchmark: a settled Hertz bed (see `demeter bench`).
//!
//! The bed is the one the peer figures were measured on: monodisperse spheres R = 1 mm,
//! ρ = 2500 kg/m³, E = 1e7 Pa, ν = 0.3, e = 0.5, μ = 0.5 (particle and floor), Hertz–Mindlin with
//! history, no rolling friction and no damping beyond restitution, a 40 mm × 40 mm footprint
//! periodic in x and y on a flat floor, dt = 0.2 T_R = 1.7308e-5 s, skin 0.4 mm. 10⁴ spheres are
//! poured from a random loose packing and settled (once; the settled state is cached); larger N
//! tiles the settled footprint in x and y. Measured single-threaded.
//!
//! [`run_scene`] times any scene file with the same measurement (`demeter bench --scene FILE`).

use crate::math::Space;
use crate::pipeline::World;
use crate::pipeline::{Simulation, Stage};
use crate::scene::{Scene, SceneError};
use std::path::PathBuf;
use std::time::Instant;

/// Options of the reference benchmark.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// number of spheres (10⁴ is the settled footprint; larger N tiles it)
    pub n: usize,
    /// measured steps
    pub steps: u64,
    /// where the settled 10⁴ bed is cached between runs
    pub cache: Option<PathBuf>,
    /// threads of the parallel stages during the measured steps (the reference figure is 1)
    pub threads: usize,
    /// a checkpoint of a run of the timed scene to start from (`run_scene` only): a flowing
    /// scene is timed in its steady state rather than from its empty start
    pub resume: Option<PathBuf>,
    /// the ranks to split the measured world over (`mpirun`; `None`: one rank); every rank
    /// runs the benchmark, rank 0 reports
    pub comm: Option<std::sync::Arc<dyn crate::pipeline::Comm>>,
    /// time the 30° chute ([`CHUTE_ANGLE`], [`CHUTE_SPEED`]) instead of the bed at rest
    /// (`run` only)
    pub chute: bool,
}

/// Tilt of the chute's floor [°]: gravity is turned this far about y, towards +x (above the
/// bed's friction angle, atan 0.5 = 26.6°, so the bed does not come to rest).
pub const CHUTE_ANGLE: f64 = 30.0;

/// Speed down the chute that every sphere of the settled bed is given at its start [m/s]:
/// the whole bed moves about 9 µm a step, so the neighbour list is rebuilt every ~25 steps,
/// as in a chute flow, and the base layer shears against the floor.
pub const CHUTE_SPEED: f64 = 0.5;

/// Figures of one benchmark run.
#[derive(Clone, Debug)]
pub struct BenchReport {
    /// what was measured (`reference bed` or the scene file)
    pub label: String,
    /// particles at the end of the measured steps
    pub n: usize,
    /// measured steps
    pub steps: u64,
    /// wall-clock seconds of the measured steps (all rounds)
    pub seconds: f64,
    /// particle-steps per second (median of five rounds; each step counts the particles present
    /// at its start) [1/s]
    pub particle_steps_per_s: f64,
    /// slowest and fastest round [particle-steps/s]
    pub spread: (f64, f64),
    /// particle–particle contact evaluations per second (in the median round) [1/s]
    pub contacts_per_s: f64,
    /// mean contacts per particle (2 × pair contacts + wall contacts) / N
    pub coordination: f64,
    /// bed height (highest sphere top) of the reference bed [m]; `None` for a scene
    pub bed_height: Option<f64>,
    /// neighbour-list rebuilds during the measured steps
    pub rebuilds: u64,
    /// peak resident memory of the process [bytes]
    pub peak_rss: u64,
    /// peak resident memory while stepping [bytes]: the high-water mark reset after the
    /// scene or bed was built (Linux `/proc/self/clear_refs`), so the setup's transient
    /// columns (tiling, settling) do not count; `None` where it cannot be reset
    pub stepping_rss: Option<u64>,
    /// bytes per particle held by the world state (columns and neighbour list)
    pub bytes_per_particle: f64,
    /// bytes per particle held by the guard's last good state (its encoding)
    pub snapshot_bytes_per_particle: f64,
    /// true when the guard keeps its last good state in a temporary file, not in memory
    pub snapshot_in_file: bool,
    /// seconds spent settling the bed (0 when loaded from the cache, or for a scene)
    pub settle_seconds: f64,
    /// threads of the parallel stages
    pub threads: usize,
    /// MPI ranks the world was split over (1 without a decomposition)
    pub ranks: usize,
    /// what rank 0 sent and reduced per measured step (`None` on one rank): ghost refreshes
    /// (neighbour exchanges), their messages and bytes, all-to-all exchanges (rebuilds) and
    /// their bytes, all-gather reductions and the floats it contributed to them
    pub traffic: Option<[f64; 7]>,
    /// each stage's share of the measured wall-clock time, in execution order (stages that
    /// took no time are left out)
    pub stages: Vec<(&'static str, f64)>,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.bed_height {
            Some(h) => writeln!(
                f,
                "{}: N = {}, bed height {:.1} mm, coordination {:.2}",
                self.label,
                self.n,
                h * 1e3,
                self.coordination
            )?,
            None => writeln!(
                f,
                "{}: N = {} at the end, coordination {:.2}",
                self.label, self.n, self.coordination
            )?,
        }
        writeln!(
            f,
            "{} steps in {:.3} s, {} neighbour rebuilds, {} thread(s), {} rank(s)",
            self.steps, self.seconds, self.rebuilds, self.threads, self.ranks
        )?;
        if let Some([nx, nmsgs, nbytes, ex, bytes, gathers, floats]) = self.traffic {
            writeln!(
                f,
                "traffic of rank 0 per step: {nx:.2} ghost refreshes ({nmsgs:.2} messages, {:.1} kB), {ex:.3} all-to-all ({:.1} kB, rebuilds), {gathers:.2} all-gathers ({floats:.1} floats)",
                nbytes / 1e3,
                bytes / 1e3
            )?;
        }
        writeln!(
            f,
            "particle-steps/s:        {:.3e} (median of 5 rounds; rounds {:.3e} … {:.3e})",
            self.particle_steps_per_s, self.spread.0, self.spread.1
        )?;
        writeln!(f, "contact evaluations/s:   {:.3e}", self.contacts_per_s)?;
        writeln!(
            f,
            "stages: {}",
            self.stages
                .iter()
                .map(|(name, share)| format!("{name} {:.1} %", share * 100.0))
                .collect::<Vec<_>>()
                .join(", ")
        )?;
        write!(
            f,
            "memory: state {:.0} B/particle, guard snapshot {:.0} B/particle{}, peak RSS {:.1} MiB = {:.0} B/particle (the whole process)",
            self.bytes_per_particle,
            self.snapshot_bytes_per_particle,
            if self.snapshot_in_file {
                " (in a temporary file)"
            } else {
                ""
            },
            self.peak_rss as f64 / 1048576.0,
            self.peak_rss as f64 / self.n.max(1) as f64
        )?;
        if let Some(b) = self.stepping_rss {
            write!(
                f,
                "; while stepping {:.1} MiB = {:.0} B/particle",
                b as f64 / 1048576.0,
                b as f64 / self.n.max(1) as f64
            )?;
        }
        Ok(())
    }
}

/// Error of the benchmark.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// bad options
    #[error("bench: {0}")]
    Invalid(String),
    /// the bed scene did not build
    #[error("bench: {0}")]
    Scene(#[from] SceneError),
    /// the bed went unstable
    #[error("bench: {0}")]
    Unstable(String),
    /// cache I/O
    #[error("bench cache: {0}")]
    Io(#[from] std::io::Error),
}

/// Side of the periodic footprint [m].
pub const FOOTPRINT: f64 = 0.04;

/// The reference bed before settling, as a scene file (`scenes/reference_bed.toml`).
pub const BED_SCENE: &str = include_str!("../scenes/reference_bed.toml");

/// Resets the process's peak resident memory to its current value (Linux ≥ 4.0: `5` written
/// to `/proc/self/clear_refs`); false where that is not possible.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// Bytes held by the world state per particle (column and list capacities).
pub fn state_bytes_per_particle<S: Space>(w: &World<S>) -> f64 {
    let p = &w.state.particles;
    let v = std::mem::size_of::<S::V>();
    let a = std::mem::size_of::<S::A>();
    let cols = p.id.capacity() * 8
        + (p.position.capacity() + p.velocity.capacity() + p.force.capacity()) * v
        + (p.angular_velocity.capacity() + p.torque.capacity()) * a
        + (p.radius.capacity()
            + p.mass.capacity()
            + p.inv_mass.capacity()
            + p.inv_inertia.capacity())
            * 8
        + p.material.capacity() * 2;
    let l = &w.state.neighbors;
    let list = l.offsets.capacity() * 4
        + l.partner.capacity() * 4
        + l.history.allocated_bytes()
        + l.wall_pairs.capacity() * 8
        + l.wall_history.allocated_bytes();
    (cols + list) as f64 / p.len().max(1) as f64
}

/// Pours and settles the 10⁴ bed (or loads it from the cache).
fn settled_bed(opts: &BenchOptions) -> Result<(Simulation, f64), BenchError> {
    let scene = Scene::from_str(BED_SCENE, "bench-bed.toml")?;
    let mut sim = scene.build()?;
    if let Some(path) = &opts.cache {
        match std::fs::metadata(path) {
            Ok(m) if !m.is_file() => {
                return Err(BenchError::Invalid(format!(
                    "--cache {}: not a regular file (a device, pipe or folder cannot hold the cached bed)",
                    path.display()
                )));
            }
            // a cache of another version or a damaged one is rebuilt
            Ok(_) if sim.load_checkpoint_file(path, scene.fingerprint).is_ok() => {
                return Ok((sim, 0.0));
            }
            _ => {}
        }
    }
    let t0 = Instant::now();
    // settle: at least 0.25 s, then until the mean speed falls below 1 mm/s (max 1.5 s)
    let steps_per_check = 500;
    loop {
        sim.run_steps(steps_per_check)
            .map_err(|e| BenchError::Unstable(e.to_string()))?;
        let n = sim.particle_count() as f64;
        let m = 4.0 / 3.0 * std::f64::consts::PI * 1e-9 * 2500.0;
        let v_mean = (2.0 * sim.kinetic_energy() / (n * m)).sqrt();
        if (sim.time() > 0.25 && v_mean < 1e-3) || sim.time() > 1.5 {
            break;
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let root = opts.comm.as_ref().is_none_or(|c| c.rank() == 0);
    if let Some(path) = opts.cache.as_ref().filter(|_| root) {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        sim.save_checkpoint_file(path, scene.fingerprint)
            .map_err(|e| BenchError::Io(std::io::Error::other(e.to_string())))?;
    }
    Ok((sim, secs))
}

/// Tiles the settled footprint `tx` × `ty` times in x and y.
fn tile(sim: &mut Simulation, tx: usize, ty: usize) {
    if let Simulation::Spatial(w) = sim {
        let src = w.state.particles.clone();
        let mut out = std::mem::take(&mut w.state.particles);
        out.reserve_exact(src.len() * (tx * ty - 1));
        for ix in 0..tx {
            for iy in 0..ty {
                if ix == 0 && iy == 0 {
                    continue;
                }
                let shift =
                    nalgebra::Vector3::new(ix as f64 * FOOTPRINT, iy as f64 * FOOTPRINT, 0.0);
                for i in 0..src.len() {
                    out.push(crate::data::ParticleDesc {
                        position: src.position[i] + shift,
                        velocity: src.velocity[i],
                        angular_velocity: src.angular_velocity[i],
                        radius: src.radius[i],
                        mass: src.mass[i],
                        inertia: 1.0 / src.inv_inertia[i],
                        material: crate::data::MaterialId(src.material[i]),
                    });
                }
            }
        }
        w.state.particles = out;
        w.config.domain.hi.x = tx as f64 * FOOTPRINT;
        w.config.domain.hi.y = ty as f64 * FOOTPRINT;
        w.state.neighbors = crate::collision::NeighborList::new(w.state.neighbors.skin);
        w.state.initialised = false;
    }
}

/// Turns the settled bed into the chute: gravity turned [`CHUTE_ANGLE`] about y (its
/// magnitude kept) and every sphere set sliding at [`CHUTE_SPEED`] along +x, as the peers'
/// inputs do (`benches/liggghts/bench5.in`, `benches/lammps/bench5.in` with `-var chute 1`).
fn tilt_into_chute(sim: &mut Simulation) {
    if let Simulation::Spatial(w) = sim {
        let g = w.config.gravity.norm();
        let a = CHUTE_ANGLE.to_radians();
        w.config.gravity = nalgebra::Vector3::new(g * a.sin(), 0.0, -g * a.cos());
        for v in &mut w.state.particles.velocity {
            v.x = CHUTE_SPEED;
        }
        // forces, the integrator's start and the energy ledger again, under the new gravity
        w.state.initialised = false;
    }
}

/// Peak memory of the reference bed per sphere while it is tiled, an upper bound [B]: the
/// source and the tiled columns side by side plus the list and its history (measured peak at
/// 10⁶: ≈ 700 B).
const BYTES_PER_PARTICLE_BOUND: f64 = 1500.0;

/// Memory this process may still take [B]: `MemAvailable` of /proc/meminfo (Linux).
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Checks the options every benchmark shares (the thread count; steps below 10¹²).
fn check_options(opts: &BenchOptions) -> Result<(), BenchError> {
    crate::math::check_threads(opts.threads)
        .map_err(|r| BenchError::Invalid(format!("--threads {r}")))?;
    if opts.steps as f64 > crate::scene::MAX_STEPS {
        return Err(BenchError::Invalid(format!(
            "--steps {} is more than {:e}",
            opts.steps,
            crate::scene::MAX_STEPS
        )));
    }
    Ok(())
}

/// Runs the benchmark.
pub fn run(opts: &BenchOptions) -> Result<BenchReport, BenchError> {
    const BASE: usize = 10_000;
    if opts.n < BASE || opts.n % BASE != 0 {
        return Err(BenchError::Invalid(format!(
            "--n must be a multiple of {BASE} (the settled footprint is tiled), got {}",
            opts.n
        )));
    }
    if opts.steps == 0 {
        return Err(BenchError::Invalid("--steps must be > 0".into()));
    }
    check_options(opts)?;
    // refuse before allocating rather than abort on a failed allocation
    let need = opts.n as f64 * BYTES_PER_PARTICLE_BOUND;
    if let Some(avail) = available_memory() {
        if need > avail as f64 {
            return Err(BenchError::Invalid(format!(
                "--n {} needs about {:.1} GiB ({BYTES_PER_PARTICLE_BOUND} B per sphere while the bed is tiled), more than the {:.1} GiB of memory available",
                opts.n,
                need / (1u64 << 30) as f64,
                avail as f64 / (1u64 << 30) as f64
            )));
        }
    }
    let (mut sim, settle_seconds) = settled_bed(opts)?;
    let tiles = opts.n / BASE;
    if tiles > 1 {
        // the most square tiling
        let mut tx = (tiles as f64).sqrt() as usize;
        while tiles % tx != 0 {
            tx -= 1;
        }
        tile(&mut sim, tx, tiles / tx);
    }
    let label = if opts.chute {
        tilt_into_chute(&mut sim);
        format!("{CHUTE_ANGLE}° chute at {CHUTE_SPEED} m/s")
    } else {
        "reference bed".into()
    };
    decompose(&mut sim, opts)?;
    let mut report = measure(&mut sim, opts, label)?;
    // read in place: a frame would copy the columns after the peak was taken
    let top = match &sim {
        Simulation::Spatial(w) => {
            let p = &w.state.particles;
            let owned = p.owned();
            p.position[..owned]
                .iter()
                .zip(&p.radius[..owned])
                .map(|(x, r)| x.z + r)
                .fold(0.0, f64::max)
        }
        Simulation::Planar(_) => 0.0,
    };
    report.bed_height = Some(match &opts.comm {
        Some(c) => crate::pipeline::ranks::max_over(&**c, top),
        None => top,
    });
    report.settle_seconds = settle_seconds;
    Ok(report)
}

/// Times `opts.steps` steps of the scene in `path` (its own time step, from its initial state
/// or from the checkpoint `opts.resume` of a run of it) on `opts.threads` threads, as [`run`]
/// times the reference bed (`opts.n` and `opts.cache` are not used).
pub fn run_scene(path: &std::path::Path, opts: &BenchOptions) -> Result<BenchReport, BenchError> {
    if opts.steps == 0 {
        return Err(BenchError::Invalid("--steps must be > 0".into()));
    }
    check_options(opts)?;
    let scene = Scene::load(path)?;
    let mut sim = scene.build()?;
    let mut label = path.display().to_string();
    if let Some(ck) = &opts.resume {
        sim.load_checkpoint_file(ck, scene.fingerprint)
            .map_err(|e| BenchError::Invalid(format!("{}: {e}", ck.display())))?;
        label = format!("{label} from step {} ({})", sim.steps(), ck.display());
    }
    decompose(&mut sim, opts)?;
    measure(&mut sim, opts, label)
}

/// Splits `sim` over `opts.comm`'s ranks (nothing without one).
fn decompose(sim: &mut Simulation, opts: &BenchOptions) -> Result<(), BenchError> {
    match &opts.comm {
        Some(c) => sim
            .decompose(c.clone())
            .map_err(|e| BenchError::Invalid(e.to_string())),
        None => Ok(()),
    }
}

/// One timed round of [`measure`].
struct Round {
    /// wall-clock seconds
    seconds: f64,
    /// particle-steps (the particles present at each step's start, summed)
    particle_steps: u64,
    /// particle–particle contact evaluations
    evaluations: u64,
}

impl Round {
    fn rate(&self) -> f64 {
        self.particle_steps as f64 / self.seconds.max(f64::MIN_POSITIVE)
    }
}

/// Warms `sim` up (200 steps: histories of tiled copies rebuild, caches fill), then times
/// `steps` steps in five rounds on `threads` threads; the figure is the median round (these
/// machines are shared VMs, and single rounds scatter by ±10 %).
fn measure(
    sim: &mut Simulation,
    opts: &BenchOptions,
    label: String,
) -> Result<BenchReport, BenchError> {
    let (steps, threads) = (opts.steps, opts.threads.max(1));
    // on several ranks the rounds start together and end when the slowest rank is done
    let barrier = || {
        if let Some(c) = &opts.comm {
            c.all_gather(&[0.0]);
        }
    };
    let ranked = opts.comm.is_some();
    sim.set_threads(threads);
    let unstable = |e: crate::pipeline::StepError| BenchError::Unstable(e.to_string());
    // the peak from here on: the warm-up (its first list build) and the measured steps
    let total_peak = peak_rss();
    let reset = reset_peak_rss();
    sim.run_steps(200).map_err(unstable)?;
    let builds0 = sim.neighbor_builds();
    let stages0 = sim.stage_seconds();
    let rounds = 5u64;
    let per = steps.div_ceil(rounds);
    let traffic0 = sim.rank_traffic();
    let mut samples = Vec::new();
    for _ in 0..rounds {
        let e0 = sim.contact_evaluations();
        let mut particle_steps = 0u64;
        barrier();
        let t0 = Instant::now();
        if ranked {
            // this rank's particles at each step's start, summed over the ranks once a round
            // (a pour or a discharge counts what is present at each step, as on one rank)
            let mut owned = 0u64;
            for _ in 0..per {
                owned += sim.owned_count() as u64;
                sim.step().map_err(unstable)?;
            }
            particle_steps = sim.summed_over_ranks(owned as f64) as u64;
        } else {
            for _ in 0..per {
                particle_steps += sim.particle_count() as u64;
                sim.step().map_err(unstable)?;
            }
        }
        barrier();
        let seconds = t0.elapsed().as_secs_f64();
        let evaluations = sim.contact_evaluations() - e0;
        let evaluations = match &opts.comm {
            Some(c) => crate::pipeline::ranks::sum_over(&**c, evaluations as f64) as u64,
            None => evaluations,
        };
        samples.push(Round {
            seconds,
            particle_steps,
            evaluations,
        });
    }
    samples.sort_by(|a, b| a.rate().total_cmp(&b.rate()));
    let median = &samples[samples.len() / 2];
    let spent: Vec<(Stage, f64)> = sim
        .stage_seconds()
        .into_iter()
        .zip(&stages0)
        .map(|((stage, t), (_, t0))| (stage, t - t0))
        .collect();
    let total: f64 = spent.iter().map(|(_, t)| t).sum();
    let n = sim.particle_count();
    // contacts of every rank (collective)
    let (pc, wc) = sim.contact_count();
    let held =
        |s: &crate::pipeline::LastGood| (s.allocated_bytes() + s.file_bytes(), s.file_bytes() > 0);
    let (bytes, (snapshot, in_file)) = match &*sim {
        Simulation::Spatial(w) => (state_bytes_per_particle(w), held(&w.snapshot)),
        Simulation::Planar(w) => (state_bytes_per_particle(w), held(&w.snapshot)),
    };
    Ok(BenchReport {
        label,
        n,
        steps: per * rounds,
        seconds: samples.iter().map(|r| r.seconds).sum(),
        particle_steps_per_s: median.rate(),
        spread: (samples[0].rate(), samples[samples.len() - 1].rate()),
        contacts_per_s: median.evaluations as f64 / median.seconds.max(f64::MIN_POSITIVE),
        coordination: (2.0 * pc as f64 + wc as f64) / n.max(1) as f64,
        bed_height: None,
        rebuilds: sim.neighbor_builds() - builds0,
        peak_rss: peak_rss().max(total_peak),
        stepping_rss: reset.then(peak_rss),
        bytes_per_particle: bytes,
        snapshot_bytes_per_particle: snapshot as f64 / sim.owned_count().max(1) as f64,
        snapshot_in_file: in_file,
        settle_seconds: 0.0,
        threads,
        ranks: opts.comm.as_ref().map_or(1, |c| c.size()),
        traffic: traffic0.zip(sim.rank_traffic()).map(|(a, b)| {
            let steps = (per * rounds).max(1) as f64;
            [
                (b.neighbour_exchanges - a.neighbour_exchanges) as f64 / steps,
                (b.neighbour_messages - a.neighbour_messages) as f64 / steps,
                (b.neighbour_bytes - a.neighbour_bytes) as f64 / steps,
                (b.exchanges - a.exchanges) as f64 / steps,
                (b.exchanged_bytes - a.exchanged_bytes) as f64 / steps,
                (b.gathers - a.gathers) as f64 / steps,
                (b.gathered_floats - a.gathered_floats) as f64 / steps,
            ]
        }),
        stages: spent
            .into_iter()
            .filter(|(_, t)| *t > 0.0)
            .map(|(stage, t)| (stage.name(), t / total.max(f64::MIN_POSITIVE)))
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chute_turns_gravity_30_degrees_and_sets_the_bed_sliding_at_half_a_metre_a_second() {
        // 300 spheres of the bed's specification, still in the air: a free fall down the
        // tilted gravity shows its direction, and the ledger restarted under it keeps the guard
        // quiet
        let text = BED_SCENE.replacen("count = 10000", "count = 300", 1);
        let scene = Scene::from_str(&text, "chute-test.toml").expect("scene");
        let mut sim = scene.build().expect("build");
        sim.run_steps(10).expect("steps before the tilt");
        let before = sim.frame();
        let vz0 = before.velocity.iter().map(|v| v[2]).sum::<f64>() / before.velocity.len() as f64;
        tilt_into_chute(&mut sim);
        let Simulation::Spatial(w) = &sim else {
            panic!("the bed is 3-D")
        };
        let g = w.config.gravity;
        assert!((g.norm() - 9.81).abs() < 1e-12, "|g| = {}", g.norm());
        assert!((g.x.atan2(-g.z).to_degrees() - CHUTE_ANGLE).abs() < 1e-12);
        assert!(
            w.state
                .particles
                .velocity
                .iter()
                .all(|v| v.x == CHUTE_SPEED)
        );
        let builds = sim.neighbor_builds();
        let steps = 300;
        sim.run_steps(steps)
            .expect("the chute runs without a guard trip");
        let t = steps as f64 * sim.dt();
        let frame = sim.frame();
        let n = frame.velocity.len() as f64;
        let mean = frame.velocity.iter().fold([0.0; 3], |a, v| {
            [a[0] + v[0] / n, a[1] + v[1] / n, a[2] + v[2] / n]
        });
        // no sphere touches another or the floor yet: the mean velocity is the free fall's to
        // round-off (1e-9 m/s of 0.5 m/s)
        assert!((mean[0] - (CHUTE_SPEED + g.x * t)).abs() < 1e-9, "{mean:?}");
        assert!((mean[2] - (vz0 + g.z * t)).abs() < 1e-9, "{mean:?}");
        // 9 µm a step: the list is rebuilt as the bed slides (skin 0.4 mm: ~every 25 steps)
        let rebuilt = sim.neighbor_builds() - builds;
        assert!(
            (8..=30).contains(&rebuilt),
            "{rebuilt} rebuilds in {steps} steps"
        );
    }
}

//! `demeter`: run, check and benchmark DEM scenes from the command line.
//!
//! * `demeter run [SCENE] [--out DIR] [--resume CKPT] [--quiet]` runs a scene (the embedded
//!   default scene without SCENE), writing VTK frames, `energy.csv`, checkpoints and
//!   `final.ckpt` into the output folder.
//!   `--from CKPT` starts the scene from the particles and contact history of any run's
//!   checkpoint; a `[stop]` condition may end the run before its duration.
//! * `demeter export CKPT [--csv FILE] [--vtk FILE]` writes the particles of a checkpoint.
//! * `demeter check SCENE` validates a scene and prints its model summary and time step.
//! * `demeter bench [--n N] [--steps S] [--cache PATH] [--threads T]` runs the reference
//!   benchmark; `demeter bench --scene FILE` times a scene with the same measurement.
//!
//! Exit status: 0 on success, 2 on any error (one line on stderr, prefixed `error: `), 3 when the
//! stability guard stopped a run (the last good state is saved as `unstable-last-good.ckpt`).

use clap::{Parser, Subcommand};
use demeter::bench::{BenchError, BenchOptions};
use demeter::io::{EnergyCsv, OutputError, VtkSeries};
use demeter::pipeline::{CheckpointError, Simulation};
use demeter::pipeline::{InstabilityReport, StepError};
use demeter::scene::{BuildInfo, DEFAULT_SCENE, DtSpec, Scene, SceneError};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Discrete element method simulator of granular material.
#[derive(Parser, Debug)]
#[command(name = "demeter", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run a scene, writing VTK frames, energy.csv and checkpoints.
    Run {
        /// Scene file (TOML); the embedded default scene when absent.
        scene: Option<PathBuf>,
        /// Output folder [default: [output] directory of the scene, or out/<scene name>].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Continue from a checkpoint written by a run of the same scene; `latest`: from the
        /// newest checkpoint in the output folder that loads (from the start when there is
        /// none), as after a crash.
        #[arg(long, value_name = "CKPT|latest")]
        resume: Option<PathBuf>,
        /// Start from the particles, clumps and contact history of a checkpoint of any run
        /// (walls, bodies, inserts and outputs from SCENE; materials matched by name).
        #[arg(long, value_name = "CKPT", conflicts_with = "resume")]
        from: Option<PathBuf>,
        /// No progress bar and no report on stdout (warnings and errors still go to stderr).
        #[arg(long, short)]
        quiet: bool,
    },
    /// Write the particles of a checkpoint as CSV (id, position, velocity, spin, radius, mass,
    /// material) and/or as a VTK PolyData file.
    Export {
        /// Checkpoint file (of any run).
        ckpt: PathBuf,
        /// CSV file to write.
        #[arg(long, value_name = "FILE", required_unless_present = "vtk")]
        csv: Option<PathBuf>,
        /// VTK PolyData file (.vtp) to write.
        #[arg(long, value_name = "FILE")]
        vtk: Option<PathBuf>,
    },
    /// Validate a scene; print the model summary, the critical step and the time step.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
    },
    /// Run the reference benchmark (a settled Hertz bed), or time a scene (`--scene FILE`).
    Bench {
        /// Time this scene (from its initial state, at its own time step) instead of the
        /// reference bed.
        #[arg(long, value_name = "FILE", conflicts_with_all = ["n"])]
        scene: Option<PathBuf>,
        /// With --scene: start from this checkpoint of a run of the scene (a flowing scene in
        /// its steady state).
        #[arg(long, value_name = "CKPT", requires = "scene")]
        resume: Option<PathBuf>,
        /// Number of spheres of the reference bed.
        #[arg(long, default_value_t = 10_000)]
        n: usize,
        /// Measured steps.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Where the settled bed is cached between runs.
        #[arg(
            long,
            value_name = "PATH",
            default_value = "target/demeter-bench-bed.ckpt"
        )]
        cache: PathBuf,
        /// Threads of the parallel stages (the reference figure is single-threaded).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Time the 30° chute instead of the bed at rest: the settled bed on a floor tilted
        /// 30° (gravity turned about y), set sliding down it at 0.5 m/s.
        #[arg(long, conflicts_with_all = ["scene"])]
        chute: bool,
    },
    /// Export a scene as an FMI co-simulation FMU: `demeter fmu build SCENE -o NAME.fmu
    /// [--fmi 2|3] [--cross-check DIR]` (runs the `demeter-fmu` packager installed beside this
    /// program, or the one of the source it was built from).
    Fmu {
        /// Arguments of `demeter-fmu` (`build SCENE -o NAME.fmu [--fmi 2|3] [--cross-check DIR]`).
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Speed against accuracy, and where the integrators fail.
    Study {
        #[command(subcommand)]
        what: StudyCommand,
    },
}

#[derive(Subcommand, Debug)]
enum StudyCommand {
    /// Sweep dt fraction × integrator × contact law × softening on a reference case
    /// (hertz-impact, restitution, oblique-impact, two-discs) or a scene file; chart error
    /// against cost with the Pareto front.
    Accuracy {
        /// Reference case name or scene file.
        target: String,
        /// Output folder [default: out/study/<target>].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Smaller sweep and charts (as CI runs it).
        #[arg(long)]
        quick: bool,
        /// Simulated time of each scene run [s] (scene targets; default: the scene's duration).
        #[arg(long)]
        duration: Option<f64>,
        /// Observables the error is taken over (scene targets), by name prefix, comma
        /// separated: "kinetic", "front", "<wall name> force" [default: all].
        #[arg(long, value_delimiter = ',')]
        observables: Vec<String>,
    },
    /// Largest stable step of each integrator (two-disc example, dense bed); energy-growth charts.
    Stability {
        /// Output folder [default: out/study/stability].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Fewer points on the charts.
        #[arg(long)]
        quick: bool,
    },
    /// Measured convergence order of each integrator (smooth oscillator and Hertz impact).
    Order,
    /// Recommend the cheapest variant of a scene whose error stays under a tolerance, with the
    /// evidence: the reference, the scene as written and every variant tried (cost, speed-up,
    /// error per observable), as a report, a CSV and an error–cost chart in the output folder.
    Advise {
        /// Scene file.
        scene: PathBuf,
        /// Tolerance on the largest relative error of the observables [-].
        #[arg(long)]
        tol: f64,
        /// Simulated time of each run [s] (default: the scene's duration).
        #[arg(long)]
        duration: Option<f64>,
        /// Observables the error is taken over, by name prefix, comma separated [default: all
        /// but the kinetic energy].
        #[arg(long, value_delimiter = ',')]
        observables: Vec<String>,
        /// Output folder for report.txt, advice.csv, observables.csv, advice.png/.svg
        /// [default: out/study/advise/<scene name>].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Write the scene with the advice applied (comments say what changed and why).
        #[arg(long, value_name = "ADVISED.toml")]
        write: Option<PathBuf>,
        /// Runs made at once (each keeps the scene's own simulation.threads).
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Time steps tried, as fractions of the critical step, comma separated.
        #[arg(long, value_delimiter = ',', default_value = "0.1,0.2,0.4,0.7,1.0")]
        fractions: Vec<f64>,
        /// Stiffness softening among the variants: auto (not with [bruising] or [[bodies]]),
        /// yes, no.
        #[arg(long, default_value = "auto", value_parser = ["auto", "yes", "no"])]
        soften: String,
        /// Coarse graining among the variants: auto (a scene of at least 1000 particles that
        /// can be coarse-grained), yes (any that can), no.
        #[arg(long, default_value = "auto", value_parser = ["auto", "yes", "no"])]
        coarsen: String,
        /// Coarse-graining factors tried (on top of the scene's own), comma separated.
        #[arg(long, value_delimiter = ',', default_value = "2,3")]
        coarse_factors: Vec<f64>,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
}

/// Why a command failed (exit status 2).
#[derive(Debug, thiserror::Error)]
enum CliError {
    #[error("{0}")]
    Scene(#[from] SceneError),
    #[error("{0}")]
    Output(#[from] OutputError),
    #[error("{0}")]
    Bench(#[from] BenchError),
    #[error("{0}")]
    Study(#[from] demeter::study::StudyError),
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Export(#[from] demeter::io::ExportError),
    #[error("{}: {source}", path.display())]
    Checkpoint {
        path: PathBuf,
        source: CheckpointError,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// How a command ended when it did not succeed.
enum Failure {
    /// an error: exit status 2
    Error(CliError),
    /// the guard stopped the run (already reported): exit status 3
    Unstable,
}

impl<E: Into<CliError>> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure::Error(e.into())
    }
}

/// Whether MPI was initialised (a start by `mpirun`, feature `mpi`).
#[cfg(feature = "mpi")]
static MPI_ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();

/// Starts MPI when `mpirun` (Open MPI) or a PMI launcher (MPICH, Slurm) started this process;
/// a plain start runs without it, so a one-rank run never needs an MPI runtime.
#[cfg(feature = "mpi")]
fn start_mpi() -> Option<mpi::environment::Universe> {
    let launched = launched_as().is_some() || std::env::var_os("PMIX_RANK").is_some();
    let universe = if launched { mpi::initialize() } else { None };
    let _ = MPI_ON.set(universe.is_some());
    universe
}

/// This process's rank and the rank count (`(0, 1)` without MPI).
fn rank_and_size() -> (usize, usize) {
    #[cfg(feature = "mpi")]
    if MPI_ON.get().copied().unwrap_or(false) {
        use demeter::pipeline::Comm;
        let c = demeter::pipeline::mpi_comm::MpiComm::world();
        return (c.rank(), c.size());
    }
    (0, 1)
}

/// The MPI ranks when there are several (feature `mpi`, started by `mpirun`).
fn ranks_comm() -> Option<std::sync::Arc<dyn demeter::pipeline::Comm>> {
    #[cfg(feature = "mpi")]
    if rank_and_size().1 > 1 {
        return Some(std::sync::Arc::new(
            demeter::pipeline::mpi_comm::MpiComm::world(),
        ));
    }
    None
}

/// Splits the world over the MPI ranks when there are several (feature `mpi`).
fn decompose(sim: &mut Simulation) -> Result<(), CliError> {
    match ranks_comm() {
        Some(comm) => sim
            .decompose(comm)
            .map_err(|e| CliError::Usage(e.to_string())),
        None => Ok(()),
    }
}

/// The process count a launcher (`mpirun`, a PMI launcher) started this program with, and
/// this process's rank in it (from its environment; `None` outside a launcher).
fn launched_as() -> Option<(usize, usize)> {
    let var = |names: &[&str]| {
        names
            .iter()
            .find_map(|n| std::env::var(n).ok()?.parse::<usize>().ok())
    };
    let size = var(&["OMPI_COMM_WORLD_SIZE", "PMI_SIZE"])?;
    Some((
        size,
        var(&["OMPI_COMM_WORLD_RANK", "PMI_RANK"]).unwrap_or(0),
    ))
}

/// Buffers from this size on get their own mapping from glibc's allocator [B].
///
/// By default glibc raises its mapping threshold to the size of each mapped buffer freed (up to
/// 32 MiB), so after the first neighbour rebuild the rebuild's buffers of a few MiB to 32 MiB
/// come from the heap, where each rebuild leaves holes the next one's differently sized buffers
/// do not fit: the 10⁶-sphere chute (`demeter bench --n 1000000 --chute`, a rebuild every ~20
/// steps) grew from 360 to 450 MB between rebuilds and peaked at 584 B per particle. A fixed
/// threshold keeps every buffer of 1 MiB or more in its own mapping, handed back to the system
/// when freed: the same run peaks at ≈ 490 B per particle, at no measurable cost in speed
/// (a 10⁵-sphere buffer is 2.4 MB; a mapping costs its page faults once per rebuild).
const MMAP_THRESHOLD: i32 = 1 << 20;

/// Sets glibc's mapping threshold ([`MMAP_THRESHOLD`]); nothing elsewhere.
fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: `mallopt` only changes the allocator's parameters; it is called first in `main`,
    // before any other thread exists, and its result (0 when refused) leaves the defaults
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD);
    }
}

fn main() -> ExitCode {
    tune_allocator();
    // MPI lives as long as the program (a run on one rank is today's program)
    #[cfg(feature = "mpi")]
    let _universe = start_mpi();
    // without MPI every process of an `mpirun -np N` would run the whole scene into the same
    // files: refuse rather than run N copies
    #[cfg(not(feature = "mpi"))]
    if let Some((size, rank)) = launched_as().filter(|&(size, _)| size > 1) {
        if rank == 0 {
            eprintln!(
                "error: started as {size} MPI processes, but this demeter was built without MPI: build it with `cargo build --release --features mpi` (Open MPI: apt-get install libopenmpi-dev openmpi-bin libclang-dev)"
            );
        }
        return ExitCode::from(2);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scene,
            out,
            resume,
            from,
            quiet,
        } => run(scene.as_deref(), out, resume, from.as_deref(), quiet),
        Command::Export { ckpt, csv, vtk } => {
            export(&ckpt, csv.as_deref(), vtk.as_deref()).map_err(Failure::Error)
        }
        Command::Check { scene } => check(&scene).map_err(Failure::Error),
        Command::Bench {
            scene,
            resume,
            n,
            steps,
            cache,
            threads,
            chute,
        } => bench(scene, resume, n, steps, cache, threads, chute).map_err(Failure::Error),
        Command::Study { what } => study(what).map_err(Failure::Error),
        Command::Fmu { args } => fmu(&args).map_err(Failure::Error),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Error(e)) => {
            // every rank of a decomposed run fails alike; rank 0 says why
            if rank_and_size().0 == 0 {
                let msg = e.to_string().replace(['\n', '\r'], " ");
                eprintln!("error: {msg}");
            }
            ExitCode::from(2)
        }
        Err(Failure::Unstable) => ExitCode::from(3),
    }
}

/// `demeter fmu …`: hands over to the `demeter-fmu` packager beside this executable or on
/// the PATH (installed with `cargo install --path fmu`); when there is none (an install with
/// `cargo install --path .` only), to the packager of the source this CLI was built from,
/// run with cargo in the profile of this CLI (release for an install): it is built there
/// once, with the FMU library beside it.
fn fmu(args: &[String]) -> Result<(), CliError> {
    let beside = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(|d| d.join("demeter-fmu")))
        .filter(|p| p.is_file());
    let packager = beside.unwrap_or_else(|| PathBuf::from("demeter-fmu"));
    let status = match std::process::Command::new(&packager).args(args).status() {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return fmu_from_source(args),
        r => r.map_err(|source| CliError::Io {
            path: packager.clone(),
            source,
        })?,
    };
    if status.success() {
        Ok(())
    } else {
        Err(CliError::Usage(format!(
            "{} {} failed ({status})",
            packager.display(),
            args.join(" ")
        )))
    }
}

/// `cargo run -p demeter-fmu -- ARGS` in the workspace this CLI was built from.
fn fmu_from_source(args: &[String]) -> Result<(), CliError> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("Cargo.toml");
    if !Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fmu/Cargo.toml")
        .is_file()
    {
        return Err(CliError::Usage(format!(
            "the FMU packager demeter-fmu is not installed and the source this CLI was built from ({}) is gone: install it with `cargo install --path fmu` from a checkout",
            manifest.display()
        )));
    }
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.args([
        "run",
        "--quiet",
        "-p",
        "demeter-fmu",
        "--bin",
        "demeter-fmu",
    ])
    .arg("--manifest-path")
    .arg(&manifest);
    if !cfg!(debug_assertions) {
        cmd.arg("--release");
    }
    eprintln!(
        "demeter-fmu is not installed: running it from {} (built there once)",
        manifest.display()
    );
    let status = cmd
        .arg("--")
        .args(args)
        .status()
        .map_err(|source| CliError::Io {
            path: PathBuf::from("cargo"),
            source,
        })?;
    if status.success() {
        Ok(())
    } else {
        Err(CliError::Usage(format!(
            "demeter-fmu {} (from {}) failed ({status})",
            args.join(" "),
            manifest.display()
        )))
    }
}

fn load_scene(path: Option<&Path>) -> Result<Scene, SceneError> {
    match path {
        Some(p) => Scene::load(p),
        None => Scene::from_str(DEFAULT_SCENE, "default.toml"),
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> CliError + '_ {
    move |source| CliError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Number of steps that covers `interval` [s] at step `dt` [s]: round(interval/dt), at least 1.
/// `key` names the scene key for the error.
fn interval_steps(
    scene: &Scene,
    key: &str,
    interval: Option<f64>,
    dt: f64,
) -> Result<Option<u64>, SceneError> {
    let Some(iv) = interval else {
        return Ok(None);
    };
    if !(iv.is_finite() && iv > 0.0) {
        return Err(SceneError::Invalid {
            file: scene.path.display().to_string(),
            key: key.into(),
            reason: format!("must be > 0 (got {iv} s)"),
        });
    }
    Ok(Some(((iv / dt).round() as u64).max(1)))
}

fn initialise(sim: &mut Simulation) {
    sim.initialise();
}

/// Writes a checkpoint atomically (temporary file, fsync, rename): a crash never leaves a
/// torn one.
fn write_checkpoint(sim: &Simulation, fingerprint: u64, path: &Path) -> Result<(), CliError> {
    sim.save_checkpoint_file(path, fingerprint)
        .map_err(|source| CliError::Checkpoint {
            path: path.to_path_buf(),
            source,
        })
}

fn dt_line(sim_dt: &DtSpec, dt: f64, crit: f64, overridden: bool) -> String {
    let how = match sim_dt {
        DtSpec::Auto => "auto".to_string(),
        DtSpec::Fixed(_) => "fixed".to_string(),
    };
    let ratio = if crit.is_finite() && crit > 0.0 {
        format!(", {:.3} × critical", dt / crit)
    } else {
        String::new()
    };
    let flag = if overridden {
        " — ABOVE the critical step"
    } else {
        ""
    };
    format!("dt {dt:.4e} s ({how}{ratio}){flag}")
}

/// The run's length and output intervals, in steps.
struct Intervals {
    /// steps of the run
    total: u64,
    /// steps between VTK frames (none without `output.vtk_interval`)
    vtk_every: Option<u64>,
    /// steps between CSV rows (default: a hundredth of the run)
    csv_every: u64,
    /// steps between checkpoints (none without `output.checkpoint_interval`)
    ckpt_every: Option<u64>,
}

impl Intervals {
    /// The intervals of `scene` run with time step `dt` [s].
    fn of(scene: &Scene, dt: f64) -> Result<Intervals, SceneError> {
        let fsim = &scene.file.simulation;
        let total = ((fsim.duration / dt).round() as u64).max(1);
        let o = &scene.file.output;
        let vtk_every = interval_steps(scene, "output.vtk_interval", o.vtk_interval, dt)?;
        let csv_every = interval_steps(
            scene,
            "output.csv_interval",
            Some(o.csv_interval.unwrap_or(fsim.duration / 100.0)),
            dt,
        )?
        .unwrap_or(1);
        let ckpt_every = interval_steps(
            scene,
            "output.checkpoint_interval",
            o.checkpoint_interval,
            dt,
        )?;
        Ok(Intervals {
            total,
            vtk_every,
            csv_every,
            ckpt_every,
        })
    }
}

/// Loads the checkpoint `ck` of `scene` into `sim`.
fn resume_from(sim: &mut Simulation, scene: &Scene, ck: &Path) -> Result<(), CliError> {
    sim.load_checkpoint_file(ck, scene.fingerprint)
        .map_err(|source| CliError::Checkpoint {
            path: ck.to_path_buf(),
            source,
        })
}

/// The checkpoints a run of a scene leaves in `dir`, newest first: `final.ckpt`, then
/// `checkpoint_<step>.ckpt` by falling step.
fn checkpoints_in(dir: &Path) -> Vec<PathBuf> {
    let mut steps: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let step = name
                .strip_prefix("checkpoint_")?
                .strip_suffix(".ckpt")?
                .parse::<u64>()
                .ok()?;
            Some((step, e.path()))
        })
        .collect();
    steps.sort_by_key(|s| std::cmp::Reverse(s.0));
    let fin = dir.join("final.ckpt");
    fin.is_file()
        .then_some(fin)
        .into_iter()
        .chain(steps.into_iter().map(|(_, p)| p))
        .collect()
}

/// `--resume latest`: loads the newest checkpoint in `dir` that loads (a damaged one is
/// skipped with a warning); `None` when there is none (the run starts from the beginning).
fn resume_latest(
    sim: &mut Simulation,
    scene: &Scene,
    dir: &Path,
) -> Result<Option<PathBuf>, CliError> {
    for ck in checkpoints_in(dir) {
        match resume_from(sim, scene, &ck) {
            Ok(()) => return Ok(Some(ck)),
            Err(e) => eprintln!("warning: skipping {e}"),
        }
    }
    Ok(None)
}

/// Removes all but the newest `keep` periodic checkpoints in `dir` (`final.ckpt` and the
/// last-good state are never removed).
fn prune_checkpoints(dir: &Path, keep: usize) -> Result<(), CliError> {
    let periodic: Vec<PathBuf> = checkpoints_in(dir)
        .into_iter()
        .filter(|p| p.file_name().is_some_and(|n| n != "final.ckpt"))
        .collect();
    for old in periodic.iter().skip(keep) {
        std::fs::remove_file(old).map_err(io_err(old))?;
    }
    Ok(())
}

/// Removes the checkpoints in `dir` that lie beyond step `step` on this run's timeline, other
/// than `loaded`: a run that starts at `step` writes the outputs after it again, so a later
/// `--resume latest` must not jump to a checkpoint whose earlier rows and frames are not on
/// disk (a fresh run, step 0, removes them all; `unstable-last-good.ckpt` is kept).
fn discard_checkpoints_after(dir: &Path, step: u64, loaded: Option<&Path>) -> Result<(), CliError> {
    for ck in checkpoints_in(dir) {
        if Some(ck.as_path()) == loaded {
            continue;
        }
        let beyond = ck
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| {
                n.strip_prefix("checkpoint_")?
                    .strip_suffix(".ckpt")?
                    .parse::<u64>()
                    .ok()
            })
            .is_none_or(|s| s > step);
        if beyond {
            std::fs::remove_file(&ck).map_err(io_err(&ck))?;
        }
    }
    Ok(())
}

/// Removes the temporary files a killed run may have left in `dir` (a checkpoint, frame or
/// collection it was writing when it died).
fn remove_stale_temporaries(dir: &Path) {
    let ours = [
        "checkpoint_",
        "final.ckpt",
        "particles",
        "walls",
        "energy.csv",
        "unstable",
    ];
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".tmp") && ours.iter().any(|p| name.starts_with(p)) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The CSV series at `csv_path` and, with `vtk_every`, the VTK series in `dir`: new, or on a
/// resume continued from the simulated time `t_keep` [s].
fn open_outputs(
    resume: bool,
    csv_path: &Path,
    dir: &Path,
    sim: &Simulation,
    t_keep: f64,
    vtk_every: Option<u64>,
) -> Result<(EnergyCsv, Option<VtkSeries>), OutputError> {
    Ok(if resume {
        (
            EnergyCsv::resume(csv_path, sim, t_keep)?,
            match vtk_every {
                Some(_) => Some(VtkSeries::resume(dir, t_keep)?),
                None => None,
            },
        )
    } else {
        (
            EnergyCsv::create(csv_path, sim)?,
            match vtk_every {
                Some(_) => Some(VtkSeries::create(dir)?),
                None => None,
            },
        )
    })
}

/// The progress bar of a run of `total` steps from step `start` (hidden when `quiet` or when
/// stderr is not a terminal).
fn progress_bar(quiet: bool, total: u64, start: u64) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{bar:40.cyan/blue} {pos}/{len} steps, t = {msg} s [{elapsed_precise} < {eta_precise}]",
        ) {
            pb.set_style(style);
        }
        pb.set_position(start);
        pb
    }
}

/// Warns of every pouring source that could not place all the particles it owed.
fn warn_shortfalls(sim: &Simulation) {
    for (name, short) in sim.insert_shortfalls() {
        if short > 0 {
            eprintln!(
                "warning: insert \"{name}\" could not place {short} particle(s) it owed at its last event: its region is full (enlarge it, lower the rate or start later)"
            );
        }
    }
}

/// The scene's warnings, and unless `quiet` its size, critical step and time step; warns when
/// the time step exceeds the critical step.
fn announce(scene: &Scene, sim: &Simulation, info: &BuildInfo, quiet: bool) {
    for w in &info.warnings {
        eprintln!("warning: {w}");
    }
    let say = |s: &str| {
        if !quiet {
            println!("{s}");
        }
    };
    let fsim = &scene.file.simulation;
    let dt = info.dt;
    say(&format!(
        "scene {} ({}-D, {} particles)",
        scene.path.display(),
        sim.dim(),
        sim.particle_count()
    ));
    if let Some(h) = &info.handover {
        say(&handover_line(h));
    }
    say(&info.critical.to_string());
    say(&dt_line(&fsim.dt, dt, info.critical.dt, info.overridden));
    if info.overridden {
        eprintln!(
            "warning: dt {dt:.4e} s exceeds the critical step {:.4e} s (simulation.allow_unstable_dt = true); the run may diverge, the guard will stop it",
            info.critical.dt
        );
    }
}

/// What a `kind = "state"` start took over, on one line.
fn handover_line(h: &demeter::pipeline::Handover) -> String {
    format!(
        "state: {} particles, {} particle–particle and {} particle–wall contacts with history taken over; {} wall contact(s) dropped (wall not in this scene)",
        h.particles, h.pair_contacts, h.wall_contacts, h.dropped_wall_contacts
    )
}

/// `demeter export CKPT [--csv FILE] [--vtk FILE]`.
fn export(ckpt: &Path, csv: Option<&Path>, vtk: Option<&Path>) -> Result<(), CliError> {
    let e = demeter::io::read_state_export(ckpt)?;
    if let Some(p) = csv {
        demeter::io::write_state_csv(p, &e)?;
    }
    if let Some(p) = vtk {
        demeter::io::write_vtp(p, &e.frame)?;
    }
    println!(
        "exported {} particles ({}-D state at t = {:.6e} s)",
        e.frame.id.len(),
        e.dim,
        e.time
    );
    Ok(())
}

fn run(
    scene_path: Option<&Path>,
    out: Option<PathBuf>,
    resume: Option<PathBuf>,
    from: Option<&Path>,
    quiet: bool,
) -> Result<(), Failure> {
    let mut scene = load_scene(scene_path)?;
    if let Some(ck) = from {
        scene = scene.with_state(ck);
    }
    let (mut sim, info) = scene.build_with_info()?;
    let (rank, ranks) = rank_and_size();
    let quiet = quiet || rank != 0;
    announce(&scene, &sim, &info, quiet);
    if ranks > 1 {
        // a resume below replaces each rank's part (its piece of a checkpoint of this rank
        // count, or the joined state split anew)
        decompose(&mut sim)?;
    }
    let say = |s: &str| {
        if !quiet {
            println!("{s}");
        }
    };
    let dt = info.dt;
    let iv = Intervals::of(&scene, dt)?;
    let dir = output_folder(&scene, out)?;
    let stop = scene.stop_rule(&sim)?;
    let resumed = resume_run(&mut sim, &scene, &dir, resume.as_deref(), &say)?;
    initialise(&mut sim);
    let mut outs = RunOutputs::open(&sim, &scene, &dir, &iv, resumed.is_some(), (rank, ranks))?;
    say(&format!(
        "{} steps to t = {:.6e} s; output in {} (csv every {} steps{}{})",
        iv.total,
        iv.total as f64 * dt,
        dir.display(),
        iv.csv_every,
        iv.vtk_every
            .map_or(String::new(), |n| format!(", vtk every {n}")),
        iv.ckpt_every
            .map_or(String::new(), |n| format!(", checkpoint every {n}")),
    ));
    let pb = progress_bar(quiet, iv.total, outs.start);
    outs.emit(&sim, false)?;
    let wall = Instant::now();
    let mut reason = demeter::pipeline::StopReason::Duration;
    // the particles present at each step's start, summed (pours and discharges change N)
    let mut particle_steps = 0u64;
    while sim.steps() < iv.total {
        particle_steps += sim.particle_count() as u64;
        if let Err(StepError::Unstable(report)) = sim.step() {
            pb.finish_and_clear();
            outs.csv.flush()?;
            return Err(unstable(&sim, &scene, &dir, &report));
        }
        let stopped = stop.check(&sim);
        outs.emit(&sim, stopped.is_some())?;
        if let Some(r) = stopped {
            reason = r;
            break;
        }
        let s = sim.steps();
        if s % 64 == 0 || s == iv.total {
            pb.set_position(s);
            pb.set_message(format!("{:.4e}", sim.time()));
        }
    }
    let secs = wall.elapsed().as_secs_f64();
    pb.finish_and_clear();
    outs.csv.sync()?;
    let final_path = dir.join("final.ckpt");
    // collective on several ranks: rank 0 writes every rank's piece
    write_checkpoint(&sim, scene.fingerprint, &final_path)?;
    warn_shortfalls(&sim);
    if sim.bruising().is_on() && rank == 0 {
        // every rank holds the same bruise state
        demeter::io::write_bruise_csv(&dir.join("bruise.csv"), &sim)?;
    }
    // collective sums: every rank takes part, rank 0 reports
    let ended = Ended {
        energies: (
            sim.kinetic_energy(),
            sim.elastic_energy(),
            sim.potential_energy(),
        ),
        contacts: sim.contact_count(),
        bruise: sim.bruise_columns(),
        fruit: sim.fruit_count(),
    };
    outs.close();
    if !quiet {
        summary(
            &sim,
            (outs.start, particle_steps),
            secs,
            (outs.rows, outs.frames),
            &ended,
            &final_path,
            &reason,
        );
    }
    Ok(())
}

/// The output folder of a run (`--out`, else the scene's), created.
fn output_folder(scene: &Scene, out: Option<PathBuf>) -> Result<PathBuf, Failure> {
    let dir = out.unwrap_or_else(|| scene.output_dir());
    if dir.exists() && !dir.is_dir() {
        return Err(Failure::Error(CliError::Usage(format!(
            "output folder {}: exists and is not a folder (choose another with --out)",
            dir.display()
        ))));
    }
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    // the files of the folder are rank 0's to tidy
    if rank_and_size().0 == 0 {
        remove_stale_temporaries(&dir);
    }
    Ok(dir)
}

/// Resumes `sim` from `resume` (a checkpoint, or `latest` in `dir`) and drops the checkpoints
/// of `dir` after it; returns the checkpoint resumed from.
fn resume_run(
    sim: &mut Simulation,
    scene: &Scene,
    dir: &Path,
    resume: Option<&Path>,
    say: &dyn Fn(&str),
) -> Result<Option<PathBuf>, Failure> {
    let resumed = match resume {
        Some(p) if p == Path::new("latest") => {
            let found = resume_latest(sim, scene, dir)?;
            if found.is_none() {
                say(&format!(
                    "no checkpoint of this scene in {}: starting from the beginning",
                    dir.display()
                ));
            }
            found
        }
        Some(ck) => {
            resume_from(sim, scene, ck)?;
            Some(ck.to_path_buf())
        }
        None => None,
    };
    if rank_and_size().0 == 0 {
        discard_checkpoints_after(dir, sim.steps(), resumed.as_deref())?;
    }
    if let Some(ck) = &resumed {
        say(&format!(
            "resumed from {} at step {} (t = {:.6e} s)",
            ck.display(),
            sim.steps(),
            sim.time()
        ));
    }
    Ok(resumed)
}

/// The outputs of a run: the CSV series, the VTK series and the checkpoints, written at
/// their intervals by [`RunOutputs::emit`].
struct RunOutputs {
    csv: EnergyCsv,
    csv_path: PathBuf,
    vtk: Option<VtkSeries>,
    dir: PathBuf,
    fingerprint: u64,
    keep_last: Option<usize>,
    total: u64,
    csv_every: u64,
    vtk_every: Option<u64>,
    ckpt_every: Option<u64>,
    /// the step the run starts at
    start: u64,
    /// this process's rank
    rank: usize,
    rows: usize,
    frames: usize,
}

impl RunOutputs {
    /// Opens the outputs in `dir` (continued after a resume: what lies before the start is
    /// kept, the start step is written again). On several ranks every rank computes the CSV
    /// rows (their sums are collective) and rank 0 writes them; each rank writes its piece
    /// of every VTK frame, rank 0 the `.pvtp` joining them.
    fn open(
        sim: &Simulation,
        scene: &Scene,
        dir: &Path,
        iv: &Intervals,
        resumed: bool,
        (rank, ranks): (usize, usize),
    ) -> Result<RunOutputs, Failure> {
        let csv_path = if rank == 0 {
            dir.join("energy.csv")
        } else {
            dir.join(format!(".energy.rank{rank}.csv"))
        };
        let (csv, mut vtk) = open_outputs(resumed, &csv_path, dir, sim, sim.time(), iv.vtk_every)?;
        if let Some(v) = vtk.as_mut() {
            v.set_pieces(rank, ranks);
        }
        Ok(RunOutputs {
            csv,
            csv_path,
            vtk,
            dir: dir.to_path_buf(),
            fingerprint: scene.fingerprint,
            keep_last: scene.file.output.keep_last.map(|k| k as usize),
            total: iv.total,
            csv_every: iv.csv_every,
            vtk_every: iv.vtk_every,
            ckpt_every: iv.ckpt_every,
            start: sim.steps(),
            rank,
            rows: 0,
            frames: 0,
        })
    }

    /// Writes what is due after the current step (everything when `last`).
    fn emit(&mut self, sim: &Simulation, last: bool) -> Result<(), CliError> {
        let s = sim.steps();
        let last = last || s == self.total;
        if s % self.csv_every == 0 || last {
            self.csv.write_row(sim)?;
            self.rows += 1;
        }
        if let (Some(every), Some(v)) = (self.vtk_every, self.vtk.as_mut())
            && (s % every == 0 || last)
        {
            v.write_frame(s, sim.time(), &sim.frame(), &sim.wall_frame())?;
            self.frames += 1;
        }
        let ckpt_due = self.ckpt_every.is_some_and(|every| s % every == 0);
        if ckpt_due && s != 0 && s != self.start && !last {
            // the rows before the checkpoint are on disk before it: a resume from it keeps them
            self.csv.sync()?;
            let p = self.dir.join(format!("checkpoint_{s:010}.ckpt"));
            write_checkpoint(sim, self.fingerprint, &p)?;
            if let Some(keep) = self.keep_last
                && self.rank == 0
            {
                prune_checkpoints(&self.dir, keep)?;
            }
        }
        Ok(())
    }

    /// Removes the scratch CSV of a rank other than 0.
    fn close(&self) {
        if self.rank != 0 {
            let _ = std::fs::remove_file(&self.csv_path);
        }
    }
}

fn unstable(sim: &Simulation, scene: &Scene, dir: &Path, report: &InstabilityReport) -> Failure {
    let (rank, ranks) = rank_and_size();
    if ranks > 1 {
        // every rank trips at once and reports its own cause
        eprintln!("error: rank {rank}: {report}");
    } else {
        eprintln!("error: {report}");
    }
    let path = dir.join("unstable-last-good.ckpt");
    // collective on several ranks (each kept its last good piece)
    match write_checkpoint(sim, scene.fingerprint, &path) {
        Ok(()) if rank != 0 => {}
        Ok(()) => eprintln!(
            "note: last good state (step {}, t = {:.6e} s) written to {}",
            report.restored_step,
            report.restored_time,
            path.display()
        ),
        Err(e) => eprintln!("note: could not save the last good state: {e}"),
    }
    Failure::Unstable
}

/// The figures of the end of a run that every rank computes together (collective sums).
struct Ended {
    /// kinetic, elastic and potential energy [J]
    energies: (f64, f64, f64),
    /// particle–particle and particle–wall contacts
    contacts: (u32, u32),
    /// the bruise figures ([`Simulation::bruise_columns`]; empty without `[bruising]`)
    bruise: Vec<(String, f64)>,
    /// fruit in the model
    fruit: usize,
}

/// The report after a run: `(start, particle_steps)` are the step the run started at and the
/// particles present at each step's start, summed; `(rows, frames)` the outputs written;
/// `ended` the end's energies and contacts.
fn summary(
    sim: &Simulation,
    (start, particle_steps): (u64, u64),
    secs: f64,
    (rows, frames): (usize, usize),
    ended: &Ended,
    ckpt: &Path,
    reason: &demeter::pipeline::StopReason,
) {
    let (ke, ee, pe) = ended.energies;
    let steps = sim.steps() - start;
    let ps = if secs > 0.0 {
        particle_steps as f64 / secs
    } else {
        0.0
    };
    let (pc, wc) = ended.contacts;
    // `+ 0.0` prints −0 as 0
    let (ke, ee, pe) = (ke + 0.0, ee + 0.0, pe + 0.0);
    println!(
        "done: {steps} steps (now step {}, t = {:.6e} s) in {secs:.3} s wall, {ps:.3e} particle-steps/s",
        sim.steps(),
        sim.time()
    );
    println!("stopped by: {reason}");
    println!("contacts: {pc} particle–particle, {wc} particle–wall");
    println!(
        "energy: kinetic {ke:.6e} J, elastic {ee:.6e} J, potential {pe:.6e} J, total {:.6e} J",
        ke + ee + pe
    );
    println!("neighbour rebuilds: {}", sim.neighbor_builds());
    if secs > 0.0 {
        let simulated = steps as f64 * sim.dt();
        println!(
            "real-time factor: {:.4} simulated s per wall-clock s",
            simulated / secs
        );
    }
    if let Some(m) = sim.machine() {
        for (i, l) in m.links.iter().enumerate() {
            if let Some(b) = m.body_state(i) {
                println!(
                    "body {}: centre of mass ({:.5}, {:.5}, {:.5}) m, particle force ({:.4e}, {:.4e}, {:.4e}) N",
                    l.name,
                    b.center_of_mass.x,
                    b.center_of_mass.y,
                    b.center_of_mass.z,
                    l.force.x,
                    l.force.y,
                    l.force.z
                );
            }
        }
    }
    let bc = &ended.bruise;
    if !bc.is_empty() {
        let cfg = sim.bruising();
        println!(
            "bruising: {} fruit; {}",
            ended.fruit,
            bc.iter()
                .map(|(k, v)| format!("{k} {v:.4e}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "  (share of fruit with a bruise > {:.0} mm³; per-fruit figures in bruise.csv)",
            cfg.significant_volume * 1e9
        );
    }
    let stages = sim.stage_seconds();
    let sum: f64 = stages.iter().map(|(_, s)| s).sum();
    println!("stage timings:");
    for (stage, s) in stages {
        let pct = if sum > 0.0 { 100.0 * s / sum } else { 0.0 };
        println!("  {:<26} {s:>10.4} s {pct:>6.1} %", stage.name());
    }
    println!(
        "wrote {rows} csv rows, {frames} vtk frames, final checkpoint {}",
        ckpt.display()
    );
}

/// `demeter check`: the materials, the contact law and the adhesion of each adhesive material.
fn print_materials(scene: &Scene, sim: &Simulation) {
    let f = &scene.file;
    let mats: Vec<_> = sim.materials().iter().cloned().collect();
    println!("materials:");
    let hertz = f.contact.normal == "hertz";
    for m in &mats {
        let elastic = if hertz {
            format!("E {:.4e} Pa, ν {}, ", m.youngs_modulus, m.poisson_ratio)
        } else {
            String::new()
        };
        println!(
            "  {}: {elastic}ρ {} kg/m³, e {}, μ {}, cohesion {} N",
            m.name, m.density, m.restitution, m.friction, m.cohesion
        );
    }
    let c = &f.contact;
    let mut law = format!(
        "contact: normal {}, tangential {}, damping {}",
        c.normal,
        c.tangential.as_deref().unwrap_or("spring"),
        c.damping.as_deref().unwrap_or("restitution")
    );
    if let Some(kn) = c.kn {
        law.push_str(&format!(", kn {kn:e} N/m"));
    }
    if let Some(ks) = c.ks {
        law.push_str(&format!(", ks {ks:e} N/m"));
    }
    if let Some(b) = c.beta {
        law.push_str(&format!(", β {b:e} s"));
    }
    println!("{law}");
    if sim.contact_model().adhesion != demeter::contact::AdhesionKind::None {
        println!("adhesion: simplified JKR cohesion with ratchet, Willett liquid bridges");
        for m in mats.iter().filter(|m| m.adhesion.active()) {
            let a = &m.adhesion;
            println!(
                "  {}: cohesion {:e} J/m³{}, surface tension {} N/m, contact angle {:.1}°, water {} % of the solid volume, size ratio {}",
                m.name,
                a.cohesion_energy_density,
                if a.ratchet { " (ratchet)" } else { "" },
                a.surface_tension,
                a.contact_angle.to_degrees(),
                100.0 * a.water_content,
                a.size_ratio
            );
        }
    }
}

/// `demeter check`: each wall with its kind, motion and belt.
fn print_walls(scene: &Scene, sim: &Simulation) {
    let f = &scene.file;
    let walls = sim.wall_forces();
    if walls.is_empty() {
        println!("walls: none");
    } else {
        println!("walls:");
        for (i, (name, _)) in walls.iter().enumerate() {
            use demeter::scene::WallKind;
            let Some(w) = f.walls.get(i) else {
                continue;
            };
            let kind = match &w.kind {
                WallKind::Plane(_) => "plane".to_string(),
                WallKind::Box(_) => "box".to_string(),
                WallKind::Incline(w) => format!("incline, {}°", w.angle),
                WallKind::Rect(_) => "rectangle".to_string(),
                WallKind::Segment(_) => "segment".to_string(),
                WallKind::Cylinder(_) => "cylinder".to_string(),
                WallKind::Cone(_) => "cone".to_string(),
                WallKind::Disc(_) => "disc".to_string(),
                WallKind::Mesh(m) => format!("mesh {}", m.file),
            };
            let motion = if w.common.rotation.is_some() {
                ", rotating"
            } else if w.common.motion.is_some() {
                ", motion table"
            } else if w.common.velocity.is_some() {
                ", translating"
            } else {
                ""
            };
            let belt = if w.common.surface_velocity.is_some() {
                ", belt"
            } else {
                ""
            };
            println!("  {name} ({kind}{motion}{belt})");
        }
    }
}

fn check(path: &Path) -> Result<(), CliError> {
    let scene = Scene::load(path)?;
    let (sim, info) = scene.build_with_info()?;
    for w in &info.warnings {
        eprintln!("warning: {w}");
    }
    let f = &scene.file;
    println!(
        "scene {} (fingerprint {:016x})",
        path.display(),
        scene.fingerprint
    );
    println!(
        "dimension: {} ({})",
        sim.dim(),
        if sim.dim() == 2 { "discs" } else { "spheres" }
    );
    println!("particles: {}", sim.particle_count());
    if let Some(c) = &scene.coarse {
        let frame = sim.frame();
        let ids: Vec<u16> = c
            .materials
            .iter()
            .filter_map(|n| sim.materials().find(n).map(|m| m.0))
            .collect();
        let coarse = frame.material.iter().filter(|m| ids.contains(m)).count();
        println!("{}", c.line(sim.particle_count(), coarse));
    }
    if let Some(h) = &info.handover {
        println!("{}", handover_line(h));
    }
    let o = &info.overlaps;
    if o.pairs > 0 {
        println!(
            "initial overlaps: {o}{}",
            if f.simulation.allow_overlaps
                && (o.coincident > 0 || o.worst_ratio > demeter::scene::DEEP_OVERLAP_RATIO)
            {
                " (allowed by simulation.allow_overlaps)"
            } else {
                ""
            }
        );
    } else {
        println!("initial overlaps: none");
    }
    print_materials(&scene, &sim);
    let integrator = sim.integrator().name();
    println!("integrator: {integrator}");
    print_walls(&scene, &sim);
    let periodic = f
        .domain
        .as_ref()
        .map(|d| d.periodic.join(", "))
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "none".into());
    println!("periodic axes: {periodic}");
    println!("{}", info.critical);
    println!(
        "{}",
        dt_line(&f.simulation.dt, info.dt, info.critical.dt, info.overridden)
    );
    if info.overridden {
        println!(
            "warning: dt exceeds the critical step (simulation.allow_unstable_dt = true); the run may diverge"
        );
    }
    let total = ((f.simulation.duration / info.dt).round() as u64).max(1);
    println!("duration {} s: {total} steps", f.simulation.duration);
    if !scene.stop_rule(&sim)?.is_empty() {
        println!(
            "stop: [stop] conditions may end the run earlier (the duration is the upper bound)"
        );
    }
    model_costs(&scene, total.min(300));
    Ok(())
}

/// Which optional parts of the model the scene switches on and what each costs: a short timed
/// run of the scene, then of the scene with each part switched off; the difference per step is
/// the part's cost. (Short runs on a shared machine scatter by ±10 %.)
fn model_costs(scene: &Scene, steps: u64) {
    fn time_per_step(s: &Scene, steps: u64) -> Option<(f64, Vec<(&'static str, f64)>)> {
        let mut sim = s.build().ok()?;
        sim.initialise();
        let t0 = std::time::Instant::now();
        sim.run_steps(steps).ok()?;
        let per = t0.elapsed().as_secs_f64() / steps as f64;
        let stages = sim
            .stage_seconds()
            .into_iter()
            .map(|(st, secs)| (st.name(), secs / steps as f64))
            .collect();
        Some((per, stages))
    }
    let Some((base, stages)) = time_per_step(scene, steps) else {
        println!("model costs: the scene does not run {steps} steps cleanly; skipped");
        return;
    };
    println!("model costs over {steps} steps: {:.3e} s/step", base);
    for (name, secs) in stages {
        println!(
            "  stage {name:<26} {:>10.3e} s/step {:>5.1} %",
            secs,
            100.0 * secs / base
        );
    }
    let f = &scene.file;
    let mut parts: Vec<(&str, Scene)> = Vec::new();
    if f.contact.tangential.as_deref().unwrap_or("spring") == "spring" {
        let mut s = scene.clone();
        s.file.contact.tangential = Some("none".into());
        s.file.contact.ks = None;
        parts.push(("tangential spring with history (friction)", s));
    }
    if f.contact.rolling.as_deref().unwrap_or("none") != "none" {
        let mut s = scene.clone();
        s.file.contact.rolling = None;
        parts.push(("rolling resistance", s));
    }
    if f.contact.damping.as_deref().unwrap_or("restitution") != "none" {
        let mut s = scene.clone();
        s.file.contact.damping = Some("none".into());
        s.file.contact.beta = None;
        parts.push(("contact damping", s));
    }
    if f.simulation.global_damping > 0.0 {
        let mut s = scene.clone();
        s.file.simulation.global_damping = 0.0;
        parts.push(("global damping", s));
    }
    if f.simulation.local_damping > 0.0 {
        let mut s = scene.clone();
        s.file.simulation.local_damping = 0.0;
        parts.push(("local damping", s));
    }
    if parts.is_empty() {
        println!("  optional parts switched on: none");
    }
    for (name, mut s) in parts {
        // keep the time step of the full model so that only the part differs
        s.file.simulation.dt = demeter::scene::DtSpec::Fixed(scene_dt(scene));
        s.file.simulation.dt_fraction = None;
        s.file.simulation.allow_unstable_dt = true;
        match time_per_step(&s, steps) {
            Some((without, _)) => println!(
                "  part {name:<44} on: costs {:>+10.3e} s/step ({:+.1} %)",
                base - without,
                100.0 * (base - without) / base
            ),
            None => println!("  part {name:<44} on: (the scene without it does not run)"),
        }
    }
}

fn scene_dt(scene: &Scene) -> f64 {
    scene.build().map_or(f64::NAN, |s| s.dt())
}

fn bench(
    scene: Option<PathBuf>,
    resume: Option<PathBuf>,
    n: usize,
    steps: u64,
    cache: PathBuf,
    threads: usize,
    chute: bool,
) -> Result<(), CliError> {
    if let Ok(Some(w)) = demeter::math::check_threads(threads) {
        eprintln!("warning: --threads: {w}");
    }
    let mut opts = BenchOptions {
        n,
        steps,
        cache: None,
        threads,
        resume,
        comm: ranks_comm(),
        chute,
    };
    let report = if let Some(scene) = scene {
        demeter::bench::run_scene(&scene, &opts)?
    } else {
        if let Some(dir) = cache.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        opts.cache = Some(cache);
        demeter::bench::run(&opts)?
    };
    if rank_and_size().0 == 0 {
        println!("{report}");
    }
    Ok(())
}

/// `demeter study accuracy`: the error–cost sweep on a reference case or a scene, its CSVs and chart.
fn study_accuracy(
    target: String,
    out: Option<PathBuf>,
    quick: bool,
    duration: Option<f64>,
    observables: Vec<String>,
) -> Result<(), CliError> {
    use demeter::pipeline::Integrator;
    use demeter::study::{self, Law, Variant, cases::Case, scene_study};
    let (fractions, softenings): (&[f64], &[f64]) = if quick {
        (&[0.1, 0.4, 1.0], &[1.0, 0.01])
    } else {
        (&[0.025, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0], &[1.0, 0.1, 0.01])
    };
    let size = if quick { (640, 480) } else { (1200, 800) };
    let dir = out.unwrap_or_else(|| PathBuf::from("out/study").join(&target));
    let (results, title) = if let Some(case) = Case::from_name(&target) {
        let integs: &[Integrator] = if case == Case::TwoDiscs {
            &[
                Integrator::CentralDifference,
                Integrator::VelocityVerlet,
                Integrator::SymplecticEuler,
                Integrator::ExplicitEuler,
            ]
        } else {
            &[
                Integrator::VelocityVerlet,
                Integrator::SymplecticEuler,
                Integrator::ExplicitEuler,
            ]
        };
        let variants = Variant::sweep(fractions, integs, case.laws(), softenings);
        let mut results = Vec::new();
        for v in &variants {
            results.push(case.run(v, 3)?);
        }
        (results, format!("{}: error against cost", case.name()))
    } else {
        let scene = Scene::load(Path::new(&target))?;
        let d = duration.unwrap_or(scene.file.simulation.duration);
        let variants = Variant::sweep(
            fractions,
            &[Integrator::VelocityVerlet, Integrator::SymplecticEuler],
            &[Law::Hertz, Law::Linear],
            softenings,
        );
        (
            scene_study::study_observables(&scene, &variants, d, &observables)?,
            format!("{}: error against cost", scene.name()),
        )
    };
    let outcome = study::write_accuracy_outputs(&results, &title, &dir, size)?;
    println!("{:<48} {:>11} {:>11}", "variant", "wall [s]", "error [-]");
    for r in &results {
        println!(
            "{:<48} {:>11.3e} {:>11.3e}",
            r.variant.label(),
            r.wall_seconds,
            r.error
        );
    }
    println!(
        "wrote {}/results.csv, points.csv, accuracy.png, accuracy.svg",
        dir.display()
    );
    if !outcome.png_has_text {
        eprintln!(
            "warning: no TrueType font found: the PNG has no text (the SVG has); set DEMETER_FONT"
        );
    }
    Ok(())
}

/// `demeter study stability`: the largest stable step of each integrator and the energy-growth charts.
fn study_stability(out: Option<PathBuf>, quick: bool) -> Result<(), CliError> {
    use demeter::study;
    let dir = out.unwrap_or_else(|| PathBuf::from("out/study/stability"));
    let ratios: Vec<f64> = if quick {
        vec![0.1, 0.5, 0.9, 1.1, 2.0]
    } else {
        vec![
            0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 0.9, 0.95, 1.05, 1.2, 1.5, 2.0, 3.0, 4.0,
        ]
    };
    let size = if quick { (640, 480) } else { (1200, 800) };
    let report = study::stability_study(&dir, &ratios, size)?;
    print!("{report}");
    println!(
        "wrote {}/limits.csv and stability_*.png/.svg",
        dir.display()
    );
    Ok(())
}

/// `demeter study order`: the measured convergence order of each integrator.
fn study_order() -> Result<(), CliError> {
    use demeter::pipeline::Integrator;
    use demeter::study;
    println!(
        "{:20} {:>14} {:>16} {:>18}",
        "integrator", "smooth order", "Hertz F_max order", "Hertz t_c order"
    );
    for integ in Integrator::ALL {
        let s = study::order::smooth_order(integ)?;
        let (f, t) = study::order::hertz_order(integ)?;
        println!("{:20} {:>14.3} {:>16.3} {:>18.3}", integ.name(), s, f, t);
    }
    Ok(())
}

/// The options of `demeter study advise`.
struct AdviseArgs {
    scene: PathBuf,
    opts: demeter::study::advise::AdviseOptions,
    out: Option<PathBuf>,
    write: Option<PathBuf>,
    quiet: bool,
}

/// The progress bar of an advice study: one tick per run.
struct RunsBar(ProgressBar);

impl demeter::study::advise::Progress for RunsBar {
    fn start(&self, runs: usize) {
        self.0.set_length(runs as u64);
    }
    fn finished(&self, label: &str) {
        self.0.set_message(label.to_string());
        self.0.inc(1);
    }
}

/// `demeter study advise`: the cheapest variant of a scene under the error `tol`, the report,
/// its CSVs and chart, and optionally the advised scene file.
fn study_advise(a: AdviseArgs) -> Result<(), CliError> {
    use demeter::study::{self, advise, advised};
    if a.opts.threads == 0 {
        return Err(CliError::Usage("--threads must be ≥ 1".into()));
    }
    let sc = Scene::load(&a.scene)?;
    let source = demeter::io::read_bounded_text(&a.scene, demeter::io::SCENE_FILE_LIMIT)
        .map_err(|e| CliError::Usage(format!("{}: {e}", a.scene.display())))?;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("out/study/advise").join(sc.name()));
    let pb = if a.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template(
            "{bar:40.cyan/blue} {pos}/{len} runs [{elapsed_precise} < {eta_precise}] {msg}",
        ) {
            pb.set_style(style);
        }
        pb
    };
    let bar = RunsBar(pb);
    let report = advise::advise_scene(&sc, &a.opts, &bar)?;
    bar.0.finish_and_clear();
    print!("{report}");
    let outcome = study::write_advice_outputs(&report, &dir, (1200, 800))?;
    println!(
        "wrote {}/report.txt, advice.csv, observables.csv, advice.png, advice.svg",
        dir.display()
    );
    if !outcome.png_has_text {
        eprintln!(
            "warning: no TrueType font found: the PNG has no text (the SVG has); set DEMETER_FONT"
        );
    }
    match (&a.write, report.advised()) {
        (Some(path), Some(_)) => {
            let text = advised::advised_scene_text(&sc, &source, &report, path)?;
            if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(d).map_err(io_err(d))?;
            }
            std::fs::write(path, text).map_err(io_err(path))?;
            println!("wrote the advised scene {}", path.display());
            Ok(())
        }
        (_, None) => Err(CliError::Usage(format!(
            "no variant keeps the error under {:?}; the evidence is in {}",
            a.opts.tol,
            dir.display()
        ))),
        (None, Some(_)) => Ok(()),
    }
}

fn study(what: StudyCommand) -> Result<(), CliError> {
    match what {
        StudyCommand::Accuracy {
            target,
            out,
            quick,
            duration,
            observables,
        } => study_accuracy(target, out, quick, duration, observables),
        StudyCommand::Stability { out, quick } => study_stability(out, quick),
        StudyCommand::Order => study_order(),
        StudyCommand::Advise {
            scene,
            tol,
            duration,
            observables,
            out,
            write,
            threads,
            fractions,
            soften,
            coarsen,
            coarse_factors,
            quiet,
        } => {
            use demeter::study::advise::{AdviseOptions, SofteningChoice};
            let choice = |s: &str| match s {
                "yes" => SofteningChoice::Always,
                "no" => SofteningChoice::Never,
                _ => SofteningChoice::Auto,
            };
            let (softening, coarsening) = (choice(&soften), choice(&coarsen));
            study_advise(AdviseArgs {
                scene,
                opts: AdviseOptions {
                    tol,
                    duration,
                    observables,
                    fractions,
                    softening,
                    coarsening,
                    coarse_factors,
                    threads,
                    ..AdviseOptions::default()
                },
                out,
                write,
                quiet,
            })
        }
    }
}

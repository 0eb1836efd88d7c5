//! The reference benchmark: a settled Hertz bed (see `demeter bench`).

use std::path::PathBuf;

/// Options of the reference benchmark.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// number of spheres (10⁴ is the settled footprint; larger N tiles it)
    pub n: usize,
    /// measured steps
    pub steps: u64,
    /// where the settled 10⁴ bed is cached between runs
    pub cache: Option<PathBuf>,
}

/// Figures of one benchmark run.
#[derive(Clone, Debug)]
pub struct BenchReport {
    /// spheres
    pub n: usize,
    /// measured steps
    pub steps: u64,
    /// wall-clock seconds of the measured steps
    pub seconds: f64,
    /// particle-steps per second
    pub particle_steps_per_s: f64,
    /// particle–particle contact evaluations per second
    pub contacts_per_s: f64,
    /// mean contacts per particle (coordination number, walls included)
    pub coordination: f64,
    /// peak resident memory [bytes]
    pub peak_rss: u64,
    /// bytes per particle of the world state
    pub bytes_per_particle: f64,
}

impl std::fmt::Display for BenchReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "N = {}, {} steps in {:.3} s: {:.3e} particle-steps/s, {:.3e} contact evaluations/s, coordination {:.2}, peak RSS {:.1} MiB, {:.0} B/particle",
            self.n,
            self.steps,
            self.seconds,
            self.particle_steps_per_s,
            self.contacts_per_s,
            self.coordination,
            self.peak_rss as f64 / 1048576.0,
            self.bytes_per_particle
        )
    }
}

/// Error of the benchmark.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// N must be positive
    #[error("bench: {0}")]
    Invalid(String),
    /// the bed went unstable
    #[error("bench: {0}")]
    Unstable(String),
    /// cache I/O
    #[error("bench cache: {0}")]
    Io(#[from] std::io::Error),
}

/// Runs the benchmark.
pub fn run(opts: &BenchOptions) -> Result<BenchReport, BenchError> {
    Err(BenchError::Invalid(format!("not built yet (n = {})", opts.n)))
}

//! The stability guard: its limits, its energy bookkeeping, its reports, and its check at
//! the end of every step (see [`crate::pipeline::GuardHook`]).

use crate::math::Space;
use crate::pipeline::{World, WorldState};
use serde::{Deserialize, Serialize};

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
    /// where the last good state is kept (memory, a temporary file, or by its size)
    #[serde(default)]
    pub snapshot_store: SnapshotStore,
}

/// Where the guard keeps its last good state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SnapshotStore {
    /// in memory up to [`SNAPSHOT_FILE_BYTES`] of encoding, in a temporary file beyond (a
    /// large run does not hold its state twice in memory)
    #[default]
    Auto,
    /// always in memory (the fastest restore)
    Memory,
    /// always in a temporary file (in `$TMPDIR`, removed when the world is dropped; in memory
    /// for a snapshot whose file cannot be written, so the run keeps a last good state)
    File,
}

/// Encoded size [B] from which [`SnapshotStore::Auto`] keeps the last good state in a file
/// (about 2 × 10⁵ particles).
pub const SNAPSHOT_FILE_BYTES: usize = 64 << 20;

impl Default for GuardConfig {
    fn default() -> Self {
        Self {
            max_overlap_ratio: 0.5,
            max_step_displacement_ratio: 1.0,
            snapshot_interval: 100,
            max_energy_growth: 10.0,
            snapshot_store: SnapshotStore::Auto,
        }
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
    /// another rank of a decomposed run became unstable (its report names the cause)
    OnRank {
        /// the first rank that tripped
        rank: usize,
    },
    /// a migration between ranks lost or duplicated particles, or a message between ranks
    /// did not decode (a defect of the build, not of the scene)
    LostParticles {
        /// particles over all ranks before the migration
        before: u64,
        /// particles over all ranks after it
        after: u64,
    },
    /// a message every rank sends to every rank did not decode on this rank (a defect of the
    /// build or the transport, not of the scene)
    UndecodedMessage {
        /// what the message carried
        what: &'static str,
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
            InstabilityCause::OnRank { rank } => write!(
                f,
                "rank {rank} of the decomposed run became unstable (see its report)"
            )?,
            InstabilityCause::LostParticles { before, after } => write!(
                f,
                "the particles' migration between ranks went wrong ({before} particles before, {after} after, or a message did not decode): a defect of this build, please report it"
            )?,
            InstabilityCause::UndecodedMessage { what } => write!(
                f,
                "a message between ranks did not decode ({what}): a defect of this build or of the transport, please report it"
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

/// The guard's last good state, kept compactly as its checkpoint encoding (postcard: no spare
/// capacity, variable-length integers) rather than as a second live copy of the world,
/// in memory or in a temporary file ([`SnapshotStore`]); decoding it gives the state bit for
/// bit (the checkpoints' round trip).
#[derive(Debug, Default)]
pub struct LastGood {
    /// where to keep it
    store: SnapshotStore,
    /// the encoded state when kept in memory (empty: none there)
    bytes: Vec<u8>,
    /// the file holding the encoded state when kept on disk
    file: Option<SnapshotFile>,
}

/// A temporary file of the last good state, removed when dropped.
#[derive(Debug)]
struct SnapshotFile {
    path: std::path::PathBuf,
    /// encoded size [B]
    len: usize,
}

impl Drop for SnapshotFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

impl SnapshotFile {
    /// A fresh, unused path in the temporary directory.
    fn fresh_path() -> std::path::PathBuf {
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        std::env::temp_dir().join(format!("demeter-last-good-{}-{k}.bin", std::process::id()))
    }
}

impl Clone for LastGood {
    /// A copy that owns its own file (a copied world keeps its own last good state).
    fn clone(&self) -> Self {
        let file = self.file.as_ref().and_then(|f| {
            let path = SnapshotFile::fresh_path();
            std::fs::copy(&f.path, &path)
                .ok()
                .map(|_| SnapshotFile { path, len: f.len })
        });
        // a file that could not be copied: the copy has no last good state
        Self {
            store: self.store,
            bytes: self.bytes.clone(),
            file,
        }
    }
}

impl LastGood {
    /// An empty last good state kept as `store` says.
    pub fn new(store: SnapshotStore) -> Self {
        Self {
            store,
            ..Self::default()
        }
    }

    /// Keeps `state` as the last good state (none when it cannot be encoded, which a state
    /// of finite numbers never is). A file that cannot be written leaves the state in memory.
    pub fn keep<S: Space>(&mut self, state: &WorldState<S>) {
        // the exact size first (a counting pass), so the buffer never grows by doubling
        // while it is written (a transient of up to twice the state) nor keeps spare room
        let size = postcard::serialize_with_flavor(state, postcard::ser_flavors::Size::default())
            .unwrap_or(0);
        let to_file = match self.store {
            SnapshotStore::Memory => false,
            SnapshotStore::File => true,
            SnapshotStore::Auto => size >= SNAPSHOT_FILE_BYTES,
        };
        if to_file && self.keep_in_file(state, size) {
            self.bytes = Vec::new();
            return;
        }
        self.file = None;
        let mut bytes = std::mem::take(&mut self.bytes);
        bytes.clear();
        if bytes.capacity() > size + size / 8 {
            bytes.shrink_to(size);
        }
        bytes.reserve_exact(size);
        self.bytes = postcard::to_extend(state, bytes).unwrap_or_default();
    }

    /// Writes `state` (`size` bytes encoded) over the snapshot file; false when it could not.
    fn keep_in_file<S: Space>(&mut self, state: &WorldState<S>, size: usize) -> bool {
        let path = match self.file.take() {
            Some(mut f) => std::mem::take(&mut f.path),
            None => SnapshotFile::fresh_path(),
        };
        let written = std::fs::File::create(&path).ok().and_then(|f| {
            let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
            postcard::to_io(state, &mut w).ok()?;
            std::io::Write::flush(&mut w).ok()
        });
        let file = SnapshotFile { path, len: size };
        if written.is_some() {
            self.file = Some(file);
            true
        } else {
            // dropped: the partial file goes
            false
        }
    }

    /// The last good state, when one is kept.
    pub fn restore<S: Space>(&self) -> Option<WorldState<S>> {
        if let Some(f) = &self.file {
            let bytes = std::fs::read(&f.path).ok()?;
            return postcard::from_bytes(&bytes).ok();
        }
        if self.bytes.is_empty() {
            return None;
        }
        postcard::from_bytes(&self.bytes).ok()
    }

    /// Bytes held in memory [B].
    pub fn allocated_bytes(&self) -> usize {
        self.bytes.capacity()
    }

    /// Bytes held in the temporary file [B] (0 when kept in memory).
    pub fn file_bytes(&self) -> usize {
        self.file.as_ref().map_or(0, |f| f.len)
    }
}

impl<S: Space> World<S> {
    /// The guard's check at the step's end, `max_dx2` the step's largest squared
    /// displacement [m²]: overlaps and displacement every step, the energy and a snapshot of
    /// the last good state every `snapshot_interval` steps; a trip resets the world to the
    /// last good state.
    pub(super) fn guard_check(&mut self, max_dx2: f64) -> Result<(), StepError> {
        let st = self.pipeline.last_stats;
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
                b: b.map(|b| ids[b as usize]),
                ratio: st.max_overlap_ratio,
            })
        } else if max_dx2.sqrt() > g.max_step_displacement_ratio * rmin {
            Err(InstabilityCause::ExcessiveDisplacement {
                ratio: max_dx2.sqrt() / rmin,
            })
        } else {
            Ok(())
        };
        // on several ranks every rank trips when one does (and the energy check below is
        // collective, so all must reach it alike)
        let result = match (&self.ranks, result) {
            (Some(r), result) => {
                let flags = r
                    .comm
                    .all_gather(&[if result.is_err() { 1.0 } else { 0.0 }]);
                match result {
                    Err(c) => Err(c),
                    Ok(()) => match flags.iter().position(|&f| f > 0.0) {
                        Some(rank) => Err(InstabilityCause::OnRank { rank }),
                        None => Ok(()),
                    },
                }
            }
            (None, result) => result,
        };
        let check = g.snapshot_interval > 0 && self.state.step % g.snapshot_interval == 0;
        let result = match result {
            Ok(()) if check => self.energy_check(),
            r => r,
        };
        match result {
            Err(c) => Err(self.trip(c)),
            Ok(()) => {
                if check {
                    self.snapshot.keep(&self.state);
                }
                Ok(())
            }
        }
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

    pub(super) fn trip(&mut self, cause: InstabilityCause) -> StepError {
        let (step, time) = (self.state.step, self.state.time);
        if let Some(s) = self.snapshot.restore() {
            self.state = s;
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
}

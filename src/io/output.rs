//! Outputs of a run other than the VTK frames (those are in `vtk.rs`, feature `cli`): the CSV
//! time series of energies, contacts and wall forces, the bruise table, and the error type of
//! every output writer.
//!
//! Plain file I/O, no transports.
//!
//! ```
//! use demeter::io::EnergyCsv;
//! use demeter::scene::Scene;
//! let dir = std::env::temp_dir().join(format!("demeter-output-doc-{}", std::process::id()));
//! let scene = Scene::from_str(demeter::scene::DEFAULT_SCENE, "default.toml").unwrap();
//! let mut sim = scene.build().unwrap();
//! sim.run_steps(2).unwrap();
//! let mut csv = EnergyCsv::create(&dir.join("energy.csv"), &sim).unwrap();
//! csv.write_row(&sim).unwrap();
//! csv.flush().unwrap();
//! assert!(dir.join("energy.csv").exists());
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use crate::pipeline::Simulation;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Error writing an output file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// a file or folder could not be created, read or written
    #[error("{path}: {source}")]
    Io {
        /// the file or folder
        path: PathBuf,
        /// the I/O error
        source: std::io::Error,
    },
    /// the VTK writer failed
    #[error("{path}: writing VTK: {reason}")]
    Vtk {
        /// the frame file
        path: PathBuf,
        /// what the writer reported
        reason: String,
    },
    /// the CSV writer or reader failed
    #[error("{path}: CSV: {source}")]
    Csv {
        /// the CSV file
        path: PathBuf,
        /// the CSV error
        source: csv::Error,
    },
    /// an existing file to append to does not have the expected layout
    #[error("{path}: {reason}")]
    Layout {
        /// the file
        path: PathBuf,
        /// what does not match
        reason: String,
    },
}

/// Maps an I/O error on `path` to [`OutputError::Io`].
pub(super) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Shortest text that reads back as exactly `x`: plain for moderate magnitudes, scientific
/// otherwise; −0 is written as 0.
fn num(x: f64) -> String {
    let x = x + 0.0;
    let a = x.abs();
    if a == 0.0 || (1e-4..1e15).contains(&a) || !a.is_finite() {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// The CSV header for a simulation: fixed columns (energies, contacts, the runout front and
/// mean x of the particles), then `<wall>_fx_N,<wall>_fy_N,<wall>_fz_N` for each wall in handle
/// order, then the flow columns of [`Simulation::flow_columns`], for an adhesive scene the
/// liquid columns of [`crate::features::csv_columns`], the rigid bodies' columns of
/// [`Simulation::body_columns`] and the bruise columns of [`Simulation::bruise_columns`].
pub fn csv_header(sim: &Simulation) -> Vec<String> {
    let mut h: Vec<String> = [
        "time_s",
        "kinetic_energy_J",
        "elastic_energy_J",
        "potential_energy_J",
        "total_energy_J",
        "particle_contacts",
        "wall_contacts",
        "front_x_m",
        "mean_x_m",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (name, _) in sim.wall_forces() {
        for c in ["x", "y", "z"] {
            h.push(format!("{name}_f{c}_N"));
        }
    }
    for (name, _) in sim.flow_columns() {
        h.push(name);
    }
    for (name, _) in crate::features::csv_columns(sim)
        .into_iter()
        .chain(sim.body_columns())
        .chain(sim.bruise_columns())
    {
        h.push(name);
    }
    h
}

/// The time series `energy.csv`: one row per call of [`EnergyCsv::write_row`] with time \[s\],
/// kinetic, elastic, potential and total energy \[J\], particle–particle and particle–wall
/// contacts, and each wall's force \[N\]. Floats are written in their shortest exact form, so a
/// deterministic run gives byte-identical files.
///
/// Rows reach the file at least every [`EnergyCsv::FLUSH_INTERVAL`] of wall time (and at every
/// [`EnergyCsv::sync`]), so a killed run loses at most that much of the series, and only rows
/// after its last checkpoint, which a resume writes again.
pub struct EnergyCsv {
    path: PathBuf,
    writer: csv::Writer<File>,
    /// when the buffered rows last went to the file
    last_flush: Instant,
}

impl std::fmt::Debug for EnergyCsv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnergyCsv")
            .field("path", &self.path)
            .finish()
    }
}

impl EnergyCsv {
    /// Creates (or truncates) `path` and writes the header for `sim`'s walls.
    pub fn create(path: &Path, sim: &Simulation) -> Result<EnergyCsv, OutputError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        }
        let file = File::create(path).map_err(io_err(path))?;
        let mut out = EnergyCsv {
            path: path.to_path_buf(),
            writer: csv::Writer::from_writer(file),
            last_flush: Instant::now(),
        };
        out.record(csv_header(sim))?;
        Ok(out)
    }

    /// Continues `path` after a resume at time `t` \[s\]: the rows of an existing file before
    /// `t` are kept byte for byte (the rest are dropped; the run writes them again, the row at
    /// `t` included), a torn last row (a run killed while writing it) is dropped, and the kept
    /// part replaces the file atomically before rows are appended — a crash during the resume
    /// loses nothing. Without an existing file (or with only a torn header) this is
    /// [`EnergyCsv::create`]. Fails if the existing header does not match.
    pub fn resume(path: &Path, sim: &Simulation, t: f64) -> Result<EnergyCsv, OutputError> {
        let layout = |reason: String| OutputError::Layout {
            path: path.to_path_buf(),
            reason,
        };
        let text = match super::read_bounded_text(path, super::DATA_FILE_LIMIT) {
            Ok(t) => t,
            Err(super::ReadError::Io(e)) if e.kind() == std::io::ErrorKind::NotFound => {
                return EnergyCsv::create(path, sim);
            }
            Err(e) => return Err(layout(e.to_string())),
        };
        // complete lines only: the text after the last newline is a row cut by a crash
        let complete = &text[..text.rfind('\n').map_or(0, |p| p + 1)];
        let mut lines = complete.split_inclusive('\n');
        let Some(head) = lines.next() else {
            return EnergyCsv::create(path, sim);
        };
        // one line as CSV fields (names with commas or quotes are quoted by the writer)
        let fields = |line: &str| -> Option<csv::StringRecord> {
            csv::ReaderBuilder::new()
                .has_headers(false)
                .from_reader(line.as_bytes())
                .records()
                .next()
                .and_then(Result::ok)
        };
        let header = csv_header(sim);
        if fields(head).is_none_or(|h| h.iter().ne(header.iter().map(String::as_str))) {
            return Err(layout("the existing header does not match this scene's columns; remove the file or choose another output folder".into()));
        }
        let mut kept = String::from(head);
        for (i, line) in lines.enumerate() {
            let rec = fields(line).unwrap_or_default();
            if rec.len() != header.len() {
                return Err(layout(format!(
                    "row {}: {} fields where the header has {}",
                    i + 2,
                    rec.len(),
                    header.len()
                )));
            }
            let time: f64 = rec
                .get(0)
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| layout(format!("row {}: time_s is not a number", i + 2)))?;
            if time < t {
                kept.push_str(line);
            }
        }
        super::write_atomic(path, |w| w.write_all(kept.as_bytes())).map_err(io_err(path))?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io_err(path))?;
        Ok(EnergyCsv {
            path: path.to_path_buf(),
            writer: csv::Writer::from_writer(file),
            last_flush: Instant::now(),
        })
    }

    fn record(&mut self, fields: Vec<String>) -> Result<(), OutputError> {
        self.writer
            .write_record(&fields)
            .map_err(|source| OutputError::Csv {
                path: self.path.clone(),
                source,
            })
    }

    /// Appends the row of `sim`'s current state.
    pub fn write_row(&mut self, sim: &Simulation) -> Result<(), OutputError> {
        let (ke, ee, pe) = (
            sim.kinetic_energy(),
            sim.elastic_energy(),
            sim.potential_energy(),
        );
        let (pc, wc) = sim.contact_count();
        let mut row = vec![
            num(sim.time()),
            num(ke),
            num(ee),
            num(pe),
            num(ke + ee + pe),
            pc.to_string(),
            wc.to_string(),
        ];
        let (front, mean) = sim.front_x();
        row.push(num(front));
        row.push(num(mean));
        for (_, f) in sim.wall_forces() {
            row.extend(f.iter().map(|&x| num(x)));
        }
        for (_, v) in sim.flow_columns() {
            row.push(num(v));
        }
        for (_, v) in crate::features::csv_columns(sim)
            .into_iter()
            .chain(sim.body_columns())
            .chain(sim.bruise_columns())
        {
            row.push(num(v));
        }
        self.record(row)?;
        if self.last_flush.elapsed() >= Self::FLUSH_INTERVAL {
            self.flush()?;
        }
        Ok(())
    }

    /// Longest wall time a written row stays in the buffer [s].
    pub const FLUSH_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

    /// Flushes buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.last_flush = Instant::now();
        self.writer.flush().map_err(io_err(&self.path))
    }

    /// Flushes buffered rows and waits until they are on disk (`fsync`): called before each
    /// checkpoint, so that the rows a checkpoint's resume keeps are durable before it.
    pub fn sync(&mut self) -> Result<(), OutputError> {
        self.flush()?;
        self.writer
            .get_ref()
            .sync_data()
            .map_err(io_err(&self.path))
    }
}

/// Writes `bruise.csv`: one row per fruit with its impacts, absorbed energy [J], bruise
/// volume [m³], largest peak force [N] and Hertz peak pressure [Pa], and whether its bruise
/// exceeds the scene's significant volume (see [`crate::features`]).
pub fn write_bruise_csv(path: &Path, sim: &Simulation) -> Result<(), OutputError> {
    let cfg = sim.bruising();
    let csv_err = |source: csv::Error| OutputError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(csv_err)?;
    w.write_record([
        "fruit",
        "impacts",
        "absorbed_energy_J",
        "bruise_volume_m3",
        "peak_force_N",
        "peak_pressure_Pa",
        "significant",
    ])
    .map_err(csv_err)?;
    for f in sim.bruise_report() {
        let name = match f.fruit {
            crate::features::Fruit::Particle(id) => format!("particle {id}"),
            crate::features::Fruit::Clump(c) => format!("clump {c}"),
        };
        w.write_record([
            name,
            f.impacts.to_string(),
            num(f.absorbed),
            num(f.bruise_volume),
            num(f.peak_force),
            num(f.peak_pressure),
            u8::from(f.bruise_volume > cfg.significant_volume).to_string(),
        ])
        .map_err(csv_err)?;
    }
    w.flush().map_err(io_err(path))
}

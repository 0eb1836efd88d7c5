//! Outputs of a run: VTK frames for ParaView, a ParaView collection (`.pvd`) that gives each
//! frame its simulated time, and a CSV time series of energies, contacts and wall forces.
//!
//! Plain file I/O, no transports. Frames are XML PolyData (`.vtp`, binary base64 arrays) with the
//! particles as points (one vertex cell each) and these point arrays:
//!
//! | array              | unit  | components |
//! |--------------------|-------|------------|
//! | `id`               | –     | 1 (UInt64) |
//! | `radius`           | m     | 1          |
//! | `velocity`         | m/s   | 3          |
//! | `angular_velocity` | rad/s | 3          |
//! | `force`            | N     | 3          |
//! | `material`         | –     | 1 (UInt16) |
//!
//! 2-D scenes are written with z = 0 (and the spin on z).
//!
//! When the scene has walls, each frame also writes `walls_<step>.vtp` (listed in `walls.pvd`):
//! the wall surfaces as triangles at their pose of that frame, infinite planes drawn as squares
//! under the particles, with the cell arrays `wall` (handle, UInt16) and `wall_force` (the
//! particles' force on that wall [N], 3 components).
//!
//! ```
//! use demeter::output::{EnergyCsv, VtkSeries};
//! use demeter::scene::Scene;
//! let dir = std::env::temp_dir().join(format!("demeter-output-doc-{}", std::process::id()));
//! let scene = Scene::from_str(demeter::scene::DEFAULT_SCENE, "default.toml").unwrap();
//! let mut sim = scene.build().unwrap();
//! sim.run_steps(2).unwrap();
//! let mut vtk = VtkSeries::create(&dir).unwrap();
//! vtk.write_frame(sim.steps(), sim.time(), &sim.frame(), &sim.wall_frame()).unwrap();
//! let mut csv = EnergyCsv::create(&dir.join("energy.csv"), &sim).unwrap();
//! csv.write_row(&sim).unwrap();
//! csv.flush().unwrap();
//! assert!(dir.join("particles.pvd").exists() && dir.join("walls.pvd").exists());
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use crate::pipeline::{ParticleFrame, Simulation, WallFrame};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, IOBuffer, PolyDataPiece,
    Version, VertexNumbers, Vtk,
};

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

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Name of the ParaView collection file in the output folder.
pub const PVD_NAME: &str = "particles.pvd";

/// Name of the ParaView collection of the wall frames.
pub const WALLS_PVD_NAME: &str = "walls.pvd";

/// File name of the wall frame that goes with particle frame `particles`.
fn wall_file_name(particles: &str) -> String {
    particles.replacen("particles_", "walls_", 1)
}

/// Writes the wall surfaces of `walls` to `path` as VTK XML PolyData (triangles).
pub fn write_walls_vtp(path: &Path, walls: &WallFrame) -> Result<(), OutputError> {
    let n = walls.triangles.len();
    let points: Vec<f64> = walls
        .triangles
        .iter()
        .flat_map(|t| t.iter().flat_map(|p| p.iter().copied()))
        .collect();
    let cell = vec![
        Attribute::DataArray(DataArray {
            name: "wall".into(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data: IOBuffer::from(walls.wall.clone()),
        }),
        Attribute::DataArray(
            DataArray::vectors("wall_force").with_data(
                walls
                    .force
                    .iter()
                    .flat_map(|f| f.iter().copied())
                    .collect::<Vec<f64>>(),
            ),
        ),
    ];
    let piece = PolyDataPiece {
        points: IOBuffer::from(points),
        polys: Some(VertexNumbers::XML {
            connectivity: (0..3 * n as u64).collect(),
            offsets: (1..=n as u64).map(|k| 3 * k).collect(),
        }),
        data: Attributes {
            point: Vec::new(),
            cell,
        },
        ..Default::default()
    };
    write_polydata(path, "Demeter walls", piece)
}

/// Writes one PolyData piece to `path`.
fn write_polydata(path: &Path, title: &str, piece: PolyDataPiece) -> Result<(), OutputError> {
    let vtk = Vtk {
        version: Version::new_xml(1, 0),
        title: String::from(title),
        byte_order: ByteOrder::LittleEndian,
        file_path: None,
        data: DataSet::inline(piece),
    };
    let file = File::create(path).map_err(io_err(path))?;
    let mut w = BufWriter::new(file);
    vtk.write_xml(&mut w).map_err(|e| OutputError::Vtk {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    w.flush().map_err(io_err(path))
}

/// File name of the frame written after `step` steps: `particles_<step, 10 digits>.vtp`.
pub fn frame_file_name(step: u64) -> String {
    format!("particles_{step:010}.vtp")
}

/// Writes one VTK XML PolyData file (`.vtp`) of the particles in `frame` to `path`.
pub fn write_vtp(path: &Path, frame: &ParticleFrame) -> Result<(), OutputError> {
    let n = frame.id.len();
    let flat = |v: &[[f64; 3]]| -> Vec<f64> { v.iter().flat_map(|x| x.iter().copied()).collect() };
    let scalars = |name: &str, data: IOBuffer| {
        Attribute::DataArray(DataArray {
            name: name.into(),
            elem: ElementType::Scalars {
                num_comp: 1,
                lookup_table: None,
            },
            data,
        })
    };
    let vectors = |name: &str, v: &[[f64; 3]]| {
        Attribute::DataArray(DataArray::vectors(name).with_data(flat(v)))
    };
    let point = vec![
        scalars("id", IOBuffer::from(frame.id.clone())),
        scalars("radius", IOBuffer::from(frame.radius.clone())),
        vectors("velocity", &frame.velocity),
        vectors("angular_velocity", &frame.angular_velocity),
        vectors("force", &frame.force),
        scalars("material", IOBuffer::from(frame.material.clone())),
    ];
    let piece = PolyDataPiece {
        points: IOBuffer::from(flat(&frame.position)),
        verts: Some(VertexNumbers::XML {
            connectivity: (0..n as u64).collect(),
            offsets: (1..=n as u64).collect(),
        }),
        data: Attributes {
            point,
            cell: Vec::new(),
        },
        ..Default::default()
    };
    write_polydata(path, "Demeter particles", piece)
}

/// A series of VTK frames in one folder, listed with their times \[s\] in `particles.pvd`.
///
/// The collection file is rewritten after every frame, so an interrupted run leaves a valid
/// series behind.
#[derive(Clone, Debug)]
pub struct VtkSeries {
    dir: PathBuf,
    /// (simulated time \[s\], particle file name relative to the folder)
    entries: Vec<(f64, String)>,
    /// true when the frames come with wall frames (`walls.pvd`)
    walls: bool,
}

impl VtkSeries {
    /// Starts a new series in `dir` (created if missing); an existing collection is replaced.
    pub fn create(dir: &Path) -> Result<VtkSeries, OutputError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        Ok(VtkSeries {
            dir: dir.to_path_buf(),
            entries: Vec::new(),
            walls: false,
        })
    }

    /// Continues the series in `dir` after a resume at time `t` \[s\]: frames of an existing
    /// `particles.pvd` before `t` are kept, the rest are dropped (the run writes them again, the
    /// frame at `t` included).
    pub fn resume(dir: &Path, t: f64) -> Result<VtkSeries, OutputError> {
        let mut s = VtkSeries::create(dir)?;
        s.walls = dir.join(WALLS_PVD_NAME).exists();
        let pvd = dir.join(PVD_NAME);
        let text = match std::fs::read_to_string(&pvd) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(s),
            Err(e) => return Err(io_err(&pvd)(e)),
        };
        for line in text.lines().filter(|l| l.contains("<DataSet")) {
            let (Some(ts), Some(file)) = (attr(line, "timestep"), attr(line, "file")) else {
                continue;
            };
            let time: f64 = ts.parse().map_err(|_| OutputError::Layout {
                path: pvd.clone(),
                reason: format!("timestep \"{ts}\" is not a number"),
            })?;
            if time < t {
                s.entries.push((time, file.to_string()));
            }
        }
        Ok(s)
    }

    /// Frames listed so far.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when no frame has been listed.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Writes the frame after `step` steps at simulated time `time` \[s\] (with its wall frame
    /// when `walls` has triangles) and updates the collections; returns the particle frame's
    /// path.
    pub fn write_frame(
        &mut self,
        step: u64,
        time: f64,
        frame: &ParticleFrame,
        walls: &WallFrame,
    ) -> Result<PathBuf, OutputError> {
        let name = frame_file_name(step);
        let path = self.dir.join(&name);
        write_vtp(&path, frame)?;
        if !walls.triangles.is_empty() {
            write_walls_vtp(&self.dir.join(wall_file_name(&name)), walls)?;
            self.walls = true;
        }
        self.entries.retain(|(_, f)| *f != name);
        self.entries.push((time, name));
        self.write_pvd()?;
        Ok(path)
    }

    fn write_pvd(&self) -> Result<(), OutputError> {
        let collection = |name: &str, file: &dyn Fn(&str) -> String| {
            let path = self.dir.join(name);
            let mut s = String::from(
                "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
            );
            for (t, f) in &self.entries {
                s.push_str(&format!(
                    "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{}\"/>\n",
                    file(f)
                ));
            }
            s.push_str("  </Collection>\n</VTKFile>\n");
            std::fs::write(&path, s).map_err(io_err(&path))
        };
        collection(PVD_NAME, &|f| f.to_string())?;
        if self.walls {
            collection(WALLS_PVD_NAME, &wall_file_name)?;
        }
        Ok(())
    }
}

/// The value of `name="…"` in one XML tag line.
fn attr<'a>(line: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = line.find(&key)? + key.len();
    let len = line[start..].find('"')?;
    Some(&line[start..start + len])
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
pub struct EnergyCsv {
    path: PathBuf,
    writer: csv::Writer<File>,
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
        };
        out.record(csv_header(sim))?;
        Ok(out)
    }

    /// Continues `path` after a resume at time `t` \[s\]: rows of an existing file before `t`
    /// are kept (the rest are dropped; the run writes them again, the row at `t` included);
    /// without an existing file this is [`EnergyCsv::create`]. Fails if the existing header does
    /// not match.
    pub fn resume(path: &Path, sim: &Simulation, t: f64) -> Result<EnergyCsv, OutputError> {
        let csv_err = |source| OutputError::Csv {
            path: path.to_path_buf(),
            source,
        };
        let mut rdr = match csv::ReaderBuilder::new().has_headers(false).from_path(path) {
            Ok(r) => r,
            Err(e) => {
                let missing = matches!(e.kind(), csv::ErrorKind::Io(io) if io.kind() == std::io::ErrorKind::NotFound);
                return if missing {
                    EnergyCsv::create(path, sim)
                } else {
                    Err(csv_err(e))
                };
            }
        };
        let header = csv_header(sim);
        let mut kept: Vec<csv::StringRecord> = Vec::new();
        for (i, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(csv_err)?;
            if i == 0 {
                if rec.iter().ne(header.iter().map(String::as_str)) {
                    return Err(OutputError::Layout {
                        path: path.to_path_buf(),
                        reason: "the existing header does not match this scene's columns; remove the file or choose another output folder".into(),
                    });
                }
                continue;
            }
            let time: f64 =
                rec.get(0)
                    .and_then(|s| s.parse().ok())
                    .ok_or_else(|| OutputError::Layout {
                        path: path.to_path_buf(),
                        reason: format!("row {}: time_s is not a number", i + 1),
                    })?;
            if time < t {
                kept.push(rec);
            }
        }
        let mut out = EnergyCsv::create(path, sim)?;
        for rec in &kept {
            out.writer.write_record(rec).map_err(csv_err)?;
        }
        Ok(out)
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
        self.record(row)
    }

    /// Flushes buffered rows to the file.
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.writer.flush().map_err(io_err(&self.path))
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

//! VTK frames for ParaView and a ParaView collection (`.pvd`) that gives each frame its
//! simulated time (feature `cli`).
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
//! the wall surfaces as triangles at their pose of that frame (a box as its six faces, an
//! infinite plane as its part inside the domain, or where the domain is open, around the
//! particles and the pouring regions), with the cell arrays `wall` (handle, UInt16) and `wall_force` (the
//! particles' force on that wall [N], 3 components).
//!
//! ```
//! use demeter::io::VtkSeries;
//! use demeter::scene::Scene;
//! let dir = std::env::temp_dir().join(format!("demeter-vtk-doc-{}", std::process::id()));
//! let scene = Scene::from_str(demeter::scene::DEFAULT_SCENE, "default.toml").unwrap();
//! let mut sim = scene.build().unwrap();
//! sim.run_steps(2).unwrap();
//! let mut vtk = VtkSeries::create(&dir).unwrap();
//! vtk.write_frame(sim.steps(), sim.time(), &sim.frame(), &sim.wall_frame()).unwrap();
//! assert!(dir.join("particles.pvd").exists() && dir.join("walls.pvd").exists());
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```

use super::output::{OutputError, io_err};
use crate::pipeline::{ParticleFrame, WallFrame};
use std::io::Write;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataArray, DataSet, ElementType, IOBuffer, PolyDataPiece,
    Version, VertexNumbers, Vtk,
};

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
    // through a temporary file and a rename: a killed run never leaves a torn frame
    let mut vtk_failure = None;
    super::replace_file(path, false, |w| {
        vtk.write_xml(w).map_err(|e| {
            let reason = e.to_string();
            vtk_failure = Some(reason.clone());
            std::io::Error::other(reason)
        })
    })
    .map_err(|e| match vtk_failure.take() {
        Some(reason) => OutputError::Vtk {
            path: path.to_path_buf(),
            reason,
        },
        None => io_err(path)(e),
    })
}

/// File name of the frame written after `step` steps: `particles_<step, 10 digits>.vtp`.
pub fn frame_file_name(step: u64) -> String {
    format!("particles_{step:010}.vtp")
}

/// File name of rank `rank`'s piece of the frame after `step` steps in a decomposed run:
/// `particles_<step>_r<rank>.vtp`.
pub fn piece_file_name(step: u64, rank: usize) -> String {
    format!("particles_{step:010}_r{rank}.vtp")
}

/// File name of the parallel frame that joins the pieces: `particles_<step>.pvtp`.
pub fn parallel_file_name(step: u64) -> String {
    format!("particles_{step:010}.pvtp")
}

/// Writes the parallel PolyData file (`.pvtp`) joining the `ranks` pieces of the frame after
/// `step` steps (the arrays are those of [`write_vtp`]).
fn write_pvtp(path: &Path, step: u64, ranks: usize) -> Result<(), OutputError> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PPolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <PPolyData GhostLevel=\"0\">\n    <PPointData>\n",
    );
    for (ty, name, comps) in [
        ("UInt64", "id", 1),
        ("Float64", "radius", 1),
        ("Float64", "velocity", 3),
        ("Float64", "angular_velocity", 3),
        ("Float64", "force", 3),
        ("UInt16", "material", 1),
    ] {
        s.push_str(&format!(
            "      <PDataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\"/>\n"
        ));
    }
    s.push_str("    </PPointData>\n    <PPoints>\n      <PDataArray type=\"Float64\" NumberOfComponents=\"3\"/>\n    </PPoints>\n");
    for rank in 0..ranks {
        s.push_str(&format!(
            "    <Piece Source=\"{}\"/>\n",
            piece_file_name(step, rank)
        ));
    }
    s.push_str("  </PPolyData>\n</VTKFile>\n");
    super::replace_file(path, false, |w| w.write_all(s.as_bytes())).map_err(io_err(path))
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
/// The collection file is replaced after every frame (a temporary file renamed over it, as
/// every frame is written), so a killed run leaves a valid series listing every frame on disk.
#[derive(Clone, Debug)]
pub struct VtkSeries {
    dir: PathBuf,
    /// (simulated time \[s\], particle file name relative to the folder)
    entries: Vec<(f64, String)>,
    /// true when the frames come with wall frames (`walls.pvd`)
    walls: bool,
    /// `(rank, ranks)` of a decomposed run: each rank writes its particles as one piece and
    /// rank 0 the `.pvtp` that joins them (and the walls and collections)
    pieces: Option<(usize, usize)>,
}

impl VtkSeries {
    /// Starts a new series in `dir` (created if missing); an existing collection is replaced.
    pub fn create(dir: &Path) -> Result<VtkSeries, OutputError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        Ok(VtkSeries {
            dir: dir.to_path_buf(),
            entries: Vec::new(),
            walls: false,
            pieces: None,
        })
    }

    /// Writes the frames of rank `rank` of `ranks` as pieces (see [`piece_file_name`]); rank 0
    /// joins them in a `.pvtp` per frame, which the collection lists, so ParaView opens the
    /// ranks' particles as one data set.
    pub fn set_pieces(&mut self, rank: usize, ranks: usize) {
        self.pieces = (ranks > 1).then_some((rank, ranks));
    }

    /// Continues the series in `dir` after a resume at time `t` \[s\]: frames of an existing
    /// `particles.pvd` before `t` are kept, the rest are dropped (the run writes them again, the
    /// frame at `t` included).
    pub fn resume(dir: &Path, t: f64) -> Result<VtkSeries, OutputError> {
        let mut s = VtkSeries::create(dir)?;
        s.walls = dir.join(WALLS_PVD_NAME).exists();
        let pvd = dir.join(PVD_NAME);
        let text = match super::read_bounded_text(&pvd, super::SCENE_FILE_LIMIT * 64) {
            Ok(t) => t,
            Err(super::ReadError::Io(e)) if e.kind() == std::io::ErrorKind::NotFound => {
                return Ok(s);
            }
            Err(e) => {
                return Err(OutputError::Layout {
                    path: pvd,
                    reason: e.to_string(),
                });
            }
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
        if let Some((rank, ranks)) = self.pieces {
            write_vtp(&self.dir.join(piece_file_name(step, rank)), frame)?;
            if rank != 0 {
                return Ok(self.dir.join(piece_file_name(step, rank)));
            }
            let name = parallel_file_name(step);
            let path = self.dir.join(&name);
            write_pvtp(&path, step, ranks)?;
            if !walls.triangles.is_empty() {
                write_walls_vtp(
                    &self.dir.join(wall_file_name(&frame_file_name(step))),
                    walls,
                )?;
                self.walls = true;
            }
            self.entries.retain(|(_, f)| *f != name);
            self.entries.push((time, name));
            self.write_pvd()?;
            return Ok(path);
        }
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
            super::replace_file(&path, false, |w| w.write_all(s.as_bytes())).map_err(io_err(&path))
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

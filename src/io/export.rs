//! `demeter export`: the particles of a checkpoint of any run as a CSV table or a VTK file.
//!
//! The CSV has one row per particle, ordered by stable id, with the columns
//! `id, x_m, y_m, z_m, vx_m_s, vy_m_s, vz_m_s, wx_rad_s, wy_rad_s, wz_rad_s, radius_m, mass_kg,
//! material` (the material's name; 2-D states have z = 0 and spin about z only). Numbers are
//! written in the shortest form that reads back to the same bits.

use super::{OutputError, io_err};
use crate::pipeline::{CheckpointState, ParticleFrame, read_checkpoint_state_file};
use std::io::Write;
use std::path::Path;

/// The particles of a checkpoint: their frame (3-D components, by stable id), the names of
/// the materials by index, and the dimension of the state.
#[derive(Clone, Debug, PartialEq)]
pub struct StateExport {
    /// the particles
    pub frame: ParticleFrame,
    /// material names by index
    pub materials: Vec<String>,
    /// 2 or 3
    pub dim: usize,
    /// simulated time of the state [s]
    pub time: f64,
}

/// Error exporting a checkpoint.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// the checkpoint could not be read
    #[error("{path}: {source}")]
    Checkpoint {
        /// the checkpoint file
        path: std::path::PathBuf,
        /// why
        source: crate::pipeline::CheckpointError,
    },
    /// an output could not be written
    #[error("{0}")]
    Output(#[from] OutputError),
}

/// Reads the particles of the checkpoint at `path`.
pub fn read_state_export(path: &Path) -> Result<StateExport, ExportError> {
    let ck = |source| ExportError::Checkpoint {
        path: path.to_path_buf(),
        source,
    };
    Ok(match read_checkpoint_state_file(path).map_err(ck)? {
        CheckpointState::Planar(s) => StateExport {
            frame: ParticleFrame::of(&s.particles),
            materials: s.material_names.clone(),
            dim: 2,
            time: s.time,
        },
        CheckpointState::Spatial(s) => StateExport {
            frame: ParticleFrame::of(&s.particles),
            materials: s.material_names.clone(),
            dim: 3,
            time: s.time,
        },
    })
}

/// Shortest text that reads back as exactly `x` (−0 written as 0).
fn num(x: f64) -> String {
    (x + 0.0).to_string()
}

/// Writes the particles of `e` as CSV to `path` (columns in the module docs).
pub fn write_state_csv(path: &Path, e: &StateExport) -> Result<(), OutputError> {
    let file = std::fs::File::create(path).map_err(io_err(path))?;
    let mut w = std::io::BufWriter::new(file);
    let f = &e.frame;
    let mut text = String::from(
        "id,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s,radius_m,mass_kg,material\n",
    );
    for i in 0..f.id.len() {
        let m = f.material[i] as usize;
        let name = e
            .materials
            .get(m)
            .map_or_else(|| m.to_string(), Clone::clone);
        let mut row = vec![f.id[i].to_string()];
        for v in [f.position[i], f.velocity[i], f.angular_velocity[i]] {
            row.extend(v.iter().map(|&x| num(x)));
        }
        row.push(num(f.radius[i]));
        row.push(num(f.mass[i]));
        row.push(if name.contains([',', '"', '\n']) {
            format!("\"{}\"", name.replace('"', "\"\""))
        } else {
            name
        });
        text.push_str(&row.join(","));
        text.push('\n');
    }
    w.write_all(text.as_bytes()).map_err(io_err(path))?;
    w.flush().map_err(io_err(path))
}

//! Writes an `.fmu`: `modelDescription.xml`, the shared library under the platform folder
//! (`binaries/linux64/` for FMI 2, `binaries/x86_64-linux/` for FMI 3, named after the model
//! identifier), and the scene with the files it names in `resources/` (the scene as
//! `resources/scene.toml`).

use crate::model::DEFAULT_SCENE_FILE;
use crate::xml::{FmiVersion, ModelInfo, model_description};
use demeter::scene::Scene;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Error packing an FMU.
#[derive(Debug, thiserror::Error)]
pub enum PackError {
    /// the scene does not load or declares a bad interface
    #[error("{0}")]
    Scene(String),
    /// a file could not be read or written
    #[error("{path}: {reason}")]
    Io {
        /// the file
        path: PathBuf,
        /// why
        reason: String,
    },
    /// the shared library was not found
    #[error("the FMU library {0} is missing: build it with `cargo build --release -p demeter-fmu`")]
    NoLibrary(PathBuf),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> PackError + '_ {
    move |e| PackError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A model identifier from a scene name: letters, digits and `_`, not starting with a digit.
pub fn identifier(name: &str) -> String {
    let mut s: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if s.is_empty() || s.starts_with(|c: char| c.is_ascii_digit()) {
        s.insert(0, 'm');
    }
    s
}

/// Files a scene names (meshes, CSV tables), relative to its folder.
fn scene_files(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let l = line.split('#').next().unwrap_or("");
        if let Some((k, v)) = l.split_once('=') {
            let k = k.trim();
            if (k == "file" || k.ends_with(".file") || l.contains("{ file"))
                && let Some(start) = v.find('"')
                && let Some(len) = v[start + 1..].find('"')
            {
                out.push(v[start + 1..start + 1 + len].to_string());
            }
        }
    }
    out
}

/// Packs `scene_path` with the shared library `library` into `out` for FMI `version`.
pub fn build_fmu(
    scene_path: &Path,
    library: &Path,
    out: &Path,
    version: FmiVersion,
) -> Result<(), PackError> {
    let text = std::fs::read_to_string(scene_path).map_err(io(scene_path))?;
    let scene = Scene::load(scene_path).map_err(|e| PackError::Scene(e.to_string()))?;
    let ports = demeter::coupling::ports(&scene).map_err(|e| PackError::Scene(e.to_string()))?;
    if ports.is_empty() {
        return Err(PackError::Scene(format!(
            "{}: the scene declares no [cosim] inputs, outputs or parameters",
            scene_path.display()
        )));
    }
    // the step size: one coupling window (or one DEM step)
    let sim = scene.build().map_err(|e| PackError::Scene(e.to_string()))?;
    let window = sim.dt() * sim.machine().map_or(1, |m| m.substeps) as f64;
    let id = identifier(&scene.name());
    let info = ModelInfo {
        identifier: id.clone(),
        description: format!("Demeter DEM scene {}", scene.name()),
        guid: crate::guid_of(text.as_bytes()),
        stop_time: scene.file.simulation.duration,
        step_size: window,
    };
    let xml = model_description(version, &info, &ports);
    if !library.is_file() {
        return Err(PackError::NoLibrary(library.to_path_buf()));
    }
    let lib = stripped(library)?;
    let file = std::fs::File::create(out).map_err(io(out))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let zerr = |e: zip::result::ZipError| PackError::Io {
        path: out.to_path_buf(),
        reason: e.to_string(),
    };
    let mut put = |name: &str, bytes: &[u8]| -> Result<(), PackError> {
        zip.start_file(name, opts).map_err(zerr)?;
        zip.write_all(bytes).map_err(io(out))
    };
    put("modelDescription.xml", xml.as_bytes())?;
    let platform = match version {
        FmiVersion::V2 => "linux64",
        FmiVersion::V3 => "x86_64-linux",
    };
    put(&format!("binaries/{platform}/{id}.so"), &lib)?;
    put(&format!("resources/{DEFAULT_SCENE_FILE}"), text.as_bytes())?;
    let base = scene_path.parent().unwrap_or(Path::new("."));
    for f in scene_files(&text) {
        let rel = crate::model::check_scene_name(&f).map_err(|_| {
            PackError::Scene(format!(
                "{f}: files a packed scene names must be relative, without '..'"
            ))
        })?;
        let bytes = std::fs::read(base.join(&rel)).map_err(io(&base.join(&rel)))?;
        put(&format!("resources/{}", rel.display()), &bytes)?;
    }
    zip.finish().map_err(zerr)?;
    Ok(())
}

/// The library's bytes without debug information when binutils' `strip` is at hand (an FMU
/// of a release build with debug info would carry ~70 MB it does not need), else as built.
fn stripped(library: &Path) -> Result<Vec<u8>, PackError> {
    let tmp = std::env::temp_dir().join(format!(
        "demeter-fmu-{}-{}.so",
        std::process::id(),
        library.metadata().map(|m| m.len()).unwrap_or_default()
    ));
    let ok = std::process::Command::new("strip")
        .arg("--strip-debug")
        .arg("-o")
        .arg(&tmp)
        .arg(library)
        .status()
        .is_ok_and(|s| s.success());
    let bytes = if ok {
        std::fs::read(&tmp).map_err(io(&tmp))
    } else {
        std::fs::read(library).map_err(io(library))
    };
    let _ = std::fs::remove_file(&tmp);
    bytes
}

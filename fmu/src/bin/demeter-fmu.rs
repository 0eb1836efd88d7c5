//! `demeter-fmu build SCENE -o NAME.fmu [--fmi 2|3]`: packs a scene as an FMI co-simulation
//! FMU (also reached as `demeter fmu build …`). The shared library is taken from beside this
//! executable (`libdemeter_fmu.so` of the same build) unless `--library` names one.

use demeter_fmu::pack::build_fmu;
use demeter_fmu::xml::FmiVersion;
use std::path::PathBuf;
use std::process::ExitCode;

fn usage() -> ExitCode {
    eprintln!("usage: demeter-fmu build SCENE -o NAME.fmu [--fmi 2|3] [--library LIB.so]");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) != Some("build") {
        return usage();
    }
    let (mut scene, mut out, mut fmi, mut lib) = (None, None, FmiVersion::V2, None);
    let mut it = args[1..].iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-o" | "--out" => out = it.next().map(PathBuf::from),
            "--fmi" => {
                fmi = match it.next().map(String::as_str) {
                    Some("2") => FmiVersion::V2,
                    Some("3") => FmiVersion::V3,
                    _ => return usage(),
                }
            }
            "--library" => lib = it.next().map(PathBuf::from),
            s if scene.is_none() && !s.starts_with('-') => scene = Some(PathBuf::from(s)),
            _ => return usage(),
        }
    }
    let (Some(scene), Some(out)) = (scene, out) else {
        return usage();
    };
    let lib = lib.unwrap_or_else(|| {
        std::env::current_exe()
            .ok()
            .and_then(|p| p.parent().map(|d| d.join("libdemeter_fmu.so")))
            .unwrap_or_else(|| PathBuf::from("libdemeter_fmu.so"))
    });
    match build_fmu(&scene, &lib, &out, fmi) {
        Ok(()) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

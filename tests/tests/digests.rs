//! Nothing moves: every shipped scene, every digest test scene and a set of variants (other laws,
//! integrators, thread counts) give the same state digest after a fixed number of steps as they
//! did when the digests were recorded (`tests/digests.txt`). A refactor must keep them bit for
//! bit; an intended change of results re-records them with `DEMETER_BLESS=1` and says why in the
//! commit.
//!
//! The digest ([`demeter::Simulation::state_digest`]) covers positions, velocities, spins, liquid,
//! contact history, clumps, walls and rapier bodies, independent of slot order.

use demeter::scene::Scene;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Steps of each case (or fewer, its duration); the digest is taken after half of them and after all.
const STEPS: u64 = 5000;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Text edits applied to a scene file: (from, to).
type Edits = Vec<(&'static str, &'static str)>;

/// (case name, scene path, edits)
fn cases() -> Vec<(String, PathBuf, Edits)> {
    let mut out = Vec::new();
    let mut files: Vec<PathBuf> = Vec::new();
    for dir in ["scenes", "tests/scenes/digest"] {
        let mut v: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .expect("scene folder")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        v.sort();
        files.extend(v);
    }
    files.push(root().join("tests/fmu/plate_press.toml"));
    for f in files {
        let name = f.file_stem().unwrap().to_string_lossy().to_string();
        out.push((name, f, vec![]));
    }
    let s = |n: &str| root().join("scenes").join(n);
    let variants: [(&str, &str, Edits); 9] = [
        (
            "default+threads2",
            "default.toml",
            vec![("seed = 7", "seed = 7\nthreads = 2")],
        ),
        (
            "default+linear_stiffness",
            "default.toml",
            vec![
                (
                    "normal = \"hertz\"",
                    "normal = \"linear\"\nkn = 300.0\nks = 100.0\nbeta = 1.0e-4",
                ),
                ("damping = \"restitution\"", "damping = \"stiffness\""),
            ],
        ),
        (
            "default+walton_braun",
            "default.toml",
            vec![(
                "normal = \"hertz\"",
                "normal = \"walton_braun\"\nkn = 300.0\nks = 100.0",
            )],
        ),
        (
            "default+explicit_euler",
            "default.toml",
            vec![("\"velocity_verlet\"", "\"explicit_euler\"")],
        ),
        (
            "dry_decline_20+elastic_plastic",
            "dry_decline_20.toml",
            vec![("\"constant_torque\"", "\"elastic_plastic_spring\"")],
        ),
        (
            "wet_decline_20+threads2",
            "wet_decline_20.toml",
            vec![("[simulation]", "[simulation]\nthreads = 2")],
        ),
        (
            "reference_bed+threads2",
            "reference_bed.toml",
            vec![("[simulation]", "[simulation]\nthreads = 2")],
        ),
        (
            "pear_drop+threads2",
            "pear_drop.toml",
            vec![("[simulation]", "[simulation]\nthreads = 2")],
        ),
        (
            "hopper+no_friction",
            "hopper.toml",
            vec![("tangential = \"spring\"", "tangential = \"none\"")],
        ),
    ];
    for (name, file, edits) in variants {
        out.push((name.to_string(), s(file), edits));
    }
    out
}

fn digests_of(path: &Path, edits: &[(&str, &str)]) -> [u64; 2] {
    let mut text = std::fs::read_to_string(path).expect("scene");
    for (from, to) in edits {
        assert!(
            text.contains(from),
            "{}: no `{from}` to edit",
            path.display()
        );
        text = text.replacen(from, to, 1);
    }
    // the scene keeps its own folder, so relative mesh and CSV paths resolve
    let tmp = path.with_file_name(format!(
        ".digest-{}-{}.toml",
        std::process::id(),
        path.file_stem().unwrap().to_string_lossy()
    ));
    std::fs::write(&tmp, &text).expect("write scene");
    let scene = Scene::load(&tmp);
    let _ = std::fs::remove_file(&tmp);
    let scene = scene.unwrap_or_else(|e| panic!("{e}"));
    let (mut sim, info) = scene
        .build_with_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    // a short scene (the seed's two discs: 50 steps) runs its own duration
    let steps = STEPS.min((scene.file.simulation.duration / info.dt).floor() as u64);
    sim.run_steps(steps / 2)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let a = sim.state_digest();
    sim.run_steps(steps - steps / 2)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    [a, sim.state_digest()]
}

fn golden_path() -> PathBuf {
    root().join("tests/digests.txt")
}

#[test]
fn every_scene_gives_the_recorded_state_digests() {
    let mut got = BTreeMap::new();
    for (name, path, edits) in cases() {
        let d = digests_of(&path, &edits);
        eprintln!("{name}: {:016x} {:016x}", d[0], d[1]);
        got.insert(name, d);
    }
    if std::env::var_os("DEMETER_BLESS").is_some() {
        let mut s = String::from(
            "# State digests after half and all of min(5000, duration/dt) steps (tests/tests/digests.rs); re-record with DEMETER_BLESS=1\n",
        );
        for (k, d) in &got {
            s.push_str(&format!("{k} {:016x} {:016x}\n", d[0], d[1]));
        }
        std::fs::write(golden_path(), s).expect("write digests");
        return;
    }
    let text = std::fs::read_to_string(golden_path()).expect("tests/digests.txt");
    let mut want = BTreeMap::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let f: Vec<&str> = line.split_whitespace().collect();
        let h = |s: &str| u64::from_str_radix(s, 16).expect("hex digest");
        want.insert(f[0].to_string(), [h(f[1]), h(f[2])]);
    }
    let mut bad = Vec::new();
    for (k, d) in &got {
        match want.get(k) {
            Some(w) if w == d => {}
            Some(w) => bad.push(format!(
                "{k}: recorded {:016x} {:016x}, now {:016x} {:016x}",
                w[0], w[1], d[0], d[1]
            )),
            None => bad.push(format!("{k}: no recorded digest")),
        }
    }
    for k in want.keys().filter(|k| !got.contains_key(*k)) {
        bad.push(format!("{k}: recorded but no longer run"));
    }
    assert!(bad.is_empty(), "state digests changed:\n{}", bad.join("\n"));
}

/// The digest sees a one-ulp change of one particle's velocity and of one contact's history,
/// so the test above can fail.
#[test]
fn the_digest_sees_a_one_ulp_change() {
    let text = std::fs::read_to_string(root().join("scenes/default.toml")).expect("scene");
    let mut sim = Scene::from_str(&text, "default.toml")
        .unwrap()
        .build()
        .unwrap();
    sim.run_steps(2000).unwrap();
    let d0 = sim.state_digest();
    let mut other = sim.clone();
    if let demeter::pipeline::Simulation::Spatial(w) = &mut other {
        let v = &mut w.state.particles.velocity[17];
        v.x = f64::from_bits(v.x.to_bits() + 1);
    }
    assert_ne!(other.state_digest(), d0, "velocity ulp");
    let mut other = sim.clone();
    if let demeter::pipeline::Simulation::Spatial(w) = &mut other {
        let h = w
            .state
            .neighbors
            .history
            .shear
            .iter_mut()
            .find(|h| h.norm_squared() > 0.0)
            .expect("a touching pair after 2000 steps");
        h.x = f64::from_bits(h.x.to_bits() + 1);
    }
    assert_ne!(other.state_digest(), d0, "history ulp");
    assert_eq!(
        sim.state_digest(),
        d0,
        "the digest is a pure function of the state"
    );
}

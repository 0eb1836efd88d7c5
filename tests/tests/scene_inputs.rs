//! Particle inputs of scene files: CSV files (relative to the scene), lattices and random
//! packings.

use demeter::scene::{Scene, SceneError};
use demeter_tests::build;

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("demeter-scene-inputs-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

const CSV_SCENE: &str = r#"
[simulation]
duration = 0.01
dt = 1e-5
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
[[materials]]
name = "glass"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "csv"
material = "glass"
file = "beads.csv"
"#;

#[test]
fn csv_particles_load_positions_radii_velocities_and_spins_relative_to_the_scene() {
    let dir = temp_dir("ok");
    std::fs::write(
        dir.join("beads.csv"),
        "x,y,z,radius,vx,vy,vz,wx,wy,wz\n\
         # a comment line\n\
         0.0, 0.0, 0.01, 0.001, 0.5, 0, 0, 0, 0, 10\n\
         0.01,0.0,0.01,0.002,0,0,-1,0,0,0\n",
    )
    .expect("write csv");
    std::fs::write(dir.join("scene.toml"), CSV_SCENE).expect("write scene");
    let scene = Scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    let sim = scene.build().unwrap_or_else(|e| panic!("{e}"));
    let f = sim.frame();
    assert_eq!(f.id.len(), 2);
    assert_eq!(f.position[1], [0.01, 0.0, 0.01]);
    assert_eq!(f.radius, vec![0.001, 0.002]);
    assert_eq!(f.velocity[0], [0.5, 0.0, 0.0]);
    assert_eq!(f.velocity[1], [0.0, 0.0, -1.0]);
    assert_eq!(f.angular_velocity[0], [0.0, 0.0, 10.0]);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn csv_with_a_wrong_column_count_names_the_file_and_line() {
    let dir = temp_dir("bad");
    std::fs::write(dir.join("beads.csv"), "0,0,0.01,0.001\n0,0,0.01\n").expect("write csv");
    std::fs::write(dir.join("scene.toml"), CSV_SCENE).expect("write scene");
    let scene = Scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    let err = scene.build().expect_err("a 3-column row must be refused");
    let msg = err.to_string();
    eprintln!("{msg}");
    assert!(matches!(err, SceneError::Invalid { .. }));
    assert!(
        msg.contains("particles[0].file") && msg.contains("beads.csv") && msg.contains("line 2")
    );
    assert_eq!(msg.lines().count(), 1);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn missing_csv_file_is_an_error_naming_it() {
    let dir = temp_dir("missing");
    std::fs::write(dir.join("scene.toml"), CSV_SCENE).expect("write scene");
    let scene = Scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    let msg = scene.build().expect_err("no csv file").to_string();
    assert!(msg.contains("beads.csv"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn random_packing_is_non_overlapping_inside_its_region_and_seeded() {
    let text = r#"
[simulation]
duration = 0.01
seed = 5
[contact]
normal = "hertz"
[[materials]]
name = "g"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "random"
material = "g"
count = 500
radius_range = [0.0008, 0.0012]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
"#;
    let (a, _) = build(text, "rand.toml");
    let (b, _) = build(text, "rand.toml");
    let (fa, fb) = (a.frame(), b.frame());
    assert_eq!(fa.position, fb.position, "same seed, same packing");
    let n = fa.id.len();
    assert_eq!(n, 500);
    for i in 0..n {
        let (p, r) = (fa.position[i], fa.radius[i]);
        assert!((0.0008..=0.0012).contains(&r));
        for (k, &c) in p.iter().enumerate() {
            assert!(
                c - r >= 0.0 && c + r <= 0.03,
                "particle {i} axis {k} leaves the region"
            );
        }
        for j in i + 1..n {
            let q = fa.position[j];
            let d2: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum();
            assert!(
                d2.sqrt() >= r + fa.radius[j],
                "particles {i} and {j} overlap"
            );
        }
    }
    let other = build(&text.replace("seed = 5", "seed = 6"), "rand6.toml")
        .0
        .frame();
    assert_ne!(other.position, fa.position, "another seed, another packing");
}

#[test]
fn empty_csv_and_a_malformed_first_row_are_errors_with_file_lines() {
    let dir = temp_dir("edge");
    std::fs::write(dir.join("scene.toml"), CSV_SCENE).expect("write scene");
    let scene = Scene::load(&dir.join("scene.toml")).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("beads.csv"), "x,y,z,radius\n").expect("write csv");
    let msg = scene.build().expect_err("no particles").to_string();
    assert!(msg.contains("no particles"), "{msg}");
    // a first row with numbers is data, not a header: its bad field is reported, on the
    // file's own line number (the comment line counts)
    std::fs::write(dir.join("beads.csv"), "# beads\n0.0,0.0,x,0.001\n").expect("write csv");
    let msg = scene.build().expect_err("bad number").to_string();
    assert!(msg.contains("line 2"), "{msg}");
    std::fs::remove_dir_all(&dir).ok();
}

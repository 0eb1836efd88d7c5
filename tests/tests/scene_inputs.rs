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

/// Radii of a loose random packing of `count` grains drawn from `dist` (TOML inline table).
fn packed_radii(dist: &str, count: u32) -> Vec<f64> {
    let text = format!(
        r#"
[simulation]
duration = 0.01
seed = 9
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
count = {count}
distribution = {dist}
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.3]
"#
    );
    build(&text, "dist.toml").0.frame().radius
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    (
        m,
        (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
    )
}

#[test]
fn size_distributions_give_their_statistics() {
    // 4000 grains: the standard error of a mean is std/√4000 ≈ 1.6 % of std, so 2 % of the
    // mean and 5 % of the std are safe bounds
    let r = packed_radii(r#"{ kind = "normal", mean = 0.001, std = 0.0001 }"#, 4000);
    let (m, s) = mean_std(&r);
    eprintln!("normal: mean {m:.4e} m, std {s:.4e} m");
    assert!((m - 0.001).abs() < 0.02 * 0.001 && (s - 1e-4).abs() < 0.05 * 1e-4);
    assert!(
        r.iter().all(|&x| (0.0007..=0.0013).contains(&x)),
        "truncated at ±3 std"
    );

    let r = packed_radii(
        r#"{ kind = "lognormal", median = 0.001, sigma = 0.2 }"#,
        4000,
    );
    let mut sorted = r.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let (ml, sl) = mean_std(&r.iter().map(|x| x.ln()).collect::<Vec<_>>());
    eprintln!("lognormal: median {median:.4e} m, σ(ln r) {sl:.4}");
    assert!((median - 0.001).abs() < 0.02 * 0.001 && (sl - 0.2).abs() < 0.05 * 0.2);
    assert!((ml - 0.001f64.ln()).abs() < 0.01);

    // sieve: mass fractions 0.5 / 0.5 of radii 1 mm and 2 mm → number ratio 8 : 1
    let r = packed_radii(
        r#"{ kind = "sieve", radii = [0.001, 0.002], mass_fractions = [0.5, 0.5] }"#,
        4000,
    );
    let big: f64 = r.iter().filter(|&&x| x > 0.0015).map(|x| x.powi(3)).sum();
    let all: f64 = r.iter().map(|x| x.powi(3)).sum();
    eprintln!("sieve: mass fraction of the 2 mm class {:.4}", big / all);
    // the class count is binomial with p = 1/9: its relative standard error ≈ 4.7 %, and the
    // mass fraction of the class moves by about half of that
    assert!(
        (big / all - 0.5).abs() < 0.05,
        "mass fraction {}",
        big / all
    );
}

#[test]
fn bad_distributions_are_refused_naming_the_key() {
    let text = |dist: &str| {
        format!(
            "[simulation]\nduration = 0.01\n[contact]\nnormal = \"hertz\"\n[[materials]]\nname = \"g\"\nyoungs_modulus = 1e7\ndensity = 2500.0\nrestitution = 0.5\nfriction = 0.5\n[[particles]]\nkind = \"random\"\nmaterial = \"g\"\ncount = 10\ndistribution = {dist}\nmin = [0.0, 0.0, 0.0]\nmax = [0.1, 0.1, 0.1]\n"
        )
    };
    for (dist, key) in [
        (
            r#"{ kind = "normal", mean = 0.001, std = -1.0 }"#,
            "distribution.std",
        ),
        (
            r#"{ kind = "sieve", radii = [0.001], mass_fractions = [0.5, 0.5] }"#,
            "mass_fractions",
        ),
        (
            r#"{ kind = "uniform", min = 0.002, max = 0.001 }"#,
            "distribution.max",
        ),
        (r#"{ kind = "gamma", shape = 2.0 }"#, "distribution"),
    ] {
        let msg = demeter_tests::try_build(&text(dist), "bad_dist.toml")
            .err()
            .unwrap_or_else(|| panic!("{dist} was accepted"))
            .to_string();
        assert!(
            msg.contains(key) && msg.lines().count() == 1,
            "{dist}: {msg}"
        );
    }
}

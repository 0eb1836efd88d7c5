//! Moving walls: motion tables (inline and from a CSV file), a drum spinning about its own
//! axis, and the errors for bad motion input.

use demeter_tests::{build, rel_err, try_build};
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("wall_motion_{name}"));
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// A sphere resting on a square plate that a motion table lifts by 10 mm between 0.1 s and
/// 0.6 s; `motion` is the plate's motion key.
fn lift(motion: &str) -> String {
    format!(
        r#"
[simulation]
duration = 0.8
dt = 2e-5
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.3
friction = 0.5
[[particles]]
kind = "list"
material = "m"
entries = [ {{ position = [0.0, 0.0, 0.00499], radius = 0.005 }} ]
[[walls]]
kind = "rect"
name = "plate"
material = "m"
corner = [-0.05, -0.05, 0.0]
edge_u = [0.1, 0.0, 0.0]
edge_v = [0.0, 0.1, 0.0]
{motion}
"#
    )
}

fn z_history(text: &str) -> Vec<f64> {
    let (mut sim, _) = build(text, "lift.toml");
    (0..40_000)
        .map(|_| {
            sim.step().unwrap_or_else(|e| panic!("{e}"));
            sim.frame().position[0][2]
        })
        .collect()
}

#[test]
fn motion_table_from_a_file_matches_the_inline_table_and_lifts_the_sphere() {
    let dir = scratch("table");
    let csv = dir.join("lift.csv");
    std::fs::write(&csv, "t,dx,dy,dz\n0.0,0,0,0\n0.1,0,0,0\n0.6,0,0,0.01\n").unwrap();
    let inline = z_history(&lift(
        "motion = { times = [0.0, 0.1, 0.6], displacement = [[0, 0, 0], [0, 0, 0], [0, 0, 0.01]] }",
    ));
    let file = z_history(&lift(&format!(
        "motion = {{ file = \"{}\" }}",
        csv.display()
    )));
    assert_eq!(
        inline, file,
        "the two tables must give the same run, bit for bit"
    );
    let (z0, z1) = (inline[4_999], *inline.last().unwrap());
    eprintln!("sphere centre: {z0:.6} m before the lift, {z1:.6} m after it");
    // carried up by the plate: 10 mm, up to the change of the static overlap (none: same load)
    assert!((z1 - z0 - 0.01).abs() < 1e-6, "lifted by {}", z1 - z0);
}

#[test]
fn sphere_in_a_spinning_drum_spins_with_the_drum_surface() {
    // horizontal drum (axis y, R = 50 mm) turning at 2 rad/s about its own axis; a sphere
    // (r = 5 mm) at the bottom is driven by friction until its contact point moves with the
    // drum surface; with its centre at rest that is ω_s r = Ω R, ω_s = 20 rad/s
    let text = r#"
[simulation]
duration = 1.5
dt = "auto"
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.3
friction = 0.8
[[particles]]
kind = "list"
material = "m"
entries = [ { position = [0.0, 0.0, -0.04501], radius = 0.005 } ]
[[walls]]
kind = "cylinder"
name = "drum"
material = "m"
base = [0.0, -0.05, 0.0]
axis = [0.0, 0.1, 0.0]
radius = 0.05
side = "inside"
rotation = { axis = [0.0, 1.0, 0.0], omega = 2.0 }
"#;
    let (mut sim, info) = build(text, "drum.toml");
    // the sphere rocks about the bottom like a rolling pendulum (period ≈ 0.5 s) while it
    // rolls on the turning surface: measure the slip at its contact point and its mean spin
    sim.run_steps((0.5 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let n = (1.0 / info.dt).round() as u64;
    let (mut slip_max, mut spin_sum) = (0.0f64, 0.0);
    for _ in 0..n {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let f = sim.frame();
        let (c, v, w) = (f.position[0], f.velocity[0], f.angular_velocity[0]);
        // unit vector from the axis to the centre, in the x–z plane
        let l = (c[0] * c[0] + c[2] * c[2]).sqrt();
        let nrm = [c[0] / l, 0.0, c[2] / l];
        let p = [0.05 * nrm[0], 0.0, 0.05 * nrm[2]];
        let wall = [2.0 * p[2], 0.0, -2.0 * p[0]]; // Ω ŷ × p
        let arm = [0.005 * nrm[0], 0.0, 0.005 * nrm[2]];
        let spin = [
            w[1] * arm[2] - w[2] * arm[1],
            w[2] * arm[0] - w[0] * arm[2],
            w[0] * arm[1] - w[1] * arm[0],
        ];
        let rel: Vec<f64> = (0..3).map(|k| v[k] + spin[k] - wall[k]).collect();
        let rn: f64 = (0..3).map(|k| rel[k] * nrm[k]).sum();
        let slip = (0..3)
            .map(|k| (rel[k] - rn * nrm[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        slip_max = slip_max.max(slip);
        spin_sum += w[1];
    }
    let spin_mean = spin_sum / n as f64;
    eprintln!(
        "largest slip at the contact {slip_max:.2e} m/s (surface speed Ω R = 0.1 m/s); mean spin {spin_mean:.3} rad/s over 1 s (Ω R / r = 20)"
    );
    // rolling on the drum surface: the contact point moves with it (1 % of Ω R)
    assert!(slip_max < 1e-3, "{slip_max}");
    // averaged over about two swings the centre is at rest, so ω_s r = Ω R (5 %: the window
    // is not a whole number of swings)
    assert!(rel_err(spin_mean, 20.0) < 0.05, "{spin_mean}");
}

#[test]
fn bad_motion_input_names_the_key() {
    let dir = scratch("bad");
    let bad_csv = dir.join("bad.csv");
    std::fs::write(&bad_csv, "t,dx,dy,dz\n0.0,0,0,0\n0.5,0,0\n").unwrap();
    let cases = [
        (
            "motion = { times = [0.0, 0.2, 0.1], displacement = [[0, 0, 0], [0, 0, 0], [0, 0, 1]] }".to_string(),
            "walls[0].motion.times",
        ),
        (
            "motion = { times = [0.0, 0.2], displacement = [[0, 0, 0]] }".to_string(),
            "walls[0].motion.displacement",
        ),
        (
            "rotation = { axis = [0, 0, 1], omega = 1.0 }\nmotion = { times = [0.0] }".to_string(),
            "walls[0].motion",
        ),
        ("rotation = { axis = [0, 0, 1] }".to_string(), "walls[0].rotation"),
        (format!("motion = {{ file = \"{}\" }}", bad_csv.display()), "line 3"),
        ("motion = { file = \"/nonexistent/m.csv\" }".to_string(), "walls[0].motion.file"),
    ];
    for (motion, want) in cases {
        let e = try_build(&lift(&motion), "lift.toml")
            .map(|_| ())
            .expect_err("must fail")
            .to_string();
        eprintln!("{e}");
        assert!(e.contains(want), "{want}: {e}");
        assert!(!e.contains('\n'));
    }
    // an infinite plane cannot rotate
    let text = lift("").replace(
        "kind = \"rect\"\nname = \"plate\"\nmaterial = \"m\"\ncorner = [-0.05, -0.05, 0.0]\nedge_u = [0.1, 0.0, 0.0]\nedge_v = [0.0, 0.1, 0.0]",
        "kind = \"plane\"\nname = \"plate\"\nmaterial = \"m\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nrotation = { axis = [1, 0, 0], omega = 1.0 }",
    );
    let e = try_build(&text, "lift.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("walls[0].rotation") && e.contains("cannot rotate"),
        "{e}"
    );
    // nor turn by a motion table
    let text = text.replace(
        "rotation = { axis = [1, 0, 0], omega = 1.0 }",
        "motion = { times = [0.0, 1.0], angle = [0.0, 10.0], axis = [1, 0, 0] }",
    );
    let e = try_build(&text, "lift.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("walls[0].motion") && e.contains("cannot rotate"),
        "{e}"
    );
}

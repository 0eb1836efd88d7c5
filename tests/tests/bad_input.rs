//! Bad scene input through the library API: typed errors that name the file, the key and the
//! reason on one line, and never a panic.

use demeter::scene::{Scene, SceneError};

const FILE: &str = "scenes/bad.toml";

const GOOD: &str = r#"
[simulation]
dimension = 3
duration = 0.01
dt = 1e-6
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
tangential = "none"
damping = "restitution"
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
[[particles]]
kind = "list"
material = "glass"
entries = [ { position = [0.0, 0.0, 0.01], radius = 0.001 } ]
"#;

/// Parses and builds without letting a panic escape; a panic fails the test with its input.
fn load(text: &str) -> Result<(), SceneError> {
    let r = std::panic::catch_unwind(|| Scene::from_str(text, FILE)?.build().map(|_| ()));
    match r {
        Ok(x) => x,
        Err(_) => panic!("the scene API panicked on:\n{text}"),
    }
}

fn expect_err(text: &str) -> SceneError {
    let e = load(text).expect_err("bad input was accepted");
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(!msg.contains('\n'), "message is not one line: {msg:?}");
    assert!(
        msg.starts_with(FILE),
        "message does not start with the file name: {msg}"
    );
    e
}

#[test]
fn the_reference_scene_is_good() {
    load(GOOD).unwrap();
}

#[test]
fn negative_radius_is_invalid_and_names_the_radius_key() {
    let e = expect_err(&GOOD.replace("radius = 0.001", "radius = -0.001"));
    match &e {
        SceneError::Invalid { key, reason, .. } => {
            assert!(key.contains("radius"), "key {key}");
            assert!(
                reason.contains("-0.001"),
                "reason should quote the value: {reason}"
            );
        }
        other => panic!("expected Invalid, got {other:?}"),
    }
}

#[test]
fn misspelt_key_is_a_parse_error_naming_it() {
    let e = expect_err(&GOOD.replace("radius = 0.001", "raduis = 0.001"));
    match &e {
        SceneError::Parse { key, reason, .. } => {
            assert!(
                key.contains("raduis") || reason.contains("raduis"),
                "key {key}, reason {reason}"
            );
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

#[test]
fn misspelt_top_level_key_is_a_parse_error_with_its_line() {
    let text = GOOD.replace("duration = 0.01", "duraton = 0.01");
    let e = expect_err(&text);
    let want_line = text.lines().position(|l| l.starts_with("duraton")).unwrap() + 1;
    match &e {
        SceneError::Parse {
            key, reason, line, ..
        } => {
            assert!(
                key.contains("duraton") || reason.contains("duraton"),
                "{key}: {reason}"
            );
            eprintln!("line {line} (key on line {want_line})");
            assert_eq!(*line, want_line, "line of the misspelt key");
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

#[test]
fn undefined_material_names_the_material() {
    let e = expect_err(&GOOD.replace("material = \"glass\"", "material = \"granite\""));
    let msg = e.to_string();
    assert!(msg.contains("granite"), "{msg}");
    assert!(matches!(e, SceneError::Invalid { .. }), "{e:?}");
}

#[test]
fn assorted_bad_input_gives_one_line_errors_and_no_panic() {
    let cases: Vec<(&str, String)> = vec![
        ("syntax", GOOD.replace("[contact]", "[contact")),
        ("dimension", GOOD.replace("dimension = 3", "dimension = 4")),
        (
            "wrong type",
            GOOD.replace("duration = 0.01", "duration = \"long\""),
        ),
        ("dt word", GOOD.replace("dt = 1e-6", "dt = \"fast\"")),
        ("zero dt", GOOD.replace("dt = 1e-6", "dt = 0.0")),
        ("NaN dt", GOOD.replace("dt = 1e-6", "dt = nan")),
        (
            "2-D vector in 3-D",
            GOOD.replace("[0.0, 0.0, 0.01]", "[0.0, 0.01]"),
        ),
        (
            "inf position",
            GOOD.replace("[0.0, 0.0, 0.01]", "[0.0, 0.0, inf]"),
        ),
        (
            "restitution 0",
            GOOD.replace("restitution = 0.5", "restitution = 0.0"),
        ),
        (
            "poisson 0.7",
            GOOD.replace("poisson_ratio = 0.3", "poisson_ratio = 0.7"),
        ),
        (
            "no materials",
            GOOD.split("[[materials]]").next().unwrap().to_string(),
        ),
        (
            "unknown law",
            GOOD.replace("normal = \"hertz\"", "normal = \"hooke\""),
        ),
        (
            "zero density",
            GOOD.replace("density = 2500.0", "density = 0.0"),
        ),
        (
            "zero wall normal",
            format!(
                "{GOOD}\n[[walls]]\nkind = \"plane\"\nmaterial = \"glass\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 0.0]\n"
            ),
        ),
        ("empty", String::new()),
    ];
    for (what, text) in cases {
        eprint!("{what}: ");
        expect_err(&text);
    }
}

#[test]
fn non_finite_angular_velocity_is_refused_naming_the_key() {
    let text = GOOD.replace(
        "radius = 0.001 }",
        "radius = 0.001, angular_velocity = [nan, 0.0, 0.0] }",
    );
    let e = expect_err(&text);
    let msg = e.to_string();
    assert!(
        msg.contains("angular_velocity") && msg.contains("finite"),
        "{msg}"
    );
}

#[test]
fn particle_outside_a_box_wall_is_refused_naming_the_group_and_wall() {
    let text = format!(
        "{GOOD}\n[[walls]]\nkind = \"box\"\nname = \"bin\"\nmaterial = \"glass\"\nmin = [0.005, -0.01, 0.0]\nmax = [0.02, 0.01, 0.02]\n"
    );
    let msg = expect_err(&text).to_string();
    assert!(msg.contains("particles[0]") && msg.contains("bin"), "{msg}");
    assert_eq!(msg.lines().count(), 1);
}

#[test]
fn impossible_particle_counts_are_refused_before_allocating() {
    let random = GOOD.replace(
        "kind = \"list\"\nmaterial = \"glass\"\nentries = [ { position = [0.0, 0.0, 0.01], radius = 0.001 } ]",
        "kind = \"random\"\nmaterial = \"glass\"\ncount = 4000000000\nradius = 0.001\nmin = [0.0, 0.0, 0.0]\nmax = [0.01, 0.01, 0.01]",
    );
    let msg = expect_err(&random).to_string();
    assert!(msg.contains("count"), "{msg}");
    let lattice = GOOD.replace(
        "kind = \"list\"\nmaterial = \"glass\"\nentries = [ { position = [0.0, 0.0, 0.01], radius = 0.001 } ]",
        "kind = \"lattice\"\nmaterial = \"glass\"\nradius = 0.001\norigin = [0.0, 0.0, 0.0]\ncount = [100000, 100000, 100000]",
    );
    let msg = expect_err(&lattice).to_string();
    assert!(msg.contains("count") && msg.contains("limit"), "{msg}");
}

#[test]
fn corrupted_checkpoint_is_an_error_not_a_panic() {
    let scene = Scene::from_str(GOOD, FILE).expect("good scene parses");
    let mut sim = scene.build().expect("builds");
    sim.run_steps(5).expect("runs");
    let mut bytes = Vec::new();
    sim.save_checkpoint(&mut bytes, scene.fingerprint)
        .expect("saves");
    for cut in [9, bytes.len() / 2, bytes.len() - 1] {
        let mut fresh = scene.build().expect("builds");
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            fresh.load_checkpoint(&mut &bytes[..cut], scene.fingerprint)
        }));
        assert!(
            matches!(r, Ok(Err(_))),
            "truncated at {cut}: not a clean error"
        );
    }
}

#[test]
fn unknown_key_inside_a_particle_list_points_at_its_own_line() {
    let text = GOOD.replace("radius = 0.001 }", "raduis = 0.001 }");
    let line = text
        .lines()
        .position(|l| l.contains("raduis"))
        .expect("the typo is in the text")
        + 1;
    match expect_err(&text) {
        SceneError::Parse { line: got, key, .. } => {
            assert_eq!(key, "particles[0].entries[0].raduis");
            assert_eq!(
                got, line,
                "the error should point at the misspelt key's line"
            );
        }
        e => panic!("expected a parse error, got {e}"),
    }
}

#[test]
fn a_stiffness_that_overflows_the_critical_step_is_refused_naming_the_step() {
    // Young's modulus 1e308 Pa (Hertz) and kn 1e308 N/m (linear): the critical step came out
    // NaN and a fixed dt was accepted against it
    let hertz = GOOD.replace("youngs_modulus = 1e7", "youngs_modulus = 1e308");
    let linear = GOOD.replace(
        "normal = \"hertz\"",
        "normal = \"linear\"\nkn = 1e308\nks = 1e308",
    );
    for (name, text) in [("hertz", hertz), ("linear", linear)] {
        for dt in ["dt = 1e-6", "dt = \"auto\""] {
            let scene = text.replace("dt = 1e-6", dt);
            match load(&scene) {
                // a finite but tiny critical step makes the run too long instead
                Err(SceneError::Invalid { key, reason, .. }) if key == "simulation.duration" => {
                    assert!(reason.contains("steps"), "{name}, {dt}: {reason}");
                }
                Err(SceneError::Invalid { key, reason, .. }) => {
                    assert_eq!(key, "simulation.dt", "{name}, {dt}");
                    assert!(reason.contains("critical step"), "{name}, {dt}: {reason}");
                }
                // a law that stays finite at this stiffness must then give a positive step
                Ok(()) => {
                    let (_, info) = Scene::from_str(&scene, FILE)
                        .unwrap()
                        .build_with_info()
                        .unwrap();
                    assert!(
                        info.critical.dt.is_finite() && info.critical.dt > 0.0,
                        "{name}, {dt}: accepted with critical step {}",
                        info.critical.dt
                    );
                }
                Err(other) => panic!("{name}, {dt}: expected Invalid, got {other:?}"),
            }
        }
    }
}

#[test]
fn an_unknown_snapshot_store_is_a_parse_error_naming_the_key_and_the_choices() {
    let e = expect_err(&format!("{GOOD}\n[guard]\nsnapshot_store = \"disk\"\n"));
    match &e {
        SceneError::Parse { key, reason, .. } => {
            assert!(key.contains("guard.snapshot_store"), "key {key}");
            assert!(
                reason.contains("disk") && reason.contains("memory") && reason.contains("file"),
                "reason names the value and the choices: {reason}"
            );
        }
        other => panic!("expected Parse, got {other:?}"),
    }
}

//! Material flow: pouring at a rate, deletion regions and measurement planes, with the mass
//! ledger `initial + inserted = in model + deleted + removed` checked as integers.

use demeter_tests::{build, flow_column, try_build};

/// Grains poured at 500 /s for 0.4 s onto a 30° chute (a finite rectangle) that they slide off
/// at x ≈ 0.17 m; a measurement plane at x = 0.1 m counts them going down the chute, an outlet
/// plane at z = −0.05 m takes out what falls past it, and a deletion box takes the half of the
/// falling stream with y > 0 before it gets there.
fn chute(rate_key: &str) -> String {
    let t = 30f64.to_radians();
    let (ux, uz) = (0.2 * t.cos(), -0.2 * t.sin());
    format!(
        r#"
[simulation]
duration = 0.8
dt = "auto"
gravity = [0.0, 0.0, -9.81]
seed = 7
[contact]
normal = "hertz"
[[materials]]
name = "grain"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.3
friction = 0.3
[[walls]]
kind = "rect"
name = "chute"
material = "grain"
corner = [0.0, -0.05, 0.1]
edge_u = [{ux:e}, 0.0, {uz:e}]
edge_v = [0.0, 0.1, 0.0]
[[inserts]]
name = "feed"
material = "grain"
min = [0.0, -0.03, 0.15]
max = [0.06, 0.03, 0.2]
radius_range = [0.0015, 0.0025]
{rate_key}
velocity = [0.0, 0.0, -0.2]
stop = 0.4
[[measure]]
name = "midway"
point = [0.1, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
[[measure]]
name = "outlet"
point = [0.0, 0.0, -0.05]
normal = [0.0, 0.0, -1.0]
remove = true
[[deletes]]
name = "far"
min = [0.18, 0.0, -1.0]
max = [1.0, 1.0, -0.01]
"#
    )
}

#[test]
fn poured_mass_is_conserved_exactly_between_model_deletions_and_outlets() {
    let (mut sim, info) = build(&chute("rate = 500.0"), "chute.toml");
    let steps = (0.8 / info.dt).round() as u64;
    let mut removed_seen = 0;
    for chunk in 0..16 {
        sim.run_steps(steps / 16).unwrap_or_else(|e| panic!("{e}"));
        let fs = sim.flow_state();
        let (entered, left) = (fs.entered(), fs.left());
        let f = sim.frame();
        let in_model = f.id.len() as i64;
        let mass: f64 = f.mass.iter().sum();
        // integers: exact
        assert_eq!(entered.count, in_model + left.count, "after chunk {chunk}");
        // masses: the same particles summed in another order, so round-off only
        let err = (entered.mass - mass - left.mass).abs() / entered.mass.max(1e-30);
        assert!(err < 1e-12, "mass ledger off by {err:e}");
        // every particle that left crossed the midway plane first; those in the model beyond
        // it crossed it too
        let beyond = f.position.iter().filter(|x| x[0] > 0.1).count() as i64;
        assert_eq!(
            fs.crossed[0].count,
            beyond + left.count,
            "midway plane after chunk {chunk}"
        );
        // the outlet's crossings along its normal are exactly what it removed
        assert_eq!(fs.crossed[1].count, fs.removed[1].count);
        removed_seen = fs.removed[1].count;
        eprintln!(
            "t = {:.3} s: inserted {}, in model {in_model}, through midway {}, out at outlet {}, deleted {}",
            sim.time(),
            fs.inserted[0].count,
            fs.crossed[0].count,
            fs.removed[1].count,
            fs.deleted[0].count
        );
    }
    let fs = sim.flow_state();
    // 500 /s for 0.4 s, with room in the region at every event
    assert_eq!(fs.inserted[0].count, 200);
    assert_eq!(fs.shortfall[0], 0);
    assert!(
        removed_seen > 30,
        "the outlet must see the flow ({removed_seen})"
    );
    assert!(
        fs.deleted[0].count > 30,
        "the deletion box must see the flow ({})",
        fs.deleted[0].count
    );
}

#[test]
fn mass_rate_pours_the_requested_mass_within_one_particle() {
    // 0.01 kg/s for 0.4 s = 4 g (a 2 mm grain is 84 mg)
    let (mut sim, info) = build(&chute("mass_rate = 0.01"), "chute.toml");
    sim.run_steps((0.45 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let fs = sim.flow_state();
    let m_max = 4.0 / 3.0 * std::f64::consts::PI * 0.0025f64.powi(3) * 2500.0;
    let got = fs.inserted[0].mass;
    eprintln!(
        "poured {got:.6e} kg of 4e-3 kg in {} grains",
        fs.inserted[0].count
    );
    assert!(got <= 4e-3 * (1.0 + 1e-12) && got > 4e-3 - m_max, "{got}");
}

#[test]
fn flow_columns_appear_in_the_csv_header() {
    let (sim, _) = build(&chute("rate = 500.0"), "chute.toml");
    let h = demeter::io::csv_header(&sim);
    for col in [
        "front_x_m",
        "particles_in_model",
        "feed_inserted_count",
        "feed_inserted_mass_kg",
        "far_deleted_count",
        "midway_crossed_mass_kg",
        "outlet_crossed_count",
    ] {
        assert!(h.iter().any(|c| c == col), "missing {col} in {h:?}");
    }
}

#[test]
fn bad_flow_input_names_the_key() {
    for (from, to, key) in [
        ("rate = 500.0", "rate = -5.0", "inserts[0].rate"),
        (
            "rate = 500.0",
            "rate = 5.0\nmass_rate = 1.0",
            "inserts[0].rate",
        ),
        (
            "max = [0.06, 0.03, 0.2]",
            "max = [0.001, 0.03, 0.2]",
            "inserts[0].max",
        ),
        (
            "normal = [1.0, 0.0, 0.0]",
            "normal = [0.0, 0.0, 0.0]",
            "measure[0].normal",
        ),
        (
            "max = [1.0, 1.0, -0.01]",
            "max = [0.1, 1.0, -0.01]",
            "deletes[0].max",
        ),
    ] {
        let text = chute("rate = 500.0").replacen(from, to, 1);
        let e = try_build(&text, "chute.toml")
            .map(|_| ())
            .expect_err("must fail")
            .to_string();
        eprintln!("{e}");
        assert!(e.contains(key), "{e}");
    }
}

#[test]
fn a_full_region_leaves_a_shortfall_and_never_overlaps() {
    // 5000 /s into a region that holds a few dozen grains at a time: most events find it full
    let text = chute("rate = 5000.0").replace(
        "min = [0.0, -0.03, 0.15]\nmax = [0.06, 0.03, 0.2]",
        "min = [0.0, -0.01, 0.15]\nmax = [0.02, 0.01, 0.17]",
    );
    let (mut sim, info) = build(&text, "chute.toml");
    sim.run_steps((0.2 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let fs = sim.flow_state();
    let owed = 5000.0 * sim.time();
    eprintln!(
        "owed {owed:.0} grains by {:.3} s, placed {}, shortfall at the last event {}",
        sim.time(),
        fs.inserted[0].count,
        fs.shortfall[0]
    );
    assert!((fs.inserted[0].count as f64) < 0.5 * owed);
    assert!(fs.shortfall[0] > 0);
    assert_eq!(
        sim.insert_shortfalls(),
        vec![("feed".to_string(), fs.shortfall[0])]
    );
    // placed grains never overlap what is there (the guard would have stopped the run, and
    // the largest overlap stays that of settled contacts)
    let f = sim.frame();
    for i in 0..f.id.len() {
        for j in i + 1..f.id.len() {
            let d: f64 = (0..3)
                .map(|k| (f.position[i][k] - f.position[j][k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                d > 0.9 * (f.radius[i] + f.radius[j]),
                "grains {i} and {j} overlap by {}",
                f.radius[i] + f.radius[j] - d
            );
        }
    }
}

#[test]
fn a_rate_that_would_exhaust_the_memory_is_refused() {
    let text = chute("rate = 5e12");
    let e = try_build(&text, "chute.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("inserts[0].rate") && e.contains("would pour"),
        "{e}"
    );
}

/// Fifteen grains at rest (no gravity) in the plane x = 0.1 m, and a paddle wall that a motion
/// table carries 0.2 m along +x in 0.1 s, far from them; a measurement plane (normal +x,
/// through the paddle's line at t = 0, crossings counted only within |y| ≤ 0.05, |z| ≤ 0.05 m)
/// and a thin box region (|x| ≤ 0.01 m about the plane) follow the paddle.
fn swept_grains() -> String {
    let mut entries = Vec::new();
    for y in [-0.08, -0.03, 0.0, 0.03, 0.08] {
        for z in [0.0, 0.03, 0.07] {
            entries.push(format!("{{ position = [0.1, {y}, {z}], radius = 0.004 }}"));
        }
    }
    format!(
        r#"
[simulation]
duration = 0.1
dt = 1e-4
gravity = [0.0, 0.0, 0.0]
[contact]
normal = "hertz"
[[materials]]
name = "grain"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.3
friction = 0.3
[[particles]]
kind = "list"
material = "grain"
entries = [{}]
[[walls]]
kind = "rect"
name = "paddle"
material = "grain"
corner = [-0.01, -0.01, 0.5]
edge_u = [0.02, 0.0, 0.0]
edge_v = [0.0, 0.02, 0.0]
motion = {{ times = [0.0, 0.1], displacement = [[0, 0, 0], [0.2, 0, 0]] }}
[[measure]]
name = "sweep"
follows = "paddle"
point = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]
width_axis = [0.0, 1.0, 0.0]
half_widths = [0.05, 0.05]
[[measure]]
name = "slab"
follows = "paddle"
region = {{ kind = "box", min = [-0.01, -0.1, -0.1], max = [0.01, 0.1, 0.1] }}
"#,
        entries.join(", ")
    )
}

/// A plane that follows a wall counts the grains it sweeps over (a grain it passes goes to its
/// back: −1 each), only those within its rectangle (6 of the 15: |y| ≤ 0.05 and |z| ≤ 0.05), and
/// a region that follows the wall holds the grains where it is now: all 15 when the paddle has
/// carried it to x = 0.1 m, none after.
#[test]
fn a_plane_and_a_region_that_follow_a_wall_count_what_they_sweep_over() {
    let (mut sim, _) = build(&swept_grains(), "swept.toml");
    assert_eq!(flow_column(&sim, "slab_count"), 0.0);
    sim.run_steps(500).expect("runs");
    // the paddle at x = 0.1 m: every grain in the slab, none crossed yet or just now
    assert_eq!(
        flow_column(&sim, "slab_count"),
        15.0,
        "the slab carried onto the grains"
    );
    sim.run_steps(500).expect("runs");
    assert_eq!(
        flow_column(&sim, "slab_count"),
        0.0,
        "the slab carried past the grains"
    );
    assert_eq!(
        flow_column(&sim, "sweep_crossed_count"),
        -6.0,
        "six grains within the rectangle"
    );
    let frame = sim.frame();
    assert!(
        frame.position.iter().all(|x| x[0] == 0.1),
        "the grains did not move: the plane and region only count"
    );
}

/// `follows`, the rectangle and a table's interpolation are checked with the key and the reason.
#[test]
fn following_planes_and_smooth_tables_refuse_bad_input_with_the_key() {
    for (from, to, key, why) in [
        (
            "follows = \"paddle\"\npoint",
            "follows = \"spade\"\npoint",
            "measure[0].follows",
            "no wall or body \"spade\"",
        ),
        (
            "width_axis = [0.0, 1.0, 0.0]",
            "width_axis = [1.0, 1.0, 0.0]",
            "measure[0].width_axis",
            "in the plane",
        ),
        (
            "half_widths = [0.05, 0.05]",
            "half_widths = [0.05, 0.05]\nradius = 0.1",
            "measure[0].radius",
            "not both",
        ),
        (
            "half_widths = [0.05, 0.05]",
            "half_widths = [0.05, -0.05]",
            "measure[0].half_widths[1]",
            "",
        ),
        (
            "width_axis = [0.0, 1.0, 0.0]\n",
            "",
            "measure[0].width_axis",
            "missing",
        ),
        (
            "[0.2, 0, 0]] }",
            "[0.2, 0, 0]], interpolation = \"monotone_cubic\" }",
            "walls[0].motion.interpolation",
            "only a driven body",
        ),
    ] {
        let text = swept_grains().replacen(from, to, 1);
        assert_ne!(text, swept_grains(), "the edit {from:?} applies");
        let e = try_build(&text, "swept.toml")
            .map(|_| ())
            .expect_err("must fail")
            .to_string();
        eprintln!("{e}");
        assert!(e.contains(key) && e.contains(why), "{key}: {e}");
    }
}

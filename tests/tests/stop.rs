//! `[stop]` conditions end a run at the step where they first hold (issue 19, item 3). Each
//! case has an analytic stop step: velocity Verlet integrates a free flight under constant
//! gravity exactly (`v_n = v_0 + g n Δt`, `x_n = x_0 + v_0 n Δt + ½ g (n Δt)²`, up to round-off),
//! and pours fire at known events.

use demeter::pipeline::{StopReason, StopRule};
use demeter::scene::Scene;

const G: f64 = 9.81;
const DT: f64 = 1.0e-4;

/// A 3-D scene without walls: one material, fixed `dt`, `extra` appended (particles, inserts,
/// planes, the `[stop]` section).
fn scene(gravity: f64, extra: &str) -> Scene {
    let text = format!(
        r#"
[simulation]
duration = 1.0
dt = {DT:e}
integrator = "velocity_verlet"
gravity = [0.0, 0.0, {g}]

[contact]
normal = "hertz"

[[materials]]
name = "glass"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 1000.0
restitution = 0.5
friction = 0.5
{extra}
"#,
        g = -gravity
    );
    Scene::from_str(&text, "stop.toml").expect("scene parses")
}

/// Runs `scene` under its `[stop]` rule; returns why and at which step it stopped.
fn run(scene: &Scene) -> (StopReason, u64) {
    let mut sim = scene.build().expect("scene builds");
    let rule = scene.stop_rule(&sim).expect("stop rule");
    let total = ((scene.file.simulation.duration / sim.dt()).round()) as u64;
    let reason = rule.run(&mut sim, total).expect("stable run");
    (reason, sim.steps())
}

/// The first step n at which `f(n)` holds, checking that the analytic boundary is not within
/// round-off of a step (so the test cannot pass or fail by a rounding accident).
fn first_step(f: impl Fn(f64) -> f64) -> u64 {
    // f increases with n and crosses 0 at the stop
    let mut n = 1u64;
    while f(n as f64) <= 0.0 {
        n += 1;
    }
    // the root lies in (n − 1, n), at least 1e-4 of a step from either end
    let n_f = n as f64;
    assert!(
        f(n_f - 1.0 + 1e-4) < 0.0 && f(n_f - 1e-4) > 0.0,
        "root near step {n}"
    );
    n
}

#[test]
fn kinetic_energy_stop_fires_at_the_apex_step_of_a_throw() {
    // thrown up at 1 m/s: KE < ½ m v_th² once |1 − g n Δt| < v_th = 0.05 m/s
    let r: f64 = 0.01;
    let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let v_th: f64 = 0.05;
    let threshold = 0.5 * m * v_th * v_th;
    let s = scene(
        G,
        &format!(
            r#"
[[particles]]
kind = "list"
material = "glass"
entries = [{{ position = [0.0, 0.0, 0.0], radius = {r}, velocity = [0.0, 0.0, 1.0] }}]

[stop]
kinetic_energy = {threshold:e}
"#
        ),
    );
    let want = first_step(|n| G * n * DT - (1.0 - v_th));
    assert_eq!(want, 969);
    let (reason, step) = run(&s);
    assert!(
        matches!(reason, StopReason::KineticEnergy { energy, .. } if energy < threshold),
        "{reason}"
    );
    assert_eq!(step, want, "{reason}");
}

#[test]
fn kinetic_energy_stop_waits_for_min_time() {
    // a particle at rest without gravity: the energy is below the threshold from the start,
    // so the run stops at the first step with t ≥ min_time = 0.01005 s: step 101
    let s = scene(
        0.0,
        r#"
[[particles]]
kind = "list"
material = "glass"
entries = [{ position = [0.0, 0.0, 0.0], radius = 0.01 }]

[stop]
kinetic_energy = 1e-9
min_time = 0.01005
"#,
    );
    let (reason, step) = run(&s);
    assert!(
        matches!(reason, StopReason::KineticEnergy { .. }),
        "{reason}"
    );
    assert_eq!(step, 101);
}

#[test]
fn particle_count_stop_fires_at_the_pour_event_that_reaches_it() {
    // 1000 particles/s in events every 0.01 s: 10 more at steps 100, 200, 300 …; at least 25
    // in the model first holds after the event of step 300 (30 particles)
    let s = scene(
        0.0,
        r#"
[[inserts]]
name = "feed"
material = "glass"
min = [0.0, 0.0, 0.0]
max = [0.2, 0.2, 0.2]
radius = 0.005
rate = 1000.0
interval = 0.01

[stop]
particles_at_least = 25
"#,
    );
    let (reason, step) = run(&s);
    assert_eq!(
        reason,
        StopReason::ParticlesReached {
            count: 30,
            target: 25
        }
    );
    assert_eq!(step, 300);
}

/// Four particles falling from rest from heights 0.01, 0.02, 0.03, 0.04 m above the plane
/// z = 0 (spread in x so they never touch), with `measure` and `stop` appended.
fn column(measure: &str, stop: &str) -> Scene {
    scene(
        G,
        &format!(
            r#"
[[particles]]
kind = "list"
material = "glass"
entries = [
  {{ position = [0.0, 0.0, 0.01], radius = 0.002 }},
  {{ position = [0.01, 0.0, 0.02], radius = 0.002 }},
  {{ position = [0.02, 0.0, 0.03], radius = 0.002 }},
  {{ position = [0.03, 0.0, 0.04], radius = 0.002 }},
]

[[measure]]
name = "floor_line"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, -1.0]
{measure}

[stop]
{stop}
"#
        ),
    )
}

/// The step at which a particle dropped from rest at height `h` [m] first has z < 0.
fn crossing_step(h: f64) -> u64 {
    first_step(|n| 0.5 * G * (n * DT).powi(2) - h)
}

#[test]
fn particles_at_most_stop_fires_when_the_second_particle_leaves_through_an_outlet() {
    let s = column("remove = true", "particles_at_most = 2");
    let (reason, step) = run(&s);
    assert_eq!(
        reason,
        StopReason::ParticlesFell {
            count: 2,
            target: 2
        }
    );
    assert_eq!(step, crossing_step(0.02));
}

#[test]
fn left_at_least_stop_counts_the_particles_taken_out() {
    let s = column("remove = true", "left_at_least = 3");
    let (reason, step) = run(&s);
    assert_eq!(
        reason,
        StopReason::ParticlesLeft {
            count: 3,
            target: 3
        }
    );
    assert_eq!(step, crossing_step(0.03));
}

#[test]
fn crossed_mass_stop_fires_when_the_third_particle_crosses_the_plane() {
    let m = 1000.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.002f64.powi(3);
    let s = column(
        "",
        &format!("plane = \"floor_line\"\ncrossed_mass = {:e}", 2.5 * m),
    );
    let (reason, step) = run(&s);
    assert!(
        matches!(&reason, StopReason::CrossedMass { plane, mass, .. }
            if plane == "floor_line" && (mass / m - 3.0).abs() < 1e-9),
        "{reason}"
    );
    assert_eq!(step, crossing_step(0.03));
}

#[test]
fn without_a_condition_the_run_lasts_its_duration() {
    let s = scene(
        G,
        r#"
[[particles]]
kind = "list"
material = "glass"
entries = [{ position = [0.0, 0.0, 0.0], radius = 0.01 }]
"#,
    );
    let mut sim = s.build().expect("builds");
    let rule = s.stop_rule(&sim).expect("rule");
    assert!(rule.is_empty());
    assert_eq!(rule.run(&mut sim, 50).expect("runs"), StopReason::Duration);
    assert_eq!(sim.steps(), 50);
    let _ = StopRule::default();
}

#[test]
fn crossed_mass_of_an_unknown_plane_is_an_error_naming_the_key_and_the_planes() {
    let s = column("", "plane = \"orifice\"\ncrossed_mass = 1.0");
    let sim = s.build().expect("builds");
    let e = s.stop_rule(&sim).expect_err("unknown plane").to_string();
    assert!(
        e.contains("stop.toml") && e.contains("stop.plane") && e.contains("floor_line"),
        "{e}"
    );
}

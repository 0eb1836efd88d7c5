//! Wet and cohesive material (issue 4).

use demeter::sim::Simulation;
use demeter_tests::{build, replace_once};

const DRY_30: &str = include_str!("../../scenes/dry_decline_30.toml");

/// FNV-1a over every f64 of the frame (positions, velocities, spins, forces) in slot order and
/// the wall forces: one number that changes when any bit of the run changes.
fn state_hash(sim: &Simulation) -> u64 {
    let f = sim.frame();
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for i in 0..f.id.len() {
        eat(f.id[i]);
        for v in [f.position[i], f.velocity[i], f.angular_velocity[i], f.force[i]] {
            for x in v {
                eat(x.to_bits());
            }
        }
    }
    for (_, w) in sim.wall_forces() {
        for x in w {
            eat(x.to_bits());
        }
    }
    h
}

/// Simulated time of the golden runs [s].
const T_GOLDEN: f64 = 0.15;

/// The dry scenes whose hashes were recorded with the build before the wet code existed.
fn dry_cases() -> Vec<(&'static str, String, u64)> {
    let dry30 = replace_once(DRY_30, "duration = 0.6 ", "duration = 0.15 ");
    let epsr = replace_once(
        &replace_once(&dry30, "rolling = \"constant_torque\"", "rolling = \"elastic_plastic_spring\""),
        "seed = 11",
        "seed = 11\nthreads = 2",
    );
    let lin2d = r#"
[simulation]
dimension = 2
duration = 0.15
dt = "auto"
integrator = "central_difference"
gravity = [0.0, -9.81]
seed = 3
local_damping = 0.1
[contact]
normal = "linear"
kn = 1.0e5
ks = 5.0e4
tangential = "spring"
damping = "restitution"
[[materials]]
name = "disc"
density = 2500.0
restitution = 0.4
friction = 0.4
cohesion = 0.001
[[particles]]
kind = "random"
material = "disc"
count = 200
radius_range = [0.0008, 0.0012]
min = [0.0, 0.0]
max = [0.04, 0.04]
velocity = [0.1, 0.0]
[[walls]]
kind = "box"
name = "box"
material = "disc"
min = [0.0, 0.0]
max = [0.04, 0.06]
"#
    .to_string();
    vec![
        ("dry_decline_30 (0.15 s)", dry30, 0x6aef77557e394e1f),
        ("dry_decline_30, elastic-plastic rolling, 2 threads", epsr, 0xc132cb3c64922f2d),
        ("2-D linear discs with shear cohesion", lin2d, 0x35e22fb582c4321d),
    ]
}

#[test]
fn dry_runs_are_bit_identical_to_the_build_without_wet_code() {
    let mut bad = Vec::new();
    for (name, text, want) in dry_cases() {
        let (mut sim, _) = build(&text, name);
        let steps = (T_GOLDEN / sim.dt()).round() as u64;
        sim.run_steps(steps).unwrap();
        let got = state_hash(&sim);
        let (pp, pw) = sim.contact_count();
        println!(
            "{name}: {steps} steps, {pp} + {pw} wall contacts, state hash {got:#018x} (recorded {want:#018x})"
        );
        assert!(pp > 0 && pw > 0, "{name}: too few contacts for a strong comparison");
        if got != want {
            bad.push(name);
        }
    }
    assert!(bad.is_empty(), "changed: {bad:?}");
}

//! 2-D (planar) worlds: discs settling on a floor under gravity, and periodic boundaries.

use demeter::pipeline::Simulation;
use demeter_tests::{build, rel_err};

const SETTLE: &str = r#"
[simulation]
dimension = 2
duration = 1.5
dt = "auto"
integrator = "velocity_verlet"
gravity = [0.0, -9.81]
thickness = 0.002
seed = 11
[contact]
normal = "linear"
kn = 100.0
ks = 50.0
tangential = "spring"
damping = "restitution"
[[materials]]
name = "disc"
density = 2500.0
restitution = 0.3
friction = 0.5
[[particles]]
kind = "random"
material = "disc"
count = 120
radius_range = [0.0008, 0.0012]
min = [0.0, 0.0]
max = [0.02, 0.04]
[[walls]]
kind = "box"
name = "box"
material = "disc"
min = [0.0, 0.0]
max = [0.02, 0.06]
"#;

#[test]
fn discs_on_a_floor_settle_and_the_floor_carries_their_weight() {
    let (mut sim, info) = build(SETTLE, "settle_2d.toml");
    let Simulation::Planar(w) = &sim else {
        panic!("a 2-D scene builds a planar world")
    };
    let weight: f64 = w.state.particles.mass.iter().sum::<f64>() * 9.81;
    let pe0 = sim.potential_energy();
    let steps = (1.5 / info.dt).round() as u64;
    let mut ke_max: f64 = 0.0;
    for _ in 0..steps / 100 {
        sim.run_steps(100).unwrap_or_else(|e| panic!("{e}"));
        ke_max = ke_max.max(sim.kinetic_energy());
    }
    let ke = sim.kinetic_energy();
    let released = pe0 - sim.potential_energy();
    let fy = sim.wall_forces()[0].1[1];
    let f = sim.frame();
    let top = f
        .position
        .iter()
        .zip(&f.radius)
        .map(|(p, r)| p[1] + r)
        .fold(0.0, f64::max);
    eprintln!(
        "2-D settle: {} discs, dt {:.3e} s, {steps} steps: KE max {ke_max:.3e} J → final {ke:.3e} J \
         ({:.2e} of the released PE {released:.3e} J); box force y {fy:.5e} N vs weight {weight:.5e} N \
         ({:+.3e} rel); bed top {top:.4e} m",
        sim.particle_count(),
        info.dt,
        ke / released,
        fy / weight + 1.0
    );
    assert!(released > 0.0);
    // settled: the kinetic energy left is a millionth of what the fall released (restitution
    // 0.3 and friction take out > 90 % per collision; a bed still flowing or bouncing holds
    // orders of magnitude more)
    assert!(
        ke < 1e-6 * released,
        "KE {ke:e} J of released {released:e} J"
    );
    // static equilibrium: the box (floor + side walls with their friction) carries the whole
    // weight; 1 % covers the residual accelerations of a bed at 1e-6 of its kinetic energy
    assert!(
        rel_err(-fy, weight) < 0.01,
        "box force {fy} N vs weight {weight} N"
    );
    // all discs are in the box, and the bed is lower than the random cloud they started in
    for (p, r) in f.position.iter().zip(&f.radius) {
        assert!(p[0] > 0.0 && p[0] < 0.02 && p[1] > 0.0 && p[1] < 0.06);
        assert!(p[1] - r > -0.5 * r, "disc sank into the floor");
    }
    assert!(top < 0.04);
}

/// Two discs of R = 1 mm on a periodic x axis of length 20 mm; elastic linear springs.
fn periodic_scene(xa: f64, va: f64, xb: f64, vb: f64) -> String {
    format!(
        r#"
[simulation]
dimension = 2
duration = 0.05
dt = 1e-6
integrator = "velocity_verlet"
gravity = [0.0, 0.0]
thickness = 0.002
[domain]
min = [0.0, -0.01]
max = [0.02, 0.01]
periodic = ["x"]
[contact]
normal = "linear"
kn = 1000.0
tangential = "none"
damping = "none"
[[materials]]
name = "disc"
density = 2500.0
[[particles]]
kind = "list"
material = "disc"
entries = [
  {{ position = [{xa:?}, 0.0], radius = 0.001, velocity = [{va:?}, 0.0] }},
  {{ position = [{xb:?}, 0.0], radius = 0.001, velocity = [{vb:?}, 0.0] }},
]
"#
    )
}

const L: f64 = 0.02;

/// (x of disc 0, x of disc 1, vx of disc 0, vx of disc 1) by stable id.
fn xs(sim: &Simulation) -> [f64; 4] {
    let f = sim.frame();
    [
        f.position[0][0],
        f.position[1][0],
        f.velocity[0][0],
        f.velocity[1][0],
    ]
}

/// Steps until the first contact has come and gone; returns the state at the first contact
/// step and whether disc 0 wrapped before it.
fn run_through_first_contact(sim: &mut Simulation) -> ([f64; 4], bool) {
    let mut first = None;
    let mut wrapped_before = false;
    let mut prev = xs(sim);
    for _ in 0..100_000 {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let now = xs(sim);
        if (now[0] - prev[0]).abs() > 0.5 * L {
            assert!(
                now[0] >= 0.0 && now[0] < L,
                "wrapped position {} outside [0, L)",
                now[0]
            );
            if first.is_none() {
                wrapped_before = true;
            }
        }
        prev = now;
        if sim.contact_count().0 > 0 {
            first.get_or_insert(now);
        } else if first.is_some() {
            return (first.unwrap(), wrapped_before);
        }
    }
    panic!("no contact within 0.1 s: the discs passed through each other across the boundary");
}

#[test]
fn disc_crossing_the_periodic_boundary_wraps_and_still_hits_the_disc_beyond_it() {
    // disc 0 at 17 mm moving +x at 1 m/s; disc 1 at rest at 3 mm, i.e. 6 mm ahead through x = L
    let (mut sim, _) = build(
        &periodic_scene(0.017, 1.0, 0.003, 0.0),
        "periodic_wrap.toml",
    );
    let (at_contact, wrapped) = run_through_first_contact(&mut sim);
    let [xa, xb, va, vb] = xs(&sim);
    eprintln!(
        "wrap: first contact at x0 = {:.5e}, x1 = {:.5e} m (disc 0 wrapped first: {wrapped}); \
         after: v0 {va:.6e}, v1 {vb:.6e} m/s, at x0 {xa:.5e}, x1 {xb:.5e}",
        at_contact[0], at_contact[1]
    );
    assert!(wrapped, "disc 0 did not wrap before reaching disc 1");
    // equal masses, elastic head-on: velocities exchange. 1e-3 m/s: 280 steps per contact of a
    // linear spring under velocity Verlet leave O((ωΔt)²) ≈ 1e-4 errors.
    assert!(
        va.abs() < 1e-3 && (vb - 1.0).abs() < 1e-3,
        "v0 {va}, v1 {vb}"
    );
}

#[test]
fn contact_across_the_periodic_boundary_is_detected() {
    // disc 0 at rest at 18.5 mm, disc 1 at 1.0 mm moving −x at 1 m/s: 2.5 mm apart through the
    // boundary (gap 0.5 mm), 17.5 mm apart in raw coordinates
    let (mut sim, _) = build(
        &periodic_scene(0.0185, 0.0, 0.001, -1.0),
        "periodic_across.toml",
    );
    let (at_contact, _) = run_through_first_contact(&mut sim);
    let [_, _, va, vb] = xs(&sim);
    eprintln!(
        "across: first contact at x0 = {:.5e}, x1 = {:.5e} m (raw separation {:.4e} m); \
         after: v0 {va:.6e}, v1 {vb:.6e} m/s",
        at_contact[0],
        at_contact[1],
        (at_contact[0] - at_contact[1]).abs()
    );
    // the contact was made while the discs sat on opposite sides of x = 0 ≡ L
    assert!((at_contact[0] - at_contact[1]).abs() > 0.5 * L);
    // velocities exchanged, as above
    assert!(
        (va + 1.0).abs() < 1e-3 && vb.abs() < 1e-3,
        "v0 {va}, v1 {vb}"
    );
}

//! Clumps in the engine: mass properties from the scene, free rotation that conserves angular
//! momentum (so the members never push on each other), and a pear that comes to rest on a
//! floor carrying exactly its weight.

use demeter::pipeline::Simulation;
use demeter_tests::{build, rel_err};

fn scene(clumps: &str, gravity: f64, walls: &str) -> String {
    format!(
        r#"
[simulation]
duration = 1.0
dt = "auto"
gravity = [0.0, 0.0, {gravity:e}]
[contact]
normal = "hertz"
[[materials]]
name = "pear"
youngs_modulus = 5e6
poisson_ratio = 0.4
density = 1000.0
restitution = 0.3
friction = 0.5
{clumps}
{walls}
"#
    )
}

fn world(sim: &Simulation) -> &demeter::pipeline::World<demeter::math::Spatial> {
    match sim {
        Simulation::Spatial(w) => w,
        Simulation::Planar(_) => panic!("3-D scene"),
    }
}

#[test]
fn touching_dumbbell_from_a_scene_has_the_analytic_mass_and_inertia() {
    let r: f64 = 0.01;
    let text = scene(
        &format!(
            "[[clumps]]\nmaterial = \"pear\"\nshape = \"spheres\"\nspheres = [[{a:e}, 0.0, 0.0, {r:e}], [{r:e}, 0.0, 0.0, {r:e}]]\nposition = [0.0, 0.0, 0.0]\n",
            a = -r
        ),
        0.0,
        "",
    );
    let (sim, _) = build(&text, "dumbbell.toml");
    let c = &world(&sim).state.clumps[0];
    let m1 = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * 1000.0;
    let axial = 2.0 * 0.4 * m1 * r * r;
    let transverse = 2.0 * (0.4 * m1 * r * r + m1 * r * r);
    eprintln!(
        "mass {:.6e} (analytic {:.6e}), moments {:?} (analytic {axial:.6e}, {transverse:.6e} ×2)",
        c.mass,
        2.0 * m1,
        c.principal_inertia
    );
    assert!(rel_err(c.mass, 2.0 * m1) < 1e-12);
    assert!(rel_err(c.principal_inertia[0], axial) < 1e-12);
    assert!(rel_err(c.principal_inertia[1], transverse) < 1e-12);
    assert!(rel_err(c.principal_inertia[2], transverse) < 1e-12);
    // the members carry the clump's mass, so gravity on them sums to its weight
    let members: f64 = world(&sim).state.particles.mass.iter().sum();
    assert!(rel_err(members, c.mass) < 1e-12);
}

#[test]
fn free_tumbling_clump_in_the_world_conserves_angular_momentum() {
    // three overlapping spheres of different sizes: three distinct moments; spin near the
    // intermediate axis so it tumbles
    let text = scene(
        "[[clumps]]\nmaterial = \"pear\"\nshape = \"spheres\"\nspheres = [[0.0, 0.0, 0.0, 0.02], [0.025, 0.0, 0.0, 0.012], [0.0, 0.018, 0.0, 0.008]]\nposition = [0.0, 0.0, 0.0]\nangular_velocity = [0.05, 20.0, 0.05]\n",
        0.0,
        "",
    );
    let (mut sim, info) = build(&text, "tumble.toml");
    sim.run_steps(1).unwrap_or_else(|e| panic!("{e}"));
    let l0 = world(&sim).state.clumps[0].angular_momentum;
    let e0 = world(&sim).state.clumps[0].rotational_energy();
    let steps = (1.0 / info.dt).round() as u64;
    sim.run_steps(steps).unwrap_or_else(|e| panic!("{e}"));
    let w = world(&sim);
    let c = &w.state.clumps[0];
    let dl = (c.angular_momentum - l0).norm() / l0.norm();
    let de = (c.rotational_energy() - e0).abs() / e0;
    eprintln!(
        "{steps} steps: |ΔL|/|L| = {dl:.2e}, ΔE/E = {de:.2e}, contacts {:?}",
        sim.contact_count()
    );
    // the members never touch each other (no internal contact), so nothing but round-off
    // changes L; the splitting integrator keeps the energy bounded
    assert!(dl < 1e-12, "{dl}");
    assert!(de < 1e-4, "{de}");
    assert_eq!(sim.contact_count(), (0, 0));
    // the members follow the body
    let p = &w.state.particles;
    for (k, id) in c.member_ids.iter().enumerate() {
        let slot = w.slot_of(*id).expect("member");
        let want = c.member_position(k).expect("member k");
        assert!((p.position[slot] - want).norm() < 1e-12);
    }
}

#[test]
fn pear_dropped_on_a_floor_settles_and_the_floor_carries_its_weight() {
    let text = scene(
        "[[clumps]]\nmaterial = \"pear\"\nshape = \"pear\"\nlength = 0.09\nradius = 0.03\nposition = [0.0, 0.0, 0.06]\nrotation = [30.0, 10.0, 0.0]\n",
        -9.81,
        "[[walls]]\nkind = \"plane\"\nname = \"floor\"\nmaterial = \"pear\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n",
    );
    let (mut sim, info) = build(&text, "pear.toml");
    let steps = (1.0 / info.dt).round() as u64;
    sim.run_steps(steps).unwrap_or_else(|e| panic!("{e}"));
    let w = world(&sim);
    let c = &w.state.clumps[0];
    let fz = sim.wall_forces()[0].1[2];
    let weight = c.mass * 9.81;
    eprintln!(
        "after 1 s: KE {:.3e} J, floor force {fz:.5} N, weight {weight:.5} N, COM height {:.4} m",
        c.kinetic_energy(),
        c.position.z
    );
    assert!(c.kinetic_energy() < 1e-6 * weight * 0.09, "not at rest");
    // at rest the floor carries the weight; 1e-3 for what is left of the settling
    assert!(rel_err(-fz, weight) < 1e-3, "{fz} vs {weight}");
    assert!(c.position.z > 0.0 && c.position.z < 0.05);
}

#[test]
fn bad_clump_input_names_the_key() {
    let floor = "[[walls]]\nkind = \"plane\"\nname = \"floor\"\nmaterial = \"pear\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n";
    let pear = "[[clumps]]\nmaterial = \"pear\"\nshape = \"pear\"\nlength = 0.09\nradius = 0.03\nposition = [0.0, 0.0, 0.06]\n";
    let cases = [
        (
            scene(
                &pear.replace("shape = \"pear\"", "shape = \"banana\""),
                -9.81,
                floor,
            ),
            "clumps[0].shape",
        ),
        (
            scene(&pear.replace("length = 0.09\n", ""), -9.81, floor),
            "clumps[0].length",
        ),
        (
            scene(
                &pear.replace("length = 0.09", "length = 0.01"),
                -9.81,
                floor,
            ),
            "clumps[0].length",
        ),
        (
            scene(
                "[[clumps]]\nmaterial = \"pear\"\nshape = \"spheres\"\nspheres = [[0.0, 0.0, 0.0, -0.01]]\nposition = [0.0, 0.0, 0.1]\n",
                -9.81,
                floor,
            ),
            "clumps[0].spheres",
        ),
        // below the floor
        (
            scene(
                &pear.replace("[0.0, 0.0, 0.06]", "[0.0, 0.0, -0.2]"),
                -9.81,
                floor,
            ),
            "clumps",
        ),
        (
            scene(pear, -9.81, floor).replace(
                "[simulation]",
                "[simulation]\nintegrator = \"explicit_euler\"",
            ),
            "simulation.integrator",
        ),
        // clumps are 3-D bodies
        (
            scene(&pear.replace("[0.0, 0.0, 0.06]", "[0.0, 0.06]"), -9.81, "")
                .replace("[simulation]", "[simulation]\ndimension = 2")
                .replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]"),
            "clumps need a 3-D scene",
        ),
    ];
    for (text, key) in &cases {
        let e = demeter_tests::try_build(text, "pear.toml")
            .map(|_| ())
            .expect_err("must fail")
            .to_string();
        eprintln!("{e}");
        assert!(e.contains(key), "{key}: {e}");
    }
}

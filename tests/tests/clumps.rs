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

/// The pear of [`pear_dropped_on_a_floor_settles_and_the_floor_carries_its_weight`] thrown
/// along x across a floor, in a domain of `[domain]` text `domain`: the centre of mass [m]
/// and the spin [rad/s] after 0.6 s, and the neighbour rebuilds.
fn thrown_pear(domain: &str) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>, u64) {
    let text = scene(
        "[[clumps]]\nmaterial = \"pear\"\nshape = \"pear\"\nlength = 0.09\nradius = 0.03\nposition = [0.05, 0.0, 0.035]\nrotation = [30.0, 10.0, 0.0]\nvelocity = [1.5, 0.2, 0.0]\nangular_velocity = [0.0, 0.0, 3.0]\n",
        -9.81,
        &format!(
            "[[walls]]\nkind = \"plane\"\nname = \"floor\"\nmaterial = \"pear\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\n{domain}"
        ),
    )
    .replace("duration = 1.0", "duration = 0.6");
    let (mut sim, info) = build(&text, "thrown_pear.toml");
    let steps = (0.6 / info.dt).round() as u64;
    sim.run_steps(steps).unwrap_or_else(|e| panic!("{e}"));
    let w = world(&sim);
    let c = &w.state.clumps[0];
    (c.position, c.angular_velocity(), sim.neighbor_builds())
}

/// A clump crossing a periodic face many times moves as in an open domain: its members are
/// wrapped into the period at rebuilds while its centre of mass is not, so the torque arms and
/// the members' positions take the nearest image (before they did not: the arms were off by
/// a period and the members were written back unwrapped, a rebuild at every step). The
/// periodic run's centre of mass equals the open run's to 1e-9 m (only the cell order of the
/// sums differs) and its spin to 1e-9 relative, with a handful of rebuilds.
#[test]
fn a_clump_crossing_a_periodic_face_moves_as_in_an_open_domain() {
    let (x_open, w_open, _) =
        thrown_pear("[domain]\nmin = [-1.0, -0.5, -0.1]\nmax = [3.0, 0.5, 0.5]\n");
    let (x_per, w_per, builds) = thrown_pear(
        "[domain]\nmin = [0.0, -0.5, -0.1]\nmax = [0.2, 0.5, 0.5]\nperiodic = [\"x\"]\n",
    );
    eprintln!("open {x_open:?} {w_open:?}; periodic {x_per:?} {w_per:?}, {builds} rebuilds");
    assert!(
        x_open.x > 0.5,
        "the pear crossed the period several times: {x_open:?}"
    );
    let mut dx = x_per - x_open;
    dx.x -= 0.2 * (dx.x / 0.2).round();
    assert!(dx.norm() < 1e-9, "centre of mass {dx:?} apart");
    assert!(
        (w_per - w_open).norm() <= 1e-9 * w_open.norm(),
        "spin {w_per:?} vs {w_open:?}"
    );
    assert!(builds < 200, "rebuilds: {builds}");
}

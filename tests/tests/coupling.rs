//! Coupling to rapier3d bodies: momentum balance per window, weight carried through a bed,
//! contacts counted once, determinism and checkpoint/resume with rapier's state, bad input.

use demeter::pipeline::Simulation;
use demeter_tests::{build, try_build};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

fn particle_momentum(sim: &Simulation) -> V3 {
    let f = sim.frame();
    f.velocity
        .iter()
        .zip(&f.mass)
        .map(|(v, m)| V3::new(v[0], v[1], v[2]) * *m)
        .sum()
}

/// A free cuboid body (no gravity) struck by a stream of spheres.
fn struck_body(integrator: &str) -> String {
    format!(
        r#"
[simulation]
duration = 0.05
dt = 2e-6
integrator = "{integrator}"
gravity = [0.0, 0.0, 0.0]
[contact]
normal = "hertz"
tangential = "spring"
[[materials]]
name = "m"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.5
friction = 0.4
[[particles]]
kind = "lattice"
material = "m"
radius = 0.004
spacing = 0.01
origin = [-0.08, -0.015, -0.012]
count = [3, 4, 3]
velocity = [2.0, 0.3, 0.1]
[coupling]
substeps = 7
[[bodies]]
name = "block"
kind = "dynamic"
position = [0.0, 0.0, 0.0]
rotation = [0.0, 0.0, 20.0]
[[bodies.colliders]]
shape = "cuboid"
half_extents = [0.02, 0.03, 0.025]
density = 800.0
material = "m"
"#
    )
}

#[test]
fn free_body_gains_exactly_the_momentum_the_particles_lose_in_every_window() {
    for integrator in ["velocity_verlet", "central_difference", "symplectic_euler"] {
        let (mut sim, _) = build(&struck_body(integrator), "struck.toml");
        let n = sim.machine().expect("a machine").substeps;
        let mass = sim.machine().unwrap().body_state(0).unwrap().mass;
        assert!((mass - 800.0 * 0.04 * 0.06 * 0.05).abs() < 1e-12);
        let (mut worst, mut total, mut windows_hit) = (0.0f64, 0.0f64, 0);
        let mut p_part = particle_momentum(&sim);
        let mut p_body = V3::zeros();
        for _ in 0..3000 {
            sim.run_steps(n).unwrap_or_else(|e| panic!("{e}"));
            let m = sim.machine().unwrap();
            let b = m.body_state(0).unwrap();
            let impulse = m.links[0].impulse;
            let pp = particle_momentum(&sim);
            let pb = b.velocity * b.mass;
            // the particles lose what the wall gave them, the body gains it in rapier's step
            let lost = p_part - pp;
            let gained = pb - p_body;
            worst = worst
                .max((lost - impulse).norm())
                .max((gained - impulse).norm());
            total += impulse.norm();
            if impulse.norm() > 0.0 {
                windows_hit += 1;
            }
            p_part = pp;
            p_body = pb;
        }
        let rel = worst / total;
        eprintln!(
            "{integrator}: {windows_hit} windows with contact, total impulse {total:.4e} N·s, \
             worst per-window imbalance {worst:.2e} N·s = {rel:.2e} of the total"
        );
        assert!(windows_hit > 20, "the spheres must hit the body");
        assert!(p_body.norm() > 1e-3, "the body must be pushed");
        // round-off of the sums only (limit of the issue: 1e-9 of the total impulse)
        assert!(rel < 1e-9, "{integrator}: imbalance {rel:e}");
    }
}

/// A container of particles (DEM box walls) with a dynamic plate lying on the bed.
fn loaded_bed(plate_kind: &str) -> String {
    format!(
        r#"
[simulation]
duration = 1.0
dt = 1e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
seed = 7
[contact]
normal = "hertz"
tangential = "spring"
[[materials]]
name = "grain"
youngs_modulus = 5e6
density = 2500.0
restitution = 0.3
friction = 0.5
[[particles]]
kind = "lattice"
material = "grain"
radius = 0.004
spacing = 0.0081
origin = [0.0045, 0.0045, 0.0042]
count = [6, 6, 3]
jitter = 0.0003
[[walls]]
kind = "box"
name = "box"
material = "grain"
min = [0.0, 0.0, 0.0]
max = [0.05, 0.05, 0.2]
[coupling]
substeps = 10
[[bodies]]
name = "plate"
kind = "{plate_kind}"
position = [0.025, 0.025, 0.035]
linear_damping = 0.0
[[bodies.colliders]]
shape = "cuboid"
half_extents = [0.0235, 0.0235, 0.005]
density = 4000.0
material = "grain"
"#
    )
}

#[test]
fn body_on_a_bed_carries_its_weight_through_the_bed_to_the_floor() {
    let (mut sim, _) = build(&loaded_bed("dynamic"), "bed.toml");
    let bed_weight: f64 = sim.frame().mass.iter().sum::<f64>() * 9.81;
    let plate = sim.machine().unwrap().body_state(0).unwrap();
    let plate_weight = plate.mass * 9.81;
    let floor = |sim: &Simulation| {
        sim.wall_forces()
            .iter()
            .find(|(n, _)| n == "box")
            .map(|(_, f)| -f[2])
            .expect("box wall")
    };
    // settle, then average the floor force (box wall: floor and sides; the side walls carry
    // shear only along z, which belongs to the load path as well) over 0.2 s
    sim.run_steps(70_000).unwrap_or_else(|e| panic!("{e}"));
    let (mut sum, mut body_sum, mut k) = (0.0, 0.0, 0);
    for _ in 0..2000 {
        sim.run_steps(10).unwrap_or_else(|e| panic!("{e}"));
        sum += floor(&sim);
        body_sum += sim.machine().unwrap().links[0].force.z;
        k += 1;
    }
    let f_floor = sum / k as f64;
    let f_body = body_sum / k as f64;
    let want = bed_weight + plate_weight;
    let err = (f_floor - want).abs() / want;
    eprintln!(
        "bed {bed_weight:.4} N + plate {plate_weight:.4} N = {want:.4} N; floor carries \
         {f_floor:.4} N (error {:.3} %); the bed pushes the plate up with {f_body:.4} N",
        100.0 * err
    );
    let v = sim.machine().unwrap().body_state(0).unwrap().velocity;
    assert!(v.norm() < 1e-3, "the plate must rest (v = {v:?} m/s)");
    // the limit of the issue: within 0.5 % in steady state
    assert!(err < 5e-3, "floor force off by {:.3} %", 100.0 * err);
    assert!((f_body - plate_weight).abs() < 5e-3 * plate_weight);
}

#[test]
fn body_on_a_rapier_floor_under_particles_is_not_pushed_twice() {
    // a box lying on a rapier floor (both bodies) with spheres resting on the box: rapier
    // carries box + spheres on its floor contact, the DEM only the spheres on the box
    let text = r#"
[simulation]
duration = 1.0
dt = 1e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
tangential = "spring"
[[materials]]
name = "m"
youngs_modulus = 5e6
density = 2500.0
restitution = 0.3
friction = 0.5
[[particles]]
kind = "lattice"
material = "m"
radius = 0.005
spacing = 0.0102
origin = [-0.015, -0.015, 0.0251]
count = [4, 4, 1]
[coupling]
substeps = 10
[[bodies]]
name = "floor"
kind = "fixed"
position = [0.0, 0.0, -0.01]
[[bodies.colliders]]
shape = "cuboid"
half_extents = [0.2, 0.2, 0.01]
material = "m"
[[bodies]]
name = "box"
kind = "dynamic"
position = [0.0, 0.0, 0.01]
[[bodies.colliders]]
shape = "cuboid"
half_extents = [0.03, 0.03, 0.01]
density = 1000.0
material = "m"
"#;
    let (mut sim, _) = build(text, "stack.toml");
    let spheres: f64 = sim.frame().mass.iter().sum::<f64>() * 9.81;
    let m = sim.machine().unwrap();
    let box_weight = m.body_state(1).unwrap().mass * 9.81;
    sim.run_steps(50_000).unwrap_or_else(|e| panic!("{e}"));
    let (mut dem, mut rapier, mut k) = (0.0, 0.0, 0);
    for _ in 0..1000 {
        sim.run_steps(10).unwrap_or_else(|e| panic!("{e}"));
        let m = sim.machine().unwrap();
        dem += -m.links[1].force.z;
        // impulse on the box from the floor over the last rapier step
        rapier += m.contact_impulse(1, 0).z / (10.0 * 1e-5);
        k += 1;
    }
    let (dem, rapier) = (dem / k as f64, rapier / k as f64);
    let b = sim.machine().unwrap().body_state(1).unwrap();
    eprintln!(
        "spheres {spheres:.4} N, box {box_weight:.4} N; DEM load on the box {dem:.4} N; \
         rapier floor contact on the box {rapier:.4} N; box z = {:.6} m, vz = {:.2e} m/s",
        b.center_of_mass.z, b.velocity.z
    );
    assert!((dem - spheres).abs() < 5e-3 * spheres, "DEM load {dem} N");
    assert!(
        (rapier - spheres - box_weight).abs() < 1e-2 * (spheres + box_weight),
        "rapier floor reaction {rapier} N"
    );
    assert!(b.velocity.norm() < 1e-3);
    // no sphere was pushed by the floor directly: all rest on the box top (z = 0.02 + r)
    let zmin = sim
        .frame()
        .position
        .iter()
        .map(|p| p[2])
        .fold(1.0, f64::min);
    assert!(zmin > 0.02 + 0.004, "a sphere fell off the box: z = {zmin}");
}

#[test]
fn coupled_run_is_deterministic_and_resumes_bit_exactly_from_a_checkpoint() {
    let text = struck_body("velocity_verlet");
    let run = |steps: u64| {
        let (mut sim, _) = build(&text, "struck.toml");
        sim.run_steps(steps).unwrap_or_else(|e| panic!("{e}"));
        sim
    };
    let a = run(14_000);
    let b = run(14_000);
    assert_eq!(a.frame(), b.frame(), "two runs must agree bit for bit");
    let sa = a.machine().unwrap().body_state(0).unwrap();
    assert_eq!(sa, b.machine().unwrap().body_state(0).unwrap());
    // checkpoint at 7003 steps (mid-window), resume, go on to 14000
    let mut first = run(7_003);
    let mut bytes = Vec::new();
    first.save_checkpoint(&mut bytes, 1).expect("save");
    let (mut resumed, _) = build(&text, "struck.toml");
    resumed
        .load_checkpoint(&mut bytes.as_slice(), 1)
        .expect("load");
    resumed
        .run_steps(14_000 - 7_003)
        .unwrap_or_else(|e| panic!("{e}"));
    first
        .run_steps(14_000 - 7_003)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        resumed.frame(),
        a.frame(),
        "resumed run must equal the straight run"
    );
    assert_eq!(resumed.machine().unwrap().body_state(0).unwrap(), sa);
    assert_eq!(first.frame(), a.frame());
    eprintln!(
        "body after 14000 steps: x = {:?} m, v = {:?} m/s (same in all runs)",
        sa.center_of_mass, sa.velocity
    );
}

#[test]
fn bad_body_input_is_refused_with_the_key() {
    let base = loaded_bed("dynamic");
    let cases = [
        (
            "kind = \"dynamic\"",
            "kind = \"floating\"",
            "bodies[0].kind",
        ),
        (
            "half_extents = [0.0235, 0.0235, 0.005]",
            "half_extents = [0.0235, -1.0, 0.005]",
            "bodies[0].colliders[0].half_extents",
        ),
        ("density = 4000.0", "density = 0.0", "has no mass"),
        (
            "density = 4000.0",
            "density = -1.0",
            "bodies[0].colliders[0].density",
        ),
        (
            "density = 4000.0\nmaterial = \"grain\"",
            "density = 4000.0\nmaterial = \"steel\"",
            "bodies[0].colliders[0].material",
        ),
        (
            "shape = \"cuboid\"",
            "shape = \"cone\"",
            "bodies[0].colliders[0].shape",
        ),
        ("substeps = 10", "substeps = 0", "coupling.substeps"),
    ];
    for (from, to, key) in cases {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let e = match try_build(&text, "bad.toml") {
            Ok(_) => panic!("{to} must be refused"),
            Err(e) => e.to_string(),
        };
        eprintln!("{e}");
        assert!(e.contains(key), "{to}: {e}");
    }
    // joints naming unknown bodies, bodies in 2-D
    let j = format!(
        "{base}\n[[joints]]\nname = \"j\"\nkind = \"revolute\"\nbodies = [\"world\", \"lid\"]\nanchor = [0.0, 0.0, 0.0]\naxis = [0.0, 1.0, 0.0]\n"
    );
    let e = match try_build(&j, "bad.toml") {
        Ok(_) => panic!("a joint to an unknown body must be refused"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("joints[0].bodies") && e.contains("lid"), "{e}");
    // rigid bodies need a 3-D scene
    let planar = "[simulation]\ndimension = 2\nduration = 0.1\ndt = 1e-4\n[contact]\nnormal = \"linear\"\nkn = 1e4\nks = 1e4\n[[materials]]\nname = \"m\"\ndensity = 1000.0\nrestitution = 0.5\nfriction = 0.5\n[[bodies]]\nname = \"b\"\nkind = \"fixed\"\nposition = [0.0, 0.0, 0.0]\n[[bodies.colliders]]\nshape = \"ball\"\nradius = 0.1\nmaterial = \"m\"\n";
    let e = match try_build(planar, "bad.toml") {
        Ok(_) => panic!("bodies in 2-D must be refused"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("bodies") && e.contains("3-D"), "{e}");
}

#[test]
fn driven_body_follows_the_master_and_reports_the_wrench() {
    // a driven plate pressed down into the bed at constant speed; the reaction grows as it sinks
    let (mut sim, _) = build(&loaded_bed("driven"), "press.toml");
    sim.run_steps(30_000).unwrap_or_else(|e| panic!("{e}"));
    let m = sim.machine_mut().unwrap();
    let start = m.body_state(0).unwrap().pose;
    let v = V3::new(0.0, 0.0, -0.0875);
    let mut z = Vec::new();
    let mut f = Vec::new();
    for w in 0..800 {
        let m = sim.machine_mut().unwrap();
        let mut pose = start;
        pose.translation.vector += v * (w as f64 * 1e-4);
        m.drive("plate", pose, v, V3::zeros()).expect("drive");
        sim.run_steps(10).unwrap_or_else(|e| panic!("{e}"));
        let m = sim.machine().unwrap();
        z.push(m.body_state(0).unwrap().pose.translation.vector.z);
        f.push(m.links[0].force.z);
    }
    eprintln!(
        "plate z {:.5} → {:.5} m; upward force on it {:.3} → {:.3} N",
        z[0], z[799], f[0], f[799]
    );
    // rapier moved it where the master said
    assert!((z[799] - (start.translation.vector.z - 0.0875 * 0.08)).abs() < 1e-9);
    assert!(
        f[799] > f[0] && f[799] > 0.0,
        "the bed must resist the press"
    );
    let e = sim
        .machine_mut()
        .unwrap()
        .set_velocity("plate", v, V3::zeros());
    assert!(e.is_err(), "a driven body takes a pose, not a velocity");
}

/// A sphere (R 10 mm) dropped onto the top of a fixed body with one collider `collider`
/// whose highest point is at z = 0.05 m.
fn sphere_on(collider: &str) -> String {
    format!(
        r#"
[simulation]
duration = 0.5
dt = 1e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
tangential = "spring"
[[materials]]
name = "m"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.2
friction = 0.5
[[particles]]
kind = "list"
material = "m"
entries = [ {{ position = [0.0, 0.0, 0.062], radius = 0.01 }} ]
[[bodies]]
name = "support"
kind = "fixed"
position = [0.0, 0.0, 0.0]
[[bodies.colliders]]
material = "m"
{collider}
"#
    )
}

#[test]
fn every_collider_shape_is_a_wall_particles_rest_on() {
    let dir = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("coupling_shapes");
    std::fs::create_dir_all(&dir).expect("scratch");
    // a cube of side 0.1 m centred at the origin, as an OBJ file
    let obj = dir.join("cube.obj");
    let mut text = String::new();
    for k in 0..8 {
        let s = |b: usize| if k & b != 0 { 0.05 } else { -0.05 };
        text += &format!("v {} {} {}\n", s(1), s(2), s(4));
    }
    for f in [
        [1, 5, 7, 3],
        [2, 4, 8, 6],
        [1, 2, 6, 5],
        [3, 7, 8, 4],
        [1, 3, 4, 2],
        [5, 6, 8, 7],
    ] {
        text += &format!(
            "f {} {} {}\nf {} {} {}\n",
            f[0], f[1], f[2], f[0], f[2], f[3]
        );
    }
    std::fs::write(&obj, text).expect("obj");
    let r = 0.01f64;
    let m = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * 2500.0;
    let w = m * 9.81;
    let e_star = 1e7 / (2.0 * (1.0 - 0.09));
    let cases = [
        ("ball", "shape = \"ball\"\nradius = 0.05".to_string(), 0.05 * r / (0.05 + r)),
        ("cuboid", "shape = \"cuboid\"\nhalf_extents = [0.05, 0.05, 0.05]".into(), r),
        (
            "cylinder, axis vertical (cap)",
            "shape = \"cylinder\"\nhalf_height = 0.05\nradius = 0.04\nrotation = [90.0, 0.0, 0.0]"
                .into(),
            r,
        ),
        (
            "capsule, lying (side)",
            "shape = \"capsule\"\nhalf_height = 0.05\nradius = 0.05".into(),
            f64::NAN,
        ),
        (
            "convex hull (cube)",
            "shape = \"convex_hull\"\npoints = [[-0.05,-0.05,-0.05],[0.05,-0.05,-0.05],[-0.05,0.05,-0.05],[0.05,0.05,-0.05],[-0.05,-0.05,0.05],[0.05,-0.05,0.05],[-0.05,0.05,0.05],[0.05,0.05,0.05]]".into(),
            r,
        ),
        (
            "mesh (cube.obj)",
            format!("shape = \"mesh\"\nfile = \"{}\"", obj.display()),
            r,
        ),
    ];
    for (name, collider, r_eff) in cases {
        let (mut sim, _) = build(&sphere_on(&collider), "shape.toml");
        sim.run_steps(50_000)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let z = sim.frame().position[0][2];
        let f = sim.wall_forces().iter().map(|(_, f)| f[2]).sum::<f64>();
        // static Hertz overlap under the weight (sphere on a plane or on a sphere); the
        // capsule's side is a cylinder: overlap between the plane and sphere values
        let delta = |re: f64| (3.0 * w / (4.0 * e_star * re.sqrt())).powf(2.0 / 3.0);
        let (lo, hi) = if r_eff.is_nan() {
            (delta(r), delta(0.05 * r / (0.05 + r)))
        } else {
            (delta(r_eff), delta(r_eff))
        };
        let gap = 0.05 + r - z;
        eprintln!(
            "{name}: rests at overlap {gap:.4e} m (Hertz {lo:.4e}–{hi:.4e} m); body carries \
             {:.6} N of {w:.6} N",
            -f
        );
        assert!((-f - w).abs() < 1e-3 * w, "{name}: force {f}");
        assert!(
            gap > 0.98 * lo && gap < 1.02 * hi,
            "{name}: overlap {gap} vs {lo}–{hi}"
        );
    }
}

#[test]
fn tipping_chute_on_a_position_motor_turns_to_its_target_angle() {
    // a plate hinged at one end about y, driven by a position motor to 20°
    let text = r#"
[simulation]
duration = 1.0
dt = 1e-4
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
tangential = "none"
[[materials]]
name = "m"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.5
friction = 0.5
[coupling]
substeps = 10
[[bodies]]
name = "chute"
kind = "dynamic"
position = [0.2, 0.0, 0.0]
[[bodies.colliders]]
shape = "cuboid"
half_extents = [0.2, 0.1, 0.005]
density = 7800.0
material = "m"
[[joints]]
name = "tilt"
kind = "revolute"
bodies = ["world", "chute"]
anchor = [0.0, 0.0, 0.0]
axis = [0.0, 1.0, 0.0]
motor = { target_position = 0.349066, stiffness = 2000.0, damping = 100.0 }
"#;
    // the plate's weight (6.24 kg × 9.81 × 0.2 m = 12.2 N·m) holds it below the target; the
    // offset falls as the motor stiffens (rapier's implicit motor spring: measured offsets
    // 0.067 rad at 2e3 and 0.0069 rad at 2e4 N·m/rad, about 11× the static k·Δθ = τ
    // estimate — rapier's soft-constraint motor, not the coupling; see the note of issue 5)
    let settle = |k: &str| {
        let (mut sim, _) = build(
            &text.replace("stiffness = 2000.0", &format!("stiffness = {k}")),
            "tilt.toml",
        );
        sim.run_steps(10_000).unwrap_or_else(|e| panic!("{e}"));
        let b = sim.machine().unwrap().body_state(0).unwrap();
        let (axis, angle) = b.pose.rotation.axis_angle().expect("turned");
        assert!((axis.y.abs() - 1.0).abs() < 1e-6, "turns about y");
        assert!(b.angular_velocity.norm() < 1e-3, "settled");
        angle
    };
    let (soft, stiff) = (settle("2000.0"), settle("20000.0"));
    eprintln!(
        "chute turned to {soft:.4} rad (k 2e3) and {stiff:.4} rad (k 2e4); target 0.3491 rad"
    );
    assert!(
        soft > stiff && stiff > 0.349066,
        "the weight pulls it below the target"
    );
    assert!(
        (stiff - 0.349066) < 0.01,
        "a stiff motor holds the target: {stiff}"
    );
    assert!(
        (soft - 0.349066) > 5.0 * (stiff - 0.349066),
        "the offset scales with 1/k"
    );
}

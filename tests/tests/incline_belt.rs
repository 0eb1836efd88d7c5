//! A sphere on an incline (sliding and rolling limits) and on a belt (surface velocity),
//! against the rigid-body results.

use demeter_tests::{build, rel_err};

/// One Hertz sphere (R = 5 mm) resting on a floor, with gravity tilted by `theta` so that the
/// floor is an incline of that angle; `surface` is the floor's surface velocity along x [m/s].
fn scene(theta_deg: f64, mu: f64, surface: f64) -> String {
    scene_rolling(theta_deg, mu, surface, 0.0)
}

/// [`scene`] with constant-torque rolling resistance of coefficient `mu_r` (0: none).
fn scene_rolling(theta_deg: f64, mu: f64, surface: f64, mu_r: f64) -> String {
    scene_law(theta_deg, mu, surface, mu_r, "constant_torque")
}

/// [`scene_rolling`] with the rolling law named `law`.
fn scene_law(theta_deg: f64, mu: f64, surface: f64, mu_r: f64, law: &str) -> String {
    let rolling = if mu_r > 0.0 {
        format!("rolling = \"{law}\"")
    } else {
        String::new()
    };
    let t = theta_deg.to_radians();
    let (gx, gz) = (9.81 * t.sin(), -9.81 * t.cos());
    format!(
        r#"
[simulation]
duration = 1.0
dt = "auto"
gravity = [{gx:e}, 0.0, {gz:e}]
[contact]
normal = "hertz"
{rolling}
[[materials]]
name = "m"
youngs_modulus = 1e8
density = 2500.0
restitution = 0.5
friction = {mu:?}
rolling_friction = {mu_r:?}
[[particles]]
kind = "list"
material = "m"
entries = [ {{ position = [0.0, 0.0, 0.004995], radius = 0.005 }} ]
[[walls]]
kind = "plane"
name = "floor"
material = "m"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
surface_velocity = [{surface:?}, 0.0, 0.0]
"#
    )
}

/// Acceleration along x [m/s²] between t = 0.1 s and t = 0.3 s (after the contact transient).
fn acceleration(text: &str) -> f64 {
    let (mut sim, info) = build(text, "incline.toml");
    let n1 = (0.1 / info.dt).round() as u64;
    let n2 = (0.3 / info.dt).round() as u64;
    sim.run_steps(n1).unwrap_or_else(|e| panic!("{e}"));
    let (t1, v1) = (sim.time(), sim.frame().velocity[0][0]);
    sim.run_steps(n2 - n1).unwrap_or_else(|e| panic!("{e}"));
    let (t2, v2) = (sim.time(), sim.frame().velocity[0][0]);
    (v2 - v1) / (t2 - t1)
}

#[test]
fn sphere_slides_down_a_steep_low_friction_incline_at_g_sin_minus_mu_cos() {
    // 30°, μ = 0.1: rolling would need μ ≥ (2/7) tan θ = 0.165, so it slides
    let (theta, mu) = (30f64.to_radians(), 0.1);
    let a = acceleration(&scene(30.0, mu, 0.0));
    let want = 9.81 * (theta.sin() - mu * theta.cos());
    eprintln!("sliding: a = {a:.5} m/s², g(sinθ − μ cosθ) = {want:.5}");
    // 1 %: the transient is over and Coulomb sliding is exact in the model
    assert!(rel_err(a, want) < 0.01, "{a} vs {want}");
}

#[test]
fn sphere_rolls_without_slip_down_a_gentle_incline_at_five_sevenths_g_sin() {
    // 20°, μ = 0.5 > (2/7) tan 20° = 0.104: rolling without slip
    let a = acceleration(&scene(20.0, 0.5, 0.0));
    let want = 5.0 / 7.0 * 9.81 * 20f64.to_radians().sin();
    eprintln!("rolling: a = {a:.5} m/s², (5/7) g sinθ = {want:.5}");
    assert!(rel_err(a, want) < 0.01, "{a} vs {want}");
}

#[test]
fn sphere_on_a_belt_stops_slipping_with_its_contact_point_at_the_belt_speed() {
    // level belt at u = 0.5 m/s under a sphere at rest: friction accelerates the centre
    // (J/m) and spins it back (5J/2m); slip ends when v + ωR = u, so v = 2u/7 and the contact
    // point moves with the belt (a free sphere is not carried at u: that needs rolling
    // resistance or neighbours)
    let u = 0.5;
    let (mut sim, info) = build(&scene(0.0, 0.5, u), "belt.toml");
    sim.run_steps((0.3 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let f = sim.frame();
    let (v, wy) = (f.velocity[0][0], f.angular_velocity[0][1]);
    let contact_point = v - wy * 0.005;
    eprintln!(
        "belt: centre {v:.5} m/s (2u/7 = {:.5}), contact point {contact_point:.5} m/s (u = {u})",
        2.0 * u / 7.0
    );
    assert!(rel_err(v, 2.0 * u / 7.0) < 0.01, "centre {v}");
    assert!(
        rel_err(contact_point, u) < 0.01,
        "contact point {contact_point}"
    );
}

#[test]
fn rolling_resistance_holds_a_sphere_at_rest_below_its_angle_and_lets_it_roll_above() {
    // 10°: tan θ = 0.176 < μ_r = 0.3 (and < μ = 0.5): the sphere stays put
    let (mut sim, info) = build(&scene_rolling(10.0, 0.5, 0.0, 0.3), "rest.toml");
    sim.run_steps((0.5 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let f = sim.frame();
    let (x, v) = (f.position[0][0], f.velocity[0][0]);
    eprintln!("rolling resistance at 10°: x = {x:.3e} m, v = {v:.3e} m/s after 0.5 s");
    // free rolling would have gone ½·(5/7)g sin10°·t² = 0.15 m at 0.61 m/s. The constant torque,
    // limited to what stops the relative spin in one step, lags the friction torque by a step
    // and lets the sphere creep (measured 6e-5 m, 1.2e-4 m/s): held to 1e-3 of free rolling.
    // An elastic-plastic rolling spring (EPSD) would hold it exactly.
    let free_x = 0.5 * 5.0 / 7.0 * 9.81 * 10f64.to_radians().sin() * 0.25;
    let free_v = 5.0 / 7.0 * 9.81 * 10f64.to_radians().sin() * 0.5;
    assert!(
        x.abs() < 1e-3 * free_x && v.abs() < 1e-3 * free_v,
        "x {x}, v {v}"
    );
    // 20°, μ_r = 0.1 < tan θ: it rolls, at a = (5/7) g (sin θ − μ_r cos θ)
    let t = 20f64.to_radians();
    let a = acceleration(&scene_rolling(20.0, 0.5, 0.0, 0.1));
    let want = 5.0 / 7.0 * 9.81 * (t.sin() - 0.1 * t.cos());
    eprintln!("rolling against resistance: a = {a:.5} m/s², (5/7) g (sinθ − μ_r cosθ) = {want:.5}");
    assert!(rel_err(a, want) < 0.01, "{a} vs {want}");
}

#[test]
fn sphere_with_rolling_resistance_on_a_belt_is_carried_at_the_belt_speed() {
    // rolling resistance stops the back-spin the belt's friction gave the sphere, so its
    // centre ends at the belt speed (a free sphere stays at 2u/7)
    let u = 0.5;
    let (mut sim, info) = build(&scene_rolling(0.0, 0.5, u, 0.3), "belt_rolling.toml");
    sim.run_steps((1.0 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let f = sim.frame();
    let (v, wy) = (f.velocity[0][0], f.angular_velocity[0][1]);
    eprintln!("belt with rolling resistance: centre {v:.5} m/s, spin {wy:.3e} rad/s (u = {u})");
    assert!(rel_err(v, u) < 0.01, "centre {v}");
}

#[test]
fn incline_wall_at_twenty_degrees_lets_a_sphere_roll_at_five_sevenths_g_sin() {
    // the same physics as the tilted-gravity incline, with the plane tilted instead
    let text = r#"
[simulation]
duration = 1.0
dt = "auto"
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e8
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "list"
material = "m"
entries = [ { position = [0.0, 0.0, 0.00532], radius = 0.005 } ]
[[walls]]
kind = "incline"
name = "decline"
material = "m"
point = [0.0, 0.0, 0.0]
angle = 20.0
downhill = "+x"
"#;
    let (mut sim, info) = build(text, "decline.toml");
    let n1 = (0.1 / info.dt).round() as u64;
    let n2 = (0.3 / info.dt).round() as u64;
    sim.run_steps(n1).unwrap_or_else(|e| panic!("{e}"));
    let f1 = sim.frame();
    let t1 = sim.time();
    sim.run_steps(n2 - n1).unwrap_or_else(|e| panic!("{e}"));
    let f2 = sim.frame();
    let t = 20f64.to_radians();
    // speed along the slope, downhill direction (cos θ, 0, −sin θ)
    let along = |v: [f64; 3]| v[0] * t.cos() - v[2] * t.sin();
    let a = (along(f2.velocity[0]) - along(f1.velocity[0])) / (sim.time() - t1);
    let want = 5.0 / 7.0 * 9.81 * t.sin();
    eprintln!("incline wall 20°: a = {a:.5} m/s² along the slope, (5/7) g sinθ = {want:.5}");
    assert!(rel_err(a, want) < 0.01, "{a} vs {want}");
}

#[test]
fn elastic_plastic_rolling_spring_holds_a_sphere_without_creep_and_yields_above_its_angle() {
    let (mut sim, info) = build(
        &scene_law(10.0, 0.5, 0.0, 0.3, "elastic_plastic_spring"),
        "epsd_rest.toml",
    );
    sim.run_steps((0.5 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let f = sim.frame();
    let (x, v) = (f.position[0][0], f.velocity[0][0]);
    eprintln!("EPSD at 10°: x = {x:.3e} m, v = {v:.3e} m/s after 0.5 s");
    // the rolling and shear springs take up the load elastically (a few micrometres of
    // settling: k_r θ = m g R sinθ gives θR ≈ 1 µm), the dashpot stops the motion, and the
    // sphere then stays: no creep over another 0.5 s (the constant torque crept 6e-5 m)
    assert!(x.abs() < 1e-5 && v.abs() < 1e-9, "x {x}, v {v}");
    sim.run_steps((0.5 / info.dt).round() as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let x2 = sim.frame().position[0][0];
    eprintln!("EPSD at 10°, 0.5 s later: x moved {:.3e} m", x2 - x);
    assert!((x2 - x).abs() < 1e-9, "crept {} m", x2 - x);
    // 20°, μ_r = 0.1: the spring yields at μ_r R F_n and the sphere rolls as with the constant
    // torque, a = (5/7) g (sin θ − μ_r cos θ)
    let t = 20f64.to_radians();
    let a = acceleration(&scene_law(20.0, 0.5, 0.0, 0.1, "elastic_plastic_spring"));
    let want = 5.0 / 7.0 * 9.81 * (t.sin() - 0.1 * t.cos());
    eprintln!("EPSD rolling at full mobilisation: a = {a:.5} m/s², theory {want:.5}");
    assert!(rel_err(a, want) < 0.01, "{a} vs {want}");
}

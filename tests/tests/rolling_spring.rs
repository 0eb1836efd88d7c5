//! The elastic–plastic rolling spring's parameters per material pair (issue 19, item 4):
//! with either stiffness rule — Ai et al. (2011) `k_r = 2.25 k_n μ_r² R*²` or LIGGGHTS' epsd2
//! `k_r = k_t R*²` — a sphere held on a slope deflects its spring by `M / k_r` under the
//! rolling moment the slope needs, `M = m g R sin θ`; and a sphere rolling on a floor, its spring
//! at the cap `μ_r R F_n`, slows at the constant-torque rate `a = (5/7) μ_r g` (translation
//! and rotation of a solid sphere rolling without slip under a resisting torque `μ_r R m g`:
//! `m a (1 + I/(m R²)) = μ_r m g`, `I = 2/5 m R²`).
//!
//! Hertz–Mindlin stiffnesses at the static overlap δ of `F_n = 4/3 E* √R δ^{3/2}`:
//! `k_n = 2 E* √(R δ)`, `k_t = 8 G* √(R δ)`, with `E* = E / (2 (1 − ν²))` and
//! `G* = G / (2 (2 − ν))` for a sphere on a wall of the same material.

use demeter::Simulation;
use demeter::scene::Scene;

const R: f64 = 0.005;
const E: f64 = 1.0e7;
const NU: f64 = 0.3;
const RHO: f64 = 2500.0;
const G: f64 = 9.81;

fn mass() -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// Static overlap [m] under the normal load `f` [N].
fn overlap(f: f64) -> f64 {
    let e_star = E / (2.0 * (1.0 - NU * NU));
    (3.0 * f / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0)
}

/// One sphere on the floor z = 0 at the static overlap of its weight component `cos_t m g`,
/// with gravity tilted by θ along x, velocity `v` [m/s] along x rolling without slip.
fn scene(rule: &str, extra_contact: &str, mu_r: f64, tan_t: f64, v: f64) -> Scene {
    let (s, c) = (
        tan_t / (1.0 + tan_t * tan_t).sqrt(),
        1.0 / (1.0 + tan_t * tan_t).sqrt(),
    );
    let z = R - overlap(mass() * G * c);
    let text = format!(
        r#"
[simulation]
duration = 0.3
dt = "auto"
integrator = "velocity_verlet"
gravity = [{gx:e}, 0.0, {gz:e}]

[contact]
normal = "hertz"
rolling = "elastic_plastic_spring"
rolling_stiffness = "{rule}"
{extra_contact}

[[materials]]
name = "glass"
youngs_modulus = {E:e}
poisson_ratio = {NU}
density = {RHO}
restitution = 0.5
friction = 0.8
rolling_friction = {mu_r}

[[particles]]
kind = "list"
material = "glass"
entries = [{{ position = [0.0, 0.0, {z:e}], radius = {R}, velocity = [{v}, 0.0, 0.0], angular_velocity = [0.0, {w:e}, 0.0] }}]

[[walls]]
kind = "plane"
name = "floor"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#,
        gx = G * s,
        gz = -G * c,
        w = v / R,
    );
    Scene::from_str(&text, "rolling.toml").expect("scene parses")
}

#[test]
fn static_spring_deflection_under_a_known_torque_is_m_over_kr_for_both_rules() {
    let tan_t: f64 = 0.1;
    let (s, c) = (
        tan_t / (1.0 + tan_t * tan_t).sqrt(),
        1.0 / (1.0 + tan_t * tan_t).sqrt(),
    );
    let mu_r = 0.3; // tan θ < μ_r: the spring holds
    let m = mass();
    let delta = overlap(m * G * c);
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let g_star = E / (2.0 * (1.0 + NU)) / (2.0 * (2.0 - NU));
    let kn = 2.0 * e_star * (R * delta).sqrt();
    let kt = 8.0 * g_star * (R * delta).sqrt();
    let torque = m * G * R * s;
    for (rule, kr) in [
        ("ai2011", 2.25 * kn * mu_r * mu_r * R * R),
        ("epsd2", kt * R * R),
    ] {
        // a dashpot for both (epsd2 has none by default) so the spring comes to rest
        let sc = scene(rule, "rolling_damping = 0.3", mu_r, tan_t, 0.0);
        let mut sim = sc.build().expect("builds");
        let dt = sim.dt();
        let steps = (0.3 / dt).round() as u64;
        // the sphere's rotation about y since the start: the rolling spring's deflection
        let mut angle = 0.0;
        for _ in 0..steps {
            sim.step().expect("stable");
            angle += sim.frame().angular_velocity[0][1] * dt;
        }
        let want = torque / kr;
        assert!(
            (angle / want - 1.0).abs() < 5e-3,
            "{rule}: deflection {angle:.6e} rad, M/k_r = {want:.6e} rad"
        );
        // the stored rolling moment is the torque the slope needs
        let Simulation::Spatial(w) = &sim else {
            panic!("3-D")
        };
        let hist = w.state.neighbors.wall_history.rolling[0];
        assert!(
            (hist.norm() / torque - 1.0).abs() < 5e-3,
            "{rule}: moment {:.6e} N·m, m g R sin θ = {torque:.6e} N·m",
            hist.norm()
        );
        // at rest
        assert!(sim.frame().velocity[0][0].abs() < 1e-5);
    }
}

#[test]
fn a_rolling_sphere_slows_at_the_constant_torque_rate_once_the_spring_yielded() {
    let mu_r = 0.1;
    let a = 5.0 / 7.0 * mu_r * G;
    for rule in ["epsd2", "ai2011"] {
        let sc = scene(rule, "", mu_r, 0.0, 0.5);
        let mut sim = sc.build().expect("builds");
        let dt = sim.dt();
        let (n1, n2) = ((0.02 / dt).round() as u64, (0.2 / dt).round() as u64);
        sim.run_steps(n1).expect("stable");
        let (t1, v1) = (sim.time(), sim.frame().velocity[0][0]);
        sim.run_steps(n2 - n1).expect("stable");
        let (t2, v2) = (sim.time(), sim.frame().velocity[0][0]);
        let f = sim.frame();
        // still rolling without slip
        assert!((f.angular_velocity[0][1] * R / v2 - 1.0).abs() < 1e-2);
        let got = (v1 - v2) / (t2 - t1);
        assert!(
            (got / a - 1.0).abs() < 1e-2,
            "{rule}: deceleration {got:.5} m/s², (5/7) μ_r g = {a:.5} m/s²"
        );
    }
}

#[test]
fn rolling_spring_keys_without_the_spring_law_are_refused() {
    let text = r#"
[simulation]
duration = 0.1
[contact]
normal = "hertz"
rolling = "constant_torque"
rolling_stiffness = "epsd2"
[[materials]]
name = "glass"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.5
"#;
    let e = Scene::from_str(text, "r.toml")
        .expect("parses")
        .build()
        .expect_err("no spring")
        .to_string();
    assert!(
        e.contains("contact.rolling_stiffness") && e.contains("elastic_plastic_spring"),
        "{e}"
    );
}

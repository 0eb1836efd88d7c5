//! Chung & Ooi (2011), Granular Matter 13:643, single-contact benchmarks 1–3 (normal impacts),
//! against the analytic Hertz solution (physics notes: δ_max, F_max, t_c) and the input
//! restitution. The rigid plane of tests 2–3 is a plane wall of E = 1e20 Pa, so E* equals the
//! sphere's E/(1−ν²) to 1 part in 1e9.

use demeter::pipeline::Simulation;
use demeter_tests::{HertzImpact, build, e_star, rel_err, sphere_mass};

/// What one impact run measured.
#[derive(Debug, Default)]
struct Impact {
    /// peak contact force [N]
    f_max: f64,
    /// peak overlap [m]
    delta_max: f64,
    /// contact duration: steps with a contact × dt [s]
    t_c: f64,
    /// normal velocity of the (first) sphere after the contact [m/s]
    v_out: f64,
}

/// Runs until the contact has opened and `tail` more steps have passed; `measure` returns
/// (force magnitude, overlap, in contact) of the current state.
fn run_impact(
    sim: &mut Simulation,
    max_steps: u64,
    measure: impl Fn(&Simulation) -> (f64, f64, bool, f64),
) -> Impact {
    let mut out = Impact::default();
    let mut contact_steps = 0u64;
    let mut touched = false;
    let mut after = 0;
    for _ in 0..max_steps {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let (f, d, c, v) = measure(sim);
        out.f_max = out.f_max.max(f);
        out.delta_max = out.delta_max.max(d);
        if c {
            contact_steps += 1;
            touched = true;
        } else if touched {
            after += 1;
            if after > 10 {
                out.v_out = v;
                break;
            }
        }
    }
    assert!(
        touched && after > 10,
        "contact never ended within {max_steps} steps"
    );
    out.t_c = contact_steps as f64 * sim.dt();
    out
}

/// Test 1: two equal glass spheres, E 48 GPa, ν 0.20, ρ 2800, R 10 mm, ±10 m/s, e = 1.
#[test]
fn chung_ooi_1_two_glass_spheres_match_hertz_peak_force_overlap_and_duration() {
    let (e, nu, rho, r, v) = (48e9, 0.20, 2800.0, 0.01, 10.0);
    let m = sphere_mass(r, rho);
    let h = HertzImpact {
        e_star: e_star(e, nu, e, nu),
        r_eff: 0.5 * r,
        m_eff: 0.5 * m,
        v: 2.0 * v,
    };
    let dt = h.contact_time() / 2000.0;
    let gap = 1e-4; // 5 µs of free flight before contact
    let text = format!(
        r#"
[simulation]
duration = 1e-4
dt = {dt:e}
integrator = "velocity_verlet"
gravity = [0.0, 0.0, 0.0]
[contact]
normal = "hertz"
tangential = "none"
damping = "restitution"
[[materials]]
name = "glass"
youngs_modulus = {e:e}
poisson_ratio = {nu:?}
density = {rho:?}
restitution = 1.0
[[particles]]
kind = "list"
material = "glass"
entries = [
  {{ position = [{x0:e}, 0.0, 0.0], radius = {r:?}, velocity = [{v:?}, 0.0, 0.0] }},
  {{ position = [{x1:e}, 0.0, 0.0], radius = {r:?}, velocity = [-{v:?}, 0.0, 0.0] }},
]
"#,
        x0 = -(r + 0.5 * gap),
        x1 = r + 0.5 * gap,
    );
    let (mut sim, _) = build(&text, "chung_ooi_1.toml");
    let got = run_impact(&mut sim, 100_000, |s| {
        let f = s.frame();
        let fx = f.force[0][0].abs();
        let d = 2.0 * r - (f.position[1][0] - f.position[0][0]);
        (fx, d.max(0.0), s.contact_count().0 > 0, f.velocity[0][0])
    });
    eprintln!(
        "C&O 1 glass: F_max {:.4e} N (analytic {:.4e}, C&O 10.7 kN), δ_max {:.4e} m (analytic {:.4e}, C&O 274 µm), \
         t_c {:.4e} s (analytic {:.4e}, C&O 40.4 µs), e {:.6}",
        got.f_max,
        h.f_max(),
        got.delta_max,
        h.delta_max(),
        got.t_c,
        h.contact_time(),
        -got.v_out / v
    );
    // 1 %: the analytic Hertz values are exact for the continuous problem; at 2000 steps per
    // contact the sampling error of the peaks is ~(π/2000)² ≈ 3e-6 and that of t_c one step
    // (5e-4); the 2.87 coefficient is 0.06 % off the exact 2.868. 1 % leaves margin for both and
    // is ten times tighter than practice (Kratos: < 10 %).
    assert!(rel_err(got.f_max, h.f_max()) < 0.01, "F_max {}", got.f_max);
    assert!(
        rel_err(got.delta_max, h.delta_max()) < 0.01,
        "δ_max {}",
        got.delta_max
    );
    assert!(rel_err(got.t_c, h.contact_time()) < 0.01, "t_c {}", got.t_c);
    // the paper's rounded figures, to 3 significant figures (0.5 %)
    assert!(rel_err(h.f_max(), 10.7e3) < 5e-3 && rel_err(h.delta_max(), 274e-6) < 5e-3);
    // elastic: the spheres leave at the speed they came, 1 % as for the restitution sweep
    assert!(rel_err(-got.v_out, v) < 0.01, "v_out {}", got.v_out);
}

/// A sphere (material `sphere`) moving down onto a rigid plane at z = 0 (material `plate`).
#[allow(clippy::too_many_arguments)]
fn sphere_on_plane_scene(
    normal: &str,
    e: f64,
    nu: f64,
    rho: f64,
    r: f64,
    v: f64,
    restitution: f64,
    dt: f64,
) -> String {
    let gap = 1e-3 * r;
    format!(
        r#"
[simulation]
duration = 1.0
dt = {dt:e}
integrator = "velocity_verlet"
gravity = [0.0, 0.0, 0.0]
[contact]
{normal}
tangential = "none"
damping = "restitution"
[[materials]]
name = "sphere"
youngs_modulus = {e:e}
poisson_ratio = {nu:?}
density = {rho:?}
restitution = 1.0
[[materials]]
name = "plate"
youngs_modulus = 1e20
poisson_ratio = 0.3
density = 7800.0
restitution = 1.0
[[pairs]]
materials = ["sphere", "plate"]
restitution = {restitution:?}
[[particles]]
kind = "list"
material = "sphere"
entries = [ {{ position = [0.0, 0.0, {z:e}], radius = {r:e}, velocity = [0.0, 0.0, -{v:?}] }} ]
[[walls]]
kind = "plane"
name = "plate"
material = "plate"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#,
        z = r + gap
    )
}

fn plane_measure(r: f64) -> impl Fn(&Simulation) -> (f64, f64, bool, f64) {
    move |s: &Simulation| {
        let f = s.frame();
        let wf = s.wall_forces();
        assert_eq!(wf[0].0, "plate");
        let d = r - f.position[0][2];
        (
            wf[0].1[2].abs(),
            d.max(0.0),
            s.contact_count().1 > 0,
            f.velocity[0][2],
        )
    }
}

/// Test 2: Al alloy sphere (70 GPa, 0.30, 2699) of R = 0.1 m onto a rigid plane at 0.2 m/s.
#[test]
fn chung_ooi_2_aluminium_sphere_on_rigid_plane_matches_hertz() {
    let (e, nu, rho, r, v) = (70e9, 0.30, 2699.0, 0.1, 0.2);
    let h = HertzImpact {
        e_star: e_star(e, nu, 1e20, 0.3),
        r_eff: r,
        m_eff: sphere_mass(r, rho),
        v,
    };
    let dt = h.contact_time() / 2000.0;
    let text = sphere_on_plane_scene(r#"normal = "hertz""#, e, nu, rho, r, v, 1.0, dt);
    let (mut sim, _) = build(&text, "chung_ooi_2.toml");
    let got = run_impact(&mut sim, 100_000, plane_measure(r));
    eprintln!(
        "C&O 2 Al: F_max {:.4e} N (analytic {:.4e}, C&O 11.4 kN), δ_max {:.4e} m (analytic {:.4e}), \
         t_c {:.4e} s (analytic {:.4e}, C&O 0.732 ms), e {:.6}",
        got.f_max,
        h.f_max(),
        got.delta_max,
        h.delta_max(),
        got.t_c,
        h.contact_time(),
        got.v_out / v
    );
    // 1 %, as in test 1 (same resolution, same arguments)
    assert!(rel_err(got.f_max, h.f_max()) < 0.01, "F_max {}", got.f_max);
    assert!(
        rel_err(got.delta_max, h.delta_max()) < 0.01,
        "δ_max {}",
        got.delta_max
    );
    assert!(rel_err(got.t_c, h.contact_time()) < 0.01, "t_c {}", got.t_c);
    // the paper's rounded figures (3 significant figures: 0.5 %)
    assert!(rel_err(h.f_max(), 11.4e3) < 5e-3 && rel_err(h.contact_time(), 0.732e-3) < 5e-3);
    assert!(rel_err(got.v_out, v) < 0.01, "v_out {}", got.v_out);
}

/// Rebound/impact normal speed for one restitution `e` of a sphere on the rigid plane.
fn restitution_of(normal: &str, e_in: f64, kn: Option<f64>, steps_per_contact: f64) -> f64 {
    // Test 3: aluminium oxide 380 GPa, ν 0.23, ρ 4000, R 2.5 mm, 3.9 m/s
    let (e, nu, rho, r, v) = (380e9, 0.23, 4000.0, 2.5e-3, 3.9);
    let m = sphere_mass(r, rho);
    // contact time: Hertz at the impact speed, or the linear spring's π √(m/k) (the undamped
    // half period; damping lengthens it, so 1000 steps of this is the coarsest resolution)
    let t_c = match kn {
        None => HertzImpact {
            e_star: e_star(e, nu, 1e20, 0.3),
            r_eff: r,
            m_eff: m,
            v,
        }
        .contact_time(),
        Some(k) => std::f64::consts::PI * (m / k).sqrt(),
    };
    let law = match kn {
        None => normal.to_string(),
        Some(k) => format!("{normal}\nkn = {k:e}"),
    };
    let text = sphere_on_plane_scene(&law, e, nu, rho, r, v, e_in, t_c / steps_per_contact);
    let (mut sim, _) = build(&text, "chung_ooi_3.toml");
    let got = run_impact(&mut sim, 1_000_000, plane_measure(r));
    got.v_out / v
}

/// Worst relative restitution error over e = 0.1 … 1.0 at 1000 steps per contact.
fn worst_restitution_error(law: &str, kn: Option<f64>) -> f64 {
    let mut worst: f64 = 0.0;
    for k in 1..=10 {
        let e_in = k as f64 / 10.0;
        let e = restitution_of(law, e_in, kn, 1000.0);
        eprintln!(
            "C&O 3 {law}: input e {e_in:.1} → measured {e:.6} ({:+.3e} rel)",
            e / e_in - 1.0
        );
        worst = worst.max(rel_err(e, e_in));
    }
    worst
}

// 1 % in both laws: the damping is calibrated (RK4 + bisection to 1e-10) for exactly this
// dimensionless collision, so only the time discretisation at 1000 steps per contact remains
// (≈ (π/1000)² ~ 1e-5 for Hertz, O(1/1000) for the linear dashpot's jump at touch); the brief's
// requirement is 1 %.
#[test]
fn chung_ooi_3_hertz_restitution_sweep_returns_the_input_restitution() {
    let worst = worst_restitution_error(r#"normal = "hertz""#, None);
    assert!(worst < 0.01, "worst relative error {worst:e}");
}

/// Test 3 with the linear spring–dashpot law (kn given): same sweep.
#[test]
fn chung_ooi_3_linear_restitution_sweep_returns_the_input_restitution() {
    let worst = worst_restitution_error(r#"normal = "linear""#, Some(1e7));
    assert!(worst < 0.01, "worst relative error {worst:e}");
}

/// At coarse steps the restitution still holds within a stated error: the normal dashpot sees
/// the velocity predicted to the force time (second order), not the half-step velocity that
/// lags by a·Δt/2 (which gave −27 % for linear e = 0.1 at 20 steps per contact).
#[test]
fn restitution_holds_at_coarse_steps() {
    // (law, kn, steps per contact, tolerance)
    // Hertz at 20 steps (≈ what dt = "auto" gives an impact at its characteristic speed): the
    // dashpot ∝ δ^¼ vanishes at touch, the error is second order; measured worst +3.8 % at
    // e = 0.1 (a small rebound from large velocities), so 5 %.
    // Linear at 50 steps: the dashpot force c·v jumps at touch, and where in the step the touch
    // falls is an O(Δt) error in impulse, so the error is first order; measured worst −8.2 % at
    // e = 0.1, so 10 %.
    let cases = [
        (r#"normal = "hertz""#, None, 20.0, 0.05),
        (r#"normal = "linear""#, Some(1e7), 50.0, 0.10),
    ];
    for (law, kn, steps, tol) in cases {
        let mut worst: f64 = 0.0;
        for e_in in [0.1, 0.3, 0.5, 0.7, 0.9] {
            let e = restitution_of(law, e_in, kn, steps);
            eprintln!(
                "restitution at {steps} steps/contact, {law}: input {e_in:.1} → {e:.5} ({:+.3e} rel)",
                e / e_in - 1.0
            );
            worst = worst.max(rel_err(e, e_in));
        }
        assert!(worst < tol, "{law}: worst relative error {worst:e}");
    }
}

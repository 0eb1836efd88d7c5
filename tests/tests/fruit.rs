//! Fruit that bruises: the apple drop of the physics notes against Hertz theory, the absorbed
//! energy of a viscoelastic impact against the kinetic energy lost, bruise volumes.

use demeter::features::{Fruit, Partner};
use demeter_tests::{HertzImpact, build, e_star, rel_err, sphere_mass};

/// An apple (R 40 mm, E 3 MPa, ν 0.35, ρ 840) dropped from 0.3 m onto a steel plate: it starts
/// 0.1 mm above the plate with the speed of the fall, √(2 g h).
fn apple_drop(restitution: f64) -> String {
    let v = (2.0f64 * 9.81 * 0.3).sqrt();
    format!(
        r#"
[simulation]
duration = 0.02
# 1e-5 s resolves the 6 ms contact in 600 steps ("auto" would take 0.1 t_c: stable, but the
# peak force is then only good to a few per cent)
dt = 1e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
tangential = "spring"
[[materials]]
name = "apple"
youngs_modulus = 3e6
poisson_ratio = 0.35
density = 840.0
restitution = {restitution}
friction = 0.42
[[materials]]
name = "steel"
youngs_modulus = 2e11
poisson_ratio = 0.3
density = 7800.0
restitution = {restitution}
friction = 0.42
[[pairs]]
materials = ["apple", "steel"]
restitution = {restitution}
[[particles]]
kind = "list"
material = "apple"
entries = [ {{ position = [0.0, 0.0, 0.0401], radius = 0.04, velocity = [0.0, 0.0, -{v}] }} ]
[[walls]]
kind = "plane"
name = "plate"
material = "steel"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[bruising]
materials = ["apple"]
susceptibility = 3e-6
failure_stress = 2.9e5
"#
    )
}

#[test]
fn elastic_apple_drop_matches_hertz_peak_force_and_contact_time() {
    let (mut sim, info) = build(&apple_drop(1.0), "apple.toml");
    let steps = (0.02 / info.dt) as u64;
    sim.run_steps(steps).unwrap_or_else(|e| panic!("{e}"));
    let log = sim.impacts();
    assert_eq!(log.len(), 1, "one impact: {log:?}");
    let (fruit, partner, imp) = log[0];
    assert_eq!(fruit, Fruit::Particle(0));
    assert_eq!(partner, Partner::Wall(0));
    let v = (2.0f64 * 9.81 * 0.3).sqrt();
    let h = HertzImpact {
        e_star: e_star(3e6, 0.35, 2e11, 0.3),
        r_eff: 0.04,
        m_eff: sphere_mass(0.04, 840.0),
        v,
    };
    // the contact lasts from the first to the last evaluation in contact, plus one step
    let tc = imp.end - imp.start + info.dt;
    let a = (0.04 * h.delta_max()).sqrt();
    let p0 = 1.5 * h.f_max() / (std::f64::consts::PI * a * a);
    eprintln!(
        "apple drop: peak force {:.1} N (Hertz {:.1} N, notes 328 N), contact {:.3} ms (Hertz \
         {:.3} ms, notes 6.1 ms), peak pressure {:.3} MPa (Hertz {:.3} MPa, notes 0.77 MPa), \
         dt = {:.3e} s",
        imp.peak_force,
        h.f_max(),
        tc * 1e3,
        h.contact_time() * 1e3,
        imp.peak_pressure / 1e6,
        p0 / 1e6,
        info.dt
    );
    // the issue's figures within 3 % (gravity adds 2.2 N of weight to the 328 N: 0.7 %)
    assert!(
        rel_err(imp.peak_force, 328.0) < 0.03,
        "F_max {}",
        imp.peak_force
    );
    assert!(rel_err(tc, 6.1e-3) < 0.03, "t_c {tc}");
    assert!(
        rel_err(imp.peak_pressure, 0.77e6) < 0.03,
        "p0 {}",
        imp.peak_pressure
    );
    // and the analytic Hertz values within 1.5 %: the step resolves the contact in 600 steps;
    // the weight (2.2 N, 0.7 % of F_max) presses on top of the impact, which Hertz's
    // free-flight formula leaves out
    assert!(rel_err(imp.peak_force, h.f_max()) < 0.015);
    assert!(rel_err(tc, h.contact_time()) < 0.01);
    // an elastic impact absorbs nothing: no bruise
    assert!(imp.absorbed.abs() < 1e-9, "absorbed {}", imp.absorbed);
    let r = sim.bruise_report();
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].bruise_volume, 0.0);
}

#[test]
fn absorbed_energy_of_a_damped_apple_drop_equals_the_kinetic_energy_lost() {
    for e in [0.65, 0.3] {
        let (mut sim, info) = build(&apple_drop(e), "apple.toml");
        let m = sim.frame().mass[0];
        // speed just before the touch and just after the release
        let (mut v_in, mut v_out, mut touching, mut released) = (0.0, 0.0, false, false);
        let steps = (0.03 / info.dt) as u64;
        for _ in 0..steps {
            let before = sim.frame().velocity[0][2];
            sim.step().unwrap_or_else(|e| panic!("{e}"));
            let (c, _) = sim.contact_count();
            let wall_contacts = sim.contact_count().1;
            let _ = c;
            if wall_contacts > 0 && !touching {
                touching = true;
                v_in = before;
            }
            if wall_contacts == 0 && touching && !released {
                released = true;
                v_out = sim.frame().velocity[0][2];
            }
        }
        assert!(released, "the apple must bounce off");
        let lost = 0.5 * m * (v_in * v_in - v_out * v_out);
        let log = sim.impacts();
        assert!(!log.is_empty());
        let imp = log[0].2;
        let e_meas = -v_out / v_in;
        eprintln!(
            "e = {e}: rebound {e_meas:.4}; kinetic energy lost {lost:.5} J, absorbed {:.5} J \
             (difference {:.3} %); peak force {:.1} N, peak pressure {:.3} MPa; bruise {:.1} mm³",
            imp.absorbed,
            100.0 * rel_err(imp.absorbed, lost),
            imp.peak_force,
            imp.peak_pressure / 1e6,
            sim.bruise_report()[0].bruise_volume * 1e9
        );
        // the restitution is calibrated exactly for Hertz damping without gravity; the weight
        // acting through the 6 ms contact costs up to g t_c / v = 0.025 of the rebound
        assert!(e_meas < e && e - e_meas < 0.025, "rebound {e_meas}");
        // W = ∫(F − F_el) v dt equals the KE lost up to the time discretisation (O(dt) of the
        // velocities read at the step before the touch and after the release: 1 %)
        assert!(
            rel_err(imp.absorbed, lost) < 0.01,
            "absorbed {} vs lost {lost}",
            imp.absorbed
        );
        // 0.77 MPa > σ_f = 0.29 MPa: the impact bruises, BV = S W
        let bv = sim.bruise_report()[0].bruise_volume;
        assert!(rel_err(bv, 3e-6 * imp.absorbed) < 1e-12);
    }
}

#[test]
fn soft_impacts_below_the_failure_stress_do_not_bruise() {
    // a drop from 2 mm: p0 ∝ v^{2/5}: (0.198/2.43)^{0.4} × 0.77 MPa ≈ 0.28 MPa < 0.29 MPa
    let text = apple_drop(0.65).replace(
        &format!("-{}", (2.0f64 * 9.81 * 0.3).sqrt()),
        &format!("-{}", (2.0f64 * 9.81 * 0.002).sqrt()),
    );
    let (mut sim, info) = build(&text, "apple.toml");
    sim.run_steps((0.01 / info.dt) as u64)
        .unwrap_or_else(|e| panic!("{e}"));
    let r = sim.bruise_report();
    eprintln!(
        "2 mm drop: peak pressure {:.3} MPa, absorbed {:.2e} J, bruise {} m³",
        r[0].peak_pressure / 1e6,
        r[0].absorbed,
        r[0].bruise_volume
    );
    assert!(r[0].peak_pressure < 2.9e5 && r[0].peak_pressure > 2.0e5);
    assert!(r[0].absorbed > 0.0);
    assert_eq!(r[0].bruise_volume, 0.0);
}

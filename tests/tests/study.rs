//! The speed/accuracy and stability studies (`demeter study`).

use demeter::pipeline::Integrator;
use demeter::study::order::{hertz_order, smooth_order};
use demeter::study::stability::{StabilityCase, oscillator_energy_ratio, stability_limit};
use demeter::study::{Law, Variant, scene_study};

#[test]
fn stability_sweep_finds_the_central_difference_limit_of_the_two_disc_example() {
    let crit = StabilityCase::TwoDiscs.critical_step().expect("builds");
    // the engine's critical step is the analytic 2/ω_max = 2/√(3K/m) = 0.100 s
    assert!((crit - 0.1).abs() < 1e-9, "critical step {crit}");
    for integ in [Integrator::CentralDifference, Integrator::VelocityVerlet] {
        let lim = stability_limit(StabilityCase::TwoDiscs, integ)
            .expect("runs")
            .expect("stable below the limit");
        eprintln!("{}: largest stable dt = {lim:.4} × 0.100 s", integ.name());
        // 1 % of the analytic limit (the bisection stops at 0.1 %)
        assert!((lim - 1.0).abs() < 0.01, "{}: {lim}", integ.name());
    }
}

#[test]
fn explicit_euler_is_unstable_at_every_step_on_the_undamped_oscillator() {
    for r in [1e-4, 1e-3, 1e-2, 0.1, 0.3] {
        let (ee, exact) = oscillator_energy_ratio(Integrator::ExplicitEuler, r, 2.0).expect("runs");
        let (vv, _) = oscillator_energy_ratio(Integrator::VelocityVerlet, r, 2.0).expect("runs");
        eprintln!(
            "dt = {r} × 2/ω: explicit Euler E/E0 = {ee:.9} (theory (1+(ωΔt)²)^n = {exact:.9}), velocity Verlet {vv:.9}"
        );
        // explicit Euler multiplies the energy by exactly 1 + (ωΔt)² per step: growth at every
        // step size, matching the theory to 1e-6 (round-off of n ≈ 1e5 steps)
        assert!(
            ee > 1.0 && ((ee - 1.0) / (exact - 1.0) - 1.0).abs() < 1e-6,
            "{ee} vs {exact}"
        );
        // velocity Verlet stays bounded: its energy error is O((ωΔt)²) and does not grow
        assert!((vv - 1.0).abs() < 4.0 * (2.0 * r).powi(2), "VV {vv}");
    }
    assert_eq!(
        stability_limit(StabilityCase::TwoDiscs, Integrator::ExplicitEuler).expect("runs"),
        None
    );
}

#[test]
fn measured_convergence_order_matches_theory_on_the_smooth_oscillator() {
    for (integ, theory) in [
        (Integrator::CentralDifference, 2.0),
        (Integrator::VelocityVerlet, 2.0),
        (Integrator::SymplecticEuler, 1.0),
        (Integrator::ExplicitEuler, 1.0),
    ] {
        let order = smooth_order(integ).expect("runs");
        eprintln!(
            "{}: measured order {order:.3} (theory {theory})",
            integ.name()
        );
        assert!((order - theory).abs() < 0.2, "{}: {order}", integ.name());
    }
}

#[test]
fn hertz_impact_reports_the_order_left_after_contact_onset() {
    let (f, t) = hertz_order(Integrator::VelocityVerlet).expect("runs");
    eprintln!("Hertz impact, velocity Verlet: peak-force order {f:.3}, contact-time order {t:.3}");
    // the literature (Kruggel-Emden et al. 2008) says the order drops at contact onset:
    // the contact time, decided by the δ^{3/2} onset, converges far below second order
    assert!(t < 1.5, "contact-time order {t}");
    assert!(f.is_finite() && t.is_finite());
}

const SMALL_SCENE: &str = r#"
[simulation]
duration = 0.08
dt = "auto"
gravity = [0.0, 0.0, -9.81]
seed = 3
[contact]
normal = "hertz"
[[materials]]
name = "glass"
youngs_modulus = 1.0e8
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "random"
material = "glass"
count = 150
radius = 0.001
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.02]
[[walls]]
kind = "box"
name = "box"
material = "glass"
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.03]
"#;

#[test]
fn advise_picks_a_variant_that_is_faster_than_the_default_and_within_tolerance_when_rerun() {
    let scene = demeter::scene::Scene::from_str(SMALL_SCENE, "small.toml").expect("parses");
    let tol = 0.05;
    let variants = Variant::sweep(
        &[0.2, 0.4, 0.7, 1.0],
        &[Integrator::VelocityVerlet, Integrator::SymplecticEuler],
        &[Law::Hertz],
        &[1.0, 0.1],
    );
    let results = scene_study::study(&scene, &variants, 0.08).expect("study runs");
    let pick = scene_study::advise(&results, tol).expect("some variant is within 5 %");
    eprintln!(
        "advised {} with error {:.3e} in {:.3e} s",
        pick.variant.label(),
        pick.error,
        pick.wall_seconds
    );
    // re-run the advised variant and the default independently against the reference
    let again = scene_study::study(&scene, &[pick.variant, Variant::DEFAULT], 0.08).expect("runs");
    eprintln!(
        "re-run: advised error {:.3e} ({:.3e} particle-steps), default error {:.3e} ({:.3e} particle-steps)",
        again[0].error,
        again[0].particle_steps as f64,
        again[1].error,
        again[1].particle_steps as f64
    );
    // the runs are deterministic: the re-run error is the advised one, under the tolerance
    assert!(again[0].error < tol, "re-run error {}", again[0].error);
    // faster than the default: measured as work (particle-steps), which wall time follows on a
    // quiet machine but which does not scatter with the machine's load
    assert!(again[0].particle_steps < again[1].particle_steps);
}

#[test]
fn stability_charts_are_valid_svg_and_png_with_one_series_per_integrator() {
    let dir = std::env::temp_dir().join(format!("demeter-study-{}", std::process::id()));
    let report =
        demeter::study::stability_study(&dir, &[0.2, 0.9, 1.5], (480, 360)).expect("study runs");
    assert_eq!(report.limits.len(), 8);
    for case in ["two-discs", "dense-bed"] {
        let svg = std::fs::read_to_string(dir.join(format!("stability_{case}.svg"))).expect("svg");
        assert!(
            svg.starts_with("<svg") || svg.contains("<svg"),
            "not an SVG"
        );
        for integ in Integrator::ALL {
            assert!(
                svg.contains(integ.name()),
                "{case}: legend lacks {}",
                integ.name()
            );
        }
        assert!(svg.contains("dt / dt_crit"));
        let png = std::fs::read(dir.join(format!("stability_{case}.png"))).expect("png");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    }
    let csv = std::fs::read_to_string(dir.join("limits.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 9);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn accuracy_study_of_a_reference_case_writes_a_chart_with_every_group_and_the_front() {
    use demeter::study::cases::Case;
    let variants = Variant::sweep(
        &[0.1, 0.4, 0.9],
        &[Integrator::CentralDifference, Integrator::SymplecticEuler],
        Case::TwoDiscs.laws(),
        &[1.0],
    );
    let results: Vec<_> = variants
        .iter()
        .map(|v| Case::TwoDiscs.run(v, 1).expect("runs"))
        .collect();
    for r in &results {
        eprintln!("{}: error {:.3e}", r.variant.label(), r.error);
    }
    // the errors fall with the step (second order for central difference)
    assert!(results[0].error < results[2].error);
    let dir = std::env::temp_dir().join(format!("demeter-accuracy-{}", std::process::id()));
    demeter::study::write_accuracy_outputs(&results, "two discs", &dir, (480, 360))
        .expect("outputs");
    let svg = std::fs::read_to_string(dir.join("accuracy.svg")).expect("svg");
    for g in [
        "central_difference linear",
        "symplectic_euler linear",
        "Pareto front",
        "cost [particle-steps]",
    ] {
        assert!(svg.contains(g), "SVG lacks {g}");
    }
    let png = std::fs::read(dir.join("accuracy.png")).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let csv = std::fs::read_to_string(dir.join("results.csv")).expect("csv");
    // header + one row per variant and observable (u1 at four times)
    assert_eq!(csv.lines().count(), 1 + 4 * results.len());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn scene_study_reports_the_mass_flow_through_each_measurement_plane() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/hopper.toml"
    ))
    .expect("hopper scene");
    let scene = demeter::scene::Scene::from_str(&text, "hopper.toml").expect("parses");
    let (obs, _, _, failure) =
        scene_study::run_variant(&scene, &scene_study::REFERENCE, 0.6).expect("runs");
    assert!(failure.is_none(), "{failure:?}");
    let flow = obs
        .iter()
        .find(|(n, _)| n == "orifice mass flow [kg/s]")
        .unwrap_or_else(|| panic!("no mass-flow observable in {obs:?}"));
    eprintln!(
        "hopper mass flow over the last quarter of 0.6 s: {:.4e} kg/s",
        flow.1
    );
    // the discharge is under way by then: the whole 600-grain charge (5.2e-2 kg) leaves in
    // under a second, so the rate is of order 5e-2 kg/s
    assert!(flow.1 > 1e-2 && flow.1 < 0.5, "{}", flow.1);
}

#[test]
fn scene_study_reports_the_bruise_energy_of_fruit_impacts() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenes/pear_drop.toml"
    ))
    .expect("pear drop scene");
    let scene = demeter::scene::Scene::from_str(&text, "pear_drop.toml").expect("parses");
    let energy = |v: &demeter::study::Variant| {
        let (obs, _, _, failure) = scene_study::run_variant(&scene, v, 0.5).expect("runs");
        assert!(failure.is_none(), "{failure:?}");
        let find = |name: &str| {
            obs.iter()
                .find(|(n, _)| n == name)
                .map(|(_, x)| *x)
                .unwrap_or_else(|| panic!("no {name} observable in {obs:?}"))
        };
        (find("bruise energy [J]"), find("bruise volume [m3]"))
    };
    let (fine, fine_bv) = energy(&scene_study::REFERENCE);
    let coarse_variant = demeter::study::Variant {
        dt_fraction: 0.5,
        ..scene_study::REFERENCE
    };
    let (coarse, _) = energy(&coarse_variant);
    eprintln!(
        "pear drop, 0.5 s: bruise energy {fine:.5} J (fine step), {coarse:.5} J at 0.5 of the \
         critical step ({:+.2} %); bruise volume {:.1} mm³",
        100.0 * (coarse - fine) / fine,
        fine_bv * 1e9
    );
    // the 0.5 m drop (≈ 1 J of impact energy at e = 0.5) absorbs most of it; the bruise
    // volume is the susceptibility 3 cm³/J times the energy of the impacts above σ_f
    assert!(fine > 0.3 && fine < 1.2, "{fine} J");
    assert!(fine_bv > 0.0 && fine_bv <= 3e-6 * fine * (1.0 + 1e-12));
    assert!((coarse - fine).abs() < 0.2 * fine, "coarse step {coarse} J");
}

#[test]
fn advise_leaves_softening_out_of_a_bruising_scene_and_says_why() {
    use demeter::study::advise::{
        AdviseOptions, SofteningChoice, advise_variants, softening_allowed,
    };
    let load = |name: &str| {
        let path = format!("{}/../scenes/{name}", env!("CARGO_MANIFEST_DIR"));
        demeter::scene::Scene::load(std::path::Path::new(&path)).expect("scene loads")
    };
    let opts = AdviseOptions::default();
    let pear = load("pear_drop.toml");
    let d = softening_allowed(&pear, SofteningChoice::Auto);
    eprintln!("pear drop: softening {}", d.reason);
    assert!(!d.tried && d.reason.contains("[bruising]"), "{}", d.reason);
    assert!(
        advise_variants(&pear, &opts, d.tried, &[])
            .iter()
            .all(|v| v.softening == 1.0)
    );
    // asked for, it is tried, and the report still says why it is doubtful
    let forced = softening_allowed(&pear, SofteningChoice::Always);
    assert!(forced.tried && forced.reason.contains("[bruising]"));
    // a machine's impact forces keep the stiffness too
    let conveyor = load("conveyor_transfer.toml");
    assert!(!softening_allowed(&conveyor, SofteningChoice::Auto).tried);
    // a runout down a decline is softened
    let decline = load("dry_decline_20.toml");
    let d = softening_allowed(&decline, SofteningChoice::Auto);
    assert!(d.tried, "{}", d.reason);
    assert!(
        advise_variants(&decline, &opts, d.tried, &[])
            .iter()
            .any(|v| v.softening < 1.0)
    );
}

#[test]
fn central_difference_shows_no_energy_creation_on_the_dense_bed_where_velocity_verlet_shows_none() {
    // the two schemes follow the same trajectory; the energy is now measured with the
    // velocities at the time of the positions, not half a step ahead
    for ratio in [0.05, 0.2, 0.5] {
        let cd = StabilityCase::DenseBed
            .energy_growth(Integrator::CentralDifference, ratio)
            .expect("runs");
        let vv = StabilityCase::DenseBed
            .energy_growth(Integrator::VelocityVerlet, ratio)
            .expect("runs");
        eprintln!(
            "dt/dt_crit {ratio}: energy growth central difference {cd:.3e}, velocity Verlet {vv:.3e}"
        );
        assert!(
            cd <= vv.max(0.0) + 1e-6,
            "dt/dt_crit {ratio}: central difference creates {cd:.3e} of the scale, velocity Verlet {vv:.3e}"
        );
    }
}

#[test]
fn advise_tries_coarse_graining_only_where_the_scene_can_be_coarse_grained_and_says_why() {
    use demeter::study::advise::{AdviseOptions, SofteningChoice, advise_variants, coarse_allowed};
    let load = |name: &str| {
        let path = format!("{}/../scenes/{name}", env!("CARGO_MANIFEST_DIR"));
        demeter::scene::Scene::load(std::path::Path::new(&path)).expect("scene loads")
    };
    // fruit are clumps and bruise one by one: refused, with the coarse-graining rule's reason
    let pear = load("pear_drop.toml");
    let d = coarse_allowed(&pear, SofteningChoice::Always, &[2.0]);
    eprintln!("pear drop: coarse graining {}", d.reason);
    assert!(d.factors.is_empty() && d.reason.contains("cannot be coarse-grained by 2"));
    // a hopper of grains: tried, and its variants are the sweep's again, coarse-grained
    let hopper = load("hopper.toml");
    let d = coarse_allowed(&hopper, SofteningChoice::Always, &[2.0, 3.0]);
    eprintln!("hopper: coarse graining {}", d.reason);
    assert_eq!(d.factors, vec![2.0, 3.0], "{}", d.reason);
    let opts = AdviseOptions::default();
    let v = advise_variants(&hopper, &opts, false, &d.factors);
    let plain = advise_variants(&hopper, &opts, false, &[]);
    let per = opts.fractions.len() * opts.integrators.len();
    assert_eq!(v.len(), plain.len() + 2 * per);
    assert!(
        v.iter()
            .filter(|x| x.coarse == 3.0)
            .all(|x| x.softening == 1.0)
    );
    // and a coarse variant builds the scene with K times the radii, K³ fewer particles
    let coarse = demeter::study::scene_study::apply(&hopper, &v[plain.len()]).expect("applies");
    let (a, b) = (
        hopper.build().expect("builds"),
        coarse.build().expect("builds"),
    );
    let rmax =
        |s: &demeter::pipeline::Simulation| s.frame().radius.iter().fold(0.0f64, |m, r| m.max(*r));
    assert!((rmax(&b) / rmax(&a) - 2.0).abs() < 1e-12);
    assert_eq!(coarse.coarse.as_ref().map(|c| c.factor), Some(2.0));
}

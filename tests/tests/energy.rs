//! Energy of an elastic, frictionless gas of Hertz spheres in a closed box (no gravity, no
//! damping): a symplectic scheme (velocity Verlet) keeps kinetic + elastic energy bounded, the
//! textbook explicit Euler pumps energy in (its amplification factor |1 + iωΔt| > 1).

use demeter::pipeline::Integrator;
use demeter::pipeline::StepError;
use demeter_tests::{SplitMix64, build, toml_vec};

const N_SIDE: usize = 6; // 216 spheres
const R: f64 = 1e-3;
const SPACING: f64 = 3.2e-3;

/// 216 spheres on a lattice in a closed box, random velocities in ±1 m/s per component.
fn gas_scene(integrator: Integrator, dt_fraction: f64) -> String {
    let mut rng = SplitMix64(2011);
    let mut entries = String::new();
    for i in 0..N_SIDE {
        for j in 0..N_SIDE {
            for k in 0..N_SIDE {
                let p = [i, j, k].map(|a| (a as f64 + 0.5) * SPACING);
                let v = [0; 3].map(|_| rng.uniform(-1.0, 1.0));
                entries.push_str(&format!(
                    "  {{ position = {}, radius = {R:e}, velocity = {} }},\n",
                    toml_vec(&p),
                    toml_vec(&v)
                ));
            }
        }
    }
    let l = N_SIDE as f64 * SPACING;
    format!(
        r#"
[simulation]
duration = 1.0
dt = "auto"
dt_fraction = {dt_fraction:?}
integrator = "{}"
gravity = [0.0, 0.0, 0.0]
[contact]
normal = "hertz"
tangential = "none"
damping = "none"
[[materials]]
name = "bead"
youngs_modulus = 5e7
poisson_ratio = 0.3
density = 2500.0
[[particles]]
kind = "list"
material = "bead"
entries = [
{entries}]
[[walls]]
kind = "box"
name = "box"
material = "bead"
min = [0.0, 0.0, 0.0]
max = [{l:e}, {l:e}, {l:e}]
"#,
        integrator.name()
    )
}

/// Runs the gas with velocity Verlet at `dt_fraction` of the critical step for `t_end` seconds;
/// returns (max − min of kinetic + elastic energy sampled every 100 steps, final drift), both
/// relative to E0, and the step.
fn verlet_energy_error(dt_fraction: f64, t_end: f64) -> (f64, f64, f64) {
    let (mut sim, info) = build(
        &gas_scene(Integrator::VelocityVerlet, dt_fraction),
        "gas_vv.toml",
    );
    let e = |s: &demeter::pipeline::Simulation| s.kinetic_energy() + s.elastic_energy();
    // no sphere touches another or a wall at t = 0 (gaps ≥ 0.6 mm), so E0 is kinetic only; the
    // elastic energy is not asked of the fresh simulation (see the last test)
    let e0 = sim.kinetic_energy();
    let (mut lo, mut hi) = (e0, e0);
    let steps = (t_end / info.dt).round() as u64;
    let mut contacts = 0u64;
    for _ in 0..steps / 100 {
        sim.run_steps(100).unwrap_or_else(|err| panic!("{err}"));
        let x = e(&sim);
        lo = lo.min(x);
        hi = hi.max(x);
        let (pp, pw) = sim.contact_count();
        contacts += (pp + pw) as u64;
    }
    let drift = (e(&sim) - e0) / e0;
    let spread = (hi - lo) / e0;
    eprintln!(
        "velocity Verlet, {} spheres, dt {:.3e} s ({dt_fraction} × critical {:.3e} s, {}), {} steps, \
         t = {:.3} s: E0 {e0:.6e} J, spread {spread:.3e}, final drift {drift:+.3e}, \
         mean contacts per sample {:.1}",
        sim.particle_count(),
        info.dt,
        info.critical.dt,
        info.critical.method,
        sim.steps(),
        sim.time(),
        contacts as f64 / (steps / 100) as f64
    );
    assert!(
        contacts > 0,
        "the gas never collided: the test would prove nothing"
    );
    (spread, drift, info.dt)
}

#[test]
fn velocity_verlet_conserves_energy_of_an_elastic_gas_over_1e5_steps() {
    let (_, info) = build(&gas_scene(Integrator::VelocityVerlet, 0.2), "gas_vv.toml");
    let (spread, _, _) = verlet_energy_error(0.2, 1e5 * info.dt);
    // 0.5 % (measured 0.33 %): velocity Verlet is symplectic, so for smooth forces the energy
    // error stays bounded at O((ωΔt)²); at 0.2 × critical a contact spans ~10 steps, and the
    // non-smooth Hertz onset (F ∝ δ^{3/2}) leaves a small error per collision that accumulates
    // like a random walk over the run's ~1e5 collisions. Sampled every 100 steps (so mid-contact
    // elastic energy is included).
    assert!(spread < 5e-3, "energy spread {spread:e} of E0");
}

#[test]
fn velocity_verlet_energy_error_shrinks_at_second_order_with_the_step() {
    // Same simulated time at 0.2 and 0.1 of the critical step. A second-order scheme divides
    // the error by 4 when Δt halves (measured: 6); ≥ 3 allows for the statistical spread of the
    // per-collision errors and still fails a first-order (÷ 2) energy error.
    let (_, info) = build(&gas_scene(Integrator::VelocityVerlet, 0.2), "gas_vv.toml");
    let t_end = 1e5 * info.dt;
    let (coarse, _, _) = verlet_energy_error(0.2, t_end);
    let (fine, _, _) = verlet_energy_error(0.1, t_end);
    eprintln!(
        "energy spread ratio (0.2 → 0.1 of critical): {:.2}",
        coarse / fine
    );
    assert!(coarse / fine > 3.0, "coarse {coarse:e}, fine {fine:e}");
}

#[test]
fn explicit_euler_pumps_energy_into_the_same_gas() {
    let (mut sim, info) = build(&gas_scene(Integrator::ExplicitEuler, 0.2), "gas_euler.toml");
    let e = |s: &demeter::pipeline::Simulation| s.kinetic_energy() + s.elastic_energy();
    let e0 = sim.kinetic_energy(); // no contact at t = 0, as above
    let mut hi = e0;
    let mut tripped = None;
    for _ in 0..20_000 {
        match sim.step() {
            Ok(()) => hi = hi.max(e(&sim)),
            Err(StepError::Unstable(r)) => {
                tripped = Some(r);
                break;
            }
        }
    }
    eprintln!(
        "explicit Euler, dt {:.3e} s: E0 {e0:.6e} J, max E {hi:.6e} J (× {:.3}) after {} steps; guard: {}",
        info.dt,
        hi / e0,
        sim.steps(),
        tripped
            .as_ref()
            .map_or("did not trip".to_string(), |r| r.to_string())
    );
    // Explicit Euler multiplies a contact oscillation's energy by 1 + (ωΔt)² per step, i.e. by
    // ~(1 + 0.3²)^10 ≈ 2 per collision at this step; so either the guard stops the run or the
    // energy grows by far more than Verlet's 0.5 % — 10 % is a clear, conservative threshold.
    assert!(
        tripped.is_some() || hi > 1.1 * e0,
        "explicit Euler did not gain energy: max {hi:e} vs E0 {e0:e}"
    );
}

#[test]
fn energies_of_a_freshly_built_simulation_are_available_before_the_first_step() {
    // A caller (CLI energy.csv row 0, FMU outputs at t = 0) may ask for the energies before
    // stepping. Nothing touches at t = 0 here, so the elastic energy must be exactly 0.
    let (sim, _) = build(
        &gas_scene(Integrator::VelocityVerlet, 0.2),
        "gas_fresh.toml",
    );
    let ke = sim.kinetic_energy();
    let el = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| sim.elastic_energy()));
    eprintln!("fresh simulation: kinetic {ke:.6e} J, elastic {el:?}");
    assert!(ke > 0.0);
    match el {
        Ok(x) => assert_eq!(x, 0.0, "elastic energy with no contact"),
        Err(_) => panic!(
            "Simulation::elastic_energy() panics before the first step (the neighbour list is not \
             built yet: offsets has length 1 for {} particles)",
            sim.particle_count()
        ),
    }
}

/// Gravity along a periodic axis (a periodic chute): each wrap moves a particle by the period
/// against `−m g·x`, which must not count as energy created by the numerics.
#[test]
fn periodic_chute_with_gravity_along_the_periodic_axis_runs_without_tripping_the_guard() {
    let text = r#"
[simulation]
duration = 0.4
dt = "auto"
gravity = [4.0, 0.0, -9.0]
[domain]
min = [0.0, 0.0, -0.01]
max = [0.02, 0.02, 0.02]
periodic = ["x", "y"]
[contact]
normal = "hertz"
[[materials]]
name = "g"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "list"
material = "g"
entries = [ { position = [0.01, 0.01, 0.001], radius = 0.001 } ]
[[walls]]
kind = "plane"
material = "g"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;
    let (mut sim, info) = demeter_tests::build(text, "chute.toml");
    let steps = (0.4 / info.dt).round() as u64;
    sim.run_steps(steps).unwrap_or_else(|e| panic!("{e}"));
    let v = sim.frame().velocity[0][0];
    let (excess, scale) = sim.energy_excess();
    eprintln!(
        "periodic chute: v_x {v:.4} m/s after 0.4 s, energy excess {excess:.3e} J of scale {scale:.3e} J"
    );
    // several periods travelled: ∫ v dt ≈ ½ a t² with a ≈ (5/7)·4 m/s² → 0.23 m ≫ 0.02 m
    assert!(
        v * 0.4 / 2.0 > 5.0 * 0.02,
        "the sphere should have wrapped several times"
    );
    assert!(excess.abs() < 0.05 * scale, "excess {excess} of {scale}");
}

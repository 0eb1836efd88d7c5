//! Wet and cohesive material (issue 4).

use demeter::contact::AdhesionKind;
use demeter::pipeline::Simulation;
use demeter::{Spatial, World};
use demeter_tests::{build, replace_once};
use nalgebra::Vector3;

const DRY_30: &str = include_str!("../../scenes/dry_decline_30.toml");

/// FNV-1a over every f64 of the frame (positions, velocities, spins, forces) in slot order and
/// the wall forces: one number that changes when any bit of the run changes.
fn state_hash(sim: &Simulation) -> u64 {
    let f = sim.frame();
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    for i in 0..f.id.len() {
        eat(f.id[i]);
        for v in [
            f.position[i],
            f.velocity[i],
            f.angular_velocity[i],
            f.force[i],
        ] {
            for x in v {
                eat(x.to_bits());
            }
        }
    }
    for (_, w) in sim.wall_forces() {
        for x in w {
            eat(x.to_bits());
        }
    }
    h
}

/// Simulated time of the golden runs [s].
const T_GOLDEN: f64 = 0.15;

/// The dry scenes whose hashes were recorded with the build before the wet code existed
/// (re-recorded when the neighbour list's rebuild trigger changed, issue 15: rebuilds at other
/// steps regroup the force sums, so the hashes move by round-off).
fn dry_cases() -> Vec<(&'static str, String, u64)> {
    let dry30 = replace_once(DRY_30, "duration = 0.6 ", "duration = 0.15 ");
    let epsr = replace_once(
        &replace_once(
            &dry30,
            "rolling = \"constant_torque\"",
            "rolling = \"elastic_plastic_spring\"",
        ),
        "seed = 11",
        "seed = 11\nthreads = 2",
    );
    let lin2d = r#"
[simulation]
dimension = 2
duration = 0.15
dt = "auto"
integrator = "central_difference"
gravity = [0.0, -9.81]
seed = 3
local_damping = 0.1
[contact]
normal = "linear"
kn = 1.0e5
ks = 5.0e4
tangential = "spring"
damping = "restitution"
[[materials]]
name = "disc"
density = 2500.0
restitution = 0.4
friction = 0.4
cohesion = 0.001
[[particles]]
kind = "random"
material = "disc"
count = 200
radius_range = [0.0008, 0.0012]
min = [0.0, 0.0]
max = [0.04, 0.04]
velocity = [0.1, 0.0]
[[walls]]
kind = "box"
name = "box"
material = "disc"
min = [0.0, 0.0]
max = [0.04, 0.06]
"#
    .to_string();
    vec![
        ("dry_decline_30 (0.15 s)", dry30, 0x010cc01087c9ce10),
        (
            "dry_decline_30, elastic-plastic rolling, 2 threads",
            epsr,
            0xbf72847ff4827962,
        ),
        (
            "2-D linear discs with shear cohesion",
            lin2d,
            0x9558e4a0ae2dc9b0,
        ),
    ]
}

#[test]
fn dry_runs_are_bit_identical_to_the_build_without_wet_code() {
    let mut bad = Vec::new();
    for (name, text, want) in dry_cases() {
        let (mut sim, _) = build(&text, name);
        let steps = (T_GOLDEN / sim.dt()).round() as u64;
        sim.run_steps(steps).unwrap();
        let got = state_hash(&sim);
        let (pp, pw) = sim.contact_count();
        println!(
            "{name}: {steps} steps, {pp} + {pw} wall contacts, state hash {got:#018x} (recorded {want:#018x})"
        );
        assert!(
            pp > 0 && pw > 0,
            "{name}: too few contacts for a strong comparison"
        );
        if got != want {
            bad.push(name);
        }
    }
    assert!(bad.is_empty(), "changed: {bad:?}");
}

#[test]
fn forced_adhesive_kernel_with_nothing_to_do_reproduces_the_dry_run_bit_for_bit() {
    // the adhesive kernel (WetCohesive) on with all-zero adhesion: no force, no bridge, no reach
    let (name, text, want) = dry_cases().remove(0);
    let forced = replace_once(
        &text,
        "rolling = \"constant_torque\"",
        "rolling = \"constant_torque\"\nadhesion = \"wet_cohesive\"",
    );
    let (mut sim, _) = build(&forced, name);
    assert_eq!(sim.contact_model().adhesion, AdhesionKind::WetCohesive);
    let steps = (T_GOLDEN / sim.dt()).round() as u64;
    sim.run_steps(steps).unwrap();
    let got = state_hash(&sim);
    println!(
        "{name} with adhesion = \"wet_cohesive\": state hash {got:#018x} (dry golden {want:#018x})"
    );
    assert_eq!(got, want);
}

// ---------------------------------------------------------------------------------------------
// two bodies at prescribed positions

/// Radius of the probe spheres [m].
const R: f64 = 0.001;
/// Surface tension of the probe liquid [N/m] (water).
const GAMMA: f64 = 0.072;
/// Contact angle of the probe liquid [°].
const THETA_DEG: f64 = 20.0;
/// Young's modulus of the probe spheres [Pa].
const E: f64 = 1.0e7;
/// Poisson's ratio of the probe spheres [-].
const NU: f64 = 0.3;

/// Two equal spheres on the x axis, touching (overlap 1e-7 m), no gravity, the material's
/// adhesion keys `adhesion`; or one sphere on the floor z = 0 with `gravity_z` [m/s²].
fn probe_scene(adhesion: &str, on_wall: bool, gravity_z: f64) -> String {
    let particles = if on_wall {
        format!(
            "{{ position = [0.0, 0.0, {:e}], radius = {R:e} }}",
            R - 1e-7
        )
    } else {
        format!(
            "{{ position = [0.0, 0.0, 0.0], radius = {R:e} }}, {{ position = [{:e}, 0.0, 0.0], radius = {R:e} }}",
            2.0 * R - 1e-7
        )
    };
    let wall = if on_wall {
        r#"
[[walls]]
kind = "plane"
name = "floor"
material = "plate"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#
    } else {
        ""
    };
    format!(
        r#"
[simulation]
dimension = 3
duration = 0.1
dt = "auto"
dt_fraction = 0.1
gravity = [0.0, 0.0, {gravity_z:e}]
sort_particles = false
[contact]
normal = "hertz"
tangential = "spring"
damping = "restitution"
[[materials]]
name = "grain"
youngs_modulus = {E:e}
poisson_ratio = {NU}
density = 2600.0
restitution = 0.3
friction = 0.5
{adhesion}
[[materials]]
name = "plate"
youngs_modulus = {E:e}
poisson_ratio = {NU}
density = 2600.0
restitution = 0.3
friction = 0.5
[[particles]]
kind = "list"
material = "grain"
entries = [ {particles} ]
{wall}
"#
    )
}

/// The wet probe material: water-like liquid, 1 % water content, no cohesion.
fn wet_keys(ratio: f64) -> String {
    format!(
        "liquid_bridge = true\nsurface_tension = {GAMMA}\ncontact_angle = {THETA_DEG}\nwater_content = 1.0\nequivalent_sphere_size_ratio = {ratio}"
    )
}

fn spatial(sim: &mut Simulation) -> &mut World<Spatial> {
    match sim {
        Simulation::Spatial(w) => w,
        Simulation::Planar(_) => unreachable!("3-D scene"),
    }
}

/// Places the second sphere at centre distance `d` [m] from the first (at rest) and returns the
/// x force on the first [N] (> 0: towards the second, attraction).
fn pair_force_at(w: &mut World<Spatial>, d: f64) -> f64 {
    let p = &mut w.state.particles;
    p.position[0] = Vector3::zeros();
    p.position[1] = Vector3::new(d, 0.0, 0.0);
    for i in 0..2 {
        p.velocity[i] = Vector3::zeros();
        p.angular_velocity[i] = Vector3::zeros();
    }
    w.probe_forces();
    w.state.particles.force[0].x
}

/// Willett et al. (2000), equal spheres of radius `r`: `F = 2π r γ cosθ / (1 + 2.1 S⁺ + 10 S⁺²)`,
/// `S⁺ = (S/2) √(r/V)`, written here independently of the engine.
fn willett(r: f64, gamma: f64, theta: f64, v: f64, s: f64) -> f64 {
    let sp = 0.5 * s.max(0.0) * (r / v).sqrt();
    2.0 * std::f64::consts::PI * r * gamma * theta.cos() / (1.0 + 2.1 * sp + 10.0 * sp * sp)
}

#[test]
fn capillary_force_follows_willett_is_zero_beyond_rupture_and_returns_only_on_touching() {
    let (mut sim, _) = build(&probe_scene(&wet_keys(1.0), false, 0.0), "probe.toml");
    let w = spatial(&mut sim);
    let theta = THETA_DEG.to_radians();
    let l0 = 0.01 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    // first touch: the bridge forms and draws 5 % of each particle's liquid
    pair_force_at(w, 2.0 * R - 1e-7);
    let v = w.state.neighbors.bridge_liquid();
    assert!(
        (v - 2.0 * 0.05 * l0).abs() < 1e-12 * l0,
        "bridge volume {v}"
    );
    let s_c = (1.0 + 0.5 * theta) * v.cbrt();
    println!("bridge volume {v:.4e} m³, rupture distance (Lian 1993) {s_c:.4e} m");
    // separations 0 … 0.99 S_c: within 1 % of the closed form (measured: round-off)
    let mut worst = 0.0f64;
    for k in 0..100 {
        let s = s_c * k as f64 / 100.0;
        let got = pair_force_at(w, 2.0 * R + s);
        let want = willett(R, GAMMA, theta, v, s);
        let err = (got - want).abs() / want;
        worst = worst.max(err);
        if k % 20 == 0 {
            println!("S = {s:.4e} m: F = {got:.6e} N, Willett {want:.6e} N, error {err:.2e}");
        }
    }
    println!("largest relative error over 100 separations below S_c: {worst:.2e} (tolerance 1e-2)");
    assert!(worst < 1e-2);
    // beyond the rupture distance: no force, the liquid is back on the particles
    let f = pair_force_at(w, 2.0 * R + 1.01 * s_c);
    assert_eq!(f, 0.0, "force beyond rupture");
    assert_eq!(w.state.neighbors.bridge_count(), (0, 0));
    let free = w.state.particles.free_liquid();
    assert!(
        (free - 2.0 * l0).abs() < 1e-12 * l0,
        "liquid back on the particles: {free}"
    );
    // back within S_c without touching: still nothing
    for frac in [0.9, 0.5, 0.1, 0.001] {
        let f = pair_force_at(w, 2.0 * R + frac * s_c);
        assert_eq!(f, 0.0, "bridge restored at {frac} S_c without touching");
    }
    // touching again restores it (the event of the touching evaluation, force from the next)
    pair_force_at(w, 2.0 * R - 1e-7);
    let f = pair_force_at(w, 2.0 * R + 0.5 * s_c);
    let want = willett(
        R,
        GAMMA,
        theta,
        w.state.neighbors.bridge_liquid(),
        0.5 * s_c,
    );
    println!("after touching again, at 0.5 S_c: F = {f:.6e} N (Willett {want:.6e} N)");
    assert!((f - want).abs() < 1e-2 * want);
}

#[test]
fn wet_spheres_pressed_and_pulled_apart_pull_off_at_the_model_force() {
    let ratio = 3.0;
    let (mut sim, _) = build(&probe_scene(&wet_keys(ratio), false, 0.0), "probe.toml");
    let w = spatial(&mut sim);
    let theta = THETA_DEG.to_radians();
    // model pull-off: the capillary force at contact, 2π R γ cosθ (equal spheres), × K
    let model = ratio * 2.0 * std::f64::consts::PI * R * GAMMA * theta.cos();
    // press in to 1 % of R, then pull apart in small steps until the bridge breaks
    let mut d = 2.0 * R - 1e-7;
    pair_force_at(w, d);
    let mut pull_off = f64::NEG_INFINITY;
    let mut broke_at = None;
    d = 2.0 * R - 0.01 * R;
    while d < 2.5 * R {
        let f = pair_force_at(w, d);
        pull_off = pull_off.max(f);
        if w.state.neighbors.bridge_count().0 == 0 {
            broke_at = Some(d - 2.0 * R);
            break;
        }
        d += 1e-7;
    }
    println!(
        "pull-off {pull_off:.6e} N, model K·2πRγcosθ = {model:.6e} N (K = {ratio}); bridge broke at gap {:?} m",
        broke_at
    );
    assert!(
        (pull_off - model).abs() < 1e-3 * model,
        "pull-off {pull_off} vs {model}"
    );
    assert!(broke_at.is_some());
}

#[test]
fn wet_sphere_on_a_wall_holds_below_the_pull_off_and_detaches_above() {
    let theta = THETA_DEG.to_radians();
    // sphere on a plane: 4π R γ cosθ
    let f0 = 4.0 * std::f64::consts::PI * R * GAMMA * theta.cos();
    let m = 2600.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    for (frac, holds) in [(0.8, true), (0.95, true), (1.05, false), (1.2, false)] {
        // the pull: gravity away from the wall (+z), m g = frac × F0
        let g = frac * f0 / m;
        let (mut sim, _) = build(&probe_scene(&wet_keys(1.0), true, g), "probe_wall.toml");
        sim.run_steps((0.05 / sim.dt()).round() as u64).unwrap();
        let w = spatial(&mut sim);
        let z = w.state.particles.position[0].z;
        let bridges = w.state.neighbors.bridge_count().1;
        println!(
            "pull {frac:.2} × F0 (F0 = {f0:.4e} N, m g = {:.4e} N): centre at z = {z:.5e} m after 0.05 s, wall bridges {bridges}",
            frac * f0
        );
        if holds {
            assert!(z < R && bridges == 1, "detached at {frac} F0");
        } else {
            assert!(z > 1.5 * R && bridges == 0, "held at {frac} F0");
        }
    }
}

#[test]
fn cohesion_pull_off_matches_the_simplified_jkr_value_and_the_ratchet_grows_it() {
    let k = 2.0e5; // J/m³
    let e_star = E / (2.0 * (1.0 - NU * NU));
    let r_eff = R / 2.0;
    let pi = std::f64::consts::PI;
    // no ratchet: largest pull of 4/3 E*√R* δ^{3/2} − k π R* δ at δ* = R* (kπ/(2E*))²
    let (mut sim, _) = build(
        &probe_scene(&format!("cohesion_energy_density = {k:e}"), false, 0.0),
        "probe_coh.toml",
    );
    let w = spatial(&mut sim);
    let d_star = r_eff * (k * pi / (2.0 * e_star)).powi(2);
    let model = k * pi * r_eff * d_star / 3.0;
    let mut pull_off = f64::NEG_INFINITY;
    let n = 4000;
    for s in 0..=n {
        let delta = 4.0 * d_star * (1.0 - s as f64 / n as f64);
        pull_off = pull_off.max(pair_force_at(w, 2.0 * R - delta));
    }
    println!(
        "simplified JKR: pull-off {pull_off:.6e} N, model k π R* δ*/3 = {model:.6e} N (δ* = {d_star:.3e} m)"
    );
    assert!((pull_off - model).abs() < 1e-3 * model);
    assert_eq!(
        pair_force_at(w, 2.0 * R + 1e-9),
        0.0,
        "no cohesion across a gap"
    );

    // ratchet: the pull-off is k π R* δ_max, the deepest compression of the contact
    let (mut sim, _) = build(
        &probe_scene(
            &format!("cohesion_energy_density = {k:e}\nratchet = true"),
            false,
            0.0,
        ),
        "probe_ratchet.toml",
    );
    let w = spatial(&mut sim);
    let mut last = 0.0;
    for depth in [0.002 * R, 0.004 * R, 0.008 * R] {
        pair_force_at(w, 2.0 * R - depth);
        let mut pull_off = f64::NEG_INFINITY;
        for s in 0..=400 {
            let delta = depth * (1.0 - s as f64 / 400.0).max(1e-9);
            pull_off = pull_off.max(pair_force_at(w, 2.0 * R - delta));
        }
        let model = k * pi * r_eff * depth;
        println!(
            "ratchet: after compression to δ_max = {depth:.2e} m, pull-off {pull_off:.6e} N (k π R* δ_max = {model:.6e} N)"
        );
        assert!((pull_off - model).abs() < 1e-3 * model);
        assert!(
            pull_off > 1.9 * last,
            "the pull-off must grow with the deepest compression"
        );
        last = pull_off;
        // separating resets the ratchet
        assert_eq!(pair_force_at(w, 2.0 * R + 1e-6), 0.0);
    }
}

// ---------------------------------------------------------------------------------------------
// whole runs

/// 150 weakly wet spheres (water, 2 % water content) flying about in a box without gravity:
/// bridges form on every collision and rupture as the spheres fly apart again.
const RATTLING_BOX: &str = r#"
[simulation]
dimension = 3
duration = 0.05
dt = "auto"
gravity = [0.0, 0.0, 0.0]
seed = 5
[contact]
normal = "hertz"
tangential = "spring"
damping = "restitution"
[[materials]]
name = "bead"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.9
friction = 0.3
surface_tension = 0.005
water_content = 2.0
contact_angle = 10.0
liquid_viscosity = 1.0e-3
[[materials]]
name = "box"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.9
friction = 0.3
[[particles]]
kind = "random"
material = "bead"
count = 150
radius_range = [0.0008, 0.0012]
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.02]
velocity = [0.4, -0.3, 0.5]
[[walls]]
kind = "box"
name = "box"
material = "box"
min = [0.0, 0.0, 0.0]
max = [0.02, 0.02, 0.02]
"#;

/// The rattling box in 2-D: 60 discs (1 mm thick) in a square.
fn rattling_box_2d() -> String {
    let t = replace_once(RATTLING_BOX, "dimension = 3", "dimension = 2");
    let t = replace_once(&t, "gravity = [0.0, 0.0, 0.0]", "gravity = [0.0, 0.0]");
    let t = replace_once(&t, "count = 150", "count = 60");
    let t = replace_once(&t, "seed = 5", "seed = 5\nthickness = 0.001");
    let t = replace_once(
        &t,
        "min = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.02]\nvelocity = [0.4, -0.3, 0.5]",
        "min = [0.0, 0.0]\nmax = [0.02, 0.02]\nvelocity = [0.4, -0.3]",
    );
    replace_once(
        &t,
        "min = [0.0, 0.0, 0.0]\nmax = [0.02, 0.02, 0.02]",
        "min = [0.0, 0.0]\nmax = [0.02, 0.02]",
    )
}

/// Runs `text` for 0.05 s checking the liquid budget after every step; returns the largest
/// relative drift of free + bridge liquid, a lower bound of the ruptures and the largest numbers
/// of particle and wall bridges at once.
fn liquid_drift(text: &str, name: &str) -> (f64, usize, (usize, usize)) {
    fn run<S: demeter::Space>(w: &mut World<S>, steps: u64) -> (f64, usize, (usize, usize)) {
        w.initialise();
        let (free0, held0) = demeter::features::liquid_budget(w);
        let total0 = free0 + held0;
        assert!(total0 > 0.0);
        let (mut worst, mut ruptures, mut most) = (0.0f64, 0usize, (0usize, 0usize));
        let mut before = w.state.neighbors.bridge_count();
        for _ in 0..steps {
            w.step().unwrap();
            let (free, held) = demeter::features::liquid_budget(w);
            worst = worst.max((free + held - total0).abs() / total0);
            let now = w.state.neighbors.bridge_count();
            // a lower bound: net losses of bridges between two steps
            ruptures += before.0.saturating_sub(now.0) + before.1.saturating_sub(now.1);
            most = (most.0.max(now.0), most.1.max(now.1));
            before = now;
        }
        // the bridges are contact history: they must have survived many neighbour rebuilds
        let builds = w.state.neighbors.builds;
        println!(
            "   {builds} neighbour rebuilds; final kinetic energy {:.17e} J",
            w.kinetic_energy()
        );
        assert!(builds > 5, "too few rebuilds: {builds}");
        (worst, ruptures, most)
    }
    let (mut sim, _) = build(text, name);
    let steps = (0.05 / sim.dt()).round() as u64;
    match &mut sim {
        Simulation::Spatial(w) => run(w, steps),
        Simulation::Planar(w) => run(w, steps),
    }
}

#[test]
fn liquid_is_conserved_across_bridge_formation_and_rupture_over_a_whole_run() {
    let two_threads = replace_once(RATTLING_BOX, "seed = 5", "seed = 5\nthreads = 2");
    for (name, text) in [
        ("3-D, serial", RATTLING_BOX.to_string()),
        ("3-D, 2 threads", two_threads),
        ("2-D discs", rattling_box_2d()),
    ] {
        let (worst, ruptures, most) = liquid_drift(&text, name);
        println!(
            "{name}: largest relative drift of free + bridge liquid over 0.05 s {worst:.2e} (tolerance 1e-12); at least {ruptures} ruptures, up to {} particle and {} wall bridges at once",
            most.0, most.1
        );
        assert!(
            ruptures > 20,
            "{name}: too few ruptures for a strong test: {ruptures}"
        );
        assert!(most.1 > 0, "{name}: no wall bridge formed");
        assert!(worst < 1e-12, "{name}: liquid drifted by {worst:e}");
    }
}

#[test]
fn wet_run_resumes_from_a_checkpoint_bit_for_bit() {
    let scene = demeter_tests::parse(RATTLING_BOX, "rattling_box.toml");
    let mut straight = scene.build().unwrap();
    let n = (0.02 / straight.dt()).round() as u64;
    straight.run_steps(2 * n).unwrap();
    let mut first = scene.build().unwrap();
    first.run_steps(n).unwrap();
    let mut bytes = Vec::new();
    first
        .save_checkpoint(&mut bytes, scene.fingerprint)
        .unwrap();
    let mut resumed = scene.build().unwrap();
    resumed
        .load_checkpoint(&mut bytes.as_slice(), scene.fingerprint)
        .unwrap();
    resumed.run_steps(n).unwrap();
    let (a, b) = (state_hash(&straight), state_hash(&resumed));
    let liquid = |s: &mut Simulation| demeter::features::liquid_budget(spatial(s));
    println!(
        "checkpoint of {} bytes at step {n}; hashes {a:#018x} / {b:#018x}; liquid {:?} / {:?}",
        bytes.len(),
        liquid(&mut straight),
        liquid(&mut resumed)
    );
    assert_eq!(a, b);
    assert_eq!(liquid(&mut straight), liquid(&mut resumed));
}

/// 150 grains of the seed's `preset` poured from the same source onto a base disc of radius
/// [`BASE`]; grains that roll off it are deleted.
fn heap_scene(preset: &str) -> String {
    format!(
        r#"
[simulation]
dimension = 3
duration = 0.6
dt = "auto"
dt_fraction = 0.1
gravity = [0.0, 0.0, -9.81]
seed = 21
[contact]
normal = "hertz"
tangential = "spring"
damping = "restitution"
rolling = "constant_torque"
[[materials]]
name = "grain"
preset = "{preset}"
youngs_modulus = 5.0e6
poisson_ratio = 0.3
density = 2600.0
[[materials]]
name = "plate"
youngs_modulus = 5.0e6
poisson_ratio = 0.3
density = 7800.0
restitution = 0.15
friction = 0.5
# a rough base, the same for both sets (a [[pairs]] entry wins over the preset's boundary
# values), so that the grains rest on it rather than roll off
[[pairs]]
materials = ["grain", "plate"]
friction = 0.9
rolling_friction = 0.3
[[walls]]
kind = "disc"
name = "base"
material = "plate"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
radius = 0.02
[[deletes]]
name = "off"
min = [-1.0, -1.0, -1.0]
max = [1.0, 1.0, -0.01]
[[inserts]]
name = "pour"
material = "grain"
min = [-0.008, -0.008, 0.08]
max = [0.008, 0.008, 0.11]
radius_range = [0.0018, 0.0022]
rate = 1000.0
count = 150
velocity = [0.0, 0.0, -0.3]
"#
    )
}

/// Radius of the heap's base disc [m].
const BASE: f64 = 0.02;

/// Angle of repose [°] of a heap on the fixed base (grains that roll off its edge leave the
/// model): `atan(H / R_base)`, H the highest grain top above the base (a cone that fills the
/// base; the fixed-base method of measuring the angle of repose).
fn repose_angle(w: &World<Spatial>) -> f64 {
    let p = &w.state.particles;
    let h = (0..p.len())
        .filter(|&i| p.position[i].z > 0.0)
        .map(|i| p.position[i].z + p.radius[i])
        .fold(0.0, f64::max);
    (h / BASE).atan().to_degrees()
}

#[test]
fn poured_wet_heap_stands_steeper_than_the_dry_heap() {
    let mut angle = Vec::new();
    for preset in ["dry", "wet"] {
        let (mut sim, _) = build(&heap_scene(preset), &format!("heap_{preset}.toml"));
        sim.run_steps((0.6 / sim.dt()).round() as u64).unwrap();
        let w = spatial(&mut sim);
        let a = repose_angle(w);
        let p = &w.state.particles;
        let on_base = p.position.iter().filter(|x| x.z > 0.0).count();
        let fs = &w.state.flow;
        let poured: i64 = fs.inserted.iter().map(|t| t.count).sum();
        println!(
            "{preset} heap: {poured} grains poured, {on_base} on the base (radius {BASE} m), angle of repose atan(H/R) = {a:.1}°, kinetic energy {:.2e} J",
            w.kinetic_energy()
        );
        assert_eq!(poured, 150, "the source could not pour all its grains");
        if preset == "wet" {
            // poured grains carry the material's liquid: 15 % of their solid volume
            let (free, held) = demeter::features::liquid_budget(w);
            let want: f64 = p.mass.iter().map(|m| 0.15 * m / 2600.0).sum();
            let bridges = w.state.neighbors.bridge_count();
            println!(
                "   wet heap liquid: free {free:.4e} + bridges {held:.4e} m³ (15 % of the solid volume: {want:.4e} m³), bridges {bridges:?}"
            );
            assert_eq!(p.len(), 150, "a wet grain left the base");
            assert!((free + held - want).abs() < 1e-12 * want);
            assert!(bridges.0 > 100 && bridges.1 > 5);
        }
        angle.push(a);
    }
    assert!(
        angle[1] > angle[0] + 5.0,
        "wet {} vs dry {}",
        angle[1],
        angle[0]
    );
}

const WET_30: &str = include_str!("../../scenes/wet_decline_30.toml");

/// Mean speed [m/s] of the grains in the upper quarter of the layer (height above the chute).
fn surface_speed(w: &World<Spatial>) -> f64 {
    let p = &w.state.particles;
    let (s, c) = (30f64.to_radians().sin(), 30f64.to_radians().cos());
    // the chute descends along +x at 30°: height above it
    let h: Vec<f64> = p.position.iter().map(|x| x.z * c + x.x * s).collect();
    let mut sorted = h.clone();
    sorted.sort_by(f64::total_cmp);
    let cut = sorted[(0.75 * (sorted.len() - 1) as f64) as usize];
    let top: Vec<f64> = (0..p.len())
        .filter(|&i| h[i] >= cut)
        .map(|i| p.velocity[i].norm())
        .collect();
    top.iter().sum::<f64>() / top.len() as f64
}

/// Number of clumps: groups of grains linked by gaps below a tenth of the smaller radius.
fn clumps(w: &World<Spatial>) -> usize {
    let p = &w.state.particles;
    let mut parent: Vec<usize> = (0..p.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let gap = (p.position[j] - p.position[i]).norm() - p.radius[i] - p.radius[j];
            if gap < 0.1 * p.radius[i].min(p.radius[j]) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                parent[a] = b;
            }
        }
    }
    (0..p.len()).filter(|&i| root(&mut parent, i) == i).count()
}

#[test]
fn wet_flow_down_the_30_degree_decline_runs_out_shorter_than_the_dry_flow() {
    let mut runout = Vec::new();
    for (name, text) in [("dry_decline_30", DRY_30), ("wet_decline_30", WET_30)] {
        let text = replace_once(text, "duration = 0.6 ", "duration = 0.3 ");
        let (mut sim, _) = build(&text, name);
        let (_, mean0) = sim.front_x();
        sim.run_steps((0.3 / sim.dt()).round() as u64).unwrap();
        let (front, mean) = sim.front_x();
        let w = spatial(&mut sim);
        println!(
            "{name} at 0.3 s: front_x {front:.4} m, mean_x {mean0:.4} → {mean:.4} m, surface speed {:.3e} m/s, {} clumps of {} grains, bridges {:?}",
            surface_speed(w),
            clumps(w),
            w.len(),
            w.state.neighbors.bridge_count()
        );
        runout.push(mean - mean0);
    }
    assert!(
        runout[1] < 0.5 * runout[0],
        "wet runout {} vs dry {}",
        runout[1],
        runout[0]
    );
}

// ---------------------------------------------------------------------------------------------
// presets and scene errors

#[test]
fn presets_hold_the_seed_parameter_sets_and_map_them_onto_the_pairs() {
    use demeter::features::{DRY, WET};
    // exactly as the slide lists them
    assert_eq!(
        (
            WET.particle_friction,
            WET.boundary_friction,
            WET.restitution,
            WET.rotational_damping
        ),
        (0.85, 0.75, 0.100, 1.00)
    );
    assert_eq!((WET.ratchet, WET.liquid_bridge), (true, true));
    assert_eq!(
        (WET.particle_cohesion_factor, WET.boundary_cohesion_factor),
        (Some(0.150), Some(0.150))
    );
    assert_eq!(
        (
            WET.surface_tension,
            WET.water_content_percent,
            WET.boundary_surface_tension_multiplier,
            WET.equivalent_sphere_size_ratio
        ),
        (Some(0.50), Some(15.0), Some(2.00), Some(15.00))
    );
    assert_eq!(
        (
            DRY.particle_friction,
            DRY.boundary_friction,
            DRY.restitution,
            DRY.rotational_damping
        ),
        (0.30, 0.20, 0.150, 2.00)
    );
    assert_eq!((DRY.ratchet, DRY.liquid_bridge), (false, false));
    assert_eq!(DRY.particle_cohesion_factor, None);
    assert_eq!(DRY.surface_tension, None);

    // the wet preset in a scene: grain = material 0, plate = material 1
    let (mut sim, _) = build(&heap_scene("wet").replace(
        "[[pairs]]\nmaterials = [\"grain\", \"plate\"]\nfriction = 0.9\nrolling_friction = 0.3\n",
        "",
    ), "heap_wet.toml");
    assert_eq!(sim.contact_model().adhesion, AdhesionKind::WetCohesive);
    let w = spatial(&mut sim);
    let (gg, gw) = (*w.pairs.get(0, 0), *w.pairs.get(0, 1));
    let four_pi = 4.0 * std::f64::consts::PI;
    println!("wet grain–grain: {gg:?}\nwet grain–plate: {gw:?}");
    assert_eq!((gg.friction, gw.friction), (0.85, 0.75));
    assert_eq!(gg.restitution, 0.1);
    assert_eq!(gg.rolling_friction, 0.01);
    assert_eq!((gg.cohesion_density, gw.cohesion_density), (1.5e5, 1.5e5));
    assert!(gg.ratchet && gw.ratchet);
    assert!((gg.bridge_force - four_pi * 0.5 * 15.0).abs() < 1e-12);
    assert!((gw.bridge_force - four_pi * 0.5 * 2.0 * 15.0).abs() < 1e-12);
    assert_eq!(gg.rupture_factor, 1.0);
    let m = w.materials.get(demeter::data::MaterialId(0)).unwrap();
    assert_eq!(m.adhesion.water_content, 0.15);

    // the dry preset: the dry friction pairs and the adhesion-free kernel
    let (mut sim, _) = build(&heap_scene("dry").replace(
        "[[pairs]]\nmaterials = [\"grain\", \"plate\"]\nfriction = 0.9\nrolling_friction = 0.3\n",
        "",
    ), "heap_dry.toml");
    assert_eq!(sim.contact_model().adhesion, AdhesionKind::None);
    let w = spatial(&mut sim);
    let (gg, gw) = (*w.pairs.get(0, 0), *w.pairs.get(0, 1));
    assert_eq!((gg.friction, gw.friction), (0.3, 0.2));
    assert_eq!((gg.restitution, gg.rolling_friction), (0.15, 0.02));
    assert!(!gg.adhesive() && !gw.adhesive());
}

#[test]
fn bad_wet_parameters_are_refused_naming_file_key_and_reason() {
    let base = probe_scene(&wet_keys(1.0), false, 0.0);
    let cases = [
        (
            "surface_tension = 0.072",
            "surface_tension = -0.072",
            "materials[0].surface_tension",
            "≥ 0",
        ),
        (
            "contact_angle = 20",
            "contact_angle = 90",
            "materials[0].contact_angle",
            "[0, 90)",
        ),
        (
            "water_content = 1.0",
            "water_content = -1.0",
            "materials[0].water_content",
            "[0, 100]",
        ),
        (
            "equivalent_sphere_size_ratio = 1",
            "equivalent_sphere_size_ratio = 0.5",
            "materials[0].equivalent_sphere_size_ratio",
            "≥ 1",
        ),
        (
            "liquid_bridge = true",
            "liquid_bridge = false",
            "materials[0].surface_tension",
            "only used with liquid_bridge = true",
        ),
        (
            "water_content = 1.0",
            "water_content = 1.0\nbridge_fraction = 0.9",
            "materials[0].bridge_fraction",
            "(0, 0.5]",
        ),
        (
            "water_content = 1.0",
            "water_content = 1.0\ncohesion_factor = -0.1",
            "materials[0].cohesion_factor",
            "≥ 0",
        ),
        (
            "water_content = 1.0",
            "water_content = 1.0\npreset = \"damp\"",
            "materials[0].preset",
            "\"wet\" or \"dry\"",
        ),
    ];
    for (from, to, key, reason) in cases {
        let text = replace_once(&base, from, to);
        let err = match demeter_tests::try_build(&text, "scenes/bad_wet.toml") {
            Ok(_) => panic!("{to:?} was accepted"),
            Err(e) => e.to_string(),
        };
        println!("{to:?}: {err}");
        assert!(err.contains("scenes/bad_wet.toml"), "{err}");
        assert!(err.contains(key), "{err}");
        assert!(err.contains(reason), "{err}");
    }
    // a wall made of a material with boundary values: refused
    let text = heap_scene("wet").replace(
        "material = \"plate\"\ncenter",
        "material = \"grain\"\ncenter",
    );
    let err = demeter_tests::try_build(&text, "scenes/bad_wet.toml")
        .err()
        .map(|e| e.to_string());
    println!("wall of the preset material: {err:?}");
    assert!(err.is_some_and(|e| e.contains("materials[0]") && e.contains("material of their own")));
}

#[test]
fn bridge_viscous_force_resists_the_normal_motion_as_pitois_gives_it() {
    let mu = 1.0e-3; // Pa·s (water)
    let keys = format!("{}\nliquid_viscosity = {mu:e}", wet_keys(1.0));
    let (mut sim, _) = build(&probe_scene(&keys, false, 0.0), "probe_visc.toml");
    let w = spatial(&mut sim);
    pair_force_at(w, 2.0 * R - 1e-7);
    let v = w.state.neighbors.bridge_liquid();
    let s_c = (1.0 + 0.5 * THETA_DEG.to_radians()) * v.cbrt();
    let r_eff = 0.5 * R;
    for (gap, speed) in [(0.3 * s_c, 0.01), (0.6 * s_c, -0.02), (0.001 * R, 0.005)] {
        let still = pair_force_at(w, 2.0 * R + gap);
        // the second sphere moves away at `speed` [m/s] (negative: towards the first)
        let p = &mut w.state.particles;
        p.position[1] = Vector3::new(2.0 * R + gap, 0.0, 0.0);
        p.velocity[1] = Vector3::new(speed, 0.0, 0.0);
        w.probe_forces();
        let moving = w.state.particles.force[0].x;
        // F_v = 6π μ R*² v_sep / S, S at least 0.01 R*
        let s = gap.max(0.01 * r_eff);
        let want = 6.0 * std::f64::consts::PI * mu * r_eff * r_eff * speed / s;
        println!(
            "gap {gap:.3e} m, separation speed {speed} m/s: viscous force {:.6e} N (6πμR*²v/S = {want:.6e} N)",
            moving - still
        );
        assert!(((moving - still) - want).abs() < 1e-9 * want.abs().max(1e-12));
    }
}

#[test]
fn particle_wall_cohesion_pulls_off_at_the_ratchet_value() {
    // particle–boundary cohesion: boundary factor 0.2 → k = 2e5 J/m³ on (grain, plate)
    let k = 0.2 * demeter::features::COHESION_FACTOR_SCALE;
    let (mut sim, _) = build(
        &probe_scene("boundary_cohesion_factor = 0.2\nratchet = true", true, 0.0),
        "probe_wall_coh.toml",
    );
    let w = spatial(&mut sim);
    assert_eq!(w.pairs.get(0, 1).cohesion_density, k);
    assert_eq!(w.pairs.get(0, 0).cohesion_density, 0.0);
    let pi = std::f64::consts::PI;
    let force_at = |w: &mut World<Spatial>, delta: f64| {
        let p = &mut w.state.particles;
        p.position[0] = Vector3::new(0.0, 0.0, R - delta);
        p.velocity[0] = Vector3::zeros();
        w.probe_forces();
        // > 0: pulled towards the wall
        -w.state.particles.force[0].z
    };
    for depth in [0.005 * R, 0.01 * R] {
        force_at(w, depth);
        let pull_off = (0..=200)
            .map(|s| force_at(w, (depth * (1.0 - s as f64 / 200.0)).max(1e-12)))
            .fold(f64::NEG_INFINITY, f64::max);
        // sphere on a plane: R* = R
        let model = k * pi * R * depth;
        println!(
            "sphere on a wall, δ_max = {depth:.1e} m: pull-off {pull_off:.6e} N (k π R δ_max = {model:.6e} N)"
        );
        assert!((pull_off - model).abs() < 1e-3 * model);
        assert_eq!(force_at(w, -1e-6), 0.0, "no cohesion across a gap");
    }
}

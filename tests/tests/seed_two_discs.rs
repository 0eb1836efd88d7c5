//! The seed's numerical model (Cundall & Strack 1979, worked by hand in the seed slides): two
//! discs (m = 1.5e-5 kg, R = 1 mm) between two walls closing at v = 1e-5 m/s, linear springs
//! K = 0.002 N/m, central difference. The three springs in series give ω_max = √(3K/m) = 20 rad/s,
//! so the critical step is 2/ω_max = 0.100 s.

use demeter::pipeline::Simulation;
use demeter::pipeline::StepError;
use demeter::scene::SceneError;
use demeter_tests::{SEED_SCENE, build, rel_err, replace_once, try_build};

const K: f64 = 0.002;
const M: f64 = 1.5e-5;
const R: f64 = 0.001;
const V_WALL: f64 = 1e-5;
const DURATION: f64 = 4.0;

fn with_dt(dt: &str) -> String {
    replace_once(SEED_SCENE, "\ndt = 0.08 ", &format!("\ndt = {dt} "))
}

fn with_unstable_dt(dt: &str, duration: &str) -> String {
    let s = with_dt(dt);
    let s = replace_once(
        &s,
        "\nduration = 4.0 ",
        &format!("\nduration = {duration}\nallow_unstable_dt = true\n#"),
    );
    assert!(s.contains("allow_unstable_dt = true"));
    s
}

/// (x of the left wall plane, x of the right wall plane, x of disc 0, x of disc 1,
/// vx of disc 0, fx of disc 0) — discs by stable id.
fn state(sim: &Simulation) -> [f64; 6] {
    let Simulation::Planar(w) = sim else {
        panic!("the seed scene is 2-D")
    };
    let p = &w.state.particles;
    let a = w.slot_of(0).expect("disc 0");
    let b = w.slot_of(1).expect("disc 1");
    let walls = &w.state.walls;
    let plane_x = |k: usize| match walls.prims[k].prim {
        demeter::walls::Prim::Plane { point, .. } => {
            walls.walls[walls.prims[k].wall as usize]
                .pose
                .to_world(point)
                .x
        }
        _ => panic!("the seed's walls are planes"),
    };
    [
        plane_x(0),
        plane_x(1),
        p.position[a].x,
        p.position[b].x,
        p.velocity[a].x,
        p.force[a].x,
    ]
}

#[test]
fn critical_step_of_the_seed_is_two_over_omega_max_of_three_springs() {
    let (_, info) = build(SEED_SCENE, "cundall_strack_two_discs.toml");
    let want = 2.0 / (3.0 * K / M).sqrt(); // = 0.100 s
    eprintln!(
        "critical step: got {:.9e} s, analytic 2/√(3K/m) = {want:.9e} s ({})",
        info.critical.dt, info.critical
    );
    // 1e-6 relative: the Gershgorin bound is exact for this chain (one row sum K/m + K/m + K/m),
    // so only round-off separates it from the closed form.
    assert!(
        rel_err(info.critical.dt, want) < 1e-6,
        "{}",
        info.critical.dt
    );
    assert!(!info.overridden);
}

#[test]
fn seed_at_dt_0_08_stays_bounded_between_the_closing_walls() {
    let (mut sim, info) = build(SEED_SCENE, "cundall_strack_two_discs.toml");
    assert_eq!(info.dt, 0.08);
    let steps = (DURATION / info.dt).round() as u64;
    let mut e_max: f64 = 0.0;
    for _ in 0..steps {
        sim.step()
            .unwrap_or_else(|e| panic!("guard tripped at a stable step: {e}"));
        let [xl, xr, xa, xb, ..] = state(&sim);
        for x in [xa, xb] {
            assert!(x.is_finite());
            // centres stay between the walls with at most a spring-sized overlap: the discs never
            // pass through a wall or each other
            assert!(x > xl && x < xr, "disc at {x} outside walls [{xl}, {xr}]");
        }
        assert!(xa < xb, "discs passed through each other");
        e_max = e_max.max(sim.kinetic_energy() + sim.elastic_energy());
    }
    // Bound: the walls close by 2 v T = 8e-5 m in all. If the whole closure sat in one spring
    // the stored energy would be ½ K (2vT)² = 6.4e-12 J; a bounded (stable) run carries an
    // energy of that order; central difference at ω_max Δt = 1.6 may inflate the top mode's
    // amplitude by 1/√(1 − (ωΔt/2)²) = 1.67 (energy × 2.8), so 5 × the one-spring bound still
    // separates "bounded" from a divergence, which grows by orders of magnitude within 50 steps.
    let closure = 2.0 * V_WALL * DURATION;
    let bound = 5.0 * 0.5 * K * closure * closure;
    let [xl, xr, xa, xb, ..] = state(&sim);
    eprintln!(
        "dt 0.08 s, {steps} steps: max(KE + elastic) {e_max:.3e} J (bound {bound:.3e} J); \
         final walls [{xl:.6e}, {xr:.6e}] m, discs at {xa:.6e}, {xb:.6e} m"
    );
    assert!(
        e_max > 0.0 && e_max < bound,
        "energy {e_max:e} J exceeds {bound:e} J"
    );
    assert!(rel_err(sim.time(), DURATION) < 1e-12);
}

#[test]
fn seed_at_dt_above_critical_is_refused_naming_the_key_and_the_override() {
    let text = with_dt("0.1732");
    let err = match try_build(&text, "cundall_strack_two_discs.toml") {
        Ok(_) => panic!("dt = 0.1732 s > 0.1 s was accepted"),
        Err(e) => e,
    };
    eprintln!("refusal: {err}");
    match &err {
        SceneError::Invalid { key, reason, .. } => {
            assert_eq!(key, "simulation.dt");
            assert!(reason.contains("critical step"), "{reason}");
            assert!(reason.contains("allow_unstable_dt"), "{reason}");
        }
        other => panic!("expected SceneError::Invalid, got {other:?}"),
    }
}

#[test]
fn seed_with_unstable_override_diverges_and_the_guard_restores_the_last_good_state() {
    let text = with_unstable_dt("0.1732", "2000.0");
    let (mut sim, info) = build(&text, "cundall_strack_two_discs.toml");
    assert!(info.overridden);
    let steps = (2000.0 / 0.1732) as u64;
    let mut report = None;
    let mut e_max: f64 = 0.0;
    for _ in 0..steps {
        match sim.step() {
            Ok(()) => e_max = e_max.max(sim.kinetic_energy() + sim.elastic_energy()),
            Err(StepError::Unstable(r)) => {
                report = Some(r);
                break;
            }
        }
    }
    let r = report.unwrap_or_else(|| {
        panic!(
            "no instability detected in {steps} steps at dt = 0.1732 s (max energy {e_max:e} J, state {:?})",
            state(&sim)
        )
    });
    eprintln!("guard report: {r}");
    eprintln!("energy before the trip: max {e_max:.3e} J");
    // dt_critical is the build's estimate, 0.1 s (1e-6 as in the critical-step test)
    assert!(rel_err(r.dt_critical, 0.1) < 1e-6, "{}", r.dt_critical);
    assert!(rel_err(r.dt, 0.1732) < 1e-12);
    assert!(
        r.restored_step < r.step,
        "restored {} ≥ tripped {}",
        r.restored_step,
        r.step
    );
    // the world holds the restored state: its step counter and time are the report's, all finite
    assert_eq!(sim.steps(), r.restored_step);
    assert!((sim.time() - r.restored_time).abs() <= 1e-12 * r.restored_time.max(1.0));
    let f = sim.frame();
    for (p, v) in f.position.iter().zip(&f.velocity) {
        assert!(p.iter().chain(v).all(|x| x.is_finite()));
    }
}

#[test]
fn seed_first_steps_at_dt_0_1732_match_the_slide() {
    let dt = 0.1732;
    let text = with_unstable_dt("0.1732", "4.0");
    let (mut sim, _) = build(&text, "cundall_strack_two_discs.toml");
    sim.step().unwrap();
    let [xl1, _, xa1, ..] = state(&sim);
    let [.., v1, f1] = state(&sim);
    let a1 = f1 / M;
    // hand calculation: overlap after step 1 is v_wall Δt, F = K v_wall Δt, a = F/m,
    // v = a Δt (central difference from rest)
    let a_hand = K * V_WALL * dt / M;
    let v_hand = a_hand * dt;
    eprintln!(
        "t = {:.4} s: v = {v1:.4e} m/s (slide 4.00e-5, hand {v_hand:.4e}), a = {a1:.4e} m/s² (slide 2.31e-4, hand {a_hand:.4e})",
        sim.time()
    );
    // 0.5 %: the slide prints 3 significant figures (rounding error ≤ 0.125 % of 4.00, 0.22 % of
    // 2.31), the rest is margin
    assert!(rel_err(v1, 4.00e-5) < 5e-3, "v {v1:e}");
    assert!(rel_err(a1, 2.31e-4) < 5e-3, "a {a1:e}");
    sim.step().unwrap();
    let [xl2, _, xa2, ..] = state(&sim);
    // relative normal displacement of the wall–disc contact in step 2, compression positive:
    // Δn = (v_wall − v_disc) Δt = (v_wall − [F/m]Δt) Δt = −5.196e-6 m on the slide
    let dn = (xl2 - xl1) - (xa2 - xa1);
    let dn_hand = (V_WALL - a_hand * dt) * dt;
    eprintln!("step 2: Δn_A = {dn:.4e} m (slide −5.196e-6, hand {dn_hand:.4e})");
    // 0.5 % as above (the slide gives 4 figures here; the tolerance is the same)
    assert!(rel_err(dn, -5.196e-6) < 5e-3, "Δn {dn:e}");
    // the contact has opened: the disc is now ahead of the wall by more than R
    assert!(xa2 - xl2 > R);
}

/// The snapshot files of this process in the temporary directory.
fn snapshot_files() -> Vec<std::path::PathBuf> {
    let prefix = format!("demeter-last-good-{}-", std::process::id());
    std::fs::read_dir(std::env::temp_dir())
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.file_name()
                        .is_some_and(|n| n.to_string_lossy().starts_with(&prefix))
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Runs the diverging seed with the last good state kept as `store` says; the guard's report
/// and the digest of the restored state.
fn diverge_with_store(store: &str) -> (demeter::pipeline::InstabilityReport, u64, Simulation) {
    let text = with_unstable_dt("0.1732", "2000.0")
        + &format!("\n[guard]\nsnapshot_store = \"{store}\"\n");
    let (mut sim, _) = build(&text, "cundall_strack_two_discs.toml");
    for _ in 0..20_000 {
        if let Err(StepError::Unstable(r)) = sim.step() {
            let digest = sim.state_digest();
            return (*r, digest, sim);
        }
    }
    panic!("no instability with the snapshot in {store}");
}

#[test]
fn a_last_good_state_kept_in_a_file_restores_as_the_one_in_memory_and_the_file_goes_with_the_run() {
    let (mem, mem_digest, _) = diverge_with_store("memory");
    let (file, file_digest, sim) = diverge_with_store("file");
    assert_eq!(
        (file.step, file.restored_step),
        (mem.step, mem.restored_step),
        "the same trip and the same state restored"
    );
    assert_eq!(file_digest, mem_digest, "restored bit for bit");
    assert_eq!(snapshot_files().len(), 1, "the run holds its snapshot file");
    drop(sim);
    assert!(
        snapshot_files().is_empty(),
        "the file is removed with the run"
    );
}

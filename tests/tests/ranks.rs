//! Domain decomposition (issue 16): a world split over ranks gives the one-rank run to
//! round-off, repeats bit for bit, and carries contact history across rank boundaries. The
//! ranks here are threads of the test process ([`LocalComm`]); `tests/cli/mpi.rs` runs the
//! same decomposition under `mpirun` when the `mpi` feature is built.

use demeter::pipeline::{Comm, LocalComm, ParticleFrame};
use demeter_tests::build;
use std::sync::Arc;

/// 1500 frictional Hertz spheres falling into a box and piling up: boundary crossings,
/// migrations, rebuilds with sorting, shear history between particles and with the walls.
const POUR: &str = include_str!("../scenes/pour_box.toml");

/// Runs `f` on `ranks` ranks (threads of this process, one communicator each) and returns
/// what each rank returned, by rank.
fn on_ranks<T: Send + 'static>(
    ranks: usize,
    f: impl Fn(Arc<dyn Comm>) -> T + Send + Sync + 'static,
) -> Vec<T> {
    let f = Arc::new(f);
    let handles: Vec<_> = LocalComm::group(ranks)
        .into_iter()
        .map(|comm| {
            let f = f.clone();
            std::thread::spawn(move || f(comm))
        })
        .collect();
    handles
        .into_iter()
        .map(|h| h.join().expect("a rank panicked"))
        .collect()
}

/// What one step of a run shows: owned particles over all ranks, kinetic energy [J], the
/// box's force along z [N].
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    count: f64,
    kinetic: f64,
    floor: f64,
    /// particle–particle and particle–wall contacts (a pair across a cut counted once)
    contacts: (u32, u32),
}

/// Runs `steps` steps of `text` on `ranks` ranks (threads), sampling every step; returns the
/// samples of rank 0 and the final particles of all ranks ordered by id.
fn run(text: &str, ranks: usize, steps: u64) -> (Vec<Sample>, ParticleFrame) {
    let text = text.to_string();
    let mut out = on_ranks(ranks, move |comm| rank_run(&text, comm, steps));
    let samples = std::mem::take(&mut out[0].0);
    (samples, merge(out.into_iter().map(|o| o.1).collect()))
}

fn rank_run(text: &str, comm: Arc<dyn Comm>, steps: u64) -> (Vec<Sample>, ParticleFrame) {
    let (mut sim, _) = build(text, "pour");
    sim.decompose(comm).expect("decomposes");
    let mut samples = Vec::new();
    for _ in 0..steps {
        sim.step().expect("stable");
        let count = sim.summed_over_ranks(sim.owned_count() as f64);
        let kinetic = sim.kinetic_energy();
        let floor = sim.wall_forces()[0].1[2];
        samples.push(Sample {
            count,
            kinetic,
            floor,
            contacts: sim.contact_count(),
        });
    }
    (samples, sim.frame())
}

/// The particles of every rank in one frame, ordered by id.
fn merge(frames: Vec<ParticleFrame>) -> ParticleFrame {
    let mut rows: Vec<(usize, usize)> = frames
        .iter()
        .enumerate()
        .flat_map(|(r, f)| (0..f.id.len()).map(move |k| (r, k)))
        .collect();
    rows.sort_by_key(|&(r, k)| frames[r].id[k]);
    let mut out = ParticleFrame::default();
    for (r, k) in rows {
        let f = &frames[r];
        out.id.push(f.id[k]);
        out.position.push(f.position[k]);
        out.velocity.push(f.velocity[k]);
        out.angular_velocity.push(f.angular_velocity[k]);
        out.mass.push(f.mass[k]);
        out.radius.push(f.radius[k]);
    }
    out
}

fn largest_position_gap(a: &ParticleFrame, b: &ParticleFrame) -> f64 {
    assert_eq!(a.id, b.id, "the same particles, each owned once");
    a.position
        .iter()
        .zip(&b.position)
        .map(|(p, q)| {
            ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

#[test]
fn two_ranks_give_the_one_rank_run_to_round_off_and_repeat_bit_for_bit() {
    let steps = 400;
    let (one, f1) = run(POUR, 1, steps);
    let (two, f2) = run(POUR, 2, steps);
    let (again, f2b) = run(POUR, 2, steps);
    assert_eq!(
        two, again,
        "two runs on 2 ranks give the same samples bit for bit"
    );
    assert_eq!(
        f2.position, f2b.position,
        "and the same particles bit for bit"
    );
    // Pairs across the cut are computed on both ranks (their sums in another order), so
    // the runs part at round-off, 1e-16 relative per step; a granular pile amplifies such
    // differences (each collision multiplies them), but over 400 steps (8 ms, a few
    // collisions per particle) they stay far below 1e-9 relative: the tolerance is set
    // there, a lost history or a missed ghost pair would show at 1e-3 or more.
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        assert_eq!(a.count, b.count, "particle count at step {k}");
        assert_eq!(a.contacts, b.contacts, "contacts at step {k}");
        let ke = (a.kinetic - b.kinetic).abs() / a.kinetic.abs().max(1e-300);
        assert!(
            ke < 1e-9,
            "kinetic energy at step {k}: {} vs {} ({ke:e})",
            a.kinetic,
            b.kinetic
        );
        let scale = one.iter().map(|s| s.floor.abs()).fold(1e-12, f64::max);
        let fl = (a.floor - b.floor).abs() / scale;
        assert!(
            fl < 1e-9,
            "floor force at step {k}: {} vs {} ({fl:e})",
            a.floor,
            b.floor
        );
    }
    let gap = largest_position_gap(&f1, &f2);
    assert!(
        gap < 1e-12,
        "positions after {steps} steps differ by {gap:e} m"
    );
}

/// The pour of [`POUR`] on a floor with a footprint periodic in x and y, thrown sideways so
/// that grains leave through the periodic faces and meet across them.
const PERIODIC_POUR: &str = r#"
[simulation]
dimension = 3
duration = 1.0
dt = 2.0e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
seed = 11
skin = 0.0004
[domain]
min = [0.0, 0.0, -0.01]
max = [0.03, 0.03, 0.1]
periodic = ["x", "y"]
[contact]
normal = "hertz"
tangential = "spring"
damping = "restitution"
[[materials]]
name = "glass"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "random"
material = "glass"
count = 1500
radius_range = [0.0008, 0.0012]
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
velocity = [0.4, -0.3, -0.3]
[[walls]]
kind = "plane"
name = "floor"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;

/// Checks `two` against `one` step by step with the tolerance of
/// [`two_ranks_give_the_one_rank_run_to_round_off_and_repeat_bit_for_bit`].
fn assert_round_off(one: &[Sample], two: &[Sample], what: &str) {
    let scale = one.iter().map(|s| s.floor.abs()).fold(1e-12, f64::max);
    for (k, (a, b)) in one.iter().zip(two).enumerate() {
        assert_eq!(a.count, b.count, "{what}: particle count at step {k}");
        assert_eq!(a.contacts, b.contacts, "{what}: contacts at step {k}");
        let ke = (a.kinetic - b.kinetic).abs() / a.kinetic.abs().max(1e-300);
        assert!(ke < 1e-9, "{what}: kinetic energy at step {k} ({ke:e})");
        let fl = (a.floor - b.floor).abs() / scale;
        assert!(fl < 1e-9, "{what}: floor force at step {k} ({fl:e})");
    }
}

#[test]
fn periodic_axes_across_ranks_give_the_one_rank_run_to_round_off() {
    let steps = 400;
    let (one, f1) = run(PERIODIC_POUR, 1, steps);
    let (two, f2) = run(PERIODIC_POUR, 2, steps);
    assert_round_off(&one, &two, "periodic, 2 ranks");
    // positions are wrapped at rebuilds: compare them modulo the period
    let gap = f1
        .position
        .iter()
        .zip(&f2.position)
        .map(|(p, q)| {
            (0..3)
                .map(|k| {
                    let mut d = (p[k] - q[k]).abs();
                    if k < 2 {
                        d = d.min((d - 0.03).abs());
                    }
                    d * d
                })
                .sum::<f64>()
                .sqrt()
        })
        .fold(0.0, f64::max);
    assert!(gap < 1e-12, "periodic positions differ by {gap:e} m");
    let (three, _) = run(PERIODIC_POUR, 3, steps);
    assert_round_off(&one, &three, "periodic, 3 ranks");
}

/// The reference bed of `demeter bench` (10⁴ spheres poured into a 40 mm × 40 mm footprint
/// periodic in x and y).
const BED: &str = include_str!("../../scenes/reference_bed.toml");

#[test]
fn the_reference_bed_on_two_ranks_is_the_one_rank_bed_to_round_off() {
    let (one, _) = run(BED, 1, 200);
    let (two, _) = run(BED, 2, 200);
    assert_round_off(&one, &two, "reference bed, 2 ranks");
}

#[test]
fn three_ranks_give_the_one_rank_run_to_round_off() {
    let (one, _) = run(POUR, 1, 300);
    let (three, _) = run(POUR, 3, 300);
    assert_round_off(&one, &three, "3 ranks");
}

#[test]
fn one_rank_through_the_decomposition_is_the_plain_run_bit_for_bit() {
    let (mut plain, _) = build(POUR, "pour");
    plain.run_steps(200).expect("stable");
    let (samples, frame) = run(POUR, 1, 200);
    assert_eq!(frame.position, plain.frame().position);
    assert_eq!(
        samples.last().map(|s| s.kinetic),
        Some(plain.kinetic_energy())
    );
}

/// Spheres rolling without slipping down a tilted floor (gravity tilted by θ, friction μ >
/// (2/7) tan θ): the floor's tangential spring holds the friction force `(2/7) m g sin θ`
/// and the centre accelerates at `(5/7) g sin θ` (a solid sphere, I = 2/5 m r²). One sphere
/// rolls across the cut between the ranks; if its wall history were lost at the migration
/// the spring would restart from zero and the friction force drop for some steps.
const ROLL: &str = r#"
[simulation]
dimension = 3
duration = 1.0
dt = 1.0e-5
integrator = "velocity_verlet"
gravity = [1.6947, 0.0, -9.6625]
[contact]
normal = "hertz"
tangential = "spring"
damping = "restitution"
[[materials]]
name = "steel"
youngs_modulus = 1.0e8
poisson_ratio = 0.3
density = 7800.0
restitution = 0.3
friction = 0.5
[[particles]]
kind = "list"
material = "steel"
entries = [
  { position = [0.13, 0.0, 0.004999], radius = 0.005 },
  { position = [0.20, 0.0, 0.004999], radius = 0.005 },
]
[[walls]]
kind = "plane"
name = "floor"
material = "steel"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;

#[test]
fn a_sphere_rolling_across_the_rank_cut_keeps_its_wall_shear_history() {
    let g = (1.6947f64 * 1.6947 + 9.6625 * 9.6625).sqrt();
    let sin = 1.6947 / g;
    let r: f64 = 0.005;
    let m = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * 7800.0;
    let friction = 2.0 / 7.0 * m * 2.0 * g * sin; // both spheres
    let out: Vec<_> = on_ranks(2, move |comm| {
        let (mut sim, _) = build(ROLL, "roll");
        sim.decompose(comm).expect("decomposes");
        let (mut fx, mut owned) = (Vec::new(), Vec::new());
        for _ in 0..30000 {
            sim.step().expect("stable");
            fx.push(sim.wall_forces()[0].1[0]);
            owned.push(sim.owned_count());
        }
        (fx, owned, sim.frame())
    });
    // the first sphere starts on rank 0 (below the cut at x = 0.165 m) and rolls over the
    // cut; the boxes may be re-cut later (rank 1 then holds both), which hands one sphere
    // over again: every hand-over must keep the history
    let owned0 = &out[0].1;
    assert_eq!(owned0[0], 1, "rank 0 owns the first sphere at the start");
    let handovers = owned0.windows(2).filter(|w| w[0] != w[1]).count();
    assert!(handovers >= 1, "the sphere changes rank at least once");
    // the same friction as on one rank at every step (a history lost at a hand-over
    // would restart the spring from zero); after the contact settles (20 ms), the floor's friction force stays at (2/7) m g sin θ
    // per sphere at every step; the damped normal bounce of the start is gone by then, so
    // 1 % is the tolerance (the contact's normal oscillation decays below it)
    let fx = &out[0].0;
    let (mut one, _) = build(ROLL, "roll");
    for (k, &f) in fx.iter().enumerate() {
        one.step().expect("stable");
        let f1 = one.wall_forces()[0].1[0];
        let gap = (f - f1).abs() / friction;
        assert!(
            gap < 1e-9,
            "step {k}: friction {f:.9e} N on 2 ranks, {f1:.9e} N on one"
        );
    }
    for (k, &f) in fx.iter().enumerate().skip(2000) {
        let err = (f - friction).abs() / friction;
        assert!(
            err < 0.01,
            "friction on the floor at step {k}: {f:.6e} N vs {friction:.6e} N"
        );
    }
    // the centres follow x0 + (5/7) g sin θ t² / 2 (to 0.5 %, the start-up transient)
    let t = 30000.0 * 1.0e-5;
    let want = 0.5 * 5.0 / 7.0 * g * sin * t * t;
    let f = &merge(out.iter().map(|o| o.2.clone()).collect());
    for (k, &x0) in [0.13, 0.20].iter().enumerate() {
        let dx = f.position[k][0] - x0;
        assert!(
            (dx - want).abs() / want < 0.005,
            "sphere {k} moved {dx:.6e} m, rolling {want:.6e} m"
        );
    }
}

/// The hopper of `scenes/hopper.toml`: 600 grains discharge through a cone; an outlet plane
/// below the orifice takes them out of the model.
const HOPPER: &str = include_str!("../../scenes/hopper.toml");

/// Runs the hopper on `ranks` ranks for `seconds` [s] of simulated time; per step: particles in the model, the
/// grains and mass taken out by the outlet [kg], and the kinetic energy [J].
fn hopper_run(ranks: usize, seconds: f64) -> Vec<(f64, f64, f64, f64)> {
    let mut all: Vec<_> = on_ranks(ranks, move |comm| {
        let (mut sim, _) = build(HOPPER, "hopper");
        sim.decompose(comm).expect("decomposes");
        let mut out = Vec::new();
        let steps = (seconds / sim.dt()).round() as u64;
        for _ in 0..steps {
            sim.step().expect("stable");
            let cols = sim.flow_columns();
            let col = |name: &str| {
                cols.iter()
                    .find(|(n, _)| n == name)
                    .map(|c| c.1)
                    .unwrap_or_else(|| panic!("no column {name}"))
            };
            out.push((
                col("particles_in_model"),
                col("orifice_crossed_count"),
                col("orifice_crossed_mass_kg"),
                sim.kinetic_energy(),
            ));
        }
        out
    });
    all.swap_remove(0)
}

#[test]
fn the_hopper_discharges_on_two_ranks_as_on_one_with_an_exact_ledger() {
    // 0.4 s: the bed settles, the discharge starts at ≈ 0.14 s
    let one = hopper_run(1, 0.4);
    let two = hopper_run(2, 0.4);
    assert_eq!(one.len(), two.len());
    let grain = 4.0 / 3.0 * std::f64::consts::PI * 0.002f64.powi(3) * 2600.0;
    let mut out_in_round_off = 0.0;
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        // the ledger closes at every step: in the model + out = the 600 of the start, in
        // count and in mass
        assert_eq!(b.0 + b.1, 600.0, "ledger at step {k}");
        assert!(
            (b.2 - b.1 * grain).abs() < 1e-12 * 600.0 * grain,
            "mass out at step {k}"
        );
        let ke = (a.3 - b.3).abs() / a.3.abs().max(1e-300);
        // the tolerance of the pour over the first 200 steps
        if k < 200 {
            assert!(
                ke < 1e-9,
                "kinetic energy at step {k}: {} vs {} ({ke:e})",
                a.3,
                b.3
            );
        }
        // while the runs agree to round-off the same grains leave at the same steps; the
        // discharge then amplifies the round-off (1e-13 at 0.14 s, 1e-9 at 0.15 s, 1e-3 at
        // 0.17 s: a chaotic flow, as any two orders of the sums would show)
        if ke < 1e-9 {
            assert_eq!(a.0, b.0, "particles in the model at step {k}");
            assert_eq!(a.1, b.1, "grains out at step {k}");
            out_in_round_off = b.1;
        }
    }
    assert!(
        out_in_round_off >= 1.0,
        "grains leave while the runs agree to round-off ({out_in_round_off})"
    );
    // after 0.4 s the discharged mass agrees statistically (5 %: one realisation each)
    let (a, b) = (one[one.len() - 1].1, two[two.len() - 1].1);
    assert!(a > 100.0, "the hopper discharges ({a} grains out in 0.4 s)");
    assert!(
        (a - b).abs() / a < 0.05,
        "grains out after 0.4 s: {a} on 1 rank, {b} on 2"
    );
}

/// The conveyor transfer as shipped: pouring at 1 kg/s onto a rapier belt, a pulley, a
/// chute; every rank steps the same rapier machine with the wall loads summed over the ranks.
const CONVEYOR: &str = include_str!("../../scenes/conveyor_transfer.toml");

/// One run of the conveyor on `ranks` ranks to 3 s: per coupling window the kinetic energy
/// [J] and the bodies' force and torque columns [N, N·m]; and the mass through the transfer
/// plane between 2 s and 3 s [kg].
fn conveyor_run(ranks: usize) -> (Vec<(f64, Vec<f64>)>, f64) {
    let mut all: Vec<_> = on_ranks(ranks, move |comm| {
        let (mut sim, _) = build(CONVEYOR, "conveyor_transfer.toml");
        sim.decompose(comm).expect("decomposes");
        let crossed = |sim: &demeter::pipeline::Simulation| {
            sim.plane_crossings()
                .iter()
                .find(|(n, _)| n == "transfer")
                .map(|c| c.1)
                .expect("transfer plane")
        };
        let window = 10;
        let windows = (3.0 / (window as f64 * sim.dt())).round() as u64;
        let mut series = Vec::new();
        let mut m2 = 0.0;
        for w in 0..windows {
            sim.run_steps(window).expect("stable");
            let wrench: Vec<f64> = sim
                .body_columns()
                .iter()
                .filter(|(n, _)| n.ends_with("_N") || n.ends_with("_Nm"))
                .map(|c| c.1)
                .collect();
            series.push((sim.kinetic_energy(), wrench));
            if w + 1 == windows * 2 / 3 {
                m2 = crossed(&sim);
            }
        }
        (series, crossed(&sim) - m2)
    });
    all.swap_remove(0)
}

#[test]
fn the_conveyor_on_two_ranks_gives_the_one_rank_wrench_and_mass_flow() {
    let (one, flow1) = conveyor_run(1);
    let (two, flow2) = conveyor_run(2);
    let scale = one
        .iter()
        .flat_map(|(_, w)| w.iter().map(|x| x.abs()))
        .fold(1e-12, f64::max);
    // the first 400 windows (0.2 s; material lands on the belt from window 200): the
    // wrenches agree to round-off (measured: below 1e-13 of the largest wrench; the tumbling
    // at the transfer then amplifies the round-off, 1e-9 at window 525, 1e-4 at 650)
    let mut loaded = false;
    for (k, (a, b)) in one.iter().zip(&two).enumerate().take(400) {
        for (x, y) in a.1.iter().zip(&b.1) {
            assert!(
                (x - y).abs() / scale < 1e-11,
                "window {k}: body wrench {x} on 1 rank, {y} on 2"
            );
            loaded |= x.abs() > 1e-3 * scale;
        }
    }
    assert!(
        loaded,
        "material loads the bodies within the first 400 windows"
    );
    // steady state: the mass through the transfer between 2 s and 3 s, within 2 % of the
    // feed (1 kg/s) on both and of each other
    eprintln!("transfer mass flow 2–3 s: {flow1:.4} kg/s on 1 rank, {flow2:.4} kg/s on 2");
    for f in [flow1, flow2] {
        assert!((f - 1.0).abs() < 0.02, "transfer mass flow {f} kg/s");
    }
    assert!(
        (flow1 - flow2).abs() < 0.02,
        "1 rank {flow1} kg/s, 2 ranks {flow2} kg/s"
    );
}

/// Runs `text` on `ranks` ranks: `before` steps, then (when `save`) a checkpoint to `path`
/// (collective), or else (when not `save`) a resume from `path` right after the build; then
/// `after` steps, sampled every step. Returns rank 0's samples of the last part.
fn checkpoint_run(
    text: &str,
    ranks: usize,
    path: &std::path::Path,
    save: bool,
    (before, after): (u64, u64),
) -> Vec<Sample> {
    let (text, path) = (text.to_string(), path.to_path_buf());
    let mut out: Vec<Vec<Sample>> = on_ranks(ranks, move |comm| {
        let (mut sim, _) = build(&text, "pour");
        sim.decompose(comm).expect("decomposes");
        if save {
            sim.run_steps(before).expect("stable");
            sim.save_checkpoint_file(&path, 7)
                .expect("checkpoint written");
        } else {
            sim.load_checkpoint_file(&path, 7).expect("checkpoint read");
        }
        let mut samples = Vec::new();
        for _ in 0..after {
            sim.step().expect("stable");
            samples.push(Sample {
                count: sim.summed_over_ranks(sim.owned_count() as f64),
                kinetic: sim.kinetic_energy(),
                floor: sim.wall_forces()[0].1[2],
                contacts: sim.contact_count(),
            });
        }
        samples
    });
    out.swap_remove(0)
}

#[test]
fn a_checkpoint_of_two_ranks_resumes_bit_for_bit_on_two_and_to_round_off_on_one_or_three() {
    let path = std::env::temp_dir().join(format!("demeter-ranks-{}.ckpt", std::process::id()));
    let straight = checkpoint_run(POUR, 2, &path, true, (200, 200));
    let same = checkpoint_run(POUR, 2, &path, false, (0, 200));
    assert_eq!(
        straight, same,
        "2 ranks → 2 ranks: the run goes on bit for bit"
    );
    let one = checkpoint_run(POUR, 1, &path, false, (0, 200));
    assert_round_off(&straight, &one, "2 ranks → 1 rank");
    let three = checkpoint_run(POUR, 3, &path, false, (0, 200));
    assert_round_off(&straight, &three, "2 ranks → 3 ranks");
    let _ = std::fs::remove_file(&path);
}

/// 600 wet grains (the seed's wet set: cohesion and liquid bridges) released as a loose
/// lattice onto a floor: bridges form at once, across the cut too.
fn wet_lattice() -> String {
    include_str!("../scenes/wet_lattice.toml").to_string()
}

/// Runs [`wet_lattice`] on `ranks` ranks for `steps` steps: the kinetic energy [J] of every
/// step and the wet figures at the end (bridges between grains, on walls, free and bridge
/// liquid [m³], summed over the ranks).
fn wet_run(ranks: usize, steps: u64) -> (Vec<f64>, Vec<(String, f64)>) {
    let text = wet_lattice();
    let mut out = on_ranks(ranks, move |comm| {
        let (mut sim, _) = build(&text, "wet");
        sim.decompose(comm).expect("decomposes");
        let mut ke = Vec::new();
        for _ in 0..steps {
            sim.step().expect("stable");
            ke.push(sim.kinetic_energy());
        }
        (ke, demeter::features::csv_columns(&sim))
    });
    out.remove(0)
}

/// Liquid bridges across a rank cut: 340 bridges form at once in the wet lattice, those of the
/// grains beside the cut between two ranks across it. Two ranks give the one-rank run to round-off — the kinetic
/// energy of every step (1e-9, as the dry tests), the bridge counts exactly, the free and the
/// bridge liquid to 1e-12 — the liquid budget is conserved, and two runs on two ranks repeat
/// bit for bit. (Before the ghost refresh carried the liquid and bridges drew from the liquid
/// as it was before the evaluation's other bridges, the bridge liquid was 2.9e-3 apart and
/// the budget 1.8e-4, while the counts and the free liquid agreed.)
#[test]
fn liquid_bridges_across_a_rank_cut_give_the_one_rank_run_and_keep_the_liquid_budget() {
    let steps = 400;
    let (one, w1) = wet_run(1, steps);
    let (two, w2) = wet_run(2, steps);
    let (again, w2b) = wet_run(2, steps);
    assert_eq!(two, again, "two ranks repeat bit for bit");
    assert_eq!(w2, w2b);
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * a.abs(),
            "kinetic energy at step {k}: {a} vs {b}"
        );
    }
    let get = |w: &[(String, f64)], key: &str| {
        w.iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| *v)
            .expect("wet column")
    };
    eprintln!("wet lattice, {steps} steps: one rank {w1:?}; two ranks {w2:?}");
    assert!(get(&w1, "liquid_bridges") > 300.0, "bridges formed");
    for key in ["liquid_bridges", "wall_bridges"] {
        assert_eq!(get(&w1, key), get(&w2, key), "{key}");
    }
    for key in ["free_liquid_m3", "bridge_liquid_m3"] {
        let (a, b) = (get(&w1, key), get(&w2, key));
        assert!((a - b).abs() <= 1e-12 * a.abs(), "{key}: {a} vs {b}");
    }
    let budget = |w: &[(String, f64)]| get(w, "free_liquid_m3") + get(w, "bridge_liquid_m3");
    // the liquid the grains started with: 15 % of their solid volume (the seed's wet set)
    let start = 600.0 * 0.15 * 4.0 / 3.0 * std::f64::consts::PI * 1e-9;
    for (what, w) in [("one rank", &w1), ("two ranks", &w2)] {
        assert!(
            (budget(w) - start).abs() <= 1e-12 * start,
            "{what}: budget {} of {start}",
            budget(w)
        );
    }
}

/// A crate of pears (clumps of five spheres, lying along x) and apples (single spheres) thrown
/// together onto a floor with bruising on: clumps straddle the rank cut (which falls across x,
/// the crate's longest side) and fruit hit fruit across it.
fn fruit_crate() -> String {
    let mut s = String::from(
        r#"
[simulation]
dimension = 3
duration = 1.0
dt = 2.0e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
tangential = "spring"
damping = "restitution"
rolling = "constant_torque"
[[materials]]
name = "pear"
youngs_modulus = 5.0e6
poisson_ratio = 0.35
density = 1000.0
restitution = 0.5
friction = 0.5
rolling_friction = 0.03
[[materials]]
name = "apple"
youngs_modulus = 3.0e6
poisson_ratio = 0.35
density = 840.0
restitution = 0.65
friction = 0.42
rolling_friction = 0.032
[[materials]]
name = "plastic"
youngs_modulus = 1.0e9
poisson_ratio = 0.4
density = 950.0
restitution = 0.65
friction = 0.42
[[walls]]
kind = "plane"
name = "floor"
material = "plastic"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
[bruising]
materials = ["pear", "apple"]
susceptibility = 3.0e-6
failure_stress = 2.9e5
significant_volume = 5.0e-7
"#,
    );
    // 4 × 3 pears, each row thrown towards the next, tilted a little
    for a in 0..4 {
        for b in 0..3 {
            let (x, y) = (0.095 * a as f64, 0.075 * b as f64);
            let vx = if a % 2 == 0 { 0.6 } else { -0.6 };
            s.push_str(&format!(
                "[[clumps]]\nmaterial = \"pear\"\nshape = \"pear\"\nlength = 0.09\nradius = 0.035\n\
                 position = [{x}, {y}, {z}]\nrotation = [0.0, 90.0, {rz}]\n\
                 velocity = [{vx}, 0.0, -0.8]\nangular_velocity = [0.0, 0.0, {wz}]\n",
                z = 0.04 + 0.01 * b as f64,
                rz = 7.0 * (a + b) as f64,
                wz = 0.5 * (b as f64 - 1.0),
            ));
        }
    }
    // apples between the pear rows
    let mut apples = Vec::new();
    for a in 0..3 {
        for b in 0..2 {
            let (x, y) = (0.0475 + 0.095 * a as f64, 0.0375 + 0.075 * b as f64);
            apples.push(format!(
                "{{ position = [{x}, {y}, 0.12], radius = 0.03, velocity = [0.0, 0.0, -1.0] }}"
            ));
        }
    }
    s.push_str(&format!(
        "[[particles]]\nkind = \"list\"\nmaterial = \"apple\"\nentries = [\n{}\n]\n",
        apples.join(",\n")
    ));
    s
}

/// What a fruit crate run shows at the end: every step's kinetic energy [J], the bruise
/// report by fruit (impacts, absorbed energy [J], bruise volume [m³], peak force [N]) and the
/// fruit count.
type CrateRun = (Vec<f64>, Vec<(String, u32, f64, f64, f64)>, usize);

fn crate_run(ranks: usize, steps: u64) -> CrateRun {
    let text = fruit_crate();
    let mut out = on_ranks(ranks, move |comm| {
        let (mut sim, _) = build(&text, "fruit_crate");
        sim.decompose(comm).expect("decomposes");
        let mut ke = Vec::new();
        for _ in 0..steps {
            sim.step().expect("stable");
            ke.push(sim.kinetic_energy());
        }
        let report = sim
            .bruise_report()
            .into_iter()
            .map(|f| {
                let name = format!("{:?}", f.fruit);
                (name, f.impacts, f.absorbed, f.bruise_volume, f.peak_force)
            })
            .collect();
        (ke, report, sim.fruit_count())
    });
    let first = out.remove(0);
    for other in out {
        assert_eq!(other.1, first.1, "every rank holds the same bruise state");
        assert_eq!(other.2, first.2, "every rank counts the same fruit");
    }
    first
}

/// Clumps and bruising across a rank cut: 12 pear clumps (members on both sides of the cut)
/// and 6 apples thrown together onto a floor. Two ranks give the one-rank run: the kinetic
/// energy at every step within 1e-9 relative (as the dry tests: only the order of the
/// member-load sums differs, round-off that a lost member load or a clump kicked on one rank
/// only would exceed by orders of magnitude), the same impacts per fruit, and absorbed
/// energies, bruise volumes and peak forces within 1e-9 relative; two runs on two ranks
/// repeat bit for bit.
#[test]
fn clumps_and_bruising_across_a_rank_cut_give_the_one_rank_run() {
    let steps = 2500;
    let one = crate_run(1, steps);
    let two = crate_run(2, steps);
    let again = crate_run(2, steps);
    assert_eq!(two, again, "two ranks repeat bit for bit");
    assert_eq!(one.2, 18, "12 pears and 6 apples");
    assert_eq!(two.2, one.2, "fruit count");
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300);
    for (k, (a, b)) in one.0.iter().zip(&two.0).enumerate() {
        assert!(close(*a, *b), "kinetic energy at step {k}: {a} vs {b}");
    }
    assert_eq!(one.1.len(), two.1.len(), "fruit in the report");
    let impacts: u32 = one.1.iter().map(|f| f.1).sum();
    let bruised = one.1.iter().filter(|f| f.3 > 0.0).count();
    eprintln!(
        "fruit crate, {steps} steps: {impacts} impacts, {bruised} fruit bruised; KE {:.6e} / {:.6e} J",
        one.0[one.0.len() - 1],
        two.0[two.0.len() - 1]
    );
    assert!(
        impacts > 30,
        "fruit hit the floor and each other: {impacts}"
    );
    assert!(bruised > 0, "some fruit bruised");
    for (a, b) in one.1.iter().zip(&two.1) {
        assert_eq!((&a.0, a.1), (&b.0, b.1), "impacts of {}", a.0);
        for (what, x, y) in [
            ("absorbed", a.2, b.2),
            ("bruise volume", a.3, b.3),
            ("peak force", a.4, b.4),
        ] {
            assert!(close(x, y), "{} {what}: {x} vs {y}", a.0);
        }
    }
}

/// A communicator that truncates the `at`-th all-to-all message rank 1 sends to rank 0 (as a
/// defect of the build or a corrupted transport would), and passes everything else on. With
/// `neighbours_too` the neighbour exchanges (migrants and ghosts at rebuilds) count as
/// all-to-alls (they are sent through them); without, they pass untouched.
#[derive(Debug)]
struct Truncating {
    inner: Arc<dyn Comm>,
    calls: std::sync::atomic::AtomicUsize,
    at: usize,
    neighbours_too: bool,
}

impl Comm for Truncating {
    fn rank(&self) -> usize {
        self.inner.rank()
    }
    fn size(&self) -> usize {
        self.inner.size()
    }
    fn exchange_bytes(&self, mut send: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let k = self.calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
        if k == self.at && self.rank() == 1 {
            let m = &mut send[0];
            m.truncate(m.len() / 2);
        }
        self.inner.exchange_bytes(send)
    }
    fn exchange_floats(&self, send: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        self.inner.exchange_floats(send)
    }
    fn all_gather(&self, values: &[f64]) -> Vec<f64> {
        self.inner.all_gather(values)
    }
    fn neighbour_bytes(&self, send: Vec<(usize, Vec<u8>)>, peers: &[usize]) -> Vec<Vec<u8>> {
        if self.neighbours_too {
            // the trait's own way: through `exchange_bytes` above
            let mut all = vec![Vec::new(); self.size()];
            for (q, b) in send {
                all[q] = b;
            }
            let got = self.exchange_bytes(all);
            peers.iter().map(|&q| got[q].clone()).collect()
        } else {
            self.inner.neighbour_bytes(send, peers)
        }
    }
}

/// A migration message that does not decode (here: cut in half on its way) does not let the
/// run go on with particles missing: at the end of that step every rank trips with the
/// counts, and the world is back at its last good state with every particle owned once.
#[test]
fn a_migration_message_that_does_not_decode_stops_every_rank_with_its_last_good_state() {
    let out = on_ranks(2, |comm| {
        // the all-to-alls of a rebuild: migrants, then ghosts; the 5th is the 3rd rebuild's
        let comm: Arc<dyn Comm> = Arc::new(Truncating {
            inner: comm,
            calls: Default::default(),
            at: 4,
            neighbours_too: true,
        });
        let (mut sim, _) = build(POUR, "pour");
        sim.decompose(comm).expect("decomposes");
        let mut err = None;
        for _ in 0..400 {
            if let Err(e) = sim.step() {
                err = Some(e.to_string());
                break;
            }
        }
        let owned = sim.summed_over_ranks(sim.owned_count() as f64);
        (err, owned, sim.steps())
    });
    for (rank, (err, owned, step)) in out.iter().enumerate() {
        let err = err
            .as_deref()
            .unwrap_or_else(|| panic!("rank {rank} ran on"));
        assert!(
            err.contains("migration between ranks went wrong"),
            "rank {rank}: {err}"
        );
        assert_eq!(
            *owned, 1500.0,
            "rank {rank}: the last good state has every particle"
        );
        assert_eq!(*step, out[0].2, "both ranks are back at the same step");
    }
}

/// The pour of [`POUR`] stretched along x into a trough four times as long, so that four
/// ranks cut it into slabs and the outer two are not neighbours.
fn long_pour() -> String {
    POUR.replace("max = [0.03, 0.03, 0.03]", "max = [0.12, 0.03, 0.03]")
        .replace("max = [0.03, 0.03, 0.05]", "max = [0.12, 0.03, 0.05]")
}

/// Migration and new ghosts at rebuilds go only to the ranks whose boxes come within the ghost
/// width (a particle moves less than the skin between rebuilds): on four slabs no rank sends an
/// all-to-all message while the boxes stay (no re-cut in this pour), an end slab sends to one
/// rank and an inner one to at most two per exchange, and the run is the one-rank run to
/// round-off (kinetic energy and floor force to 1e-9 at every step, as the other tests).
#[test]
fn migrants_and_ghosts_go_only_to_neighbouring_ranks() {
    let steps = 300;
    let text = long_pour();
    let one = {
        let t = text.clone();
        on_ranks(1, move |comm| rank_run(&t, comm, steps))
            .remove(0)
            .0
    };
    let t = text.clone();
    let four = on_ranks(4, move |comm| {
        let (mut sim, _) = build(&t, "long_pour");
        sim.decompose(comm).expect("decomposes");
        let mut ke = Vec::new();
        for _ in 0..steps {
            sim.step().expect("stable");
            ke.push((sim.kinetic_energy(), sim.wall_forces()[0].1[2]));
        }
        (
            ke,
            sim.rank_traffic().expect("ranks"),
            sim.neighbor_builds(),
        )
    });
    for (k, (a, b)) in one.iter().zip(&four[0].0).enumerate() {
        assert!(
            (a.kinetic - b.0).abs() <= 1e-9 * a.kinetic.abs(),
            "kinetic energy at step {k}: {} vs {}",
            a.kinetic,
            b.0
        );
        assert!(
            (a.floor - b.1).abs() <= 1e-9 * a.floor.abs().max(1e-12),
            "floor force at step {k}: {} vs {}",
            a.floor,
            b.1
        );
    }
    for (rank, (_, t, builds)) in four.iter().enumerate() {
        eprintln!("rank {rank}: {builds} rebuilds, {t:?}");
        assert!(*builds >= 3, "rebuilds happened: {builds}");
        assert_eq!(t.exchanges, 0, "rank {rank}: no all-to-all");
        let most = if rank == 0 || rank == 3 { 1 } else { 2 };
        assert!(
            t.neighbour_messages <= most * t.neighbour_exchanges,
            "rank {rank}: {} messages in {} exchanges",
            t.neighbour_messages,
            t.neighbour_exchanges
        );
    }
}

/// The re-balancing's cuts without gathering the positions: 40 000 points (a lattice whose
/// planes hold 200 equal coordinates each, plus a random cloud) dealt out unevenly over 2, 3
/// and 5 ranks give, from histograms summed over the ranks, exactly the boxes of the serial
/// bisection of all the points.
#[test]
fn the_distributed_bisection_gives_the_serial_cuts_to_the_bit() {
    use demeter::pipeline::ranks::Boxes;
    // a small linear congruential stream: the same points in every run
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pts: Vec<[f64; 3]> = Vec::new();
    for i in 0..100 {
        for j in 0..200 {
            pts.push([0.001 * i as f64, 0.0005 * j as f64, 0.02]);
        }
    }
    for _ in 0..20_000 {
        pts.push([0.1 * next(), 0.1 * next(), 0.04 * next()]);
    }
    // rank r of n holds the points of index ≡ r mod n, ranks above 0 leaving every
    // (r + 2)-th of those out: uneven shares
    let holds = |i: usize, r: usize, n: usize| i % n == r && (r == 0 || (i / n) % (r + 2) != 1);
    for ranks in [2usize, 3, 5] {
        let all = Arc::new(pts.clone());
        let got = on_ranks(ranks, move |comm| {
            let (r, n) = (comm.rank(), comm.size());
            let mine: Vec<[f64; 3]> = (0..all.len())
                .filter(|&i| holds(i, r, n))
                .map(|i| all[i])
                .collect();
            Boxes::bisect_over(&*comm, &mine, 3)
        });
        let held: Vec<[f64; 3]> = (0..pts.len())
            .filter(|&i| holds(i, i % ranks, ranks))
            .map(|i| pts[i])
            .collect();
        assert!(held.len() > 30_000, "most points held: {}", held.len());
        let serial = Boxes::bisect(&held, 3, ranks);
        for (r, b) in got.iter().enumerate() {
            assert_eq!(b, &serial, "{ranks} ranks, rank {r}: the serial boxes");
        }
    }
}

/// Rank 0's (contacts, kinetic energy [J]) per step, the final particles of all ranks, and
/// each rank's mesh index entries.
type TroughRun = (Vec<((u32, u32), f64)>, ParticleFrame, Vec<usize>);

/// Runs the mesh trough of `tests/scenes/digest/mesh_trough.toml` (300 grains poured into a
/// V-shaped mesh) on `ranks` ranks for `steps` steps; rank 0's samples of particle–wall contacts
/// and kinetic energy [J], the final particles, and each rank's mesh index entries.
fn trough_run(ranks: usize, steps: u64) -> TroughRun {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/digest/mesh_trough.toml");
    let mut out = on_ranks(ranks, move |comm| {
        let scene = demeter::scene::Scene::load(&path).expect("the trough scene loads");
        let mut sim = scene.build().expect("builds");
        sim.decompose(comm).expect("decomposes");
        let mut samples = Vec::new();
        for _ in 0..steps {
            sim.step().expect("stable");
            samples.push((sim.contact_count(), sim.kinetic_energy()));
        }
        let entries = sim.mesh_index_entries();
        assert_eq!(entries.len(), 1, "one mesh wall");
        (samples, sim.frame(), entries[0])
    });
    let samples = std::mem::take(&mut out[0].0);
    let entries = out.iter().map(|o| o.2).collect();
    (
        samples,
        merge(out.into_iter().map(|o| o.1).collect()),
        entries,
    )
}

#[test]
fn each_rank_indexes_only_the_mesh_triangles_about_its_box_and_the_run_is_unchanged() {
    let steps = 3000;
    let (one, f1, whole) = trough_run(1, steps);
    let (two, f2, parts) = trough_run(2, steps);
    // the trough runs along x, the cut too: each rank keeps the buckets of its half grown by
    // twice the ghost width
    for (rank, &n) in parts.iter().enumerate() {
        assert!(
            (n as f64) < 0.8 * whole[0] as f64,
            "rank {rank} indexes {n} of {} triangle entries",
            whole[0]
        );
    }
    // the grains touch the mesh, across the cut as everywhere
    let touching = one.last().map_or(0, |s| s.0.1);
    eprintln!("index entries: {whole:?} on one rank, {parts:?} on two; {touching} wall contacts");
    assert!(
        touching > 100,
        "{touching} particle–wall contacts at the end"
    );
    // the contacts are those of the one-rank run step by step; the energy and the positions to
    // round-off (the sums over the ranks add in another order: 1e-9 relative covers the
    // ~1e-13 per step this chaotic pour amplifies over 3000 steps, as for the other scenes here)
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        assert_eq!(a.0, b.0, "contacts at step {k}");
        assert!(
            (a.1 - b.1).abs() <= 1e-9 * a.1.abs().max(1e-12),
            "kinetic energy at step {k}: {} vs {}",
            a.1,
            b.1
        );
    }
    let gap = largest_position_gap(&f1, &f2);
    assert!(gap < 1e-9, "largest position gap {gap} m");
}

/// A fruit impact sample that does not decode on one rank (rank 1's samples cut in half on
/// their way to rank 0) does not leave the ranks with different bruise states: at that step's
/// end rank 0 trips naming the message, rank 1 trips pointing at rank 0, and both are back at
/// the same last good state.
#[test]
fn an_impact_sample_that_does_not_decode_stops_every_rank() {
    let text = fruit_crate();
    let out = on_ranks(2, move |comm| {
        // the all-to-alls of this run are the impact samples of every force evaluation (the
        // migrants and ghosts go to the neighbour only): the 300th is that of step ~300
        let comm: Arc<dyn Comm> = Arc::new(Truncating {
            inner: comm,
            calls: Default::default(),
            at: 299,
            neighbours_too: false,
        });
        let (mut sim, _) = build(&text, "fruit_crate");
        sim.decompose(comm).expect("decomposes");
        let mut err = None;
        for _ in 0..600 {
            if let Err(e) = sim.step() {
                err = Some(e.to_string());
                break;
            }
        }
        (err, sim.steps(), sim.fruit_count())
    });
    let err = |rank: usize| {
        out[rank]
            .0
            .clone()
            .unwrap_or_else(|| panic!("rank {rank} ran on"))
    };
    assert!(
        err(0).contains("did not decode (the fruit's impact samples)"),
        "rank 0: {}",
        err(0)
    );
    assert!(
        err(1).contains("rank 0 of the decomposed run"),
        "rank 1: {}",
        err(1)
    );
    assert_eq!(out[0].1, out[1].1, "both ranks are back at the same step");
    assert!(
        out[0].1 <= 300,
        "back at or before the bad step ({})",
        out[0].1
    );
    assert_eq!(out[0].2, 18, "every fruit is still there");
}

/// The rapier machine steps on every rank with the same window wrench, and after each window
/// every rank goes on with rank 0's dynamic bodies (their poses and twists are broadcast): a
/// rank whose head pulley was set spinning a little faster is back on rank 0's state, bit for
/// bit, after the next window.
#[test]
fn every_rank_goes_on_with_rank_0s_dynamic_bodies_after_a_window() {
    let out = on_ranks(2, |comm| {
        let rank = comm.rank();
        let (mut sim, _) = build(CONVEYOR, "conveyor_transfer.toml");
        sim.decompose(comm).expect("decomposes");
        sim.run_steps(50).expect("stable");
        let m = sim.machine_mut().expect("a machine");
        let mut s = m.dynamic_states();
        assert_eq!(s.len(), 13, "one dynamic body, the head pulley");
        // floats that are no state (not finite, a zero quaternion) are not taken
        m.set_dynamic_states(&[f64::NAN; 13]);
        m.set_dynamic_states(&[0.0; 13]);
        assert_eq!(m.dynamic_states(), s, "no state taken from invalid floats");
        if rank == 1 {
            // its angular velocity about y
            s[11] += 1e-3;
            m.set_dynamic_states(&s);
        }
        let perturbed = m.dynamic_states();
        sim.run_steps(100).expect("stable");
        let after = sim.machine().expect("a machine").dynamic_states();
        (perturbed, after)
    });
    assert_ne!(out[0].0, out[1].0, "rank 1 was perturbed");
    assert_eq!(out[0].1, out[1].1, "both ranks hold rank 0's bodies");
}

//! The conveyor transfer scene as shipped: material rides the feed belt at belt speed, and in
//! steady state the mass flow at the transfer equals the feed rate.

use demeter_tests::build;

const SCENE: &str = include_str!("../../scenes/conveyor_transfer.toml");

#[test]
fn conveyor_carries_material_at_belt_speed_and_passes_the_feed_rate_at_the_transfer() {
    let (mut sim, info) = build(SCENE, "conveyor_transfer.toml");
    let crossed = |sim: &demeter::pipeline::Simulation| {
        sim.plane_crossings()
            .iter()
            .find(|(n, _)| n == "transfer")
            .map(|(_, m)| *m)
            .expect("transfer plane")
    };
    let steps_to = |t: f64| (t / info.dt).round() as u64;
    // the flow is steady after ≈ 1.5 s (1.2 m of belt at 1 m/s plus the throw)
    sim.run_steps(steps_to(2.0))
        .unwrap_or_else(|e| panic!("{e}"));
    let (t0, m0) = (sim.time(), crossed(&sim));
    // speed of the material riding the middle of the feed belt, sampled over the last second
    let (mut vx_sum, mut n) = (0.0, 0usize);
    let end = steps_to(3.0);
    while sim.steps() < end {
        sim.run_steps(1000.min(end - sim.steps()))
            .unwrap_or_else(|e| panic!("{e}"));
        let f = sim.frame();
        for (x, v) in f.position.iter().zip(&f.velocity) {
            if x[0] > 0.5 && x[0] < 1.0 && x[2] > 0.0 && x[2] < 0.006 {
                vx_sum += v[0];
                n += 1;
            }
        }
    }
    let rate = (crossed(&sim) - m0) / (sim.time() - t0);
    let vx = vx_sum / n as f64;
    let drive: f64 = -sim
        .body_columns()
        .iter()
        .find(|(k, _)| k == "feed_belt_Fx_N")
        .map(|(_, v)| *v)
        .expect("belt force column");
    eprintln!(
        "transfer mass flow {rate:.4} kg/s (feed 1.0 kg/s, {:+.2} %); material on the belt moves \
         at {vx:.4} m/s (belt 1.0 m/s, {n} samples); belt drive force {drive:.3} N",
        100.0 * (rate - 1.0)
    );
    // limits of the issue: mass flow within 2 % of the feed rate; belt speed within 2 %
    assert!((rate - 1.0).abs() < 0.02, "mass flow {rate} kg/s");
    assert!(n > 1000, "too few particles on the belt: {n}");
    assert!((vx - 1.0).abs() < 0.02, "speed on the belt {vx} m/s");
    // the belt pulls the material along (net forward force on the material)
    assert!(drive > 0.0, "drive force {drive} N");
}

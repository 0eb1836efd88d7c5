//! Criterion benchmark of one DEM step on a compressed lattice bed (Hertz–Mindlin with history,
//! periodic in x and y, on a floor). For the reference figures use `demeter bench`, which runs the
//! poured-and-settled bed the peers were measured on.
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use demeter::scene::Scene;

const BED: &str = r#"
[simulation]
duration = 1.0
dt = 1.7308e-5
gravity = [0.0, 0.0, -9.81]
skin = 0.0004
[domain]
min = [0.0, 0.0, -0.01]
max = [0.04, 0.04, 0.1]
periodic = ["x", "y"]
[contact]
normal = "hertz"
[[materials]]
name = "bead"
youngs_modulus = 1.0e7
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "lattice"
material = "bead"
radius = 0.001
origin = [0.001, 0.001, 0.00099]
spacing = 0.002
count = [20, 20, 20]
jitter = 0.00001
[[walls]]
kind = "plane"
material = "bead"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;

fn step(c: &mut Criterion) {
    let scene = Scene::from_str(BED, "bench-lattice.toml").expect("bench scene parses");
    let mut sim = scene.build().expect("bench scene builds");
    sim.run_steps(100).expect("bed is stable");
    let mut g = c.benchmark_group("lattice_bed_8000");
    g.throughput(Throughput::Elements(sim.particle_count() as u64));
    g.bench_function("step", |b| b.iter(|| sim.step().expect("bed is stable")));
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);

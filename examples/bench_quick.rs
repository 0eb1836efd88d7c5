//! Runs the reference bed benchmark (same as `demeter bench`): `cargo run --release --example bench_quick -- N STEPS`.
fn main() {
    let mut a = std::env::args().skip(1);
    let n = a.next().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let steps = a.next().and_then(|s| s.parse().ok()).unwrap_or(2000);
    let opts = demeter::bench::BenchOptions {
        n,
        steps,
        cache: Some("target/demeter-bench-bed.ckpt".into()),
    };
    match demeter::bench::run(&opts) {
        Ok(r) => println!("{r}\nsettle {:.1} s", r.settle_seconds),
        Err(e) => eprintln!("{e}"),
    }
}

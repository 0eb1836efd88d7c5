fn main() {
    let path = std::env::args().nth(1).unwrap();
    let scene = demeter::scene::Scene::load(std::path::Path::new(&path)).unwrap_or_else(|e| { eprintln!("{e}"); std::process::exit(2) });
    let (mut sim, info) = scene.build_with_info().unwrap_or_else(|e| { eprintln!("{e}"); std::process::exit(2) });
    println!("{} dt {}", info.critical, info.dt);
    for _ in 0..10 { sim.step().unwrap(); let f = sim.frame(); println!("t {:.4} x {:?} v {:?} f {:?}", sim.time(), f.position, f.velocity, f.force); }
}

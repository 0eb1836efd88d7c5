use demeter_tests::*;
#[test]
fn probe() {
    let (rho, r, v) = (4000.0f64, 2.5e-3f64, 3.9f64);
    let m = sphere_mass(r, rho);
    let k = 1e7;
    let tc = std::f64::consts::PI * (m / k).sqrt();
    for integ in ["velocity_verlet"] {
    for n in [8.0, 20.0, 50.0, 100.0] {
        for (law, e_in) in [("linear", 0.1), ("hertz", 0.1), ("linear", 0.5), ("hertz", 0.5), ("linear", 0.9), ("hertz", 0.9)] {
        let dt = if law == "linear" { tc / n } else { 6.1e-6 / n };
        let lawline = if law == "linear" { format!("normal = \"linear\"\nkn = {k:e}") } else { "normal = \"hertz\"".into() };
        let text = format!(r#"
[simulation]
duration = 1.0
dt = {dt:e}
integrator = "{integ}"
gravity = [0.0, 0.0, 0.0]
[contact]
{lawline}
tangential = "none"
damping = "restitution"
[[materials]]
name = "sphere"
youngs_modulus = 380e9
poisson_ratio = 0.23
density = 4000.0
restitution = {e_in:?}
[[particles]]
kind = "list"
material = "sphere"
entries = [ {{ position = [0.0, 0.0, 0.0025025], radius = 2.5e-3, velocity = [0.0, 0.0, -{v:?}] }} ]
[[walls]]
kind = "plane"
name = "plate"
material = "sphere"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#);
        let (mut sim, _) = build(&text, "p.toml");
        let mut touched = false;
        for _ in 0..10_000_000u64 {
            sim.step().unwrap();
            if sim.contact_count().1 > 0 { touched = true; } else if touched { break; }
        }
        sim.run_steps(5).unwrap();
        let vz = sim.frame().velocity[0][2];
        eprintln!("{integ} {law} n {n} e {e_in} -> {:.6} rel {:+.3e}", vz / v, vz / v / e_in - 1.0);
        }
    }
    }
}

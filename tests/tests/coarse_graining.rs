//! `[coarse_graining]` (issue 20): the scaling rules applied to a scene and the errors of bad
//! values. The invariance of the results is tested in `soil.rs` (repose and blade draft).

use demeter_tests::{parse, replace_once, try_build};
use std::path::Path;

fn blade() -> (String, String) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/blade_cutting.toml");
    (
        std::fs::read_to_string(&p).expect("scene"),
        p.display().to_string(),
    )
}

#[test]
fn coarse_graining_scales_radii_counts_and_the_time_step_as_documented() {
    let (text, name) = blade();
    let (fine, _) = parse(&text, &name).build_with_info().expect("K = 1");
    // K = 3 needs a wider slab than the shipped 40 mm (23 mm grains do not pack in it)
    {
        let k = 2.0f64;
        let t = replace_once(
            &text,
            "# [coarse_graining]\n# factor = 2.0",
            &format!("[coarse_graining]\nfactor = {k}"),
        );
        let scene = parse(&t, &name);
        let report = scene.coarse.clone().expect("a coarse-graining report");
        let (sim, _) = scene.build_with_info().expect("coarse scene builds");
        let f = sim.frame();
        let (lo, hi) = f
            .radius
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), r| (a.min(*r), b.max(*r)));
        eprintln!(
            "K = {k}: {} particles (fine {}), radii {lo:.5}–{hi:.5} m, dt {:.4e} s (fine {:.4e} s, ratio {:.4}); {}",
            sim.particle_count(),
            fine.particle_count(),
            sim.dt(),
            fine.dt(),
            sim.dt() / fine.dt(),
            report.line(sim.particle_count(), sim.particle_count())
        );
        assert_eq!(
            sim.particle_count() as f64,
            (4630.0 / k.powi(3)).round(),
            "count ÷ K³"
        );
        assert!(lo >= 0.00315 * k * (1.0 - 1e-12) && hi <= 0.00385 * k * (1.0 + 1e-12));
        // the automatic step follows the critical step, which grows as the radius (the
        // smallest radius drawn and the highest grain of the pour move it by a few tenths of
        // a per cent: 579 draws against 4630)
        let ratio = sim.dt() / fine.dt();
        assert!((ratio - k).abs() < 0.02 * k, "dt ratio {ratio}");
        assert_eq!(report.grains_per_particle, k.powi(3));
        assert_eq!(report.saving, k.powi(4));
        // the real grains the model stands for: the same mass
        let mass: f64 = f.mass.iter().sum();
        let fine_mass: f64 = fine.frame().mass.iter().sum();
        assert!(
            (mass / fine_mass - 1.0).abs() < 0.02,
            "mass {mass} vs {fine_mass}"
        );
    }
}

#[test]
fn coarse_graining_scales_cohesion_stiffness_rates_and_fixed_steps() {
    let text = r#"
[simulation]
duration = 0.01
dt = 1e-5
skin = 1e-4
[contact]
normal = "linear"
kn = 1000.0
ks = 500.0
damping = "stiffness"
beta = 1e-4
[[materials]]
name = "m"
density = 2500.0
friction = 0.5
cohesion = 0.01
[[materials]]
name = "wall"
density = 2500.0
[[pairs]]
materials = ["m", "wall"]
cohesion = 0.02
[[inserts]]
material = "m"
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
radius = 0.002
rate = 8000.0
count = 800
[[particles]]
kind = "lattice"
material = "m"
radius = 0.001
origin = [0.001, 0.001, 0.001]
count = [6, 6, 3]
[coarse_graining]
factor = 3.0
materials = ["m"]
"#;
    let s = parse(text, "cg.toml");
    let f = &s.file;
    assert_eq!(f.contact.kn, Some(3000.0));
    assert_eq!(f.contact.ks, Some(1500.0));
    assert!((f.contact.beta.unwrap() - 3e-4).abs() < 1e-18);
    assert!(
        matches!(f.simulation.dt, demeter::scene::DtSpec::Fixed(x) if (x - 3e-5).abs() < 1e-18)
    );
    assert!((f.simulation.skin.unwrap() - 3e-4).abs() < 1e-18);
    assert!((f.materials[0].cohesion - 0.09).abs() < 1e-15, "× K²");
    assert_eq!(f.materials[1].cohesion, 0.0);
    assert!((f.pairs[0].cohesion.unwrap() - 0.18).abs() < 1e-15);
    let ins = &f.inserts[0];
    assert!((ins.radius.unwrap() - 0.006).abs() < 1e-15);
    assert!((ins.rate.unwrap() - 8000.0 / 27.0).abs() < 1e-9);
    assert_eq!(ins.count, Some(30));
    match &f.particles[0] {
        demeter::scene::ParticleSection::Lattice(l) => {
            assert_eq!(l.count, vec![2, 2, 1]);
            assert!((l.radius - 0.003).abs() < 1e-15);
            assert!((l.spacing.unwrap() - 0.006).abs() < 1e-15);
            // the block keeps its lower face: first centre one model radius inside it
            assert!((l.origin[0] - 0.003).abs() < 1e-15);
        }
        _ => panic!("lattice expected"),
    }
}

#[test]
fn bad_coarse_graining_is_refused_naming_the_key_and_the_reason() {
    let (text, name) = blade();
    let with = |s: &str| replace_once(&text, "# [coarse_graining]\n# factor = 2.0", s);
    let cases = [
        (
            "[coarse_graining]\nfactor = 0.5",
            "coarse_graining.factor",
            "must be in [1, 100]",
        ),
        (
            "[coarse_graining]\nfactor = nan",
            "coarse_graining.factor",
            "must be in",
        ),
        (
            "[coarse_graining]\nfactor = 1e9",
            "coarse_graining.factor",
            "must be in",
        ),
        (
            "[coarse_graining]\nfactor = 2.0\nmaterials = [\"clay\"]",
            "coarse_graining.materials[0]",
            "\"clay\" is not defined",
        ),
        (
            "[coarse_graining]\nfactor = 2.0\nmaterials = []",
            "coarse_graining.materials",
            "at least one",
        ),
    ];
    for (section, key, why) in cases {
        let e = try_build(&with(section), &name)
            .err()
            .unwrap_or_else(|| panic!("{section:?} was accepted"))
            .to_string();
        eprintln!("{e}");
        assert!(
            e.contains(&name) && e.contains(key) && e.contains(why),
            "{e}"
        );
    }
    // particles given one by one cannot be coarse-grained
    let list = r#"
[simulation]
duration = 0.01
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e7
density = 2500.0
[[particles]]
kind = "list"
material = "m"
entries = [ { position = [0.0, 0.0, 0.0], radius = 0.001 } ]
[coarse_graining]
factor = 2.0
"#;
    let e = try_build(list, "list.toml")
        .map(|_| ())
        .expect_err("refused")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("particles[0].kind") && e.contains("cannot be coarse-grained"),
        "{e}"
    );
}

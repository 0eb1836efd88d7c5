//! Regions of random packings, pouring sources and deletion (issue 19, item 2): every sphere
//! a region places lies wholly inside it (checked against each shape's own inequality, written
//! out here independently of the engine's depth functions), the packing fraction measured by
//! centres in a region matches a lattice's analytic value, a pour through a disc region lands
//! within the disc, and a deletion region takes a particle out at the step its centre enters.

use demeter::features::Region;
use demeter::scene::Scene;
use nalgebra::Vector3;
use std::f64::consts::PI;

type V3 = Vector3<f64>;

fn scene(extra: &str, gravity: f64) -> String {
    format!(
        r#"
[simulation]
duration = 0.3
dt = 5.0e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, {g}]
seed = 3

[contact]
normal = "hertz"

[[materials]]
name = "glass"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.2
friction = 0.5
{extra}
"#,
        g = -gravity
    )
}

/// Positions [m] and radii [m] of a `kind = "random"` group of 300 spheres of radius 2 mm in
/// `region`.
fn pack(region: &str, dir: &std::path::Path) -> Vec<(V3, f64)> {
    let text = scene(
        &format!(
            "[[particles]]\nkind = \"random\"\nmaterial = \"glass\"\ncount = 300\nradius = 0.002\nregion = {region}\n"
        ),
        0.0,
    );
    let s = Scene::from_str(&text, &dir.join("r.toml").display().to_string()).expect("parses");
    let sim = s.build().expect("builds");
    let f = sim.frame();
    assert_eq!(f.id.len(), 300, "all placed");
    f.position
        .iter()
        .zip(&f.radius)
        .map(|(p, &r)| (V3::new(p[0], p[1], p[2]), r))
        .collect()
}

/// A regular octahedron |x| + |y| + |z| ≤ a about `c`, as an OBJ file.
fn octahedron_obj(a: f64, c: V3) -> String {
    let v = [
        [a, 0., 0.],
        [-a, 0., 0.],
        [0., a, 0.],
        [0., -a, 0.],
        [0., 0., a],
        [0., 0., -a],
    ];
    let mut s = String::new();
    for p in v {
        s.push_str(&format!("v {} {} {}\n", p[0] + c.x, p[1] + c.y, p[2] + c.z));
    }
    // outward counter-clockwise faces (1-based)
    for f in [
        [1, 3, 5],
        [3, 2, 5],
        [2, 4, 5],
        [4, 1, 5],
        [3, 1, 6],
        [2, 3, 6],
        [4, 2, 6],
        [1, 4, 6],
    ] {
        s.push_str(&format!("f {} {} {}\n", f[0], f[1], f[2]));
    }
    s
}

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("demeter-region-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn random_packings_place_every_sphere_wholly_inside_each_region_kind() {
    let dir = temp("pack");
    let eps = 1e-12;
    // oblique cylinder: base (0.01, 0.02, 0), axis (0.06, 0.06, 0.03), radius 0.02
    let (b, ax) = (V3::new(0.01, 0.02, 0.0), V3::new(0.06, 0.06, 0.03));
    let (l, u) = (ax.norm(), ax.normalize());
    for (x, r) in pack(
        "{ kind = \"cylinder\", base = [0.01, 0.02, 0.0], axis = [0.06, 0.06, 0.03], radius = 0.02 }",
        &dir,
    ) {
        let s = (x - b).dot(&u);
        let rho = ((x - b) - u * s).norm();
        assert!(s >= r - eps && s <= l - r + eps && rho <= 0.02 - r + eps);
    }
    // cone frustum on z: radius 0.04 at z = 0 to 0.01 at z = 0.05
    let cos = 0.05 / (0.05f64.powi(2) + 0.03f64.powi(2)).sqrt();
    for (x, r) in pack(
        "{ kind = \"cone\", base = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 0.05], radius_base = 0.04, radius_top = 0.01 }",
        &dir,
    ) {
        let rho = (x.x * x.x + x.y * x.y).sqrt();
        let side = (0.04 - 0.6 * x.z - rho) * cos;
        assert!(x.z >= r - eps && x.z <= 0.05 - r + eps && side >= r - eps);
    }
    for (x, r) in pack(
        "{ kind = \"sphere\", center = [0.1, 0.0, 0.0], radius = 0.03 }",
        &dir,
    ) {
        assert!((x - V3::new(0.1, 0.0, 0.0)).norm() <= 0.03 - r + eps);
    }
    for (x, r) in pack(
        "{ kind = \"box\", min = [0.0, 0.0, 0.0], max = [0.04, 0.05, 0.03] }",
        &dir,
    ) {
        let hi = V3::new(0.04, 0.05, 0.03);
        assert!((0..3).all(|k| x[k] >= r - eps && x[k] <= hi[k] - r + eps));
    }
    let c = V3::new(0.0, 0.0, 0.1);
    std::fs::write(dir.join("octa.obj"), octahedron_obj(0.05, c)).expect("write mesh");
    for (x, r) in pack("{ kind = \"mesh\", file = \"octa.obj\" }", &dir) {
        let d = x - c;
        // distance to the nearest face plane of |x| + |y| + |z| = a is (a − Σ|x_k|)/√3
        let depth = (0.05 - d.x.abs() - d.y.abs() - d.z.abs()) / 3f64.sqrt();
        assert!(depth >= r - 1e-9, "depth {depth} < r {r}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn packing_fraction_measured_in_each_region_kind_matches_a_simple_cubic_lattice() {
    // centres on a cubic lattice of spacing a = 2r: φ = (4/3 π r³)/a³ = π/6
    let (r, a) = (0.001, 0.002);
    let n = 60;
    let mut pts = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = V3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * a;
                pts.push((x, 1.0, 4.0 / 3.0 * PI * r * r * r));
            }
        }
    }
    let tri = |a: V3, b: V3, c: V3| [a, b, c];
    let (o, h) = (V3::repeat(0.06), 0.04);
    let octa: Vec<[V3; 3]> = {
        let v = [
            o + V3::x() * h,
            o - V3::x() * h,
            o + V3::y() * h,
            o - V3::y() * h,
            o + V3::z() * h,
            o - V3::z() * h,
        ];
        [
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ]
        .iter()
        .map(|f| tri(v[f[0]], v[f[1]], v[f[2]]))
        .collect()
    };
    let axis = V3::new(1.0, 2.0, 2.0) / 3.0;
    let regions = [
        (
            "box",
            Region::Box {
                min: V3::repeat(0.02),
                max: V3::repeat(0.1),
            },
            0.08f64.powi(3),
        ),
        (
            "cylinder",
            Region::Frustum {
                base: V3::new(0.04, 0.02, 0.02),
                axis,
                length: 0.06,
                radius_base: 0.02,
                radius_top: 0.02,
            },
            PI * 0.02 * 0.02 * 0.06,
        ),
        (
            "cone",
            Region::Frustum {
                base: V3::new(0.06, 0.06, 0.02),
                axis: V3::z(),
                length: 0.08,
                radius_base: 0.035,
                radius_top: 0.015,
            },
            PI * 0.08 / 3.0 * (0.035f64.powi(2) + 0.035 * 0.015 + 0.015f64.powi(2)),
        ),
        (
            "sphere",
            Region::Sphere {
                center: V3::repeat(0.06),
                radius: 0.04,
            },
            4.0 / 3.0 * PI * 0.04f64.powi(3),
        ),
        (
            "mesh",
            Region::mesh(octa).expect("closed"),
            4.0 / 3.0 * h.powi(3),
        ),
    ];
    for (name, region, volume) in regions {
        assert!(
            (region.measure(3) / volume - 1.0).abs() < 1e-12,
            "{name}: volume {} vs {volume}",
            region.measure(3)
        );
        let c = region.contents(3, pts.iter().copied());
        // boundary error of counting by centres ~ (surface/volume) × spacing, here < 2 %
        let err = c.packing_fraction / (PI / 6.0) - 1.0;
        assert!(
            err.abs() < 0.02,
            "{name}: φ = {} ({err:+.4})",
            c.packing_fraction
        );
        assert_eq!(c.mass, c.count as f64);
    }
}

#[test]
fn a_pour_through_a_disc_region_lands_within_the_disc() {
    // a disc region 30 mm across, 4.4 mm thick, 0.1 m above a floor, pouring 2 mm beads at
    // rest: they fall straight down onto the floor within the disc's footprint
    let (radius, rp) = (0.015, 0.001);
    let text = scene(
        &format!(
            r#"
[[inserts]]
name = "spout"
material = "glass"
region = {{ kind = "cylinder", base = [0.0, 0.0, 0.1], axis = [0.0, 0.0, 0.0044], radius = {radius} }}
radius = {rp}
rate = 400.0
interval = 0.01
stop = 0.1

[[walls]]
kind = "plane"
name = "floor"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#
        ),
        9.81,
    );
    let s = Scene::from_str(&text, "pour.toml").expect("parses");
    let mut sim = s.build().expect("builds");
    let steps = (0.3 / sim.dt()).round() as u64;
    // where each bead comes down to 10 radii above the floor: it fell straight from its
    // place in the disc region (no bead or wall is above that height), so its (x, y) is the
    // one the pour gave it and its landing point on the floor
    let mut landed = std::collections::BTreeMap::new();
    for _ in 0..steps {
        sim.step().expect("runs");
        let f = sim.frame();
        for (k, p) in f.position.iter().enumerate() {
            if p[2] <= 10.0 * rp {
                landed
                    .entry(f.id[k])
                    .or_insert((p[0] * p[0] + p[1] * p[1]).sqrt());
            }
        }
    }
    let poured = sim.particle_count();
    assert!(poured >= 35, "{poured} poured");
    assert_eq!(landed.len(), poured, "every bead came down");
    let mut rho_max: f64 = 0.0;
    for (&id, &rho) in &landed {
        rho_max = rho_max.max(rho);
        // wholly inside the disc: the centre within R − r of the axis
        assert!(
            rho <= radius - rp + 1e-12,
            "bead {id} at ρ = {rho}, beyond the disc"
        );
    }
    // the pour used the disc, not only its centre
    assert!(rho_max > 0.7 * radius, "ρ_max = {rho_max}");
}

#[test]
fn a_sphere_deletion_region_takes_a_particle_out_when_its_centre_enters() {
    // a particle dropped from rest at z = 0.05 m reaches the sphere of radius 0.01 m about
    // z = 0 when its centre passes z = 0.01: first step n with ½ g (nΔt)² > 0.04
    let text = scene(
        r#"
[[particles]]
kind = "list"
material = "glass"
entries = [{ position = [0.0, 0.0, 0.05], radius = 0.001 }]

[[deletes]]
name = "sink"
region = { kind = "sphere", center = [0.0, 0.0, 0.0], radius = 0.01 }
"#,
        9.81,
    );
    let s = Scene::from_str(&text, "delete.toml").expect("parses");
    let mut sim = s.build().expect("builds");
    let dt = sim.dt();
    let t = (2.0 * 0.04 / 9.81f64).sqrt() / dt;
    let n = t.ceil() as u64;
    assert!(
        t.fract() > 1e-3 && t.fract() < 1.0 - 1e-3,
        "not at a step boundary"
    );
    sim.run_steps(n - 1).expect("runs");
    assert_eq!(sim.particle_count(), 1, "still there at step {}", n - 1);
    sim.step().expect("step");
    assert_eq!(sim.particle_count(), 0, "deleted at step {n}");
    let deleted = sim.flow_state().deleted[0];
    assert_eq!(deleted.count, 1);
}

#[test]
fn a_region_with_min_and_max_besides_is_an_error_naming_the_key() {
    let text = scene(
        r#"
[[particles]]
kind = "random"
material = "glass"
count = 10
radius = 0.002
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.1]
region = { kind = "sphere", center = [0.0, 0.0, 0.0], radius = 0.05 }
"#,
        0.0,
    );
    let e = Scene::from_str(&text, "both.toml")
        .expect("parses")
        .build()
        .expect_err("both given")
        .to_string();
    assert!(
        e.contains("both.toml") && e.contains("particles[0].region"),
        "{e}"
    );
}

#[test]
fn a_measurement_region_reports_the_packing_fraction_of_a_lattice_in_energy_columns() {
    // simple cubic lattice of 1 mm beads (spacing 2 mm): φ = π/6 in any region well inside
    let text = scene(
        r#"
[[particles]]
kind = "lattice"
material = "glass"
radius = 0.001
origin = [0.001, 0.001, 0.001]
count = [30, 30, 30]

[[measure]]
name = "core"
region = { kind = "cylinder", base = [0.03, 0.03, 0.01], axis = [0.0, 0.0, 0.04], radius = 0.02 }
"#,
        0.0,
    );
    let sim = Scene::from_str(&text, "measure.toml")
        .expect("parses")
        .build()
        .expect("builds");
    let cols = sim.flow_columns();
    let get = |n: &str| {
        cols.iter()
            .find(|(k, _)| k == n)
            .map(|(_, v)| *v)
            .unwrap_or_else(|| panic!("no column {n}: {cols:?}"))
    };
    let phi = get("core_packing_fraction");
    assert!((phi / (PI / 6.0) - 1.0).abs() < 0.02, "φ = {phi}");
    let count = get("core_count");
    let m = 2500.0 * 4.0 / 3.0 * PI * 1e-9;
    assert!((get("core_mass_kg") / (count * m) - 1.0).abs() < 1e-12);
    // about π R² L / a³ centres
    let expect = PI * 0.02 * 0.02 * 0.04 / 0.002f64.powi(3);
    assert!((count / expect - 1.0).abs() < 0.02, "{count} vs {expect}");
}

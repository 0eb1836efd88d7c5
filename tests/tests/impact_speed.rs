//! The automatic time step of flows (issue 19, item 5): the Hertz estimate's impact speed is
//! the largest the scene can produce, `√(v₀² + 2|g|H) + v_wall`, for a pour falling from the
//! top of its region with initial speed v₀ through the drop H to the lowest point of the walls,
//! whatever their kind.

use demeter::scene::Scene;

const TOP: f64 = 0.12;
const V0: f64 = 0.5;

/// A pour of 2 mm beads from the box z ∈ [0.1, 0.12] m at 0.5 m/s downwards onto `wall`
/// (its lowest point at z = 0), `sim_extra` added to `[simulation]`.
fn pour_onto(wall: &str, sim_extra: &str) -> String {
    format!(
        r#"
[simulation]
duration = 0.5
gravity = [0.0, 0.0, -9.81]
{sim_extra}

[contact]
normal = "hertz"

[[materials]]
name = "glass"
youngs_modulus = 5.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.1
friction = 0.5

[[inserts]]
name = "spout"
material = "glass"
min = [-0.01, -0.01, 0.1]
max = [0.01, 0.01, {TOP}]
radius = 0.002
rate = 500.0
velocity = [0.0, 0.0, -{V0}]

[[walls]]
name = "target"
material = "glass"
{wall}
"#
    )
}

fn impact(text: &str) -> (f64, f64) {
    let dir = std::env::temp_dir().join(format!("demeter-impact-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    // a floor of two triangles at z = 0 for the mesh wall
    std::fs::write(
        dir.join("floor.obj"),
        "v -0.1 -0.1 0\nv 0.1 -0.1 0\nv 0.1 0.1 0\nv -0.1 0.1 0\nf 1 2 3\nf 1 3 4\n",
    )
    .expect("mesh");
    let s = Scene::from_str(text, &dir.join("pour.toml").display().to_string()).expect("parses");
    let (_, info) = s.build_with_info().expect("builds");
    (
        info.critical.impact_speed.expect("a Hertz estimate"),
        info.critical.dt,
    )
}

const WALLS: [(&str, &str); 8] = [
    (
        "plane",
        "kind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]",
    ),
    (
        "box",
        "kind = \"box\"\nmin = [-0.05, -0.05, 0.0]\nmax = [0.05, 0.05, 0.3]",
    ),
    (
        "disc",
        "kind = \"disc\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nradius = 0.05",
    ),
    (
        "rect",
        "kind = \"rect\"\ncorner = [-0.05, -0.05, 0.0]\nedge_u = [0.1, 0.0, 0.0]\nedge_v = [0.0, 0.1, 0.0]",
    ),
    (
        "cylinder",
        "kind = \"cylinder\"\nbase = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 0.3]\nradius = 0.05\nside = \"inside\"",
    ),
    (
        "cone",
        "kind = \"cone\"\nbase = [0.0, 0.0, 0.0]\naxis = [0.0, 0.0, 0.1]\nradius_base = 0.01\nradius_top = 0.05\nside = \"inside\"",
    ),
    (
        "cone, axis down",
        "kind = \"cone\"\nbase = [0.0, 0.0, 0.1]\naxis = [0.0, 0.0, -0.1]\nradius_base = 0.05\nradius_top = 0.01\nside = \"inside\"",
    ),
    ("mesh", "kind = \"mesh\"\nfile = \"floor.obj\""),
];

#[test]
fn a_pour_meets_every_wall_kind_at_the_free_fall_speed_from_its_region() {
    let want = (V0 * V0 + 2.0 * 9.81 * TOP).sqrt();
    for (kind, wall) in WALLS {
        let (v, _) = impact(&pour_onto(wall, ""));
        assert!(
            (v / want - 1.0).abs() < 1e-12,
            "{kind}: impact speed {v} m/s, √(v₀² + 2gH) = {want} m/s"
        );
    }
}

#[test]
fn a_moving_wall_adds_its_speed() {
    let want = (V0 * V0 + 2.0 * 9.81 * TOP).sqrt() + 0.3;
    let wall = "kind = \"disc\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]\nradius = 0.05\nvelocity = [0.3, 0.0, 0.0]";
    let (v, _) = impact(&pour_onto(wall, ""));
    assert!((v / want - 1.0).abs() < 1e-12, "{v} vs {want}");
}

#[test]
fn the_plane_only_estimate_misses_a_disc_and_gives_a_longer_step() {
    // today's estimate sees only plane walls: above a disc it takes the pour's own speed
    let disc = WALLS[2].1;
    let (v_planes, dt_planes) = impact(&pour_onto(disc, "impact_speed = \"planes\""));
    assert!((v_planes - V0).abs() < 1e-12, "{v_planes}");
    let (v_all, dt_all) = impact(&pour_onto(disc, ""));
    assert!(v_all > 3.0 * v_planes);
    // the faster impact presses deeper and stiffer: the Hertz bound shortens the step
    assert!(dt_all < dt_planes, "{dt_all} vs {dt_planes}");
    // a given speed is taken as it is
    let (v_given, _) = impact(&pour_onto(disc, "impact_speed = 2.5"));
    assert_eq!(v_given, 2.5);
}

#[test]
fn a_pour_from_a_cylinder_region_in_a_silo_is_probed_at_the_top_of_the_region() {
    // the spout region (radius 30 mm, z 0.10–0.12 m) sits in a silo of radius 40 mm: its
    // bounding box's corner (ρ = 42 mm) lies inside the silo wall, so the probe of the pour
    // goes to the highest place inside the region instead, z = 0.12 − r
    let text = pour_onto(WALLS[4].1, "")
        .replace(
            "min = [-0.01, -0.01, 0.1]\nmax = [0.01, 0.01, 0.12]",
            "region = { kind = \"cylinder\", base = [0.0, 0.0, 0.1], axis = [0.0, 0.0, 0.02], radius = 0.03 }",
        );
    assert!(text.contains("kind = \"cylinder\", base = [0.0, 0.0, 0.1]"));
    let s = Scene::from_str(&text, "silo.toml").expect("parses");
    let (_, info) = s.build_with_info().expect("builds");
    let want = (V0 * V0 + 2.0 * 9.81 * (TOP - 0.002)).sqrt();
    let v = info.critical.impact_speed.expect("Hertz");
    assert!((v / want - 1.0).abs() < 1e-9, "{v} vs {want}");
    // no phantom contact of the probe with the silo wall in the estimate
    assert_eq!(info.critical.contacts, 0, "{}", info.critical);
}

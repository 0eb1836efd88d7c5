//! Mesh walls against analytic walls: the same impact and the same roll must give the same
//! forces, however the flat surface is triangulated, and bad mesh files give errors that name
//! the file and the key.

use demeter_tests::{build, try_build};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// A folder of its own under the target directory for this test's files.
fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("mesh_walls_{name}"));
    std::fs::create_dir_all(&d).expect("scratch folder");
    d
}

/// An ASCII STL of the floor z = 0 over [x0, x1] × [y0, y1] in squares of side `h`, each split
/// along alternating diagonals (so vertices have 4 or 8 triangles and edges run in three
/// directions), normals +z.
fn floor_stl(path: &Path, x0: f64, x1: f64, y0: f64, y1: f64, h: f64) -> usize {
    let nx = ((x1 - x0) / h).round() as usize;
    let ny = ((y1 - y0) / h).round() as usize;
    let mut s = String::from("solid floor\n");
    let mut n = 0;
    let p = |i: usize, j: usize| [x0 + i as f64 * h, y0 + j as f64 * h, 0.0];
    for i in 0..nx {
        for j in 0..ny {
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            let tris = if (i + j) % 2 == 0 {
                [[a, b, c], [a, c, d]]
            } else {
                [[a, b, d], [b, c, d]]
            };
            for t in tris {
                s.push_str("facet normal 0 0 1\nouter loop\n");
                for v in t {
                    writeln!(s, "vertex {:e} {:e} {:e}", v[0], v[1], v[2]).unwrap();
                }
                s.push_str("endloop\nendfacet\n");
                n += 1;
            }
        }
    }
    s.push_str("endsolid floor\n");
    std::fs::write(path, s).expect("write stl");
    n
}

/// One Hertz sphere (R = 5 mm) with friction on a floor, gravity tilted by 20° about y so it
/// rolls along +x; launched at `y0` with speed `v0`, sideways speed 0.05 m/s and a spin with
/// components about all three axes; the floor is `floor`.
fn rolling_scene(floor: &str, y0: f64, v0: f64) -> String {
    launched(floor, y0, [v0, 0.05, -0.3], [3.0, -20.0, 1.0])
}

/// [`rolling_scene`] with the launch velocity `v` [m/s] and spin `w` [rad/s] given.
fn launched(floor: &str, y0: f64, v: [f64; 3], w: [f64; 3]) -> String {
    let t = 20f64.to_radians();
    let (gx, gz) = (9.81 * t.sin(), -9.81 * t.cos());
    format!(
        r#"
[simulation]
duration = 0.3
dt = 2e-6
gravity = [{gx:e}, 0.0, {gz:e}]
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e8
density = 2500.0
restitution = 0.5
friction = 0.4
[[particles]]
kind = "list"
material = "m"
entries = [ {{ position = [0.0, {y0:e}, 0.0052], radius = 0.005, velocity = [{:e}, {:e}, {:e}], angular_velocity = [{:e}, {:e}, {:e}] }} ]
{floor}
"#,
        v[0], v[1], v[2], w[0], w[1], w[2]
    )
}

const PLANE: &str = r#"
[[walls]]
kind = "plane"
name = "floor"
material = "m"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;

fn mesh_floor(path: &Path) -> String {
    format!(
        r#"
[[walls]]
kind = "mesh"
name = "floor"
material = "m"
file = "{}"
"#,
        path.display()
    )
}

/// Per step: position, velocity, spin of the sphere and force on the floor.
fn history(text: &str, steps: u64) -> Vec<[f64; 12]> {
    let (mut sim, _) = build(text, "roll.toml");
    let mut out = Vec::new();
    for _ in 0..steps {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let f = sim.frame();
        let w = sim.wall_forces()[0].1;
        let (x, v, o) = (f.position[0], f.velocity[0], f.angular_velocity[0]);
        out.push([
            x[0], x[1], x[2], v[0], v[1], v[2], o[0], o[1], o[2], w[0], w[1], w[2],
        ]);
    }
    out
}

/// Largest difference of the two histories, per quantity group, relative to the group's scale
/// (position: the radius; velocity, spin, force: their largest magnitude in the plane run).
fn max_rel_diff(a: &[[f64; 12]], b: &[[f64; 12]]) -> [f64; 4] {
    let mut scale = [0.005, 0.0f64, 0.0, 0.0];
    for r in a {
        for g in 1..4 {
            let m = (r[3 * g].powi(2) + r[3 * g + 1].powi(2) + r[3 * g + 2].powi(2)).sqrt();
            scale[g] = scale[g].max(m);
        }
    }
    let mut d = [0.0f64; 4];
    for (ra, rb) in a.iter().zip(b) {
        for g in 0..4 {
            let e = ((ra[3 * g] - rb[3 * g]).powi(2)
                + (ra[3 * g + 1] - rb[3 * g + 1]).powi(2)
                + (ra[3 * g + 2] - rb[3 * g + 2]).powi(2))
            .sqrt();
            d[g] = d[g].max(e / scale[g]);
        }
    }
    d
}

#[test]
fn mesh_floor_gives_the_analytic_plane_force_history_for_an_oblique_impact_and_roll() {
    let dir = scratch("impact");
    let stl = dir.join("floor.stl");
    let tris = floor_stl(&stl, -0.02, 0.14, -0.03, 0.03, 0.004);
    // the sphere lands inside a triangle, bounces, slides, rolls across many edges and vertices
    let steps = 40_000; // 0.08 s: several bounces, then rolling over ~9 squares
    let plane = history(&rolling_scene(PLANE, 0.0013, 0.5), steps);
    let mesh = history(&rolling_scene(&mesh_floor(&stl), 0.0013, 0.5), steps);
    let travelled = plane.last().unwrap()[0] - plane[0][0];
    let d = max_rel_diff(&plane, &mesh);
    eprintln!(
        "{tris} triangles, travelled {travelled:.4} m: max relative difference position {:.2e}, velocity {:.2e}, spin {:.2e}, wall force {:.2e}",
        d[0], d[1], d[2], d[3]
    );
    assert!(
        travelled > 0.03,
        "the sphere must cross many triangles ({travelled} m)"
    );
    // 1e-9: the mesh resolves to the same contact point and normal as the plane up to
    // round-off (~1e-16 per step); a double-counted edge or a lost shear spring shows as O(1)
    for (g, name) in ["position", "velocity", "spin", "force"].iter().enumerate() {
        assert!(d[g] < 1e-9, "{name} differs by {:.3e}", d[g]);
    }
}

#[test]
fn sphere_rolling_along_a_line_of_shared_edges_and_vertices_feels_no_bump() {
    // y = 0 is a grid line, and the sphere is set down on it rolling straight along +x, so its
    // contact point runs along shared edges and through vertices used by 4 or 8 triangles the
    // whole way
    let dir = scratch("edge_line");
    let stl = dir.join("floor.stl");
    floor_stl(&stl, -0.02, 0.14, -0.02, 0.02, 0.004);
    let (v, w) = ([0.2, 0.0, 0.0], [0.0, 40.0, 0.0]); // ω R = v: rolling from the start
    let text =
        |floor: &str| launched(floor, 0.0, v, w).replace("0.0052], radius", "0.004999], radius");
    let steps = 40_000;
    let plane = history(&text(PLANE), steps);
    let mesh = history(&text(&mesh_floor(&stl)), steps);
    let d = max_rel_diff(&plane, &mesh);
    let weight = 4.0 / 3.0 * std::f64::consts::PI * 0.005f64.powi(3) * 2500.0 * 9.81;
    // after the first 5 ms (the set-down transient): the contact never opens, and the normal
    // force changes by the same amount from step to step in both runs
    let settled = &mesh[2_500..];
    let min_fz = settled.iter().map(|r| -r[11]).fold(f64::INFINITY, f64::min);
    let jump = |h: &[[f64; 12]]| {
        h[2_500..]
            .windows(2)
            .map(|w| (w[1][11] - w[0][11]).abs())
            .fold(0.0, f64::max)
    };
    let (yd, travelled) = (
        mesh.iter().map(|r| r[1].abs()).fold(0.0, f64::max),
        mesh.last().unwrap()[0],
    );
    eprintln!(
        "along the edge line: rolled {travelled:.4} m, largest |y| {yd:.1e} m; smallest normal force {:.3} of the weight; largest step-to-step change plane {:.2e}, mesh {:.2e} of the weight; differences position {:.2e}, force {:.2e}",
        min_fz / weight,
        jump(&plane) / weight,
        jump(&mesh) / weight,
        d[0],
        d[3]
    );
    assert!(
        travelled > 0.02,
        "must cross at least five vertices 4 mm apart ({travelled} m)"
    );
    assert!(yd < 1e-9, "must stay on the edge line ({yd} m)");
    assert!(
        min_fz > 0.5 * weight,
        "the contact opened (a bump): {min_fz} N"
    );
    // a double-counted edge or vertex would double the force at each crossing: O(1) jumps
    assert!(jump(&mesh) <= jump(&plane) * (1.0 + 1e-6) + 1e-9 * weight);
    assert!(d[0] < 1e-9 && d[3] < 1e-9, "{d:?}");
}

fn mesh_scene(file: &str) -> String {
    rolling_scene(&mesh_floor(Path::new(file)), 0.0, 0.0)
}

#[test]
fn missing_mesh_file_is_an_error_naming_the_file_and_the_key() {
    let e = try_build(&mesh_scene("/nonexistent/floor.stl"), "s.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("walls[0].file") && e.contains("/nonexistent/floor.stl"),
        "{e}"
    );
    assert!(!e.contains('\n'));
}

#[test]
fn file_that_is_not_a_mesh_or_is_empty_is_an_error_naming_it() {
    let dir = scratch("bad");
    let junk = dir.join("junk.stl");
    std::fs::write(&junk, b"\x00\x01 this is not a mesh at all").unwrap();
    let empty = dir.join("empty.obj");
    std::fs::write(&empty, "# nothing here\n").unwrap();
    for f in [&junk, &empty] {
        let e = try_build(&mesh_scene(&f.display().to_string()), "s.toml")
            .map(|_| ())
            .expect_err("must fail")
            .to_string();
        eprintln!("{e}");
        assert!(
            e.contains("walls[0].file") && e.contains(&f.display().to_string()),
            "{e}"
        );
    }
}

#[test]
fn degenerate_triangles_are_skipped_with_a_warning_that_counts_them() {
    let dir = scratch("degenerate");
    let obj = dir.join("floor.obj");
    // a good square floor and two degenerate triangles (collinear, repeated vertex)
    std::fs::write(
        &obj,
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nv 0 -1 0\nf 1 2 3\nf 1 3 4\nf 1 5 2\nf 1 1 3\n",
    )
    .unwrap();
    let (_, info) = build(&mesh_scene(&obj.display().to_string()), "s.toml");
    eprintln!("{:?}", info.warnings);
    assert_eq!(info.warnings.len(), 1);
    assert!(
        info.warnings[0].contains("skipped 2 degenerate"),
        "{:?}",
        info.warnings
    );
    // only degenerate triangles: an error
    let bad = dir.join("all_bad.obj");
    std::fs::write(&bad, "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n").unwrap();
    let e = try_build(&mesh_scene(&bad.display().to_string()), "s.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("walls[0].file") && e.contains("all_bad.obj"),
        "{e}"
    );
}

#[test]
fn mesh_in_a_two_dimensional_scene_is_refused() {
    let text = r#"
[simulation]
dimension = 2
duration = 0.1
dt = "auto"
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e8
density = 2500.0
restitution = 0.5
friction = 0.3
[[walls]]
kind = "mesh"
material = "m"
file = "x.stl"
"#;
    let e = try_build(text, "s.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    assert!(e.contains("walls[0].kind") && e.contains("3-D"), "{e}");
}

#[test]
fn non_positive_mesh_scale_is_an_error_naming_the_scale_key() {
    let dir = scratch("scale");
    let stl = dir.join("floor.stl");
    floor_stl(&stl, 0.0, 0.01, 0.0, 0.01, 0.005);
    let text = mesh_scene(&stl.display().to_string()).replace(
        &format!("file = \"{}\"", stl.display()),
        &format!("file = \"{}\"\nscale = -1.0", stl.display()),
    );
    let e = try_build(&text, "s.toml")
        .map(|_| ())
        .expect_err("must fail")
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("walls[0].scale") && e.contains("positive"),
        "{e}"
    );
}

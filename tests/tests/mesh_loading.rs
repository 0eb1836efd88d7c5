//! Triangle-mesh loading for mesh walls (`demeter::geometry`): a unit cube written as ASCII STL,
//! binary STL and OBJ loads to the same welded, closed, outward-oriented mesh; degenerate facets
//! are skipped and counted; bad files give typed one-line errors that start with the path, and
//! never a panic.

use demeter::geometry::{LoadReport, MeshError, TriMesh, load};
use std::path::{Path, PathBuf};

/// A scratch folder under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "demeter-mesh-loading-{}-{test}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        TempDir(dir)
    }

    /// Writes `bytes` to `name` in the folder and returns its path.
    fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The unit cube's corners: index = x + 2y + 4z.
fn corner(i: usize) -> [f64; 3] {
    [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]
}

/// The cube's faces as quads, counter-clockwise seen from outside.
const QUADS: [[usize; 4]; 6] = [
    [0, 2, 3, 1], // z = 0
    [4, 5, 7, 6], // z = 1
    [0, 1, 5, 4], // y = 0
    [2, 6, 7, 3], // y = 1
    [0, 4, 6, 2], // x = 0
    [1, 3, 7, 5], // x = 1
];

/// The cube's 12 triangles as corner positions.
fn cube_triangles() -> Vec<[[f64; 3]; 3]> {
    QUADS
        .iter()
        .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
        .map(|t| t.map(corner))
        .collect()
}

fn ascii_stl(triangles: &[[[f64; 3]; 3]]) -> String {
    let mut s = String::from("solid cube\n");
    for t in triangles {
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for v in t {
            s.push_str(&format!("      vertex {:?} {:e} {}\n", v[0], v[1], v[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid cube\n");
    s
}

fn binary_stl(header: &[u8], triangles: &[[[f64; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..header.len()].copy_from_slice(header);
    b.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        for _ in 0..3 {
            b.extend_from_slice(&0f32.to_le_bytes()); // normal, ignored
        }
        for v in t {
            for x in v {
                b.extend_from_slice(&(*x as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&0u16.to_le_bytes());
    }
    b
}

/// The cube as OBJ with 8 shared vertices and quad faces in every index form.
fn obj_cube() -> String {
    let mut s = String::from("# unit cube\nmtllib cube.mtl\no cube\n");
    for i in 0..8 {
        let [x, y, z] = corner(i);
        s.push_str(&format!("v {x} {y} {z} # corner {i}\n"));
    }
    s.push_str("vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\nusemtl steel\ns off\n");
    for (k, q) in QUADS.iter().enumerate() {
        let idx: Vec<String> = q
            .iter()
            .map(|&i| match k % 4 {
                0 => format!("{}", i + 1),
                1 => format!("{}/1", i + 1),
                2 => format!("{}//1", i + 1),
                // negative: relative to the 8 vertices so far (-8 is the first)
                _ => format!("{}/2/1", i as i64 - 8),
            })
            .collect();
        s.push_str(&format!("f {}\n", idx.join(" ")));
    }
    s
}

/// The cube as OBJ the way many exporters write it: 4 vertices of its own per face (24 in
/// all, with a `-0` among them), which welding must merge back into 8.
fn obj_cube_unshared() -> String {
    let mut s = String::new();
    for (k, q) in QUADS.iter().enumerate() {
        for &i in q {
            let [x, y, z] = corner(i);
            if k == 0 && i == 0 {
                s.push_str("v -0 0.0 -0.0\n");
            } else {
                s.push_str(&format!("v {x} {y} {z}\n"));
            }
        }
        s.push_str("f -4 -3 -2 -1\n");
    }
    s
}

/// Loads without letting a panic escape; a panic fails the test with the path.
fn try_load(path: &Path, scale: f64) -> Result<(TriMesh, LoadReport), MeshError> {
    std::panic::catch_unwind(|| load(path, scale))
        .unwrap_or_else(|_| panic!("load panicked on {}", path.display()))
}

fn load_ok(path: &Path, scale: f64) -> (TriMesh, LoadReport) {
    try_load(path, scale).unwrap_or_else(|e| panic!("{e}"))
}

/// Loads a bad file: the error is one line that starts with the path.
fn load_err(path: &Path, scale: f64) -> MeshError {
    let e = match try_load(path, scale) {
        Ok((mesh, report)) => panic!(
            "{} was accepted: {} triangles, {report:?}",
            path.display(),
            mesh.triangles.len()
        ),
        Err(e) => e,
    };
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(!msg.contains('\n'), "message is not one line: {msg:?}");
    assert!(
        msg.starts_with(&path.display().to_string()),
        "message does not start with the path: {msg}"
    );
    assert_eq!(e.path(), path);
    e
}

/// The mesh is the unit cube scaled by `scale`: 8 welded vertices, 12 triangles, area 6·s²,
/// outward unit normals and every edge shared by exactly two triangles.
fn assert_unit_cube(mesh: &TriMesh, report: &LoadReport, scale: f64) {
    assert_eq!(mesh.vertices.len(), 8, "vertices: {:?}", mesh.vertices);
    assert_eq!(mesh.triangles.len(), 12);
    assert_eq!(
        *report,
        LoadReport {
            degenerate_skipped: 0,
            non_manifold_edges: 0,
            triangles: 12,
        }
    );
    let area = mesh.total_area();
    assert!(
        (area - 6.0 * scale * scale).abs() <= 1e-12 * scale * scale,
        "area {area}"
    );
    for a in mesh.areas() {
        assert!((a - 0.5 * scale * scale).abs() <= 1e-12 * scale * scale);
    }
    let bb = mesh.bounding_box().unwrap();
    assert_eq!(bb.min, [0.0; 3]);
    for m in bb.max {
        assert!((m - scale).abs() <= 1e-12 * scale, "max {:?}", bb.max);
    }

    let n = mesh.vertices.len() as f64;
    let centre = mesh.vertices.iter().fold([0.0; 3], |c, v| {
        [c[0] + v[0] / n, c[1] + v[1] / n, c[2] + v[2] / n]
    });
    for (t, normal) in mesh.triangles.iter().zip(mesh.normals()) {
        let len = (normal.iter().map(|x| x * x).sum::<f64>()).sqrt();
        assert!((len - 1.0).abs() < 1e-12, "normal {normal:?} is not unit");
        let tc = t.iter().fold([0.0; 3], |c, &i| {
            let v = mesh.vertices[i as usize];
            [c[0] + v[0] / 3.0, c[1] + v[1] / 3.0, c[2] + v[2] / 3.0]
        });
        let out: f64 = (0..3).map(|k| normal[k] * (tc[k] - centre[k])).sum();
        assert!(out > 0.0, "triangle {t:?} faces inwards ({normal:?})");
    }

    let neighbours = mesh.edge_neighbours();
    assert_eq!(neighbours.len(), 12);
    for (t, (tri, ns)) in mesh.triangles.iter().zip(&neighbours).enumerate() {
        for k in 0..3 {
            let u = ns[k].unwrap_or_else(|| panic!("triangle {t} edge {k} has no neighbour"));
            assert_ne!(u as usize, t);
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            let other = mesh.triangles[u as usize];
            assert!(
                other.contains(&a) && other.contains(&b),
                "neighbour {u} of triangle {t} does not share edge {k}"
            );
            assert!(
                neighbours[u as usize].contains(&Some(t as u32)),
                "adjacency is not symmetric between {t} and {u}"
            );
        }
    }
}

#[test]
fn unit_cube_as_ascii_stl_loads_welded_closed_and_outward() {
    let dir = TempDir::new("ascii");
    let path = dir.write("cube.stl", ascii_stl(&cube_triangles()));
    let (mesh, report) = load_ok(&path, 1.0);
    assert_unit_cube(&mesh, &report, 1.0);
}

#[test]
fn unit_cube_as_binary_stl_loads_welded_closed_and_outward() {
    let dir = TempDir::new("binary");
    let path = dir.write("cube.stl", binary_stl(b"binary cube", &cube_triangles()));
    let (mesh, report) = load_ok(&path, 1.0);
    assert_unit_cube(&mesh, &report, 1.0);
}

#[test]
fn binary_stl_whose_header_begins_with_solid_still_loads_as_binary() {
    let dir = TempDir::new("solid-header");
    let bytes = binary_stl(
        b"solid cube exported by a careless CAD tool",
        &cube_triangles(),
    );
    let path = dir.write("CUBE.STL", bytes);
    let (mesh, report) = load_ok(&path, 1.0);
    assert_unit_cube(&mesh, &report, 1.0);
    // a header that even holds a line break and a `facet` keyword
    let bytes = binary_stl(b"solid cube\nfacet normal 0 0 1\n", &cube_triangles());
    let path = dir.write("cube_lines.stl", bytes);
    let (mesh, report) = load_ok(&path, 1.0);
    assert_unit_cube(&mesh, &report, 1.0);
}

#[test]
fn unit_cube_as_obj_quads_is_fan_triangulated_welded_closed_and_outward() {
    let dir = TempDir::new("obj");
    let path = dir.write("cube.obj", obj_cube());
    let (mesh, report) = load_ok(&path, 1.0);
    assert_unit_cube(&mesh, &report, 1.0);
}

#[test]
fn obj_with_vertices_repeated_per_face_welds_them_including_negative_zero() {
    let dir = TempDir::new("obj-unshared");
    let path = dir.write("cube.obj", obj_cube_unshared());
    let (mesh, report) = load_ok(&path, 1.0);
    assert_unit_cube(&mesh, &report, 1.0);
}

#[test]
fn the_three_formats_give_the_same_mesh() {
    let dir = TempDir::new("same");
    let a = load_ok(&dir.write("a.stl", ascii_stl(&cube_triangles())), 1.0).0;
    let b = load_ok(&dir.write("b.stl", binary_stl(b"", &cube_triangles())), 1.0).0;
    let c = load_ok(&dir.write("c.obj", obj_cube()), 1.0).0;
    assert_eq!(a, b);
    assert_eq!(a, c);
    // and loading is deterministic
    assert_eq!(
        a,
        load_ok(&dir.write("a2.stl", ascii_stl(&cube_triangles())), 1.0).0
    );
}

#[test]
fn a_scale_of_one_thousandth_scales_the_area_by_one_millionth() {
    let dir = TempDir::new("scale");
    for (name, bytes) in [
        ("mm.stl", ascii_stl(&cube_triangles()).into_bytes()),
        ("mm_bin.stl", binary_stl(b"", &cube_triangles())),
        ("mm.obj", obj_cube().into_bytes()),
    ] {
        let path = dir.write(name, bytes);
        let (mesh, report) = load_ok(&path, 0.001);
        assert_unit_cube(&mesh, &report, 0.001);
        let area = mesh.total_area();
        assert!((area / 6e-6 - 1.0).abs() < 1e-12, "{name}: area {area}");
    }
}

#[test]
fn a_degenerate_facet_is_skipped_and_counted() {
    let dir = TempDir::new("degenerate");
    // collinear corners: zero area, though all three vertices differ
    let mut tris = cube_triangles();
    tris.insert(5, [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]]);
    for (name, bytes) in [
        ("ascii.stl", ascii_stl(&tris).into_bytes()),
        ("binary.stl", binary_stl(b"", &tris)),
    ] {
        let path = dir.write(name, bytes);
        let (mesh, report) = load_ok(&path, 1.0);
        assert_eq!(report.degenerate_skipped, 1, "{name}");
        // the point only the degenerate facet used is dropped too
        assert_unit_cube(
            &mesh,
            &LoadReport {
                degenerate_skipped: 0,
                ..report
            },
            1.0,
        );
    }
    // a repeated vertex index
    let path = dir.write("repeated.obj", format!("{}f 1 2 1\n", obj_cube()));
    let (mesh, report) = load_ok(&path, 1.0);
    assert_eq!(report.degenerate_skipped, 1);
    assert_eq!(mesh.triangles.len(), 12);
}

#[test]
fn only_degenerate_facets_is_an_empty_mesh() {
    let dir = TempDir::new("all-degenerate");
    let tris = [[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [2.0, 2.0, 2.0]]];
    let path = dir.write("line.stl", ascii_stl(&tris));
    let e = load_err(&path, 1.0);
    assert!(
        matches!(
            e,
            MeshError::Empty {
                degenerate_skipped: 1,
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn an_edge_shared_by_three_triangles_is_reported_non_manifold() {
    let dir = TempDir::new("non-manifold");
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n";
    let path = dir.write("fin.obj", text);
    let (mesh, report) = load_ok(&path, 1.0);
    assert_eq!(report.non_manifold_edges, 1);
    assert_eq!(report.triangles, 3);
    // the shared edge is edge 0 (vertex 0 → 1) of every triangle: no unique neighbour
    for ns in mesh.edge_neighbours() {
        assert_eq!(ns, [None; 3]);
    }
}

#[test]
fn a_missing_file_is_an_io_error() {
    let dir = TempDir::new("missing");
    let path = dir.0.join("no_such_mesh.stl");
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::Io { .. }), "{e:?}");
}

#[test]
fn an_unknown_extension_is_named() {
    let dir = TempDir::new("extension");
    let path = dir.write("cube.ply", "ply\n");
    let e = load_err(&path, 1.0);
    assert!(
        matches!(&e, MeshError::UnknownExtension { extension, .. } if extension == "ply"),
        "{e:?}"
    );
    assert!(e.to_string().contains(".ply"));
    let e = load_err(&dir.write("cube", "x"), 1.0);
    assert!(matches!(e, MeshError::UnknownExtension { .. }), "{e:?}");
}

#[test]
fn a_text_file_that_is_not_a_mesh_is_not_a_mesh() {
    let dir = TempDir::new("text");
    let path = dir.write("notes.stl", "Shopping list:\n- eggs\n- flour\n");
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::NotAMesh { .. }), "{e:?}");
    let long = "A text file longer than the 84-byte header of a binary STL, which it is not.\n";
    let path = dir.write("long_notes.stl", long.repeat(3));
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::NotAMesh { .. }), "{e:?}");
    let path = dir.write("notes.obj", "Shopping list:\n- eggs\n- flour\n");
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::NotAMesh { .. }), "{e:?}");
    // text beginning with `solid` that is not ASCII STL: the offending line is named
    let path = dir.write("advice.stl", "solid advice\nkeep going\n");
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::Parse { line: 2, .. }), "{e:?}");
}

#[test]
fn an_empty_stl_is_an_empty_mesh() {
    let dir = TempDir::new("empty");
    for (name, bytes) in [
        ("zero_bytes.stl", Vec::new()),
        ("ascii.stl", b"solid nothing\nendsolid nothing\n".to_vec()),
        ("binary.stl", binary_stl(b"no facets", &[])),
        ("solid_header.stl", binary_stl(b"solid", &[])),
    ] {
        let path = dir.write(name, bytes);
        let e = load_err(&path, 1.0);
        assert!(
            matches!(
                e,
                MeshError::Empty {
                    degenerate_skipped: 0,
                    ..
                }
            ),
            "{name}: {e:?}"
        );
    }
}

#[test]
fn a_binary_stl_with_a_wrong_length_is_not_a_mesh() {
    let dir = TempDir::new("length");
    let good = binary_stl(b"cube", &cube_triangles());
    let solid = binary_stl(b"solid cube", &cube_triangles());
    for (name, bytes) in [
        ("truncated.stl", good[..good.len() - 7].to_vec()),
        ("padded.stl", [good.as_slice(), &[0u8; 3]].concat()),
        ("solid_truncated.stl", solid[..solid.len() - 50].to_vec()),
        ("header_only.stl", good[..40].to_vec()),
    ] {
        let path = dir.write(name, bytes);
        let e = load_err(&path, 1.0);
        assert!(matches!(e, MeshError::NotAMesh { .. }), "{name}: {e:?}");
        assert!(e.to_string().contains("bytes"), "{name}: {e}");
    }
}

#[test]
fn an_obj_face_index_out_of_range_names_the_line() {
    let dir = TempDir::new("index");
    let path = dir.write("bad.obj", format!("{}f 1 2 9\n", obj_cube()));
    let line = obj_cube().lines().count() + 1;
    let e = load_err(&path, 1.0);
    assert!(
        matches!(
            e,
            MeshError::IndexOutOfRange { line: l, index: 9, vertices: 8, .. } if l == line
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains(&format!(":{line}:")), "{e}");
    // a negative index reaching before the first vertex, and index 0
    for (face, index) in [("f -1 -2 -9", -9), ("f 0 1 2", 0)] {
        let path = dir.write("neg.obj", format!("{}{face}\n", obj_cube()));
        let e = load_err(&path, 1.0);
        assert!(
            matches!(e, MeshError::IndexOutOfRange { index: i, .. } if i == index),
            "{e:?}"
        );
    }
}

#[test]
fn a_malformed_number_names_its_line() {
    let dir = TempDir::new("number");
    let text = ascii_stl(&cube_triangles()).replacen("vertex 1.0", "vertex 1,0", 1);
    let line = text.lines().position(|l| l.contains("1,0")).unwrap() + 1;
    let path = dir.write("comma.stl", text);
    let e = load_err(&path, 1.0);
    assert!(
        matches!(e, MeshError::Parse { line: l, .. } if l == line),
        "{e:?}"
    );
    assert!(e.to_string().contains("1,0"), "{e}");
    let path = dir.write("bad.obj", "v 0 0 0\nv 1 zero 0\n");
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::Parse { line: 2, .. }), "{e:?}");
}

#[test]
fn non_finite_coordinates_are_refused() {
    let dir = TempDir::new("non-finite");
    let path = dir.write("nan.obj", format!("v nan 0 0\n{}", obj_cube()));
    let e = load_err(&path, 1.0);
    assert!(matches!(e, MeshError::NonFinite { .. }), "{e:?}");
    let mut tris = cube_triangles();
    tris[3][1] = [f64::INFINITY, 0.0, 0.0];
    let path = dir.write("inf.stl", binary_stl(b"", &tris));
    let e = load_err(&path, 1.0);
    assert!(
        matches!(&e, MeshError::NonFinite { location, .. } if location == "facet 4"),
        "{e:?}"
    );
    // finite as written, infinite once scaled
    let path = dir.write("huge.obj", "v 1e300 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n");
    let e = load_err(&path, 1e10);
    assert!(matches!(e, MeshError::NonFinite { .. }), "{e:?}");
}

#[test]
fn a_scale_that_is_not_finite_and_positive_is_refused() {
    let dir = TempDir::new("bad-scale");
    let path = dir.write("cube.obj", obj_cube());
    for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = load_err(&path, s);
        assert!(matches!(e, MeshError::InvalidScale { .. }), "{s}: {e:?}");
    }
}

//! Triangle meshes for mesh walls: loading from STL (binary and ASCII) and Wavefront OBJ files,
//! vertex welding, removal of degenerate triangles, and derived quantities (unit normals, areas,
//! bounding box, edge adjacency).
//!
//! Triangles are oriented by their vertex order (right-hand rule, counter-clockwise seen from
//! outside), as both formats prescribe; the normals written in STL facets are ignored, since
//! exporters often leave them zero or stale.
//!
//! Loading is deterministic: vertices are welded by exact coordinate equality and numbered in
//! order of first use, so the same file always gives the same `TriMesh`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Relative tolerance below which a triangle counts as degenerate: a triangle is skipped when
/// its area `A` [m²] satisfies `A <= DEGENERATE_RELATIVE_AREA · e²`, with `e` [m] its longest
/// edge (an equilateral triangle has `A/e² ≈ 0.433`; a triangle of three collinear points has
/// `A/e²` at round-off level, about 1e-16). The test is scale-free.
pub const DEGENERATE_RELATIVE_AREA: f64 = 1e-12;

/// Bytes of a binary STL header: 80 free bytes and a little-endian `u32` facet count.
const STL_HEADER_BYTES: usize = 84;
/// Bytes of one binary STL facet: normal and three vertices as 12 `f32`, and a `u16` attribute.
const STL_FACET_BYTES: usize = 50;

/// A triangle mesh with shared (welded) vertices.
///
/// Every triangle indexes three distinct entries of `vertices`; its orientation (vertex order,
/// right-hand rule) gives its normal. A mesh returned by [`load`] has no degenerate triangles
/// and no unused vertices.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriMesh {
    /// vertex positions [m] (after the load scale), in the world frame
    pub vertices: Vec<[f64; 3]>,
    /// triangles as indices into `vertices`, counter-clockwise seen from the normal's side
    pub triangles: Vec<[u32; 3]>,
}

/// What [`load`] found besides the mesh, for the caller to report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoadReport {
    /// triangles skipped as degenerate: a repeated vertex after welding, or an area below
    /// [`DEGENERATE_RELATIVE_AREA`] relative to the longest edge squared
    pub degenerate_skipped: usize,
    /// edges shared by more than two triangles (each such edge counted once)
    pub non_manifold_edges: usize,
    /// triangles in the loaded mesh
    pub triangles: usize,
}

/// An axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// smallest coordinate along each axis [m]
    pub min: [f64; 3],
    /// largest coordinate along each axis [m]
    pub max: [f64; 3],
}

/// Error loading a mesh file. The message is one line that starts with the file's path.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// the file is missing or cannot be read
    #[error("{}: cannot read the mesh file: {source}", path.display())]
    Io {
        /// the mesh file
        path: PathBuf,
        /// the I/O error
        source: std::io::Error,
    },
    /// the file's extension names no supported mesh format
    #[error("{}: {}", path.display(), unknown_extension_message(extension))]
    UnknownExtension {
        /// the mesh file
        path: PathBuf,
        /// the extension found, without the dot (empty when the file has none)
        extension: String,
    },
    /// the scale factor is not finite and positive
    #[error("{}: mesh scale {scale} must be finite and positive", path.display())]
    InvalidScale {
        /// the mesh file
        path: PathBuf,
        /// the scale given [m per file unit]
        scale: f64,
    },
    /// the file is not a mesh of its format as a whole (for example, a binary STL whose length
    /// does not match its facet count, or a text file with no mesh records)
    #[error("{}: not a mesh: {reason}", path.display())]
    NotAMesh {
        /// the mesh file
        path: PathBuf,
        /// what is wrong
        reason: String,
    },
    /// a line of a text format (ASCII STL, OBJ) cannot be read: malformed number, unexpected
    /// keyword, wrong number of vertices
    #[error("{}:{line}: {reason}", path.display())]
    Parse {
        /// the mesh file
        path: PathBuf,
        /// 1-based line
        line: usize,
        /// what is wrong
        reason: String,
    },
    /// an OBJ face refers to a vertex that does not exist
    #[error(
        "{}:{line}: face vertex index {index} is out of range ({vertices} vertices available)",
        path.display()
    )]
    IndexOutOfRange {
        /// the mesh file
        path: PathBuf,
        /// 1-based line of the face
        line: usize,
        /// the index as written (1-based, or negative relative to the last vertex so far)
        index: i64,
        /// vertices the index may refer to: all vertices of the file for a positive index, the
        /// vertices before the face's line for a negative one
        vertices: usize,
    },
    /// no triangles are left after skipping degenerate ones (or the file has none)
    #[error(
        "{}: the mesh has no triangles ({degenerate_skipped} degenerate skipped)",
        path.display()
    )]
    Empty {
        /// the mesh file
        path: PathBuf,
        /// degenerate triangles skipped
        degenerate_skipped: usize,
    },
    /// a coordinate is infinite or NaN, as written or after scaling
    #[error("{}: {location}: non-finite coordinate {value}", path.display())]
    NonFinite {
        /// the mesh file
        path: PathBuf,
        /// where: `line N` for text formats, `facet N` (1-based) for binary STL
        location: String,
        /// the offending coordinate [m] (after scaling when the written value was finite)
        value: f64,
    },
}

impl MeshError {
    /// The mesh file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            MeshError::Io { path, .. }
            | MeshError::UnknownExtension { path, .. }
            | MeshError::InvalidScale { path, .. }
            | MeshError::NotAMesh { path, .. }
            | MeshError::Parse { path, .. }
            | MeshError::IndexOutOfRange { path, .. }
            | MeshError::Empty { path, .. }
            | MeshError::NonFinite { path, .. } => path,
        }
    }
}

fn unknown_extension_message(extension: &str) -> String {
    if extension.is_empty() {
        "no file extension: expected .stl or .obj".to_string()
    } else {
        format!("unknown mesh format `.{extension}`: expected .stl or .obj")
    }
}

/// Loads a triangle mesh from `path`, choosing the format by extension (case-insensitive):
/// `.stl` (binary or ASCII) or `.obj` (Wavefront; `v` and `f` records, faces of 3+ vertices
/// fan-triangulated, `v/vt/vn` index forms, negative relative indices; other records ignored).
///
/// `scale` [m per file unit] multiplies every coordinate, e.g. `0.001` for a file in
/// millimetres. Vertices with exactly equal coordinates are welded; degenerate triangles are
/// skipped and counted in the [`LoadReport`], whose `non_manifold_edges` counts edges shared by
/// more than two triangles.
///
/// An STL file is read as ASCII when it begins with `solid` and its lines parse as ASCII STL
/// with at least one facet (or it is plain text holding an empty solid), and as binary
/// otherwise, since some binary files also begin with `solid`; a binary file's length must be
/// `84 + 50·n` for its `n` facets. A file of zero bytes or only whitespace is an empty mesh.
///
/// # Errors
/// A [`MeshError`] naming the file: unreadable file, unknown extension, a scale that is not
/// finite and positive, a file that is not a mesh, a malformed line, a face index out of range,
/// a non-finite coordinate, or no triangles left after skipping degenerate ones.
pub fn load(path: &Path, scale: f64) -> Result<(TriMesh, LoadReport), MeshError> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(MeshError::InvalidScale {
            path: path.to_path_buf(),
            scale,
        });
    }
    let extension = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    let is_stl = extension.eq_ignore_ascii_case("stl");
    if !is_stl && !extension.eq_ignore_ascii_case("obj") {
        return Err(MeshError::UnknownExtension {
            path: path.to_path_buf(),
            extension,
        });
    }
    let bytes =
        crate::io::read_bounded(path, crate::io::DATA_FILE_LIMIT).map_err(|e| MeshError::Io {
            path: path.to_path_buf(),
            source: match e {
                crate::io::ReadError::Io(io) => io,
                other => std::io::Error::new(std::io::ErrorKind::InvalidData, other.to_string()),
            },
        })?;
    let soup = if is_stl {
        parse_stl(path, &bytes, scale)?
    } else {
        parse_obj(path, &String::from_utf8_lossy(&bytes), scale)?
    };
    let Some((mesh, degenerate_skipped)) = weld(&soup) else {
        return Err(not_a_mesh(
            path,
            format!(
                "{} triangles are more than 32-bit vertex indices can address",
                soup.len()
            ),
        ));
    };
    if mesh.triangles.is_empty() {
        return Err(MeshError::Empty {
            path: path.to_path_buf(),
            degenerate_skipped,
        });
    }
    let report = LoadReport {
        degenerate_skipped,
        non_manifold_edges: mesh.non_manifold_edges(),
        triangles: mesh.triangles.len(),
    };
    Ok((mesh, report))
}

impl TriMesh {
    /// The three corner positions [m] of triangle `t`, or `None` when an index is out of range
    /// (possible only in a hand-built mesh).
    fn corners(&self, t: [u32; 3]) -> Option<[[f64; 3]; 3]> {
        let at = |i: u32| {
            usize::try_from(i)
                .ok()
                .and_then(|i| self.vertices.get(i).copied())
        };
        Some([at(t[0])?, at(t[1])?, at(t[2])?])
    }

    /// The unit normal of each triangle (right-hand rule on its vertex order), in triangle
    /// order. A hand-built triangle with zero area or an index out of range gets `[0, 0, 0]`.
    pub fn normals(&self) -> Vec<[f64; 3]> {
        self.triangles
            .iter()
            .map(|&t| {
                let Some([a, b, c]) = self.corners(t) else {
                    return [0.0; 3];
                };
                let n = cross(sub(b, a), sub(c, a));
                let len = norm(n);
                if len > 0.0 && len.is_finite() {
                    n.map(|x| x / len)
                } else {
                    [0.0; 3]
                }
            })
            .collect()
    }

    /// The area [m²] of each triangle, in triangle order (0 for a hand-built triangle with an
    /// index out of range).
    pub fn areas(&self) -> Vec<f64> {
        self.triangles
            .iter()
            .map(|&t| self.corners(t).map_or(0.0, triangle_area))
            .collect()
    }

    /// The total area [m²] of all triangles.
    pub fn total_area(&self) -> f64 {
        self.areas().iter().sum()
    }

    /// The bounding box of all vertices [m], or `None` for a mesh without vertices.
    pub fn bounding_box(&self) -> Option<Aabb> {
        let (first, rest) = self.vertices.split_first()?;
        let mut b = Aabb {
            min: *first,
            max: *first,
        };
        for v in rest {
            for ((lo, hi), x) in b.min.iter_mut().zip(b.max.iter_mut()).zip(v) {
                *lo = lo.min(*x);
                *hi = hi.max(*x);
            }
        }
        Some(b)
    }

    /// For each triangle and each of its edges `k` (from vertex `k` to vertex `(k + 1) % 3`), the
    /// other triangle sharing that edge, or `None` when the edge is on a boundary. A
    /// non-manifold edge (shared by more than two triangles) has no unique neighbour and is also
    /// `None`.
    pub fn edge_neighbours(&self) -> Vec<[Option<u32>; 3]> {
        let mut out = vec![[None; 3]; self.triangles.len()];
        for group in self.edge_groups().chunk_by(|x, y| x.0 == y.0) {
            if let [(_, t1, k1), (_, t2, k2)] = group
                && t1 != t2
            {
                if let Some(e) = slot(&mut out, *t1, *k1) {
                    *e = Some(*t2);
                }
                if let Some(e) = slot(&mut out, *t2, *k2) {
                    *e = Some(*t1);
                }
            }
        }
        out
    }

    /// Edge numbering: for each triangle the ids of its edges `k` (from vertex `k` to vertex
    /// `(k + 1) % 3`), and for each edge id the number of triangles using it. Ids follow the
    /// sorted order of the edges' vertex pairs, so they are deterministic.
    pub fn edge_ids(&self) -> (Vec<[u32; 3]>, Vec<u32>) {
        let mut ids = vec![[0u32; 3]; self.triangles.len()];
        let mut uses = Vec::new();
        for group in self.edge_groups().chunk_by(|x, y| x.0 == y.0) {
            let id = uses.len() as u32;
            uses.push(group.len() as u32);
            for &(_, t, k) in group {
                if let Some(e) = ids
                    .get_mut(t as usize)
                    .and_then(|row| row.get_mut(k as usize))
                {
                    *e = id;
                }
            }
        }
        (ids, uses)
    }

    /// The number of edges shared by more than two triangles.
    pub fn non_manifold_edges(&self) -> usize {
        self.edge_groups()
            .chunk_by(|x, y| x.0 == y.0)
            .filter(|g| g.len() > 2)
            .count()
    }

    /// Every triangle edge as (undirected vertex pair, triangle, local edge), sorted so that
    /// the uses of one edge are adjacent.
    fn edge_groups(&self) -> Vec<((u32, u32), u32, u8)> {
        let mut edges = Vec::with_capacity(self.triangles.len() * 3);
        for (t, tri) in (0u32..).zip(&self.triangles) {
            for (k, (a, b)) in (0u8..).zip([(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])]) {
                edges.push(((a.min(b), a.max(b)), t, k));
            }
        }
        edges.sort_unstable();
        edges
    }
}

/// The neighbour slot of triangle `t`, edge `k`.
fn slot(out: &mut [[Option<u32>; 3]], t: u32, k: u8) -> Option<&mut Option<u32>> {
    out.get_mut(usize::try_from(t).ok()?)?
        .get_mut(usize::from(k))
}

/// A triangle soup: three corner positions [m] per triangle.
type Soup = Vec<[[f64; 3]; 3]>;

/// Welds exactly equal vertices and drops degenerate triangles; returns the mesh (vertices
/// numbered in order of first use by a kept triangle) and the number of triangles dropped.
/// `None` when the soup has too many corners for `u32` indices.
fn weld(soup: &[[[f64; 3]; 3]]) -> Option<(TriMesh, usize)> {
    u32::try_from(soup.len().checked_mul(3)?).ok()?;
    // lookup only: indices are handed out in insertion order, never by iterating the map
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut welded: Vec<[f64; 3]> = Vec::new();
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(soup.len());
    let mut degenerate = 0;
    for tri in soup {
        let mut ids = [0u32; 3];
        for (id, p) in ids.iter_mut().zip(tri) {
            // `+ 0.0` turns -0.0 into +0.0, so the two zeros weld
            let key = p.map(|x| (x + 0.0).to_bits());
            *id = match index.get(&key) {
                Some(&i) => i,
                None => {
                    let i = u32::try_from(welded.len()).ok()?;
                    index.insert(key, i);
                    welded.push(*p);
                    i
                }
            };
        }
        if ids[0] == ids[1] || ids[1] == ids[2] || ids[2] == ids[0] || is_degenerate(tri) {
            degenerate += 1;
        } else {
            kept.push(ids);
        }
    }
    // renumber by first use in the kept triangles, dropping vertices only degenerate ones used
    let mut renumber: Vec<Option<u32>> = vec![None; welded.len()];
    let mut vertices = Vec::new();
    let mut triangles = Vec::with_capacity(kept.len());
    for ids in kept {
        let mut new = [0u32; 3];
        for (n, &old) in new.iter_mut().zip(&ids) {
            let old = usize::try_from(old).ok()?;
            let r = renumber.get_mut(old)?;
            *n = match *r {
                Some(i) => i,
                None => {
                    let i = u32::try_from(vertices.len()).ok()?;
                    vertices.push(*welded.get(old)?);
                    *r = Some(i);
                    i
                }
            };
        }
        triangles.push(new);
    }
    Some((
        TriMesh {
            vertices,
            triangles,
        },
        degenerate,
    ))
}

/// Whether a triangle's area is at most [`DEGENERATE_RELATIVE_AREA`] times its longest edge
/// squared (NaN counts as degenerate).
fn is_degenerate(tri: &[[f64; 3]; 3]) -> bool {
    let [a, b, c] = *tri;
    let e2 = [sub(b, a), sub(c, b), sub(a, c)]
        .iter()
        .map(|e| dot(*e, *e))
        .fold(0.0, f64::max);
    let area = triangle_area(*tri);
    // NaN fails the comparison and so counts as degenerate
    area.partial_cmp(&(DEGENERATE_RELATIVE_AREA * e2)) != Some(std::cmp::Ordering::Greater)
}

fn triangle_area([a, b, c]: [[f64; 3]; 3]) -> f64 {
    0.5 * norm(cross(sub(b, a), sub(c, a)))
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn not_a_mesh(path: &Path, reason: String) -> MeshError {
    MeshError::NotAMesh {
        path: path.to_path_buf(),
        reason,
    }
}

fn parse_error(path: &Path, line: usize, reason: String) -> MeshError {
    MeshError::Parse {
        path: path.to_path_buf(),
        line,
        reason,
    }
}

/// Scales a written point and checks that it is finite, before and after scaling.
fn scaled_point(
    path: &Path,
    raw: [f64; 3],
    scale: f64,
    location: impl Fn() -> String,
) -> Result<[f64; 3], MeshError> {
    let mut p = [0.0; 3];
    for (out, x) in p.iter_mut().zip(raw) {
        let s = x * scale;
        if !s.is_finite() {
            return Err(MeshError::NonFinite {
                path: path.to_path_buf(),
                location: location(),
                value: if x.is_finite() { s } else { x },
            });
        }
        *out = s;
    }
    Ok(p)
}

/// Reads an STL file, ASCII or binary (see [`load`] for how the two are told apart).
fn parse_stl(path: &Path, bytes: &[u8], scale: f64) -> Result<Soup, MeshError> {
    let start = bytes.trim_ascii_start();
    if start.is_empty() {
        return Ok(Vec::new());
    }
    let solid = start
        .get(..5)
        .is_some_and(|s| s.eq_ignore_ascii_case(b"solid"));
    if solid {
        // ASCII when its lines parse with at least one facet, or (an empty solid) when the file
        // is plain text: a binary header beginning with `solid` and no newline in the data
        // would otherwise pass as a single `solid` line
        match parse_ascii_stl(path, &String::from_utf8_lossy(bytes), scale) {
            Ok(soup) if !soup.is_empty() || looks_like_text(bytes) => return Ok(soup),
            Ok(_) => {}
            Err(ascii) => {
                if binary_stl_facets(bytes).is_none() && looks_like_text(bytes) {
                    return Err(ascii);
                }
            }
        }
    }
    parse_binary_stl(path, bytes, scale)
}

/// The facet count of a binary STL whose length matches it, or `None`.
fn binary_stl_facets(bytes: &[u8]) -> Option<u32> {
    let count = u32::from_le_bytes(bytes.get(80..STL_HEADER_BYTES)?.try_into().ok()?);
    let expected = u64::try_from(STL_HEADER_BYTES).ok()?
        + u64::from(count) * u64::try_from(STL_FACET_BYTES).ok()?;
    (u64::try_from(bytes.len()).ok()? == expected).then_some(count)
}

/// Whether the bytes are UTF-8 text without control characters other than whitespace.
fn looks_like_text(bytes: &[u8]) -> bool {
    std::str::from_utf8(bytes).is_ok()
        && !bytes
            .iter()
            .any(|&b| (b < 0x20 && !b.is_ascii_whitespace()) || b == 0x7f)
}

fn parse_binary_stl(path: &Path, bytes: &[u8], scale: f64) -> Result<Soup, MeshError> {
    let Some(header) = bytes.get(80..STL_HEADER_BYTES) else {
        return Err(not_a_mesh(
            path,
            format!(
                "{} bytes: shorter than the {STL_HEADER_BYTES}-byte header of a binary STL, \
                 and not an ASCII STL (which begins with `solid`)",
                bytes.len()
            ),
        ));
    };
    let mut count = [0u8; 4];
    count.copy_from_slice(header);
    let count = u32::from_le_bytes(count);
    if binary_stl_facets(bytes).is_none() {
        if looks_like_text(bytes) {
            return Err(not_a_mesh(
                path,
                "a text file that is not an ASCII STL (which begins with `solid`)".to_string(),
            ));
        }
        let expected = STL_HEADER_BYTES as u128 + u128::from(count) * STL_FACET_BYTES as u128;
        return Err(not_a_mesh(
            path,
            format!(
                "binary STL of {count} facets should be {expected} bytes (84 + 50·n), \
                 the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    let body = bytes.get(STL_HEADER_BYTES..).unwrap_or_default();
    let mut soup = Vec::with_capacity(body.len() / STL_FACET_BYTES);
    for (i, facet) in body.chunks_exact(STL_FACET_BYTES).enumerate() {
        let f32_at = |offset: usize| {
            facet
                .get(offset..offset + 4)
                .and_then(|b| b.try_into().ok())
                .map_or(f64::NAN, |b| f64::from(f32::from_le_bytes(b)))
        };
        let mut tri = [[0.0; 3]; 3];
        for (v, corner) in tri.iter_mut().enumerate() {
            // skip the 12-byte normal; each vertex is 3 × f32
            let base = 12 + 12 * v;
            let raw = [f32_at(base), f32_at(base + 4), f32_at(base + 8)];
            *corner = scaled_point(path, raw, scale, || format!("facet {}", i + 1))?;
        }
        soup.push(tri);
    }
    Ok(soup)
}

fn parse_ascii_stl(path: &Path, text: &str, scale: f64) -> Result<Soup, MeshError> {
    let mut soup = Vec::new();
    // the open facet: its vertices so far
    let mut facet: Option<Vec<[f64; 3]>> = None;
    let mut last_line = 0;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        last_line = ln;
        let mut tokens = line.split_ascii_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        let kw = keyword.to_ascii_lowercase();
        match (kw.as_str(), facet.as_mut()) {
            ("solid" | "endsolid", None) => {}
            ("facet", None) => facet = Some(Vec::with_capacity(3)),
            ("outer" | "endloop", Some(_)) => {}
            ("vertex", Some(vertices)) => {
                if vertices.len() == 3 {
                    return Err(parse_error(
                        path,
                        ln,
                        "a facet has more than 3 vertices".to_string(),
                    ));
                }
                let mut raw = [0.0; 3];
                for x in &mut raw {
                    let Some(tok) = tokens.next() else {
                        return Err(parse_error(
                            path,
                            ln,
                            "`vertex` needs 3 coordinates".to_string(),
                        ));
                    };
                    *x = tok
                        .parse()
                        .map_err(|_| parse_error(path, ln, format!("malformed number `{tok}`")))?;
                }
                if let Some(extra) = tokens.next() {
                    return Err(parse_error(
                        path,
                        ln,
                        format!("unexpected `{extra}` after the 3 vertex coordinates"),
                    ));
                }
                vertices.push(scaled_point(path, raw, scale, || format!("line {ln}"))?);
            }
            ("endfacet", Some(vertices)) => {
                let [a, b, c] = vertices[..] else {
                    return Err(parse_error(
                        path,
                        ln,
                        format!("a facet has {} vertices, expected 3", vertices.len()),
                    ));
                };
                soup.push([a, b, c]);
                facet = None;
            }
            ("solid" | "endsolid" | "facet", Some(_)) => {
                return Err(parse_error(
                    path,
                    ln,
                    format!("`{keyword}` inside a facet (missing `endfacet`)"),
                ));
            }
            ("outer" | "endloop" | "vertex" | "endfacet", None) => {
                return Err(parse_error(
                    path,
                    ln,
                    format!("`{keyword}` outside a facet"),
                ));
            }
            _ => {
                return Err(parse_error(
                    path,
                    ln,
                    format!("unexpected `{keyword}`: not an ASCII STL keyword"),
                ));
            }
        }
    }
    if facet.is_some() {
        return Err(parse_error(
            path,
            last_line,
            "the file ends inside a facet".to_string(),
        ));
    }
    Ok(soup)
}

/// One corner of an OBJ face: the index as written and the 0-based vertex it resolves to.
struct ObjCorner {
    written: i64,
    vertex: usize,
}

fn parse_obj(path: &Path, text: &str, scale: f64) -> Result<Soup, MeshError> {
    let mut vertices: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<(usize, Vec<ObjCorner>)> = Vec::new();
    let mut other_records = false;
    for (i, line) in text.lines().enumerate() {
        let ln = i + 1;
        let content = line.split('#').next().unwrap_or_default();
        let mut tokens = content.split_ascii_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" => {
                let mut raw = [0.0; 3];
                for x in &mut raw {
                    let Some(tok) = tokens.next() else {
                        return Err(parse_error(path, ln, "`v` needs 3 coordinates".to_string()));
                    };
                    *x = tok
                        .parse()
                        .map_err(|_| parse_error(path, ln, format!("malformed number `{tok}`")))?;
                }
                // a 4th value (weight) or vertex colours are ignored
                vertices.push(scaled_point(path, raw, scale, || format!("line {ln}"))?);
            }
            "f" => {
                let mut corners = Vec::new();
                for tok in tokens {
                    let index = tok.split('/').next().unwrap_or_default();
                    let written: i64 = index.parse().map_err(|_| {
                        parse_error(path, ln, format!("malformed face vertex `{tok}`"))
                    })?;
                    let out_of_range = |available: usize| MeshError::IndexOutOfRange {
                        path: path.to_path_buf(),
                        line: ln,
                        index: written,
                        vertices: available,
                    };
                    let vertex = if written > 0 {
                        // checked against all vertices once the file is read
                        usize::try_from(written - 1).map_err(|_| out_of_range(vertices.len()))?
                    } else {
                        // negative: relative to the vertices so far (-1 is the last); 0 is invalid
                        let back = usize::try_from(written.unsigned_abs())
                            .map_err(|_| out_of_range(vertices.len()))?;
                        if written == 0 || back > vertices.len() {
                            return Err(out_of_range(vertices.len()));
                        }
                        vertices.len() - back
                    };
                    corners.push(ObjCorner { written, vertex });
                }
                if corners.len() < 3 {
                    return Err(parse_error(
                        path,
                        ln,
                        format!("a face needs at least 3 vertices, found {}", corners.len()),
                    ));
                }
                faces.push((ln, corners));
            }
            _ => other_records = true,
        }
    }
    if vertices.is_empty() && faces.is_empty() && other_records {
        return Err(not_a_mesh(
            path,
            "no `v` or `f` records of a Wavefront OBJ file".to_string(),
        ));
    }
    let mut soup = Vec::new();
    for (line, corners) in &faces {
        let mut points = Vec::with_capacity(corners.len());
        for c in corners {
            let Some(p) = vertices.get(c.vertex) else {
                return Err(MeshError::IndexOutOfRange {
                    path: path.to_path_buf(),
                    line: *line,
                    index: c.written,
                    vertices: vertices.len(),
                });
            };
            points.push(*p);
        }
        // fan triangulation around the first corner
        if let Some((&first, rest)) = points.split_first() {
            for pair in rest.windows(2) {
                if let [b, c] = pair {
                    soup.push([first, *b, *c]);
                }
            }
        }
    }
    Ok(soup)
}

//! Triangle-mesh walls: their prepared geometry, the closest point on a triangle, and the
//! resolution of one sphere against a group of triangles of one mesh.

use crate::geometry::TriMesh;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

type V3 = Vector3<f64>;

/// A triangle mesh prepared for contact: welded vertices, per-edge and per-vertex incidence
/// (for the local-minimum rule) and a static bucket grid of triangles (for candidate search),
/// all in the wall's reference frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshGeom {
    /// wall the mesh belongs to
    pub wall: u16,
    /// vertex positions [m]
    pub vertices: Vec<V3>,
    /// triangles (vertex indices, counter-clockwise seen from the normal side)
    pub triangles: Vec<[u32; 3]>,
    /// unit normal of each triangle (right-hand rule)
    pub normals: Vec<V3>,
    /// edge ids of each triangle's edges (v0v1, v1v2, v2v0)
    pub tri_edges: Vec<[u32; 3]>,
    /// number of triangles using each edge
    pub edge_uses: Vec<u32>,
    /// number of triangles using each vertex
    pub vertex_uses: Vec<u32>,
    /// first primitive index of this mesh's triangles in [`WallSet::prims`]
    pub first_prim: u32,
    /// bucket size of the triangle grid [m]
    pub cell: f64,
    /// triangles near each bucket (keys: integer cell coordinates)
    pub buckets: HashMap<[i32; 3], Vec<u32>>,
    /// the cells the buckets cover (lowest and highest cell, inclusive) when the index holds
    /// only part of the mesh ([`MeshGeom::index_within`]: a rank of a decomposed run keeps the
    /// buckets about its own box); `None` when it covers the whole mesh. A query reaching
    /// outside these cells is answered by a scan over all triangles, so it is never wrong.
    #[serde(default)]
    pub indexed: Option<([i32; 3], [i32; 3])>,
    /// lower corner of the mesh's bounding box [m]
    #[serde(default)]
    pub lo: V3,
    /// upper corner of the mesh's bounding box [m]
    #[serde(default)]
    pub hi: V3,
}

/// Where on a triangle its closest point to a query point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Feature {
    /// the interior
    Face,
    /// edge k (0: v0v1, 1: v1v2, 2: v2v0)
    Edge(u8),
    /// vertex k
    Vertex(u8),
}

/// Closest point of triangle `(a, b, c)` to `p` [m] and the feature it lies on, by the Voronoi
/// regions of the triangle's vertices, edges and face (Ericson, *Real-Time Collision
/// Detection*, 2005, §5.1.5). A point within a relative `1e-12` of an edge's region boundary
/// counts as on the edge, so two coplanar triangles never both report the same point as their
/// face (the resolution rule then keeps one contact).
pub fn closest_on_triangle(p: V3, a: V3, b: V3, c: V3) -> (V3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex(1));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex(2));
    }
    // barycentric numerators; their sum is |ab × ac|²
    let vc = d1 * d4 - d3 * d2;
    let vb = d5 * d2 - d1 * d6;
    let va = d3 * d6 - d5 * d4;
    let tol = 1e-12 * (va + vb + vc).abs();
    if vc <= tol && d1 >= 0.0 && d3 <= 0.0 {
        let s = (d1 / (d1 - d3)).clamp(0.0, 1.0);
        return (a + ab * s, Feature::Edge(0));
    }
    if vb <= tol && d2 >= 0.0 && d6 <= 0.0 {
        let s = (d2 / (d2 - d6)).clamp(0.0, 1.0);
        return (a + ac * s, Feature::Edge(2));
    }
    if va <= tol && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let s = ((d4 - d3) / ((d4 - d3) + (d5 - d6))).clamp(0.0, 1.0);
        return (b + (c - b) * s, Feature::Edge(1));
    }
    let den = 1.0 / (va + vb + vc);
    (a + ab * (vb * den) + ac * (vc * den), Feature::Face)
}

/// A candidate's claim in the mesh resolution: the feature of its triangle closest to the
/// sphere centre.
#[derive(Clone, Copy, Debug)]
pub struct Claim {
    /// candidate entry index
    pub entry: usize,
    /// triangle index in the mesh
    pub tri: u32,
    /// feature key: (0, triangle) face, (1, edge id) edge, (2, vertex id) vertex
    pub key: (u8, u32),
    /// closest point, reference frame [m]
    pub point: V3,
    /// true when this claim is a contact the resolution keeps
    pub keep: bool,
}

/// Resolves the contacts of one sphere (centre `x` [m], radius `r` [m], reference frame) with
/// the triangles of entries `range` of one mesh into `claims` (kept claims have `keep`).
///
/// The contacts are the local minima of the distance from the centre to the surface. A
/// triangle whose closest point is inside its face is always one. A closest point on an edge
/// is a minimum over the surface only when *every* triangle sharing that edge finds the same
/// edge as its closest feature (otherwise some neighbour's face is closer nearby), and a
/// vertex only when every triangle using it finds that vertex. Each such feature gives exactly
/// one contact, held by its first claimant. This removes the double counting where a sphere
/// touches several triangles of one flat or convex surface, keeps both contacts in a concave
/// corner, and makes the force continuous across a flat shared edge (the face point and the
/// edge point coincide there).
pub fn resolve_mesh_group(
    m: &MeshGeom,
    pairs: &[(u32, u32)],
    range: std::ops::Range<usize>,
    x: V3,
    r: f64,
    claims: &mut Vec<Claim>,
) {
    claims.clear();
    for e in range {
        let tri = pairs[e].1 - m.first_prim;
        let (cp, f) = m.closest(tri, x);
        if (x - cp).norm() >= r {
            continue;
        }
        let t = m.triangles[tri as usize];
        let key = match f {
            Feature::Face => (0, tri),
            Feature::Edge(k) => (1, m.tri_edges[tri as usize][k as usize]),
            Feature::Vertex(k) => (2, t[k as usize]),
        };
        claims.push(Claim {
            entry: e,
            tri,
            key,
            point: cp,
            keep: false,
        });
    }
    // group by feature (stable: first claimant first)
    claims.sort_by_key(|c| (c.key, c.entry));
    let mut s = 0;
    while s < claims.len() {
        let mut e = s + 1;
        while e < claims.len() && claims[e].key == claims[s].key {
            e += 1;
        }
        let count = e - s;
        let needed = match claims[s].key.0 {
            0 => 1,
            1 => m.edge_uses[claims[s].key.1 as usize] as usize,
            _ => m.vertex_uses[claims[s].key.1 as usize] as usize,
        };
        if count >= needed {
            claims[s].keep = true;
        }
        s = e;
    }
    claims.sort_by_key(|c| c.entry);
}

impl MeshGeom {
    /// Prepares `mesh` for wall `wall`, its triangles starting at primitive `first_prim`.
    pub fn new(wall: u16, mesh: &TriMesh, first_prim: u32) -> Self {
        let vertices: Vec<V3> = mesh
            .vertices
            .iter()
            .map(|v| V3::new(v[0], v[1], v[2]))
            .collect();
        let triangles = mesh.triangles.clone();
        let normals = mesh
            .normals()
            .iter()
            .map(|n| V3::new(n[0], n[1], n[2]))
            .collect();
        let (tri_edges, edge_uses) = mesh.edge_ids();
        let mut vertex_uses = vec![0u32; vertices.len()];
        for &v in triangles.iter().flatten() {
            if let Some(u) = vertex_uses.get_mut(v as usize) {
                *u += 1;
            }
        }
        // bucket grid: cell about the mean edge length, but at least 16 and at most ~128
        // cells along the box (a box of a few large triangles still gets a grid that tells
        // its faces apart)
        let mut lo = V3::repeat(f64::INFINITY);
        let mut hi = V3::repeat(f64::NEG_INFINITY);
        let mut edge_sum = 0.0;
        for t in &triangles {
            for k in 0..3 {
                let p = vertices[t[k] as usize];
                lo = lo.inf(&p);
                hi = hi.sup(&p);
                edge_sum += (vertices[t[(k + 1) % 3] as usize] - p).norm();
            }
        }
        let mean_edge = edge_sum / (3 * triangles.len().max(1)) as f64;
        let span = (hi - lo).max();
        let cell = mean_edge
            .min(span / 16.0)
            .max(span / 128.0)
            .max(f64::MIN_POSITIVE);
        let mut g = Self {
            wall,
            vertices,
            triangles,
            normals,
            tri_edges,
            edge_uses,
            vertex_uses,
            first_prim,
            cell,
            buckets: HashMap::new(),
            indexed: None,
            lo,
            hi,
        };
        g.fill_buckets(None);
        g
    }

    /// Rebuilds the bucket grid over the whole mesh (undoes [`MeshGeom::index_within`]).
    pub fn index_all(&mut self) {
        if self.indexed.is_some() {
            self.fill_buckets(None);
        }
    }

    /// Rebuilds the bucket grid over the cells that meet the box `lo`–`hi` [m] (reference
    /// frame) only: the index of a rank that handles the particles of that box. Queries there
    /// cost what they cost over the whole index; a query reaching beyond it scans all triangles
    /// (correct, slow). The triangles themselves stay (their incidence decides contacts). An
    /// empty box (`lo > hi` on some axis) keeps no bucket ([`MeshGeom::index_nothing`]).
    pub fn index_within(&mut self, lo: V3, hi: V3) {
        if (0..3).any(|a| lo[a] > hi[a]) {
            self.index_nothing();
            return;
        }
        let (m0, m1) = (self.cell_of(self.lo), self.cell_of(self.hi));
        let (b0, b1) = (self.cell_of(lo), self.cell_of(hi));
        let c0: [i32; 3] = std::array::from_fn(|a| b0[a].max(m0[a]));
        let c1: [i32; 3] = std::array::from_fn(|a| b1[a].min(m1[a]));
        if (0..3).all(|a| c0[a] <= m0[a] && c1[a] >= m1[a]) {
            // the box holds the whole mesh
            self.index_all();
        } else {
            self.fill_buckets(Some((c0, c1)));
        }
    }

    /// Keeps no bucket: every query scans all triangles (a rank whose box does not come near
    /// the mesh, where such queries do not happen).
    pub fn index_nothing(&mut self) {
        self.buckets.clear();
        // an empty cell range: every query reaches beyond it
        self.indexed = Some(([0; 3], [-1; 3]));
    }

    /// Fills the buckets of the cells in `range` (all when `None`) with the triangles that come
    /// within half a cell diagonal of the cell's centre.
    fn fill_buckets(&mut self, range: Option<([i32; 3], [i32; 3])>) {
        self.buckets.clear();
        self.indexed = range;
        let cell = self.cell;
        let half_diag = 0.5 * 3f64.sqrt() * cell;
        for ti in 0..self.triangles.len() as u32 {
            let t = self.triangles[ti as usize];
            let p = t.map(|v| self.vertices[v as usize]);
            let tlo = p[0].inf(&p[1]).inf(&p[2]);
            let thi = p[0].sup(&p[1]).sup(&p[2]);
            let mut c0 = self.cell_of(tlo);
            let mut c1 = self.cell_of(thi);
            if let Some((r0, r1)) = range {
                c0 = std::array::from_fn(|a| c0[a].max(r0[a]));
                c1 = std::array::from_fn(|a| c1[a].min(r1[a]));
            }
            for i in c0[0]..=c1[0] {
                for j in c0[1]..=c1[1] {
                    for k in c0[2]..=c1[2] {
                        let centre = V3::new(
                            (i as f64 + 0.5) * cell,
                            (j as f64 + 0.5) * cell,
                            (k as f64 + 0.5) * cell,
                        );
                        let (cp, _) = closest_on_triangle(centre, p[0], p[1], p[2]);
                        if (centre - cp).norm() <= half_diag {
                            self.buckets.entry([i, j, k]).or_default().push(ti);
                        }
                    }
                }
            }
        }
    }

    /// Number of triangle entries in the bucket grid (the index's size).
    pub fn index_entries(&self) -> usize {
        self.buckets.values().map(Vec::len).sum()
    }

    fn cell_of(&self, x: V3) -> [i32; 3] {
        let c = |v: f64| (v / self.cell).floor().clamp(-1e9, 1e9) as i32;
        [c(x.x), c(x.y), c(x.z)]
    }

    /// Triangles that may lie within `reach` [m] of `x` (a superset), sorted, into `out`.
    pub fn near(&self, x: V3, reach: f64, out: &mut Vec<u32>) {
        out.clear();
        // far from the whole mesh: nothing (a point outside the box grown by `reach`)
        let r = V3::repeat(reach);
        if (x - self.hi - r).max() > 0.0 || (self.lo - r - x).max() > 0.0 {
            return;
        }
        // the query box clamped to the mesh's own cells: a huge reach (a skin of 1e4 m) visits
        // no more cells than the mesh has, and the count cannot overflow
        let (m0, m1) = (self.cell_of(self.lo), self.cell_of(self.hi));
        let q0 = self.cell_of(x - V3::repeat(reach));
        let q1 = self.cell_of(x + V3::repeat(reach));
        let c0: [i32; 3] = std::array::from_fn(|a| q0[a].max(m0[a]));
        let c1: [i32; 3] = std::array::from_fn(|a| q1[a].min(m1[a]));
        if let Some((r0, r1)) = self.indexed {
            if (0..3).any(|a| c0[a] < r0[a] || c1[a] > r1[a]) {
                // beyond the cells this index holds: every triangle whose box comes within
                // `reach`
                for (ti, t) in self.triangles.iter().enumerate() {
                    let p = t.map(|v| self.vertices[v as usize]);
                    let tlo = p[0].inf(&p[1]).inf(&p[2]) - r;
                    let thi = p[0].sup(&p[1]).sup(&p[2]) + r;
                    if (x - thi).max() <= 0.0 && (tlo - x).max() <= 0.0 {
                        out.push(ti as u32);
                    }
                }
                return;
            }
        }
        let cells = (0..3).fold(1i64, |n, a| {
            n.saturating_mul((i64::from(c1[a]) - i64::from(c0[a]) + 1).max(0))
        });
        if cells > self.buckets.len() as i64 {
            for b in self.buckets.values() {
                out.extend_from_slice(b);
            }
        } else {
            for i in c0[0]..=c1[0] {
                for j in c0[1]..=c1[1] {
                    for k in c0[2]..=c1[2] {
                        if let Some(b) = self.buckets.get(&[i, j, k]) {
                            out.extend_from_slice(b);
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }

    /// Closest point of triangle `tri` to `x` [m] and its feature.
    #[inline]
    pub fn closest(&self, tri: u32, x: V3) -> (V3, Feature) {
        let t = self.triangles[tri as usize];
        closest_on_triangle(
            x,
            self.vertices[t[0] as usize],
            self.vertices[t[1] as usize],
            self.vertices[t[2] as usize],
        )
    }

    /// Unit normal of triangle `tri` (right-hand rule).
    #[inline]
    pub fn normal(&self, tri: u32) -> V3 {
        self.normals[tri as usize]
    }

    /// True when triangles `a` and `b` share a vertex.
    pub fn share_vertex(&self, a: u32, b: u32) -> bool {
        match (
            self.triangles.get(a as usize),
            self.triangles.get(b as usize),
        ) {
            (Some(ta), Some(tb)) => ta.iter().any(|v| tb.contains(v)),
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_reach_visits_only_the_meshs_own_cells_and_finds_every_triangle() {
        // two triangles of a 1 m square; reaches up to 1e300 m (a skin of 1e4 m or a huge
        // particle) once overflowed the cell count and looped over ~10^19 cells
        let mesh = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        };
        let m = MeshGeom::new(0, &mesh, 0);
        // on a thread, so that a regression fails here instead of hanging the test run
        let (tx, rx) = std::sync::mpsc::channel();
        let probe = m.clone();
        std::thread::spawn(move || {
            let mut out = Vec::new();
            for reach in [1e4, 1e9, 1e300] {
                probe.near(V3::new(0.5, 0.5, 0.1), reach, &mut out);
                let _ = tx.send((reach, out.clone()));
            }
        });
        for reach in [1e4, 1e9, 1e300] {
            let got = rx.recv_timeout(std::time::Duration::from_secs(30));
            assert_eq!(got, Ok((reach, vec![0, 1])), "reach {reach}");
        }
        let mut out = Vec::new();
        // a small reach far from the mesh still finds nothing
        m.near(V3::new(5.0, 5.0, 5.0), 0.1, &mut out);
        assert!(out.is_empty());
    }

    /// A 1 m × 1 m square of 20 × 20 × 2 triangles at z = 0.
    fn grid_mesh() -> TriMesh {
        let n = 20u32;
        let mut vertices = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                vertices.push([
                    f64::from(i) / f64::from(n),
                    f64::from(j) / f64::from(n),
                    0.0,
                ]);
            }
        }
        let at = |i: u32, j: u32| j * (n + 1) + i;
        let mut triangles = Vec::new();
        for j in 0..n {
            for i in 0..n {
                triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        TriMesh {
            vertices,
            triangles,
        }
    }

    #[test]
    fn a_partial_index_answers_as_the_whole_one_inside_its_box_and_by_a_scan_beyond() {
        let whole = MeshGeom::new(0, &grid_mesh(), 0);
        let mut part = whole.clone();
        part.index_within(V3::new(-1.0, -1.0, -1.0), V3::new(0.3, 2.0, 1.0));
        // the part holds the buckets of the cells up to x = 0.3 m: about a third
        let (n_whole, n_part) = (whole.index_entries(), part.index_entries());
        assert!(
            n_part * 2 < n_whole && n_part > 0,
            "{n_part} of {n_whole} entries"
        );
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let reach = 0.04;
        for k in 0..200 {
            // points over the square and beyond its x range, some off its plane
            let x = V3::new(
                -0.1 + 1.2 * f64::from(k) / 199.0,
                (f64::from(k) * 0.37).fract(),
                0.03 * (f64::from(k) * 0.11).sin(),
            );
            whole.near(x, reach, &mut a);
            part.near(x, reach, &mut b);
            if x.x + reach < 0.25 {
                // well inside the part's cells: the same answer as the whole index
                assert_eq!(a, b, "at {x:?}");
            }
            // everywhere: every triangle within reach is a candidate (beyond the cells, the
            // scan finds them)
            for t in 0..whole.triangles.len() as u32 {
                if (x - whole.closest(t, x).0).norm() < reach {
                    assert!(b.binary_search(&t).is_ok(), "triangle {t} missed at {x:?}");
                }
            }
        }
        // back to the whole mesh: the very index a fresh build gives
        part.index_all();
        assert_eq!(part, whole);
        // an empty box: no buckets, and the scan still finds the triangles
        part.index_within(V3::repeat(1.0), V3::repeat(0.0));
        assert_eq!(part.index_entries(), 0);
        part.near(V3::new(0.5, 0.5, 0.01), reach, &mut b);
        assert!(!b.is_empty());
    }
}

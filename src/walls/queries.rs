//! Geometric queries of the wall set: closest points, distances, contact candidates and their
//! resolution, surface triangles for output.

use super::*;
use crate::math::Space;
use nalgebra::Vector3;

use super::set::unit_or;

type V3 = Vector3<f64>;

/// Closest point on the meridian segment `a`–`b` to `q` in the (ρ, z) half-plane, and whether
/// it lies strictly inside the segment.
fn closest_on_segment2(q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> ([f64; 2], bool) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let s = ((q[0] - a[0]) * d[0] + (q[1] - a[1]) * d[1]) / l2;
    if s <= 0.0 {
        (a, false)
    } else if s >= 1.0 {
        (b, false)
    } else {
        ([a[0] + s * d[0], a[1] + s * d[1]], true)
    }
}

/// Geometry of a contact in the reference frame: closest point [m], unit normal from the wall
/// towards the particle centre, and (signed) distance of the centre from the surface [m].
#[derive(Clone, Copy, Debug)]
pub struct Closest {
    /// closest point on the surface [m]
    pub point: V3,
    /// unit normal from the surface towards the particle centre
    pub normal: V3,
    /// distance of the centre from the surface along `normal` [m] (negative: past a
    /// one-sided surface)
    pub distance: f64,
}

impl WallSet {
    /// Closest point of primitive `prim` to reference-frame point `x` [m].
    pub fn closest(&self, prim: &Prim, x: V3) -> Closest {
        match *prim {
            Prim::Plane { point, normal } => {
                let d = (x - point).dot(&normal);
                Closest {
                    point: x - normal * d,
                    normal,
                    distance: d,
                }
            }
            Prim::Rect {
                center,
                u,
                v,
                half_u,
                half_v,
            } => {
                let r = x - center;
                let s = r.dot(&u).clamp(-half_u, half_u);
                let t = if half_v.is_finite() {
                    r.dot(&v).clamp(-half_v, half_v)
                } else {
                    r.dot(&v)
                };
                let cp = center + u * s + v * t;
                let (n, d) = unit_or(x - cp, u.cross(&v));
                Closest {
                    point: cp,
                    normal: n,
                    distance: d,
                }
            }
            Prim::Revolved {
                origin,
                axis,
                e1,
                a,
                b,
                side,
            } => {
                let w = x - origin;
                let z = w.dot(&axis);
                let radial = w - axis * z;
                let (er, rho) = unit_or(radial, e1);
                let (q, interior) = closest_on_segment2([rho, z], a, b);
                let cp = origin + axis * q[1] + er * q[0];
                if interior && side != Side::Both {
                    // one-sided face: signed distance along the meridian normal
                    let t = [b[0] - a[0], b[1] - a[1]];
                    let l = (t[0] * t[0] + t[1] * t[1]).sqrt();
                    let mut nm = [t[1] / l, -t[0] / l];
                    let towards_axis = side == Side::Inside;
                    if (nm[0] < 0.0) != towards_axis {
                        nm = [-nm[0], -nm[1]];
                    }
                    let d = (rho - q[0]) * nm[0] + (z - q[1]) * nm[1];
                    return Closest {
                        point: cp,
                        normal: er * nm[0] + axis * nm[1],
                        distance: d,
                    };
                }
                let (n, d) = unit_or(x - cp, V3::zeros());
                // a centre exactly on the surface: the meridian normal
                let n = if d > 0.0 {
                    n
                } else {
                    let t = [b[0] - a[0], b[1] - a[1]];
                    let l = (t[0] * t[0] + t[1] * t[1]).sqrt().max(f64::MIN_POSITIVE);
                    er * (t[1] / l) - axis * (t[0] / l)
                };
                Closest {
                    point: cp,
                    normal: n,
                    distance: d,
                }
            }
            Prim::Capsule { a, b, radius } => {
                let ab = b - a;
                let l2 = ab.norm_squared();
                let s = if l2 > 0.0 {
                    ((x - a).dot(&ab) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let c = a + ab * s;
                let fallback = if l2 > 0.0 {
                    let t = if ab.x.abs() < 0.9 * l2.sqrt() {
                        V3::x()
                    } else {
                        V3::y()
                    };
                    (t - ab * (t.dot(&ab) / l2)).normalize()
                } else {
                    V3::z()
                };
                let (n, d) = unit_or(x - c, fallback);
                Closest {
                    point: c + n * radius,
                    normal: n,
                    distance: d - radius,
                }
            }
            Prim::Triangle { mesh, tri } => {
                let m = &self.meshes[mesh as usize];
                let (cp, _) = m.closest(tri, x);
                let (n, d) = unit_or(x - cp, m.normal(tri));
                Closest {
                    point: cp,
                    normal: n,
                    distance: d,
                }
            }
        }
    }

    /// Calls `found` with every primitive closer than `reach` [m] to world point `x` [m]
    /// (signed distance for one-sided primitives); `scratch` is reused between calls.
    pub fn within(&self, x: V3, reach: f64, scratch: &mut Vec<u32>, mut found: impl FnMut(u32)) {
        for (pi, pe) in (0u32..).zip(&self.prims) {
            if matches!(pe.prim, Prim::Triangle { .. }) {
                continue;
            }
            let xb = self.walls[pe.wall as usize].pose.to_body(x);
            if self.closest(&pe.prim, xb).distance < reach {
                found(pi);
            }
        }
        for m in &self.meshes {
            let xb = self.walls[m.wall as usize].pose.to_body(x);
            m.near(xb, reach, scratch);
            for &t in scratch.iter() {
                if (xb - m.closest(t, xb).0).norm() < reach {
                    found(m.first_prim + t);
                }
            }
        }
    }

    /// True when a sphere of radius `r` [m] centred at world point `x` [m] touches no wall
    /// (where a pouring source may place a particle).
    pub fn clear_of(&self, x: V3, r: f64) -> bool {
        let mut touches = false;
        self.within(x, r, &mut Vec::new(), |_| touches = true);
        !touches
    }

    /// Wall candidates of particles at world positions `pos` [m] with radii `rad` [m]: every
    /// (particle slot, primitive) whose distance is below `r + skin`, sorted. With `threads` > 1
    /// the particles are searched in fixed blocks whose sorted lists are joined in block order:
    /// the serial list exactly.
    pub fn candidates(
        &self,
        pos: &[V3],
        rad: &[f64],
        skin: f64,
        threads: usize,
        out: &mut Vec<(u32, u32)>,
    ) {
        out.clear();
        let bounds = crate::math::row_blocks(pos.len(), threads, crate::math::PARALLEL_CONTACTS);
        let mut parts: Vec<Vec<(u32, u32)>> = vec![Vec::new(); bounds.len() - 1];
        if let Some(first) = parts.first_mut() {
            // the serial search writes straight into `out` (its capacity is reused)
            std::mem::swap(first, out);
        }
        crate::math::for_blocks(&bounds, &mut parts, |rows, part| {
            let mut scratch = Vec::new();
            for i in rows {
                self.within(pos[i], rad[i] + skin, &mut scratch, |pi| {
                    part.push((i as u32, pi))
                });
            }
            part.sort_unstable();
        });
        let mut parts = parts.into_iter();
        if let Some(first) = parts.next() {
            *out = first;
        }
        for part in parts {
            out.extend(part);
        }
    }

    /// Resolves the contacts of the candidate list `pairs` (sorted (particle, primitive)) for
    /// particles at `pos` [m] with radii `rad` [m] into `hits` (in entry order). `touching`
    /// tells which entries were in contact at the previous evaluation (for the mesh history
    /// hand-over); `scratch` is reused between calls.
    ///
    /// With `threads` > 1 the entries are resolved in fixed blocks that never cut one
    /// particle's entries ([`crate::math::align_blocks`]), each into its own part of `parts`,
    /// joined in block order: the serial hits exactly.
    #[allow(clippy::too_many_arguments)]
    pub fn resolve<S: Space>(
        &self,
        pairs: &[(u32, u32)],
        pos: &[S::V],
        rad: &[f64],
        touching: &(dyn Fn(usize) -> bool + Sync),
        threads: usize,
        hits: &mut Vec<WallHit>,
        parts: &mut Vec<(Vec<WallHit>, Vec<Claim>)>,
    ) {
        hits.clear();
        let mut bounds =
            crate::math::row_blocks(pairs.len(), threads, crate::math::PARALLEL_CONTACTS);
        crate::math::align_blocks(&mut bounds, pairs.len(), |k| pairs[k].0 == pairs[k - 1].0);
        parts.resize_with(bounds.len() - 1, Default::default);
        if let Some(first) = parts.first_mut() {
            std::mem::swap(&mut first.0, hits);
        }
        crate::math::for_blocks(&bounds, parts, |rows, (part, scratch)| {
            part.clear();
            self.resolve_rows::<S>(pairs, rows, pos, rad, touching, part, scratch);
        });
        if let Some(first) = parts.first_mut() {
            std::mem::swap(&mut first.0, hits);
        }
        for (part, _) in parts.iter().skip(1) {
            hits.extend_from_slice(part);
        }
    }

    /// [`WallSet::resolve`] of the entries `rows` of `pairs` (whole runs of one particle's
    /// entries) into `hits`.
    #[allow(clippy::too_many_arguments)]
    fn resolve_rows<S: Space>(
        &self,
        pairs: &[(u32, u32)],
        rows: std::ops::Range<usize>,
        pos: &[S::V],
        rad: &[f64],
        touching: &(dyn Fn(usize) -> bool + Sync),
        hits: &mut Vec<WallHit>,
        scratch: &mut Vec<Claim>,
    ) {
        let mut k = rows.start;
        while k < rows.end {
            let (i, pi) = pairs[k];
            let pe = &self.prims[pi as usize];
            let wall = &self.walls[pe.wall as usize];
            let x = S::to_3(pos[i as usize]);
            let r = rad[i as usize];
            if let Prim::Triangle { mesh, .. } = pe.prim {
                // the run of entries of this particle on this mesh
                let mut end = k + 1;
                while end < rows.end
                    && pairs[end].0 == i
                    && matches!(self.prims[pairs[end].1 as usize].prim,
                        Prim::Triangle { mesh: m2, .. } if m2 == mesh)
                {
                    end += 1;
                }
                let m = &self.meshes[mesh as usize];
                let xb = wall.pose.to_body(x);
                resolve_mesh_group(m, pairs, k..end, xb, r, scratch);
                let first_hit = hits.len();
                for c in scratch.iter().filter(|c| c.keep) {
                    let (n_b, d) = unit_or(xb - c.point, m.normal(c.tri));
                    hits.push(self.hit(wall, pe.wall, c.entry, i, c.point, n_b, r - d));
                }
                // hand the history of a released entry to a new contact next to it
                for h in first_hit..hits.len() {
                    let e = hits[h].entry as usize;
                    if touching(e) {
                        continue;
                    }
                    let tri_of = |e: usize| match self.prims[pairs[e].1 as usize].prim {
                        Prim::Triangle { tri, .. } => Some(tri),
                        _ => None,
                    };
                    let Some(te) = tri_of(e) else { continue };
                    let from = (k..end).find(|&j| {
                        touching(j)
                            && !hits[first_hit..].iter().any(|x| x.entry == j as u32)
                            && !hits[first_hit..h]
                                .iter()
                                .any(|x| x.inherit == Some(j as u32))
                            && tri_of(j).is_some_and(|tj| m.share_vertex(te, tj))
                    });
                    hits[h].inherit = from.map(|j| j as u32);
                }
                k = end;
                continue;
            }
            let xb = wall.pose.to_body(x);
            let c = self.closest(&pe.prim, xb);
            if c.distance < r {
                let mut h = self.hit(wall, pe.wall, k, i, c.point, c.normal, r - c.distance);
                if let Prim::Capsule { a, b, radius } = pe.prim {
                    let ab = b - a;
                    let l2 = ab.norm_squared();
                    let s = if l2 > 0.0 {
                        (xb - a).dot(&ab) / l2
                    } else {
                        0.0
                    };
                    h.r_wall = radius;
                    h.cylindrical = s > 0.0 && s < 1.0;
                    h.r_eff = h.contact_radius(r);
                }
                hits.push(h);
            }
            k += 1;
        }
        for h in hits.iter_mut() {
            if h.r_eff.is_nan() {
                h.r_eff = rad[h.particle as usize];
            }
        }
    }

    /// A hit from reference-frame geometry.
    #[allow(clippy::too_many_arguments)]
    fn hit(
        &self,
        wall: &Wall,
        handle: u16,
        entry: usize,
        particle: u32,
        point_b: V3,
        normal_b: V3,
        delta: f64,
    ) -> WallHit {
        let pose = &wall.pose;
        let point = pose.to_world(point_b);
        let n_out = pose.rotation * normal_b; // wall → particle
        let body_velocity = pose.velocity_at(point);
        let sv = pose.rotation * wall.surface_velocity;
        let belt = sv - n_out * sv.dot(&n_out);
        WallHit {
            entry: entry as u32,
            particle,
            wall: handle,
            normal: -n_out,
            delta,
            point,
            body_velocity,
            surface_velocity: body_velocity + belt,
            inherit: None,
            r_eff: f64::NAN,
            r_wall: f64::INFINITY,
            cylindrical: false,
        }
    }

    /// The wall surfaces at the current pose as triangles (world frame), for output. A plane
    /// is drawn as the polygon its own wall's other planes cut out of it (a box face as that
    /// face of the box), and, where that leaves it unbounded (a floor, an incline), as its
    /// part inside the view box `view = (lo, hi)` [m] (the domain or what the particles
    /// occupy); 2-D segments are drawn as deep as the view, curved surfaces with `segments`
    /// facets around.
    pub fn surface_triangles(&self, view: (V3, V3), segments: usize) -> Vec<(u16, [V3; 3])> {
        let mut out = Vec::new();
        let segs = segments.max(3);
        let (vlo, vhi) = view;
        let plane_size = (vhi - vlo).norm().max(1e-9);
        for (pi, pe) in self.prims.iter().enumerate() {
            if let Prim::Plane { point, normal } = pe.prim {
                let pose = &self.walls[pe.wall as usize].pose;
                // the wall's other planes, in its reference frame
                let others: Vec<(V3, V3)> = self
                    .prims
                    .iter()
                    .enumerate()
                    .filter(|(pj, o)| *pj != pi && o.wall == pe.wall)
                    .filter_map(|(_, o)| match o.prim {
                        Prim::Plane { point, normal } => Some((point, normal)),
                        _ => None,
                    })
                    .collect();
                for t in plane_polygon(point, normal, &others, pose, view) {
                    out.push((pe.wall, t));
                }
                continue;
            }
            let pose = &self.walls[pe.wall as usize].pose;
            let mut quad = |c: V3, u: V3, v: V3, hu: f64, hv: f64| {
                let p = [
                    c - u * hu - v * hv,
                    c + u * hu - v * hv,
                    c + u * hu + v * hv,
                    c - u * hu + v * hv,
                ]
                .map(|q| pose.to_world(q));
                out.push((pe.wall, [p[0], p[1], p[2]]));
                out.push((pe.wall, [p[0], p[2], p[3]]));
            };
            match pe.prim {
                Prim::Plane { .. } => {}
                Prim::Rect {
                    center,
                    u,
                    v,
                    half_u,
                    half_v,
                } => {
                    let hv = if half_v.is_finite() {
                        half_v
                    } else {
                        0.5 * plane_size
                    };
                    quad(center, u, v, half_u, hv);
                }
                Prim::Revolved {
                    origin,
                    axis,
                    e1,
                    a,
                    b,
                    ..
                } => {
                    let e2 = axis.cross(&e1);
                    let at = |q: [f64; 2], phi: f64| {
                        pose.to_world(
                            origin + axis * q[1] + (e1 * phi.cos() + e2 * phi.sin()) * q[0],
                        )
                    };
                    for s in 0..segs {
                        let p0 = std::f64::consts::TAU * s as f64 / segs as f64;
                        let p1 = std::f64::consts::TAU * (s + 1) as f64 / segs as f64;
                        let q = [at(a, p0), at(a, p1), at(b, p1), at(b, p0)];
                        out.push((pe.wall, [q[0], q[1], q[2]]));
                        out.push((pe.wall, [q[0], q[2], q[3]]));
                    }
                }
                Prim::Capsule { a, b, radius } => {
                    // a latitude–longitude sphere split at the equator and stretched along
                    // the axis: hemispheres at the two ends joined by the cylinder
                    let ab = b - a;
                    let ax = if ab.norm() > 0.0 {
                        ab.normalize()
                    } else {
                        V3::z()
                    };
                    let trial = if ax.x.abs() < 0.9 { V3::x() } else { V3::y() };
                    let e1 = (trial - ax * trial.dot(&ax)).normalize();
                    let e2 = ax.cross(&e1);
                    let rings = segs / 2 + 1;
                    let at = |ring: usize, s: usize| {
                        // ring 0 .. rings: polar angle from the b pole to the a pole
                        let th = std::f64::consts::PI * ring as f64 / rings as f64;
                        let ph = std::f64::consts::TAU * s as f64 / segs as f64;
                        let base = if 2 * ring <= rings { b } else { a };
                        pose.to_world(
                            base + (ax * th.cos() + (e1 * ph.cos() + e2 * ph.sin()) * th.sin())
                                * radius,
                        )
                    };
                    for r in 0..rings {
                        for s in 0..segs {
                            let q = [at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s)];
                            out.push((pe.wall, [q[0], q[1], q[2]]));
                            out.push((pe.wall, [q[0], q[2], q[3]]));
                        }
                    }
                }
                Prim::Triangle { mesh, tri } => {
                    let m = &self.meshes[mesh as usize];
                    let t = m.triangles[tri as usize];
                    out.push((pe.wall, t.map(|v| pose.to_world(m.vertices[v as usize]))));
                }
            }
        }
        out
    }
}

/// Keeps the part of the convex polygon `poly` where `n · x ≥ d` (Sutherland & Hodgman 1974,
/// one clipping plane).
fn clip_polygon(poly: &[V3], n: V3, d: f64) -> Vec<V3> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for (k, &a) in poly.iter().enumerate() {
        let b = poly[(k + 1) % poly.len()];
        let (da, db) = (n.dot(&a) - d, n.dot(&b) - d);
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            out.push(a + (b - a) * (da / (da - db)));
        }
    }
    out
}

/// The triangles (world frame) of the one-sided plane through `point` with unit `normal` (in
/// the wall's reference frame) inside the half-spaces of `others` (the same wall's other
/// planes), and, when those leave it unbounded, inside the world box `view`.
fn plane_polygon(
    point: V3,
    normal: V3,
    others: &[(V3, V3)],
    pose: &Pose,
    view: (V3, V3),
) -> Vec<[V3; 3]> {
    let (vlo, vhi) = view;
    let trial = if normal.x.abs() < 0.9 {
        V3::x()
    } else {
        V3::y()
    };
    let u = (trial - normal * trial.dot(&normal)).normalize();
    let v = normal.cross(&u);
    let a = pose.to_body(0.5 * (vlo + vhi));
    let c = a - normal * (a - point).dot(&normal);
    // far larger than the view and any wall the view shows, so the clipping decides the shape
    let far = 1e3 * (vhi - vlo).norm().max(1e-9)
        + others
            .iter()
            .map(|(p, _)| (p - c).norm())
            .fold(0.0, f64::max);
    let mut poly = vec![
        c - u * far - v * far,
        c + u * far - v * far,
        c + u * far + v * far,
        c - u * far + v * far,
    ];
    for &(p, n) in others {
        poly = clip_polygon(&poly, n, n.dot(&p));
    }
    let bounded = poly.iter().all(|q| (q - c).norm() < 0.5 * far);
    let mut poly: Vec<V3> = poly.into_iter().map(|q| pose.to_world(q)).collect();
    if !bounded {
        // the view box, stretched to reach the plane (a floor just below the particles)
        let cw = pose.to_world(c);
        let (vlo, vhi) = (vlo.inf(&cw), vhi.sup(&cw));
        for k in 0..3 {
            let mut e = V3::zeros();
            e[k] = 1.0;
            poly = clip_polygon(&poly, e, vlo[k]);
            poly = clip_polygon(&poly, -e, -vhi[k]);
        }
    }
    if poly.len() < 3 {
        return Vec::new();
    }
    (1..poly.len() - 1)
        .map(|k| [poly[0], poly[k], poly[k + 1]])
        .collect()
}

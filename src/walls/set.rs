//! The wall set: insertion of walls and the motion of all of them (its geometric queries are in
//! `queries.rs`).

use super::*;
use crate::geometry::TriMesh;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

/// The walls of a scene.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct WallSet {
    /// walls in handle order
    pub walls: Vec<Wall>,
    /// primitives of all walls (mesh triangles contiguous per mesh)
    pub prims: Vec<PrimEntry>,
    /// meshes of mesh walls
    pub meshes: Vec<MeshGeom>,
    /// when `Some`, each force evaluation lists its particle–wall contacts here (cleared at
    /// the start of the evaluation); `None` (the default) costs nothing. Used by transports
    /// that publish contact forces (the ROS node); not part of a checkpoint.
    #[serde(skip)]
    pub contact_log: Option<Vec<WallContact>>,
}

/// One particle–wall contact of the last force evaluation, for publishing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    /// particle slot (index into the particle columns, not the stable id)
    pub particle: u32,
    /// wall handle
    pub wall: u16,
    /// contact point on the wall surface, world frame [m]
    pub point: V3,
    /// force the particle exerts on the wall, world frame [N] (normal, tangential and
    /// adhesive parts; rolling-resistance couples are not forces and are left out)
    pub force: V3,
    /// normal overlap [m] (negative for a liquid bridge across a gap)
    pub overlap: f64,
}

/// A resolved wall contact of one evaluation.
#[derive(Clone, Copy, Debug)]
pub struct WallHit {
    /// index of the candidate entry in the neighbour list's wall pairs
    pub entry: u32,
    /// particle slot
    pub particle: u32,
    /// wall handle
    pub wall: u16,
    /// unit normal from the particle centre towards the wall, world frame
    pub normal: V3,
    /// overlap [m]
    pub delta: f64,
    /// contact point on the wall surface, world frame [m]
    pub point: V3,
    /// velocity of the wall body at the contact point [m/s]
    pub body_velocity: V3,
    /// velocity of the wall surface material at the contact point (body + belt) [m/s]
    pub surface_velocity: V3,
    /// a released entry of the same mesh and particle whose contact history this new contact
    /// takes over
    pub inherit: Option<u32>,
    /// effective radius R* of the contact [m]: the particle radius on flat walls (planes,
    /// rectangles, triangles; revolved surfaces are taken as locally flat, as LIGGGHTS and
    /// EDEM do for their walls); on a capsule `rR/(r+R)` at its spherical ends and Hertz's
    /// equivalent radius `√(R'R'')` with `R' = rR/(r+R)`, `R'' = r` along its cylinder
    /// (Johnson, *Contact Mechanics*, 1985, §4.2)
    pub r_eff: f64,
    /// curvature radius of the wall at the contact [m] (infinite on flat walls)
    pub r_wall: f64,
    /// true when the wall is curved in one direction only there (a capsule's cylinder)
    pub cylindrical: bool,
}

impl WallHit {
    /// Effective radius of this contact for a particle of radius `r` [m] (see
    /// [`WallHit::r_eff`]).
    pub fn contact_radius(&self, r: f64) -> f64 {
        if self.r_wall.is_infinite() {
            return r;
        }
        let sphere = r * self.r_wall / (r + self.r_wall);
        if self.cylindrical {
            (sphere * r).sqrt()
        } else {
            sphere
        }
    }
}

/// Unit vector of `d`, or `fallback` when `d` is zero.
#[inline]
pub(super) fn unit_or(d: V3, fallback: V3) -> (V3, f64) {
    let l = d.norm();
    if l > 0.0 { (d / l, l) } else { (fallback, 0.0) }
}

impl WallSet {
    /// Adds a wall of `shape` (reference frame = its pose at t = 0) with material index
    /// `material`, motion and surface velocity [m/s].
    pub fn insert(
        &mut self,
        name: &str,
        material: u16,
        shape: Shape,
        motion: Motion,
        surface_velocity: V3,
    ) -> Result<WallHandle, WallError> {
        let h = u16::try_from(self.walls.len()).map_err(|_| WallError::TooMany)?;
        if self.walls.iter().any(|w| w.name == name) {
            return Err(WallError::DuplicateName(name.to_string()));
        }
        let pivot = match &motion {
            Motion::Fixed => V3::zeros(),
            Motion::Steady { pivot, .. }
            | Motion::Table { pivot, .. }
            | Motion::Driven { pivot, .. } => *pivot,
        };
        let sweep = self.push_prims(h, shape, &motion, pivot)?;
        if u32::try_from(self.prims.len()).is_err() {
            return Err(WallError::TooMany);
        }
        let mut pose = motion.pose(0.0, 0.0);
        pose.pivot = pivot;
        self.walls.push(Wall {
            name: name.to_string(),
            material,
            motion,
            surface_velocity,
            pose,
            extent: sweep.extent,
            sweep,
            force: V3::zeros(),
            torque: V3::zeros(),
            impulse: V3::zeros(),
            angular_impulse: V3::zeros(),
        });
        Ok(WallHandle(h))
    }

    /// Appends the primitives of wall `h` of `shape` moving by `motion` about `pivot` [m];
    /// returns what bounds its surface's motion when it turns (bounding box and extent about
    /// the pivot [m], infinite for planes, and its axis of symmetry).
    fn push_prims(
        &mut self,
        h: u16,
        shape: Shape,
        motion: &Motion,
        pivot: V3,
    ) -> Result<SweepBound, WallError> {
        let rotates = !motion.is_translation_only();
        let unbounded = || SweepBound::boxed(V3::zeros(), V3::zeros(), f64::INFINITY);
        Ok(match shape {
            Shape::Plane { point, normal } => {
                if rotates {
                    return Err(WallError::InfiniteRotation);
                }
                self.push_prim(
                    h,
                    Prim::Plane {
                        point,
                        normal: normal.normalize(),
                    },
                );
                unbounded()
            }
            Shape::Box { min, max, dim } => {
                if rotates {
                    return Err(WallError::InfiniteRotation);
                }
                for k in 0..dim {
                    let mut n = V3::zeros();
                    n[k] = 1.0;
                    self.push_prim(
                        h,
                        Prim::Plane {
                            point: min,
                            normal: n,
                        },
                    );
                    self.push_prim(
                        h,
                        Prim::Plane {
                            point: max,
                            normal: -n,
                        },
                    );
                }
                unbounded()
            }
            Shape::Rect {
                corner,
                edge_u,
                edge_v,
            } => self.push_rect(h, corner, edge_u, edge_v, pivot),
            Shape::Revolved {
                origin,
                axis,
                a,
                b,
                side,
            } => {
                let ax = axis.normalize();
                self.push_revolved(h, origin, ax, [a, b], side, pivot)
            }
            Shape::Capsule { a, b, radius } => {
                self.push_prim(h, Prim::Capsule { a, b, radius });
                let r = V3::repeat(radius);
                let (ya, yb) = (a - pivot, b - pivot);
                let mut sweep = SweepBound::boxed(
                    ya.inf(&yb) - r,
                    ya.sup(&yb) + r,
                    ya.norm().max(yb.norm()) + radius,
                );
                let along = yb - ya;
                sweep.symmetry = if along.norm() > 0.0 {
                    let dir = along.normalize();
                    Symmetry::Axis {
                        dir,
                        foot: ya - dir * ya.dot(&dir),
                        shell: 0.0,
                    }
                } else {
                    Symmetry::Point { centre: ya }
                };
                sweep
            }
            Shape::Mesh(mesh) => self.push_mesh(h, &mesh, pivot)?,
        })
    }

    fn push_prim(&mut self, wall: u16, prim: Prim) {
        self.prims.push(PrimEntry { wall, prim });
    }

    /// A finite rectangle (or a strip infinite along z without `edge_v`) of wall `h`; returns
    /// its sweep bound about `pivot` (a strip's box spans only its corner's z: it turns only
    /// about z).
    fn push_rect(
        &mut self,
        h: u16,
        corner: V3,
        edge_u: V3,
        edge_v: Option<V3>,
        pivot: V3,
    ) -> SweepBound {
        let (u, lu) = unit_or(edge_u, V3::x());
        let (v, lv, center) = match edge_v {
            Some(ev) => {
                let (v, lv) = unit_or(ev, V3::y());
                (v, lv, corner + edge_u * 0.5 + ev * 0.5)
            }
            None => (V3::z(), f64::INFINITY, corner + edge_u * 0.5),
        };
        let half_v = 0.5 * lv;
        let extent =
            (center - pivot).norm() + 0.5 * lu + if half_v.is_finite() { half_v } else { 0.0 };
        let ev = edge_v.unwrap_or_else(V3::zeros);
        let (mut lo, mut hi) = (corner - pivot, corner - pivot);
        for c in [edge_u, ev, edge_u + ev] {
            lo = lo.inf(&(corner + c - pivot));
            hi = hi.sup(&(corner + c - pivot));
        }
        self.push_prim(
            h,
            Prim::Rect {
                center,
                u,
                v,
                half_u: 0.5 * lu,
                half_v,
            },
        );
        SweepBound::boxed(lo, hi, extent)
    }

    /// A surface of revolution of wall `h` about the unit axis `ax` through `origin` [m], its
    /// meridian the segment `ab` in (ρ, z) [m]; returns its sweep bound about `pivot`: the
    /// box of the two end circles of the largest radius, and the axis of symmetry.
    fn push_revolved(
        &mut self,
        h: u16,
        origin: V3,
        ax: V3,
        [a, b]: [[f64; 2]; 2],
        side: Side,
        pivot: V3,
    ) -> SweepBound {
        // a unit vector perpendicular to the axis
        let trial = if ax.x.abs() < 0.9 { V3::x() } else { V3::y() };
        let e1 = (trial - ax * trial.dot(&ax)).normalize();
        let rmax = a[0].max(b[0]);
        let zmax = a[1].abs().max(b[1].abs());
        let extent = (origin - pivot).norm() + (rmax * rmax + zmax * zmax).sqrt();
        // a circle of radius rmax about the axis reaches rmax·√(1 − ax_k²) along axis k
        let half = V3::from_fn(|k, _| rmax * (1.0 - ax[k] * ax[k]).max(0.0).sqrt());
        let y0 = origin - pivot;
        let (ca, cb) = (y0 + ax * a[1], y0 + ax * b[1]);
        let foot = y0 - ax * y0.dot(&ax);
        let sweep = SweepBound {
            lo: ca.inf(&cb) - half,
            hi: ca.sup(&cb) + half,
            extent,
            symmetry: Symmetry::Axis {
                dir: ax,
                foot,
                shell: 0.0,
            },
        };
        self.push_prim(
            h,
            Prim::Revolved {
                origin,
                axis: ax,
                e1,
                a,
                b,
                side,
            },
        );
        sweep
    }

    /// The triangles of mesh wall `h`; returns its sweep bound about `pivot` (the vertices'
    /// box).
    fn push_mesh(&mut self, h: u16, mesh: &TriMesh, pivot: V3) -> Result<SweepBound, WallError> {
        if mesh.triangles.is_empty() {
            return Err(WallError::EmptyMesh);
        }
        let m = u32::try_from(self.meshes.len()).map_err(|_| WallError::TooMany)?;
        let first = u32::try_from(self.prims.len()).map_err(|_| WallError::TooMany)?;
        let geom = MeshGeom::new(h, mesh, first);
        let mut extent: f64 = 0.0;
        let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
        for v in &geom.vertices {
            extent = extent.max((v - pivot).norm());
            lo = lo.inf(&(v - pivot));
            hi = hi.sup(&(v - pivot));
        }
        for t in 0..geom.triangles.len() as u32 {
            self.push_prim(h, Prim::Triangle { mesh: m, tri: t });
        }
        self.meshes.push(geom);
        Ok(SweepBound::boxed(lo, hi, extent))
    }

    /// Gives wall `h` the pose `pose` at time `t` [s] (its displacement, rotation and rates;
    /// the pivot stays the wall's own); the wall then moves on with the pose's velocities
    /// ([`Motion::Driven`]). Returns how far any surface point of the wall jumped [m] from
    /// where its previous motion had put it (for the neighbour-list skin), or `None` for an
    /// unknown handle.
    pub fn drive(&mut self, h: WallHandle, t: f64, pose: Pose) -> Option<f64> {
        let w = self.walls.get_mut(h.0 as usize)?;
        let pivot = w.pose.pivot;
        let old = w.pose;
        w.motion = Motion::Driven {
            t0: t,
            displacement: pose.displacement,
            rotation: pose.rotation,
            velocity: pose.velocity,
            omega: pose.omega,
            pivot,
        };
        w.pose = Pose { pivot, ..pose };
        let shift = (w.pose.displacement - old.displacement).norm();
        Some(shift + w.sweep.turn(&old.rotation, &w.pose.rotation))
    }

    /// Adds `weight` [s] times each wall's current force and torque to its impulse sums
    /// (called by the pipeline with the integrator's kick weights).
    pub fn accumulate_impulses(&mut self, weight: f64) {
        for w in &mut self.walls {
            w.impulse += w.force * weight;
            w.angular_impulse += w.torque * weight;
        }
    }

    /// Zeroes every wall's impulse sums (start of a coupling window).
    pub fn clear_impulses(&mut self) {
        for w in &mut self.walls {
            w.impulse = V3::zeros();
            w.angular_impulse = V3::zeros();
        }
    }

    /// Moves every wall to its pose at time `t` [s] (the end of a step of `dt` [s]); returns a
    /// bound on how far any wall surface point moved in the step [m].
    pub fn advance(&mut self, t: f64, dt: f64) -> f64 {
        let mut max_move: f64 = 0.0;
        for w in &mut self.walls {
            if matches!(w.motion, Motion::Fixed) {
                continue;
            }
            let old = w.pose;
            w.pose = w.motion.pose(t, dt);
            let shift = (w.pose.displacement - old.displacement).norm();
            // (a translating wall has no turn; a rotating one is finite, see `insert`)
            let turn = if w.motion.is_translation_only() {
                0.0
            } else {
                w.sweep.turn(&old.rotation, &w.pose.rotation)
            };
            max_move = max_move.max(shift + turn);
        }
        max_move
    }

    /// Declares that wall `h` is (nearly) a surface of revolution about the axis through
    /// `point` along `dir` (reference frame [m]), within `shell` [m] of the true surface: a
    /// rapier cylinder drawn as a faceted mesh. The rebuild trigger then counts its spin about
    /// that axis as at most `shell`.
    pub fn declare_axis_symmetry(&mut self, h: WallHandle, point: V3, dir: V3, shell: f64) {
        let Some(w) = self.walls.get_mut(h.0 as usize) else {
            return;
        };
        let (dir, l) = unit_or(dir, V3::z());
        if l == 0.0 || !shell.is_finite() || shell < 0.0 {
            return;
        }
        let y = point - w.pose.pivot;
        w.sweep.symmetry = Symmetry::Axis {
            dir,
            foot: y - dir * y.dot(&dir),
            shell,
        };
    }

    /// Every wall's pose (pivot displacement [m], rotation) now: the reference of
    /// [`WallSet::moved_since`].
    pub fn poses(&self) -> impl Iterator<Item = (V3, UnitQuaternion<f64>)> + '_ {
        self.walls
            .iter()
            .map(|w| (w.pose.displacement, w.pose.rotation))
    }

    /// A bound on how far any wall surface moved since the walls had the poses `reference`
    /// ([`WallSet::poses`]) [m]; infinite when the walls are not those of the reference.
    pub fn moved_since(&self, reference: &[(V3, UnitQuaternion<f64>)]) -> f64 {
        if reference.len() != self.walls.len() {
            return f64::INFINITY;
        }
        let mut out: f64 = 0.0;
        for (w, (d, r)) in self.walls.iter().zip(reference) {
            if matches!(w.motion, Motion::Fixed) {
                continue;
            }
            let shift = (w.pose.displacement - d).norm();
            out = out.max(shift + w.sweep.turn(r, &w.pose.rotation));
        }
        out
    }

    /// Number of walls.
    pub fn len(&self) -> usize {
        self.walls.len()
    }

    /// True when the scene has no wall.
    pub fn is_empty(&self) -> bool {
        self.walls.is_empty()
    }

    /// Largest speed of any wall surface point [m/s].
    pub fn max_speed(&self) -> f64 {
        self.walls
            .iter()
            .map(|w| {
                let rot = if w.motion.is_translation_only() {
                    0.0
                } else {
                    w.pose.omega.norm() * w.extent
                };
                w.pose.velocity.norm() + rot
            })
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TriMesh;

    fn flat_square() -> TriMesh {
        // unit square in z = 0 split along its diagonal
        TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    fn hits_for(set: &WallSet, x: V3, r: f64) -> Vec<WallHit> {
        let mut pairs = Vec::new();
        set.candidates(&[x], &[r], 0.0, 1, &mut pairs);
        let mut hits = Vec::new();
        set.resolve::<crate::math::Spatial>(
            &pairs,
            &[x],
            &[r],
            &|_| false,
            1,
            &mut hits,
            &mut Vec::new(),
        );
        hits
    }

    #[test]
    fn triangle_regions_match_brute_force_closest_points() {
        let (a, b, c) = (
            V3::new(0.0, 0.0, 0.0),
            V3::new(2.0, 0.0, 0.0),
            V3::new(0.3, 1.5, 0.0),
        );
        let mut seed = 1u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 2.0
        };
        for _ in 0..2000 {
            let p = V3::new(rnd(), rnd(), rnd() * 0.5);
            let (cp, _) = closest_on_triangle(p, a, b, c);
            // brute force over a fine barycentric grid
            let mut best = f64::INFINITY;
            let n = 200;
            for i in 0..=n {
                for j in 0..=(n - i) {
                    let q = a + (b - a) * (i as f64 / n as f64) + (c - a) * (j as f64 / n as f64);
                    best = best.min((p - q).norm());
                }
            }
            let d = (p - cp).norm();
            assert!(d <= best + 1e-12, "closest point not closest: {d} > {best}");
            assert!(best - d < 0.02, "grid too far from exact: {best} vs {d}");
        }
    }

    #[test]
    fn sphere_on_a_shared_flat_edge_gets_one_contact() {
        let mut set = WallSet::default();
        set.insert(
            "floor",
            0,
            Shape::Mesh(flat_square()),
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        for &(x, y) in &[
            (0.5, 0.5),
            (0.3, 0.3),
            (0.7, 0.3),
            (0.2, 0.6),
            (0.0, 0.0),
            (0.5, 0.0),
        ] {
            let hits = hits_for(&set, V3::new(x, y, 0.09), 0.1);
            assert_eq!(hits.len(), 1, "at ({x}, {y}): {} contacts", hits.len());
            assert!(
                (hits[0].delta - 0.01).abs() < 1e-12,
                "overlap {}",
                hits[0].delta
            );
        }
    }

    #[test]
    fn fine_flat_fan_still_gives_one_contact_near_its_centre() {
        // 12 thin triangles around the origin: a centre away from the hub must not see the
        // edges of triangles that share only the hub vertex
        let mut v = vec![[0.0, 0.0, 0.0]];
        let n = 12;
        for k in 0..n {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            v.push([a.cos(), a.sin(), 0.0]);
        }
        let tris = (0..n as u32)
            .map(|k| [0, 1 + k, 1 + (k + 1) % n as u32])
            .collect();
        let mut set = WallSet::default();
        set.insert(
            "fan",
            0,
            Shape::Mesh(TriMesh {
                vertices: v,
                triangles: tris,
            }),
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        for &(x, y) in &[(0.05, 0.01), (0.0, 0.0), (0.02, 0.03), (-0.04, 0.02)] {
            let hits = hits_for(&set, V3::new(x, y, 0.05), 0.1);
            assert_eq!(hits.len(), 1, "at ({x}, {y}): {} contacts", hits.len());
            assert!((hits[0].delta - 0.05).abs() < 1e-12);
        }
    }

    #[test]
    fn concave_corner_keeps_both_faces_and_convex_ridge_one_edge() {
        // two faces meeting at 90° along the y axis: floor z = 0 (x > 0) and wall x = 0 (z > 0)
        let valley = TriMesh {
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [1.0, 1.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 1.0, 1.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [0, 3, 5], [0, 5, 4]],
        };
        let mut set = WallSet::default();
        set.insert("valley", 0, Shape::Mesh(valley), Motion::Fixed, V3::zeros())
            .unwrap();
        let hits = hits_for(&set, V3::new(0.09, 0.5, 0.09), 0.1);
        assert_eq!(hits.len(), 2, "concave corner: {} contacts", hits.len());
        // the same faces seen from the other side form a convex ridge
        let hits = hits_for(&set, V3::new(-0.05, 0.5, -0.05), 0.1);
        assert_eq!(hits.len(), 1, "convex ridge: {} contacts", hits.len());
        let d = 0.1 - 0.05 * 2f64.sqrt();
        assert!((hits[0].delta - d).abs() < 1e-12);
    }

    #[test]
    fn cylinder_inside_and_cone_give_the_analytic_overlap() {
        let mut set = WallSet::default();
        set.insert(
            "drum",
            0,
            Shape::Revolved {
                origin: V3::zeros(),
                axis: V3::z(),
                a: [0.5, 0.0],
                b: [0.5, 1.0],
                side: Side::Inside,
            },
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        let h = hits_for(&set, V3::new(0.45, 0.0, 0.5), 0.1);
        assert_eq!(h.len(), 1);
        assert!((h[0].delta - 0.05).abs() < 1e-12);
        assert!((h[0].normal - V3::x()).norm() < 1e-12);
        // past the surface, a one-sided face still pushes inwards
        let h = hits_for(&set, V3::new(0.0, 0.52, 0.5), 0.1);
        assert!((h[0].delta - 0.12).abs() < 1e-12 && (h[0].normal - V3::y()).norm() < 1e-12);
        // a 45° funnel: ρ = z, particle on the axis side
        let mut set = WallSet::default();
        set.insert(
            "funnel",
            0,
            Shape::Revolved {
                origin: V3::zeros(),
                axis: V3::z(),
                a: [0.1, 0.1],
                b: [1.0, 1.0],
                side: Side::Inside,
            },
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        let x = V3::new(0.5 - 0.05, 0.0, 0.5 + 0.05);
        let h = hits_for(&set, x, 0.1);
        assert_eq!(h.len(), 1);
        assert!((h[0].delta - (0.1 - 0.05 * 2f64.sqrt())).abs() < 1e-12);
    }

    #[test]
    fn rotating_rect_moves_its_contact_and_surface_velocity() {
        let mut set = WallSet::default();
        // a 2 m × 2 m plate in z = 0 spinning about z at 1 rad/s
        set.insert(
            "plate",
            0,
            Shape::Rect {
                corner: V3::new(-1.0, -1.0, 0.0),
                edge_u: V3::new(2.0, 0.0, 0.0),
                edge_v: Some(V3::new(0.0, 2.0, 0.0)),
            },
            Motion::Steady {
                velocity: V3::zeros(),
                omega: V3::new(0.0, 0.0, 1.0),
                pivot: V3::zeros(),
            },
            V3::zeros(),
        )
        .unwrap();
        let moved = set.advance(0.5, 0.5);
        assert!(moved > 0.0);
        let h = hits_for(&set, V3::new(0.5, 0.0, 0.05), 0.1);
        assert_eq!(h.len(), 1);
        assert!((h[0].surface_velocity - V3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
        // a corner has turned: the old corner (1, -1) is now off the plate
        let off = V3::new(1.0, -1.0, 0.0);
        let c = set.closest(
            &set.prims[0].prim,
            set.walls[0].pose.to_body(off + V3::z() * 0.05),
        );
        assert!(c.distance > 0.05 + 1e-3);
    }

    #[test]
    fn motion_table_interpolates_and_holds() {
        let m = Motion::Table {
            times: vec![0.0, 1.0, 2.0],
            displacement: vec![V3::zeros(), V3::new(1.0, 0.0, 0.0), V3::new(1.0, 2.0, 0.0)],
            angle: vec![0.0, 0.0, 0.0],
            axis: V3::z(),
            pivot: V3::zeros(),
        };
        let p = m.pose(0.5, 0.1);
        assert!((p.displacement - V3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        assert!((p.velocity - V3::new(1.0, 0.0, 0.0)).norm() < 1e-15);
        let p = m.pose(1.5, 0.1);
        assert!((p.velocity - V3::new(0.0, 2.0, 0.0)).norm() < 1e-15);
        let p = m.pose(5.0, 0.1);
        assert!((p.displacement - V3::new(1.0, 2.0, 0.0)).norm() < 1e-15);
        assert_eq!(p.velocity, V3::zeros());
    }

    #[test]
    fn surface_triangles_cover_each_wall_where_it_is() {
        let mut set = WallSet::default();
        set.insert(
            "floor",
            0,
            Shape::Plane {
                point: V3::zeros(),
                normal: V3::z(),
            },
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        set.insert(
            "drum",
            0,
            Shape::Revolved {
                origin: V3::zeros(),
                axis: V3::z(),
                a: [0.5, 0.0],
                b: [0.5, 1.0],
                side: Side::Inside,
            },
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        set.insert(
            "mesh",
            0,
            Shape::Mesh(flat_square()),
            Motion::Fixed,
            V3::zeros(),
        )
        .unwrap();
        let t = set.surface_triangles((V3::new(2.0, 3.0, 6.0), V3::new(4.0, 5.0, 8.0)), 16);
        // 2 for the plane, 2 per facet of the drum, the mesh's own 2
        assert_eq!(t.len(), 2 + 32 + 2);
        // the plane is drawn where the view box's footprint falls on it, in z = 0
        let plane: Vec<_> = t.iter().filter(|x| x.0 == 0).flat_map(|x| x.1).collect();
        assert!(
            plane
                .iter()
                .all(|p| p.z == 0.0 && (p.x - 3.0).abs() <= 1.0 && (p.y - 4.0).abs() <= 1.0)
        );
        // the drum's vertices lie on its surface
        for (_, tri) in t.iter().filter(|x| x.0 == 1) {
            for p in tri {
                assert!(((p.x * p.x + p.y * p.y).sqrt() - 0.5).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn infinite_plane_cannot_rotate() {
        let mut set = WallSet::default();
        let e = set.insert(
            "p",
            0,
            Shape::Plane {
                point: V3::zeros(),
                normal: V3::z(),
            },
            Motion::Steady {
                velocity: V3::zeros(),
                omega: V3::x(),
                pivot: V3::zeros(),
            },
            V3::zeros(),
        );
        assert_eq!(e, Err(WallError::InfiniteRotation));
    }
}

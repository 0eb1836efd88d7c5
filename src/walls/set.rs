//! Walls: the boundaries particles touch.
//!
//! A wall is one user object (a plane, a box, a finite rectangle, a cylinder, a cone, an
//! annular plate, a triangle mesh) made of *primitives*; each primitive keeps its wall's handle,
//! so the reaction force and torque sum per wall. All wall geometry lives in three dimensions in
//! the wall's reference frame (its pose at t = 0); a 2-D scene embeds its discs at z = 0, so a
//! cylinder with its axis along z is a circle and a rectangle spanning z is a segment.
//!
//! Contact with a primitive is found from its closest point to the particle centre:
//! - a [`Prim::Plane`] is one-sided (the signed distance may go negative, so a particle can
//!   never tunnel through it), as are the faces of a cylinder or cone declared with a side;
//! - a [`Prim::Rect`], a cone's rim and a mesh triangle are two-sided thin surfaces;
//! - a sphere touching several triangles of one mesh gets one contact per *local minimum* of
//!   its distance to the surface (see [`resolve_mesh_group`]), so it never feels a shared edge
//!   or vertex twice, and never feels a bump rolling across a flat edge.
//!
//! Walls are fixed, translate, rotate about an axis, or follow a motion table ([`Motion`]); a
//! surface velocity makes a wall act as a conveyor belt without moving it.

use crate::geometry::TriMesh;
use crate::math::Space;
use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

type V3 = Vector3<f64>;

/// Handle of a wall in a [`WallSet`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WallHandle(pub u16);

/// Which side of a surface of revolution particles may be on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Side {
    /// either side (a thin shell, two-sided)
    #[default]
    Both,
    /// the side towards the axis (inside a cylinder or funnel); one-sided on the faces
    Inside,
    /// the side away from the axis; one-sided on the faces
    Outside,
}

/// A geometric primitive of a wall, in the wall's reference frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Prim {
    /// Infinite plane through `point` [m]; particles stay on the side `normal` (unit) points
    /// to. One-sided.
    Plane {
        /// a point of the plane [m]
        point: V3,
        /// unit normal into the particle side
        normal: V3,
    },
    /// Finite rectangle `center + s u + t v`, |s| ≤ `half_u`, |t| ≤ `half_v` (`u`, `v` unit
    /// and orthogonal; `half_v` may be infinite, which makes a 2-D segment). Two-sided.
    Rect {
        /// centre [m]
        center: V3,
        /// first in-plane unit axis
        u: V3,
        /// second in-plane unit axis
        v: V3,
        /// half length along `u` [m]
        half_u: f64,
        /// half length along `v` [m]
        half_v: f64,
    },
    /// Surface swept by rotating the meridian segment from `(ρ, z) = a` to `b` about the axis
    /// through `origin` along unit `axis` (ρ: distance from the axis [m], z: coordinate along
    /// it [m]). A cylinder has equal ρ, a cone (funnel) differing ρ, an annular plate equal z.
    Revolved {
        /// a point of the axis [m]
        origin: V3,
        /// unit axis direction
        axis: V3,
        /// a unit vector perpendicular to the axis (used on the axis itself)
        e1: V3,
        /// first end of the meridian segment (ρ, z) [m]
        a: [f64; 2],
        /// second end of the meridian segment (ρ, z) [m]
        b: [f64; 2],
        /// side particles stay on
        side: Side,
    },
    /// Capsule: the points within `radius` [m] of the segment from `a` to `b` [m] (a sphere
    /// when `a == b`). Particles stay outside. Exact geometry for rapier's ball and capsule
    /// colliders.
    Capsule {
        /// first end of the axis segment [m]
        a: V3,
        /// second end of the axis segment [m]
        b: V3,
        /// radius [m]
        radius: f64,
    },
    /// Triangle `tri` of mesh `mesh` of the wall set.
    Triangle {
        /// index into [`WallSet::meshes`]
        mesh: u32,
        /// triangle index in that mesh
        tri: u32,
    },
}

/// A primitive and the wall it belongs to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PrimEntry {
    /// wall the primitive belongs to
    pub wall: u16,
    /// geometry in the wall's reference frame
    pub prim: Prim,
}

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
    /// lower corner of the mesh's bounding box [m]
    #[serde(default)]
    pub lo: V3,
    /// upper corner of the mesh's bounding box [m]
    #[serde(default)]
    pub hi: V3,
}

/// How a wall moves: its pose at time t maps a reference-frame point `p` to
/// `pivot + d(t) + R(t)(p − pivot)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// fixed in place
    Fixed,
    /// constant translation velocity `velocity` [m/s] and constant rotation `omega` [rad/s]
    /// (axis × rate) about the point `pivot` [m], which moves with the translation
    Steady {
        /// translation velocity [m/s]
        velocity: V3,
        /// angular velocity [rad/s]
        omega: V3,
        /// centre of rotation at t = 0 [m]
        pivot: V3,
    },
    /// piecewise-linear displacement `displacement[k]` [m] and rotation angle `angle[k]`
    /// [rad] about unit `axis` through `pivot` at times `times[k]` [s] (increasing); held at
    /// the last row after the table ends and at the first row before it starts
    Table {
        /// sample times [s], strictly increasing
        times: Vec<f64>,
        /// displacement at each time [m]
        displacement: Vec<V3>,
        /// rotation angle at each time [rad]
        angle: Vec<f64>,
        /// unit rotation axis
        axis: V3,
        /// centre of rotation at t = 0 [m]
        pivot: V3,
    },
    /// Driven from outside (a rapier body, or a master that owns the body): the pose at `t0`
    /// is given, and the wall moves on with the constant velocity and angular velocity given
    /// with it until the next pose arrives (the start-of-window velocity of the coupled step,
    /// `DESIGN.md` §3). Set through [`WallSet::drive`].
    Driven {
        /// time the pose was given [s]
        t0: f64,
        /// displacement of the pivot at `t0` since t = 0 [m]
        displacement: V3,
        /// rotation at `t0` since t = 0
        rotation: UnitQuaternion<f64>,
        /// translation velocity of the pivot [m/s]
        velocity: V3,
        /// angular velocity [rad/s]
        omega: V3,
        /// centre of rotation at t = 0 [m] (a body's centre of mass)
        pivot: V3,
    },
}

impl Motion {
    /// Pose at time `t` [s]: displacement [m], rotation, and the rates over the step that ends
    /// at `t` (translation velocity [m/s] and angular velocity [rad/s]).
    fn pose(&self, t: f64, dt: f64) -> Pose {
        match self {
            Motion::Fixed => Pose::default(),
            Motion::Steady {
                velocity,
                omega,
                pivot,
            } => Pose {
                displacement: velocity * t,
                rotation: UnitQuaternion::from_scaled_axis(omega * t),
                velocity: *velocity,
                omega: *omega,
                pivot: *pivot,
            },
            Motion::Table {
                times,
                displacement,
                angle,
                axis,
                pivot,
            } => {
                let ax = Unit::new_unchecked(*axis);
                let n = times.len();
                let (d, a) = if n == 0 {
                    (V3::zeros(), 0.0)
                } else if t <= times[0] {
                    (displacement[0], angle[0])
                } else if t >= times[n - 1] {
                    (displacement[n - 1], angle[n - 1])
                } else {
                    let k = times.partition_point(|&x| x <= t).clamp(1, n - 1);
                    let s = (t - times[k - 1]) / (times[k] - times[k - 1]);
                    (
                        displacement[k - 1] + (displacement[k] - displacement[k - 1]) * s,
                        angle[k - 1] + (angle[k] - angle[k - 1]) * s,
                    )
                };
                // rates: slope of the segment containing the middle of the step
                let tm = t - 0.5 * dt;
                let (v, w) = if n >= 2 && tm > times[0] && tm < times[n - 1] {
                    let k = times.partition_point(|&x| x <= tm).clamp(1, n - 1);
                    let h = times[k] - times[k - 1];
                    (
                        (displacement[k] - displacement[k - 1]) / h,
                        (angle[k] - angle[k - 1]) / h,
                    )
                } else {
                    (V3::zeros(), 0.0)
                };
                Pose {
                    displacement: d,
                    rotation: UnitQuaternion::from_axis_angle(&ax, a),
                    velocity: v,
                    omega: *axis * w,
                    pivot: *pivot,
                }
            }
            Motion::Driven {
                t0,
                displacement,
                rotation,
                velocity,
                omega,
                pivot,
            } => {
                let s = t - t0;
                Pose {
                    displacement: displacement + velocity * s,
                    rotation: UnitQuaternion::from_scaled_axis(omega * s) * rotation,
                    velocity: *velocity,
                    omega: *omega,
                    pivot: *pivot,
                }
            }
        }
    }

    /// True when the wall never rotates.
    pub fn is_translation_only(&self) -> bool {
        match self {
            Motion::Fixed => true,
            Motion::Steady { omega, .. } => omega.norm_squared() == 0.0,
            Motion::Table { angle, .. } => angle.iter().all(|&a| a == 0.0),
            Motion::Driven { .. } => false,
        }
    }
}

/// A wall's pose and rates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// displacement of the pivot since t = 0 [m]
    pub displacement: V3,
    /// rotation since t = 0
    pub rotation: UnitQuaternion<f64>,
    /// translation velocity [m/s]
    pub velocity: V3,
    /// angular velocity [rad/s]
    pub omega: V3,
    /// centre of rotation at t = 0 [m]
    pub pivot: V3,
}

impl Default for Pose {
    fn default() -> Self {
        Self {
            displacement: V3::zeros(),
            rotation: UnitQuaternion::identity(),
            velocity: V3::zeros(),
            omega: V3::zeros(),
            pivot: V3::zeros(),
        }
    }
}

impl Pose {
    /// World position of reference-frame point `p` [m].
    #[inline]
    pub fn to_world(&self, p: V3) -> V3 {
        self.pivot + self.displacement + self.rotation * (p - self.pivot)
    }
    /// Reference-frame position of world point `x` [m].
    #[inline]
    pub fn to_body(&self, x: V3) -> V3 {
        self.pivot
            + self
                .rotation
                .inverse_transform_vector(&(x - self.pivot - self.displacement))
    }
    /// Velocity [m/s] of the wall material at world point `x` [m].
    #[inline]
    pub fn velocity_at(&self, x: V3) -> V3 {
        self.velocity + self.omega.cross(&(x - self.pivot - self.displacement))
    }
    /// Current centre of rotation in the world frame [m].
    pub fn center(&self) -> V3 {
        self.pivot + self.displacement
    }
}

/// One wall.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Wall {
    /// name for outputs
    pub name: String,
    /// material index
    pub material: u16,
    /// prescribed motion
    pub motion: Motion,
    /// surface velocity in the reference frame [m/s]: the surface moves tangentially without
    /// moving the wall (a belt); at each contact only its part tangent to the surface acts
    pub surface_velocity: V3,
    /// current pose
    pub pose: Pose,
    /// true when the wall's geometry maps onto itself under its rotation (a cylinder or cone
    /// spinning about its own axis): its surface moves but its shape does not
    pub symmetric_rotation: bool,
    /// largest distance of the wall's geometry from its pivot [m] (infinite for planes)
    pub extent: f64,
    /// force the particles exerted on the wall in the last force evaluation [N]
    pub force: V3,
    /// torque the particles exerted on the wall about its current pivot [N·m]
    pub torque: V3,
    /// impulse the particles delivered to the wall since [`WallSet::clear_impulses`] [N·s]:
    /// the wall forces weighted as the integrator applied their reactions to the particles,
    /// so it equals the particles' momentum change through this wall exactly
    #[serde(default)]
    pub impulse: V3,
    /// angular impulse about the (moving) pivot over the same interval [N·m·s]
    #[serde(default)]
    pub angular_impulse: V3,
}

/// Error adding a wall.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WallError {
    /// a rotating wall must be finite: an infinite plane cannot rotate
    #[error("an infinite plane or box cannot rotate; use a finite rectangle or a mesh")]
    InfiniteRotation,
    /// too many walls or primitives for the handle types
    #[error("too many walls or wall primitives")]
    TooMany,
    /// a mesh with no triangles
    #[error("the mesh has no triangles")]
    EmptyMesh,
}

/// A user-level wall shape, in the reference frame.
#[derive(Clone, Debug)]
pub enum Shape {
    /// infinite one-sided plane through `point` with `normal` (any length > 0)
    Plane {
        /// a point of the plane [m]
        point: V3,
        /// normal into the particle side
        normal: V3,
    },
    /// axis-aligned box from `min` to `max` [m] with particles inside (2·dim one-sided planes;
    /// in 2-D only x and y faces)
    Box {
        /// lower corner [m]
        min: V3,
        /// upper corner [m]
        max: V3,
        /// number of axes that get faces (2 or 3)
        dim: usize,
    },
    /// rectangle `corner + s·edge_u + t·edge_v`, s, t ∈ [0, 1] (`edge_v` infinite-length
    /// along z is written as `None`: a 2-D segment)
    Rect {
        /// a corner [m]
        corner: V3,
        /// first edge [m]
        edge_u: V3,
        /// second edge [m], `None` for a 2-D segment
        edge_v: Option<V3>,
    },
    /// surface of revolution of a meridian segment (cylinder, cone, annulus)
    Revolved {
        /// a point of the axis [m]
        origin: V3,
        /// axis direction (any length > 0)
        axis: V3,
        /// first end (ρ, z) [m]
        a: [f64; 2],
        /// second end (ρ, z) [m]
        b: [f64; 2],
        /// side particles stay on
        side: Side,
    },
    /// capsule around the segment `a`–`b` [m] of `radius` [m] (a sphere when `a == b`)
    Capsule {
        /// first end of the axis [m]
        a: V3,
        /// second end of the axis [m]
        b: V3,
        /// radius [m]
        radius: f64,
    },
    /// triangle mesh
    Mesh(TriMesh),
}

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
    /// takes over (`u32::MAX`: none)
    pub inherit: u32,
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

/// Unit vector of `d`, or `fallback` when `d` is zero.
#[inline]
fn unit_or(d: V3, fallback: V3) -> (V3, f64) {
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
        let rotates = !motion.is_translation_only();
        let pivot = match &motion {
            Motion::Fixed => V3::zeros(),
            Motion::Steady { pivot, .. }
            | Motion::Table { pivot, .. }
            | Motion::Driven { pivot, .. } => *pivot,
        };
        let mut extent: f64 = 0.0;
        let mut symmetric = false;
        match shape {
            Shape::Plane { point, normal } => {
                if rotates {
                    return Err(WallError::InfiniteRotation);
                }
                extent = f64::INFINITY;
                self.prims.push(PrimEntry {
                    wall: h,
                    prim: Prim::Plane {
                        point,
                        normal: normal.normalize(),
                    },
                });
            }
            Shape::Box { min, max, dim } => {
                if rotates {
                    return Err(WallError::InfiniteRotation);
                }
                extent = f64::INFINITY;
                for k in 0..dim {
                    let mut n = V3::zeros();
                    n[k] = 1.0;
                    self.prims.push(PrimEntry {
                        wall: h,
                        prim: Prim::Plane {
                            point: min,
                            normal: n,
                        },
                    });
                    self.prims.push(PrimEntry {
                        wall: h,
                        prim: Prim::Plane {
                            point: max,
                            normal: -n,
                        },
                    });
                }
            }
            Shape::Rect {
                corner,
                edge_u,
                edge_v,
            } => {
                let (u, lu) = unit_or(edge_u, V3::x());
                let (v, lv, center) = match edge_v {
                    Some(ev) => {
                        let (v, lv) = unit_or(ev, V3::y());
                        (v, lv, corner + edge_u * 0.5 + ev * 0.5)
                    }
                    None => (V3::z(), f64::INFINITY, corner + edge_u * 0.5),
                };
                let half_v = 0.5 * lv;
                extent = (center - pivot).norm()
                    + 0.5 * lu
                    + if half_v.is_finite() { half_v } else { 0.0 };
                self.prims.push(PrimEntry {
                    wall: h,
                    prim: Prim::Rect {
                        center,
                        u,
                        v,
                        half_u: 0.5 * lu,
                        half_v,
                    },
                });
            }
            Shape::Revolved {
                origin,
                axis,
                a,
                b,
                side,
            } => {
                let ax = axis.normalize();
                // a unit vector perpendicular to the axis
                let trial = if ax.x.abs() < 0.9 { V3::x() } else { V3::y() };
                let e1 = (trial - ax * trial.dot(&ax)).normalize();
                let rmax = a[0].max(b[0]);
                let zmax = a[1].abs().max(b[1].abs());
                extent = (origin - pivot).norm() + (rmax * rmax + zmax * zmax).sqrt();
                if let Motion::Steady {
                    velocity, omega, ..
                } = &motion
                {
                    // spinning about its own axis, standing still: the shape stays put
                    let w = omega.norm();
                    symmetric = velocity.norm_squared() == 0.0
                        && w > 0.0
                        && (omega / w).cross(&ax).norm() < 1e-12
                        && (origin - pivot).cross(&ax).norm() < 1e-12 * (1.0 + origin.norm());
                }
                self.prims.push(PrimEntry {
                    wall: h,
                    prim: Prim::Revolved {
                        origin,
                        axis: ax,
                        e1,
                        a,
                        b,
                        side,
                    },
                });
            }
            Shape::Capsule { a, b, radius } => {
                extent = (a - pivot).norm().max((b - pivot).norm()) + radius;
                self.prims.push(PrimEntry {
                    wall: h,
                    prim: Prim::Capsule { a, b, radius },
                });
            }
            Shape::Mesh(mesh) => {
                if mesh.triangles.is_empty() {
                    return Err(WallError::EmptyMesh);
                }
                let m = u32::try_from(self.meshes.len()).map_err(|_| WallError::TooMany)?;
                let first = u32::try_from(self.prims.len()).map_err(|_| WallError::TooMany)?;
                let geom = MeshGeom::new(h, &mesh, first);
                for v in &geom.vertices {
                    extent = extent.max((v - pivot).norm());
                }
                for t in 0..geom.triangles.len() as u32 {
                    self.prims.push(PrimEntry {
                        wall: h,
                        prim: Prim::Triangle { mesh: m, tri: t },
                    });
                }
                self.meshes.push(geom);
            }
        }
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
            symmetric_rotation: symmetric,
            extent,
            force: V3::zeros(),
            torque: V3::zeros(),
            impulse: V3::zeros(),
            angular_impulse: V3::zeros(),
        });
        Ok(WallHandle(h))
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
        let turn = (w.pose.rotation * old.rotation.inverse()).angle() * w.extent;
        Some(shift + if turn.is_finite() { turn } else { 0.0 })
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
            let turn = if w.symmetric_rotation || w.motion.is_translation_only() {
                0.0
            } else {
                (w.pose.rotation * old.rotation.inverse()).angle() * w.extent
            };
            max_move = max_move.max(shift + turn);
        }
        max_move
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
    /// (particle slot, primitive) whose distance is below `r + skin`, sorted.
    pub fn candidates(&self, pos: &[V3], rad: &[f64], skin: f64, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let mut scratch = Vec::new();
        for (i, (&x, &r)) in (0u32..).zip(pos.iter().zip(rad)) {
            self.within(x, r + skin, &mut scratch, |pi| out.push((i, pi)));
        }
        out.sort_unstable();
    }

    /// Resolves the contacts of the candidate list `pairs` (sorted (particle, primitive)) for
    /// particles at `pos` [m] with radii `rad` [m] into `hits` (in entry order). `touching`
    /// tells which entries were in contact at the previous evaluation (for the mesh history
    /// hand-over); `scratch` is reused between calls.
    pub fn resolve<S: Space>(
        &self,
        pairs: &[(u32, u32)],
        pos: &[S::V],
        rad: &[f64],
        touching: &dyn Fn(usize) -> bool,
        hits: &mut Vec<WallHit>,
        scratch: &mut Vec<Claim>,
    ) {
        hits.clear();
        let mut k = 0;
        while k < pairs.len() {
            let (i, pi) = pairs[k];
            let pe = &self.prims[pi as usize];
            let wall = &self.walls[pe.wall as usize];
            let x = S::to_3(pos[i as usize]);
            let r = rad[i as usize];
            if let Prim::Triangle { mesh, .. } = pe.prim {
                // the run of entries of this particle on this mesh
                let mut end = k + 1;
                while end < pairs.len()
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
                        Prim::Triangle { tri, .. } => tri,
                        _ => u32::MAX,
                    };
                    let te = tri_of(e);
                    let from = (k..end).find(|&j| {
                        touching(j)
                            && !hits[first_hit..].iter().any(|x| x.entry == j as u32)
                            && !hits[first_hit..h].iter().any(|x| x.inherit == j as u32)
                            && m.share_vertex(te, tri_of(j))
                    });
                    if let Some(j) = from {
                        hits[h].inherit = j as u32;
                    }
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
            inherit: u32::MAX,
            r_eff: f64::NAN,
            r_wall: f64::INFINITY,
            cylindrical: false,
        }
    }

    /// The wall surfaces at the current pose as triangles (world frame), for output: infinite
    /// planes (and box faces) as squares of side `plane_size` [m] centred where `around` [m]
    /// projects onto them, 2-D segments `plane_size` deep, curved surfaces with `segments`
    /// facets around.
    pub fn surface_triangles(
        &self,
        around: V3,
        plane_size: f64,
        segments: usize,
    ) -> Vec<(u16, [V3; 3])> {
        let mut out = Vec::new();
        let segs = segments.max(3);
        for pe in &self.prims {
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
                Prim::Plane { point, normal } => {
                    let trial = if normal.x.abs() < 0.9 {
                        V3::x()
                    } else {
                        V3::y()
                    };
                    let u = (trial - normal * trial.dot(&normal)).normalize();
                    let v = normal.cross(&u);
                    let a = pose.to_body(around);
                    let c = a - normal * (a - point).dot(&normal);
                    quad(c, u, v, 0.5 * plane_size, 0.5 * plane_size);
                }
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
            lo,
            hi,
        };
        let half_diag = 0.5 * 3f64.sqrt() * cell;
        for ti in 0..g.triangles.len() as u32 {
            let t = g.triangles[ti as usize];
            let p = t.map(|v| g.vertices[v as usize]);
            let tlo = p[0].inf(&p[1]).inf(&p[2]);
            let thi = p[0].sup(&p[1]).sup(&p[2]);
            let c0 = g.cell_of(tlo);
            let c1 = g.cell_of(thi);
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
                            g.buckets.entry([i, j, k]).or_default().push(ti);
                        }
                    }
                }
            }
        }
        g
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
        let c0 = self.cell_of(x - V3::repeat(reach));
        let c1 = self.cell_of(x + V3::repeat(reach));
        let cells =
            (c1[0] - c0[0] + 1) as i64 * (c1[1] - c0[1] + 1) as i64 * (c1[2] - c0[2] + 1) as i64;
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
        set.candidates(&[x], &[r], 0.0, &mut pairs);
        let mut hits = Vec::new();
        let mut scratch = Vec::new();
        set.resolve::<crate::math::Spatial>(
            &pairs,
            &[x],
            &[r],
            &|_| false,
            &mut hits,
            &mut scratch,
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
        let t = set.surface_triangles(V3::new(3.0, 4.0, 7.0), 2.0, 16);
        // 2 for the plane, 2 per facet of the drum, the mesh's own 2
        assert_eq!(t.len(), 2 + 32 + 2);
        // the plane's square is centred under `around`, in z = 0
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

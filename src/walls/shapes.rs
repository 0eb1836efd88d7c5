//! What a wall is made of: its handle, the primitives, the shapes a wall is built from, the
//! wall record and its errors.

use super::*;
use crate::geometry::TriMesh;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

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
    /// largest distance of the wall's geometry from its pivot [m] (infinite for planes)
    pub extent: f64,
    /// what bounds the surface's motion when the wall turns (see [`SweepBound`])
    pub sweep: SweepBound,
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
    /// another wall has this name (outputs name their columns after the walls)
    #[error(
        "the name \"{0}\" is taken by another wall (energy.csv names its force columns after the walls)"
    )]
    DuplicateName(String),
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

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

mod mesh;
mod motion;
mod queries;
mod set;
mod shapes;
mod sweep;

pub use mesh::*;
pub use motion::*;
pub use queries::*;
pub use set::*;
pub use shapes::*;
pub use sweep::*;

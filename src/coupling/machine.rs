//! The machine beside the material: rigid bodies simulated by rapier3d, coupled to the DEM as
//! walls (`DESIGN.md` §3). This is the only module that touches rapier types.
//!
//! # One coupled window
//! Over one rapier step `H` the DEM runs `n` substeps (`n h = H`, [`Machine::substeps`]):
//! 1. begin: every body's pose and twist are read from rapier into its walls
//!    ([`crate::walls::Motion::Driven`]); over the window each wall moves with its
//!    start-of-window velocity;
//! 2. the DEM substeps sum, on each wall, the impulse the particles receive from it, weighted
//!    exactly as the integrator applies it ([`crate::pipeline::Integrator::kick_weights`]),
//!    so the particles' momentum change through a body equals minus the body's impulse;
//! 3. end: the mean force and torque (about the centre of mass) over the window are written
//!    into rapier as user forces (reset first: rapier keeps user forces between steps) and
//!    rapier steps once by `H`, with its own contacts, joints and motors between bodies;
//!    the walls' impulse sums are zeroed for the next window.
//!
//! Contacts are counted once: particle–body contacts come from the DEM only (rapier never
//! sees the particles), body–body contacts from rapier only (the DEM never sees a body's
//! colliders as anything but walls for particles).
//!
//! # Body kinds
//! * `fixed`: never moves (a frame, a floor);
//! * `dynamic`: moved by rapier under gravity, joints, motors, rapier contacts and the mean
//!   particle wrench;
//! * `kinematic`: moves with a prescribed velocity (rapier's velocity-based kinematic body),
//!   which an input may change between windows;
//! * `driven`: its pose and velocity are set by a master each window (a robot or machine
//!   simulator that owns the body; rapier's position-based kinematic body); the DEM reports
//!   the wrench on it.
//!
//! rapier3d is used in its f64 build (`rapier3d-f64`, pinned) so that body states carry the
//! same precision as the DEM columns and the momentum exchange balances to round-off.

use crate::geometry::mesh::TriMesh;
use crate::walls::{Motion, Pose, Shape, WallError, WallHandle, WallSet};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude as rp;
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

fn to_rp(v: V3) -> rp::Vector {
    rp::Vector::new(v.x, v.y, v.z)
}

fn from_rp(v: rp::Vector) -> V3 {
    V3::new(v.x, v.y, v.z)
}

fn quat_to_rp(q: &UnitQuaternion<f64>) -> rp::Rotation {
    let c = q.quaternion().coords;
    rp::Rotation::from_xyzw(c.x, c.y, c.z, c.w)
}

fn quat_from_rp(q: rp::Rotation) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z))
}

fn iso_to_rp(p: &Isometry3<f64>) -> rp::Pose {
    rp::Pose::from_parts(to_rp(p.translation.vector), quat_to_rp(&p.rotation))
}

/// How a body moves (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BodyKind {
    /// never moves
    Fixed,
    /// moved by rapier
    Dynamic,
    /// prescribed velocity
    Kinematic,
    /// pose and velocity set by a master each window
    Driven,
}

/// Geometry of one collider, in the collider's own frame (rapier's conventions: cylinders
/// and capsules along the local y axis).
#[derive(Clone, Debug, PartialEq)]
pub enum ColliderShape {
    /// sphere of `radius` [m]
    Ball {
        /// radius [m]
        radius: f64,
    },
    /// box of half extents [m]
    Cuboid {
        /// half extents along x, y, z [m]
        half_extents: V3,
    },
    /// cylinder along y
    Cylinder {
        /// half height [m]
        half_height: f64,
        /// radius [m]
        radius: f64,
    },
    /// capsule along y
    Capsule {
        /// half height of the axis segment [m]
        half_height: f64,
        /// radius [m]
        radius: f64,
    },
    /// convex hull of points [m]
    ConvexHull {
        /// the points [m]
        points: Vec<V3>,
    },
    /// triangle mesh [m]
    TriMesh(TriMesh),
}

/// Segments around a cylinder's circumference in its DEM surface (the facets lie inside the
/// true surface by at most `r (1 − cos(π/48))` = 2.1e-3 r).
pub const CYLINDER_SEGMENTS: usize = 48;

/// One collider of a body.
#[derive(Clone, Debug, PartialEq)]
pub struct ColliderDef {
    /// geometry in the collider frame
    pub shape: ColliderShape,
    /// collider frame relative to the body frame
    pub offset: Isometry3<f64>,
    /// density [kg/m³] (gives the body its mass in rapier)
    pub density: f64,
    /// friction coefficient of rapier's body–body contacts [-]
    pub friction: f64,
    /// restitution of rapier's body–body contacts [-]
    pub restitution: f64,
    /// DEM material index of the wall the particles see
    pub material: u16,
    /// belt velocity of the surface in the body frame [m/s] (see [`crate::walls::Wall`])
    pub surface_velocity: V3,
    /// true when particles touch this collider (a wall of the DEM)
    pub touches_particles: bool,
}

/// A body of the machine, as a scene declares it.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyDef {
    /// name (outputs, inputs, joints)
    pub name: String,
    /// how it moves
    pub kind: BodyKind,
    /// pose of the body frame at t = 0 (world)
    pub pose: Isometry3<f64>,
    /// initial velocity of the body origin [m/s]
    pub velocity: V3,
    /// initial angular velocity [rad/s]
    pub angular_velocity: V3,
    /// its colliders
    pub colliders: Vec<ColliderDef>,
    /// rapier's linear damping [1/s]
    pub linear_damping: f64,
    /// rapier's angular damping [1/s]
    pub angular_damping: f64,
    /// the motion table a driven body follows when no master commands it
    pub program: Option<BodyProgram>,
}

/// A motion table for a driven body: piecewise-linear displacement of the body origin from
/// its pose at t = 0 [m] and rotation angle [rad] about a fixed unit `axis` through the body
/// origin (world frame), at `times` [s]; held at the first row before the table and at the
/// last after it. Each coupling window that no master commands, the body is driven as a
/// master would drive it: to the table's pose at the window's start `t = n H` (window `n`,
/// `H = substeps · dt`) with the twist that reaches the table's pose at `t + H`:
/// `v = (d(t + H) − d(t)) / H`, `ω = axis (θ(t + H) − θ(t)) / H`; the rotation is the
/// quaternion `(cos θ/2, axis sin θ/2) · q₀`, normalised as a commanded one is on arrival. A
/// master that sends the same poses and twists (computed the same way, as
/// `ros/examples/dig_cycle.py` does) reproduces the run bit for bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyProgram {
    /// sample times [s], strictly increasing
    pub times: Vec<f64>,
    /// displacement of the body origin from its pose at t = 0, at each time [m]
    pub displacement: Vec<V3>,
    /// rotation angle about `axis` at each time [rad]
    pub angle: Vec<f64>,
    /// unit rotation axis (world frame), through the body origin
    pub axis: V3,
    /// how the table is read between its rows
    #[serde(default)]
    pub interpolation: Interpolation,
}

/// How a motion table is read between its rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interpolation {
    /// straight lines: the velocity jumps at every row (and so do the viscous contact forces
    /// on the body, which are proportional to it)
    #[default]
    Linear,
    /// monotone piecewise cubic Hermite (Fritsch & Carlson 1980, "Monotone piecewise cubic
    /// interpolation", SIAM J. Numer. Anal. 17; the slopes of Fritsch & Butland 1984, as in
    /// PCHIP): through every row with a continuous velocity, no overshoot (a value held
    /// between two rows stays held, a row where the motion turns back is at rest), at rest at
    /// the first and the last row
    MonotoneCubic,
}

/// The slope [1/s] at row `k` of the monotone cubic through `(t, y)`: zero at the ends and
/// where the secants on either side differ in sign or one is zero, else the weighted
/// harmonic mean of the two secants (Fritsch & Butland 1984).
fn monotone_slope(t: &[f64], y: impl Fn(usize) -> f64, k: usize) -> f64 {
    if k == 0 || k + 1 >= t.len() {
        return 0.0;
    }
    let (h0, h1) = (t[k] - t[k - 1], t[k + 1] - t[k]);
    let (d0, d1) = ((y(k) - y(k - 1)) / h0, (y(k + 1) - y(k)) / h1);
    if d0 * d1 <= 0.0 {
        return 0.0;
    }
    let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
    (w1 + w2) / (w1 / d0 + w2 / d1)
}

/// The cubic Hermite between rows `k − 1` and `k` at `s = (t − t[k−1]) / h` [-].
fn hermite(y0: f64, y1: f64, m0: f64, m1: f64, h: f64, s: f64) -> f64 {
    let (s2, s3) = (s * s, s * s * s);
    let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
    let h10 = s3 - 2.0 * s2 + s;
    let h01 = -2.0 * s3 + 3.0 * s2;
    let h11 = s3 - s2;
    h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1
}

impl BodyProgram {
    /// Displacement [m] and angle [rad] at time `t` [s], interpolated as the table says.
    pub fn at(&self, t: f64) -> (V3, f64) {
        let (times, d, a) = (&self.times, &self.displacement, &self.angle);
        let n = times.len();
        if n == 0 {
            return (V3::zeros(), 0.0);
        }
        if t <= times[0] {
            return (d[0], a[0]);
        }
        if t >= times[n - 1] {
            return (d[n - 1], a[n - 1]);
        }
        let k = times.partition_point(|&x| x <= t).clamp(1, n - 1);
        let h = times[k] - times[k - 1];
        let s = (t - times[k - 1]) / h;
        match self.interpolation {
            Interpolation::Linear => (
                d[k - 1] + (d[k] - d[k - 1]) * s,
                a[k - 1] + (a[k] - a[k - 1]) * s,
            ),
            Interpolation::MonotoneCubic => {
                let cubic = |y: &dyn Fn(usize) -> f64| {
                    let (m0, m1) = (monotone_slope(times, y, k - 1), monotone_slope(times, y, k));
                    hermite(y(k - 1), y(k), m0, m1, h, s)
                };
                let comp = |c: usize| cubic(&|j: usize| d[j][c]);
                (V3::new(comp(0), comp(1), comp(2)), cubic(&|j: usize| a[j]))
            }
        }
    }

    /// The command of the window `[t, t + h]` [s] for a body whose origin is at `origin` [m]
    /// with rotation `rot0` at t = 0: the pose at `t`, the origin's velocity [m/s] and the
    /// angular velocity [rad/s] over the window.
    pub fn command(
        &self,
        origin: V3,
        rot0: UnitQuaternion<f64>,
        t: f64,
        h: f64,
    ) -> (Isometry3<f64>, V3, V3) {
        let (d0, a0) = self.at(t);
        let (d1, a1) = self.at(t + h);
        let axis = nalgebra::Unit::new_unchecked(self.axis);
        // normalised as a master's command is when it arrives (the quaternion of the
        // product is unit only to round-off), so that a master sending this rotation's
        // components reproduces the run bit for bit
        let q = (UnitQuaternion::from_axis_angle(&axis, a0) * rot0).into_inner();
        let pose = Isometry3::from_parts(
            Translation3::from(origin + d0),
            UnitQuaternion::from_quaternion(q),
        );
        (pose, (d1 - d0) / h, self.axis * ((a1 - a0) / h))
    }
}

/// A joint motor (rapier's joint motor on the joint's free axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorDef {
    /// target velocity [rad/s or m/s]
    pub target_velocity: f64,
    /// target position [rad or m]
    pub target_position: f64,
    /// stiffness towards the target position [N·m/rad or N/m]
    pub stiffness: f64,
    /// damping towards the target velocity [N·m·s/rad or N·s/m]
    pub damping: f64,
    /// largest motor force or torque [N or N·m]
    pub max_force: f64,
}

/// What a joint leaves free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointKind {
    /// nothing
    Fixed,
    /// rotation about `axis` (world frame at t = 0)
    Revolute {
        /// unit axis
        axis: V3,
    },
    /// translation along `axis` (world frame at t = 0)
    Prismatic {
        /// unit axis
        axis: V3,
    },
}

/// A joint between two bodies (or a body and the world), declared in the world frame at
/// t = 0.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDef {
    /// name (inputs)
    pub name: String,
    /// what it leaves free
    pub kind: JointKind,
    /// index of the first body in the definitions, `None` for the world
    pub body1: Option<usize>,
    /// index of the second body
    pub body2: usize,
    /// the joint point, world frame at t = 0 [m]
    pub anchor: V3,
    /// optional motor on the free axis
    pub motor: Option<MotorDef>,
    /// limits of the free coordinate [rad or m]
    pub limits: Option<[f64; 2]>,
}

/// Error building the machine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MachineError {
    /// a collider's geometry is degenerate
    #[error("body \"{body}\" collider {collider}: {reason}")]
    BadCollider {
        /// body name
        body: String,
        /// collider index
        collider: usize,
        /// why
        reason: String,
    },
    /// the DEM could not take the wall
    #[error("body \"{body}\": {source}")]
    Wall {
        /// body name
        body: String,
        /// the wall error
        source: WallError,
    },
    /// a dynamic body without mass
    #[error("dynamic body \"{0}\" has no mass: give its colliders a density > 0")]
    Massless(String),
    /// a joint names bodies that do not exist or the same body twice
    #[error("joint \"{0}\": {1}")]
    BadJoint(String, String),
}

/// Error of an input to the machine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// no body or joint of that name
    #[error("no {what} named \"{name}\"")]
    Unknown {
        /// "body" or "joint"
        what: &'static str,
        /// the name asked for
        name: String,
    },
    /// the body's kind does not take this input
    #[error("body \"{name}\" is {kind:?}: {reason}")]
    WrongKind {
        /// body name
        name: String,
        /// its kind
        kind: BodyKind,
        /// what it takes instead
        reason: &'static str,
    },
    /// a value is not finite
    #[error("input for \"{0}\" is not finite")]
    NonFinite(String),
}

/// A body of the machine and the walls the particles see of it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BodyLink {
    /// name
    pub name: String,
    /// how it moves
    pub kind: BodyKind,
    handle: rp::RigidBodyHandle,
    /// DEM walls of its colliders
    pub walls: Vec<WallHandle>,
    /// centre of mass in the body frame [m]
    local_com: V3,
    /// centre of mass at t = 0, world [m]: the walls' pivot
    com0: V3,
    /// body rotation at t = 0
    rot0: UnitQuaternion<f64>,
    /// mean force the particles exerted on the body over the last window [N]
    pub force: V3,
    /// mean torque about its centre of mass over the last window [N·m]
    pub torque: V3,
    /// impulse the particles delivered to the body over the last window [N·s]
    pub impulse: V3,
    /// pose and twist a master set for the next window (driven bodies)
    command: Option<(Isometry3<f64>, V3, V3)>,
    /// origin of the body frame at t = 0, world [m]
    origin0: V3,
    /// the motion table a driven body follows when no master commands it
    program: Option<BodyProgram>,
}

/// State of one body, for outputs and masters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyState {
    /// pose of the body frame (world)
    pub pose: Isometry3<f64>,
    /// centre of mass (world) [m]
    pub center_of_mass: V3,
    /// velocity of the centre of mass [m/s]
    pub velocity: V3,
    /// angular velocity [rad/s]
    pub angular_velocity: V3,
    /// mass [kg] (0 for fixed and massless kinematic bodies)
    pub mass: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct JointLink {
    name: String,
    handle: rp::ImpulseJointHandle,
    axis: Option<rp::JointAxis>,
}

/// The rigid-body machine: rapier's world plus the links between its bodies and the DEM's
/// walls. Lives in the DEM's state, so checkpoints and the guard's last good state carry it.
#[derive(Serialize, Deserialize)]
pub struct Machine {
    world: rp::PhysicsWorld,
    /// the bodies, in declaration order
    pub links: Vec<BodyLink>,
    joints: Vec<JointLink>,
    /// DEM substeps per rapier step (window `H = substeps · dt`)
    pub substeps: u64,
    /// rapier steps taken
    pub windows: u64,
}

impl Clone for Machine {
    fn clone(&self) -> Self {
        let w = &self.world;
        Self {
            world: rp::PhysicsWorld {
                gravity: w.gravity,
                integration_parameters: w.integration_parameters,
                physics_pipeline: rp::PhysicsPipeline::new(),
                collision_pipeline: rp::CollisionPipeline::new(),
                islands: w.islands.clone(),
                broad_phase: w.broad_phase.clone(),
                narrow_phase: w.narrow_phase.clone(),
                bodies: w.bodies.clone(),
                colliders: w.colliders.clone(),
                impulse_joints: w.impulse_joints.clone(),
                multibody_joints: w.multibody_joints.clone(),
                soft_bodies: w.soft_bodies.clone(),
                ccd_solver: w.ccd_solver.clone(),
            },
            links: self.links.clone(),
            joints: self.joints.clone(),
            substeps: self.substeps,
            windows: self.windows,
        }
    }
}

impl std::fmt::Debug for Machine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Machine")
            .field("links", &self.links)
            .field("substeps", &self.substeps)
            .field("windows", &self.windows)
            .finish_non_exhaustive()
    }
}

/// Triangles of a box of half extents `h` (outward counter-clockwise).
fn box_mesh(h: V3) -> TriMesh {
    let mut vertices = Vec::with_capacity(8);
    for k in 0..8 {
        let s = |bit: usize| if k & bit != 0 { 1.0 } else { -1.0 };
        vertices.push([s(1) * h.x, s(2) * h.y, s(4) * h.z]);
    }
    // faces as corner indices, counter-clockwise seen from outside
    let faces = [
        [0, 4, 6, 2], // -x
        [1, 3, 7, 5], // +x
        [0, 1, 5, 4], // -y
        [2, 6, 7, 3], // +y
        [0, 2, 3, 1], // -z
        [4, 5, 7, 6], // +z
    ];
    let mut triangles = Vec::with_capacity(12);
    for f in faces {
        triangles.push([f[0], f[1], f[2]]);
        triangles.push([f[0], f[2], f[3]]);
    }
    TriMesh {
        vertices,
        triangles,
    }
}

/// Triangles of a closed cylinder along y.
fn cylinder_mesh(half_height: f64, radius: f64, segments: usize) -> TriMesh {
    let n = segments.max(3);
    let mut vertices = Vec::with_capacity(2 * n + 2);
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        let (x, z) = (radius * a.cos(), radius * a.sin());
        vertices.push([x, -half_height, z]);
        vertices.push([x, half_height, z]);
    }
    let (bottom, top) = (2 * n as u32, 2 * n as u32 + 1);
    vertices.push([0.0, -half_height, 0.0]);
    vertices.push([0.0, half_height, 0.0]);
    let mut triangles = Vec::with_capacity(4 * n);
    for k in 0..n as u32 {
        let j = (k + 1) % n as u32;
        let (b0, t0, b1, t1) = (2 * k, 2 * k + 1, 2 * j, 2 * j + 1);
        triangles.push([b0, t0, t1]);
        triangles.push([b0, t1, b1]);
        triangles.push([bottom, b0, b1]);
        triangles.push([top, t1, t0]);
    }
    TriMesh {
        vertices,
        triangles,
    }
}

fn transform_mesh(m: &TriMesh, iso: &Isometry3<f64>) -> TriMesh {
    TriMesh {
        vertices: m
            .vertices
            .iter()
            .map(|v| {
                let p = iso * nalgebra::Point3::new(v[0], v[1], v[2]);
                [p.x, p.y, p.z]
            })
            .collect(),
        triangles: m.triangles.clone(),
    }
}

impl ColliderDef {
    /// The rapier collider.
    fn rapier(&self, body: &str, index: usize) -> Result<rp::Collider, MachineError> {
        let bad = |reason: &str| MachineError::BadCollider {
            body: body.to_string(),
            collider: index,
            reason: reason.to_string(),
        };
        let b = match &self.shape {
            ColliderShape::Ball { radius } => rp::ColliderBuilder::ball(*radius),
            ColliderShape::Cuboid { half_extents: h } => rp::ColliderBuilder::cuboid(h.x, h.y, h.z),
            ColliderShape::Cylinder {
                half_height,
                radius,
            } => rp::ColliderBuilder::cylinder(*half_height, *radius),
            ColliderShape::Capsule {
                half_height,
                radius,
            } => rp::ColliderBuilder::capsule_y(*half_height, *radius),
            ColliderShape::ConvexHull { points } => {
                let pts: Vec<rp::Vector> = points.iter().map(|p| to_rp(*p)).collect();
                rp::ColliderBuilder::convex_hull(&pts)
                    .ok_or_else(|| bad("the convex hull of the points is degenerate"))?
            }
            ColliderShape::TriMesh(m) => {
                let v: Vec<rp::Vector> = m
                    .vertices
                    .iter()
                    .map(|p| rp::Vector::new(p[0], p[1], p[2]))
                    .collect();
                rp::ColliderBuilder::trimesh(v, m.triangles.clone())
                    .map_err(|e| bad(&format!("rapier refuses the mesh: {e}")))?
            }
        };
        Ok(b.position(iso_to_rp(&self.offset))
            .density(self.density)
            .friction(self.friction)
            .restitution(self.restitution)
            .build())
    }

    /// The DEM wall shape in the world frame for a body at `body_pose`.
    fn dem_shape(
        &self,
        collider: &rp::Collider,
        body_pose: &Isometry3<f64>,
        body: &str,
        index: usize,
    ) -> Result<Shape, MachineError> {
        let iso = body_pose * self.offset;
        let at = |x: f64, y: f64, z: f64| (iso * nalgebra::Point3::new(x, y, z)).coords;
        Ok(match &self.shape {
            ColliderShape::Ball { radius } => Shape::Capsule {
                a: at(0.0, 0.0, 0.0),
                b: at(0.0, 0.0, 0.0),
                radius: *radius,
            },
            ColliderShape::Capsule {
                half_height,
                radius,
            } => Shape::Capsule {
                a: at(0.0, -half_height, 0.0),
                b: at(0.0, *half_height, 0.0),
                radius: *radius,
            },
            ColliderShape::Cuboid { half_extents } => {
                Shape::Mesh(transform_mesh(&box_mesh(*half_extents), &iso))
            }
            ColliderShape::Cylinder {
                half_height,
                radius,
            } => Shape::Mesh(transform_mesh(
                &cylinder_mesh(*half_height, *radius, CYLINDER_SEGMENTS),
                &iso,
            )),
            ColliderShape::ConvexHull { .. } => {
                let Some(hull) = collider.shape().as_convex_polyhedron() else {
                    return Err(MachineError::BadCollider {
                        body: body.to_string(),
                        collider: index,
                        reason: "rapier did not build a convex polyhedron".into(),
                    });
                };
                let (v, t) = hull.to_trimesh();
                let m = TriMesh {
                    vertices: v.iter().map(|p| [p.x, p.y, p.z]).collect(),
                    triangles: t,
                };
                Shape::Mesh(transform_mesh(&m, &iso))
            }
            ColliderShape::TriMesh(m) => Shape::Mesh(transform_mesh(m, &iso)),
        })
    }
}

impl Machine {
    /// Builds rapier's world from the definitions and adds each body's walls to `walls`
    /// (named `body/collider`). `gravity` [m/s²] acts on the dynamic bodies; `substeps` DEM
    /// steps make one window.
    pub fn build(
        bodies: &[BodyDef],
        joints: &[JointDef],
        gravity: V3,
        substeps: u64,
        walls: &mut WallSet,
    ) -> Result<Self, MachineError> {
        let mut world = rp::PhysicsWorld::new();
        world.gravity = to_rp(gravity);
        let mut links = Vec::with_capacity(bodies.len());
        for b in bodies {
            links.push(Self::add_body(&mut world, b, walls)?);
        }
        let mut ground = None;
        let mut jl = Vec::with_capacity(joints.len());
        for j in joints {
            jl.push(Self::add_joint(&mut world, j, bodies, &links, &mut ground)?);
        }
        Ok(Self {
            world,
            links,
            joints: jl,
            substeps: substeps.max(1),
            windows: 0,
        })
    }

    /// Adds body `b` with its colliders to rapier's `world` (velocities set at the centre of
    /// mass) and the colliders that touch particles to `walls` as driven walls.
    fn add_body(
        world: &mut rp::PhysicsWorld,
        b: &BodyDef,
        walls: &mut WallSet,
    ) -> Result<BodyLink, MachineError> {
        let builder = match b.kind {
            BodyKind::Fixed => rp::RigidBodyBuilder::fixed(),
            BodyKind::Dynamic => rp::RigidBodyBuilder::dynamic(),
            BodyKind::Kinematic => rp::RigidBodyBuilder::kinematic_velocity_based(),
            BodyKind::Driven => rp::RigidBodyBuilder::kinematic_position_based(),
        };
        let rb = builder
            .pose(iso_to_rp(&b.pose))
            .linear_damping(b.linear_damping)
            .angular_damping(b.angular_damping)
            .can_sleep(false)
            .build();
        let h = world.bodies.insert(rb);
        let mut made = Vec::with_capacity(b.colliders.len());
        for (ci, c) in b.colliders.iter().enumerate() {
            let col = c.rapier(&b.name, ci)?;
            let ch = world
                .colliders
                .insert_with_parent(col, h, &mut world.bodies);
            made.push(ch);
        }
        let Some(rb) = world.bodies.get_mut(h) else {
            return Err(MachineError::Massless(b.name.clone()));
        };
        rb.recompute_mass_properties_from_colliders(&world.colliders);
        if b.kind == BodyKind::Dynamic && (rb.mass().is_nan() || rb.mass() <= 0.0) {
            return Err(MachineError::Massless(b.name.clone()));
        }
        let local_com = from_rp(rb.local_center_of_mass());
        let com0 = b.pose * nalgebra::Point3::from(local_com);
        // the velocity of the centre of mass from the origin's
        let v_com = b.velocity
            + b.angular_velocity
                .cross(&(com0.coords - b.pose.translation.vector));
        if b.kind != BodyKind::Fixed {
            rb.set_linvel(to_rp(v_com), true);
            rb.set_angvel(to_rp(b.angular_velocity), true);
        }
        let mut wall_handles = Vec::new();
        for (ci, (c, ch)) in b.colliders.iter().zip(&made).enumerate() {
            if !c.touches_particles {
                continue;
            }
            let Some(col) = world.colliders.get(*ch) else {
                continue;
            };
            let shape = c.dem_shape(col, &b.pose, &b.name, ci)?;
            let motion = Motion::Driven {
                t0: 0.0,
                displacement: V3::zeros(),
                rotation: UnitQuaternion::identity(),
                velocity: if b.kind == BodyKind::Fixed {
                    V3::zeros()
                } else {
                    v_com
                },
                omega: if b.kind == BodyKind::Fixed {
                    V3::zeros()
                } else {
                    b.angular_velocity
                },
                pivot: com0.coords,
            };
            let sv = b.pose.rotation * (c.offset.rotation * c.surface_velocity);
            // the wall's reference frame is the world frame at t = 0
            let wh = walls
                .insert(&format!("{}/{ci}", b.name), c.material, shape, motion, sv)
                .map_err(|source| MachineError::Wall {
                    body: b.name.clone(),
                    source,
                })?;
            if let ColliderShape::Cylinder { radius, .. } = &c.shape {
                // the faceted prism lies within R (1 − cos(π/n)) of its true cylinder
                let iso = b.pose * c.offset;
                let shell =
                    radius * (1.0 - (std::f64::consts::PI / CYLINDER_SEGMENTS as f64).cos());
                walls.declare_axis_symmetry(
                    wh,
                    iso.translation.vector,
                    iso.rotation * V3::y(),
                    shell,
                );
            }
            wall_handles.push(wh);
        }
        Ok(BodyLink {
            name: b.name.clone(),
            kind: b.kind,
            handle: h,
            walls: wall_handles,
            local_com,
            com0: com0.coords,
            rot0: b.pose.rotation,
            force: V3::zeros(),
            torque: V3::zeros(),
            impulse: V3::zeros(),
            command: None,
            origin0: b.pose.translation.vector,
            program: b.program.clone(),
        })
    }

    /// Adds joint `j` between two of `bodies` (already in `links`; a missing first body is
    /// the fixed `ground`, created on first use) to rapier's `world`, with its motor and limits.
    fn add_joint(
        world: &mut rp::PhysicsWorld,
        j: &JointDef,
        bodies: &[BodyDef],
        links: &[BodyLink],
        ground: &mut Option<rp::RigidBodyHandle>,
    ) -> Result<JointLink, MachineError> {
        let bad = |why: &str| MachineError::BadJoint(j.name.clone(), why.to_string());
        if j.body2 >= bodies.len() || j.body1.is_some_and(|b| b >= bodies.len()) {
            return Err(bad("names a body that does not exist"));
        }
        if j.body1 == Some(j.body2) {
            return Err(bad("joins a body to itself"));
        }
        let (h1, pose1) = match j.body1 {
            Some(b) => (links[b].handle, bodies[b].pose),
            None => {
                let g = *ground.get_or_insert_with(|| {
                    world.bodies.insert(rp::RigidBodyBuilder::fixed().build())
                });
                (g, Isometry3::identity())
            }
        };
        let (h2, pose2) = (links[j.body2].handle, bodies[j.body2].pose);
        let local = |pose: &Isometry3<f64>, p: V3| {
            to_rp(
                pose.inverse_transform_point(&nalgebra::Point3::from(p))
                    .coords,
            )
        };
        let local_axis =
            |pose: &Isometry3<f64>, a: V3| to_rp(pose.rotation.inverse_transform_vector(&a));
        let (mut g, axis): (rp::GenericJoint, _) = match j.kind {
            JointKind::Fixed => (rp::FixedJointBuilder::new().build().into(), None),
            JointKind::Revolute { axis } => (
                rp::RevoluteJointBuilder::new(local_axis(&pose1, axis))
                    .build()
                    .into(),
                Some((axis, rp::JointAxis::AngX)),
            ),
            JointKind::Prismatic { axis } => (
                rp::PrismaticJointBuilder::new(local_axis(&pose1, axis))
                    .build()
                    .into(),
                Some((axis, rp::JointAxis::LinX)),
            ),
        };
        g.set_local_anchor1(local(&pose1, j.anchor));
        g.set_local_anchor2(local(&pose2, j.anchor));
        if let JointKind::Fixed = j.kind {
            g.set_local_frame1(rp::Pose::from_parts(
                local(&pose1, j.anchor),
                quat_to_rp(&(pose1.rotation.inverse() * pose2.rotation)),
            ));
            g.set_local_frame2(rp::Pose::from_parts(
                local(&pose2, j.anchor),
                rp::Rotation::IDENTITY,
            ));
        }
        let free = axis.map(|(a, ax)| {
            g.set_local_axis1(local_axis(&pose1, a));
            g.set_local_axis2(local_axis(&pose2, a));
            ax
        });
        if let (Some(ax), Some(m)) = (free, j.motor) {
            g.set_motor(
                ax,
                m.target_position,
                m.target_velocity,
                m.stiffness,
                m.damping,
            );
            g.set_motor_max_force(ax, m.max_force);
        }
        if let (Some(ax), Some(l)) = (free, j.limits) {
            g.set_limits(ax, l);
        }
        let handle = world.impulse_joints.insert(h1, h2, g, true);
        Ok(JointLink {
            name: j.name.clone(),
            handle,
            axis: free,
        })
    }

    fn link(&self, name: &str) -> Result<usize, InputError> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .ok_or_else(|| InputError::Unknown {
                what: "body",
                name: name.to_string(),
            })
    }

    /// Index of the body called `name`.
    pub fn body_index(&self, name: &str) -> Option<usize> {
        self.link(name).ok()
    }

    /// State of body `i` (declaration order).
    pub fn body_state(&self, i: usize) -> Option<BodyState> {
        let l = self.links.get(i)?;
        let rb = self.world.bodies.get(l.handle)?;
        let p = rb.position();
        let pose = Isometry3::from_parts(
            Translation3::from(from_rp(p.translation)),
            quat_from_rp(p.rotation),
        );
        Some(BodyState {
            pose,
            center_of_mass: (pose * nalgebra::Point3::from(l.local_com)).coords,
            velocity: from_rp(rb.linvel()),
            angular_velocity: from_rp(rb.angvel()),
            mass: rb.mass(),
        })
    }

    /// Sets the velocity of kinematic body `name` (its origin's velocity [m/s] and angular
    /// velocity [rad/s]) from the next window on.
    pub fn set_velocity(&mut self, name: &str, v: V3, w: V3) -> Result<(), InputError> {
        let i = self.link(name)?;
        if !(v.iter().chain(w.iter()).all(|x| x.is_finite())) {
            return Err(InputError::NonFinite(name.to_string()));
        }
        let l = &self.links[i];
        if l.kind != BodyKind::Kinematic {
            return Err(InputError::WrongKind {
                name: name.to_string(),
                kind: l.kind,
                reason: "only kinematic bodies take a velocity; driven bodies take a pose",
            });
        }
        let (h, lc) = (l.handle, l.local_com);
        if let Some(rb) = self.world.bodies.get_mut(h) {
            let p = rb.position();
            let com = from_rp(p.translation + p.rotation * to_rp(lc));
            let v_com = v + w.cross(&(com - from_rp(p.translation)));
            rb.set_linvel(to_rp(v_com), true);
            rb.set_angvel(to_rp(w), true);
        }
        Ok(())
    }

    /// Sets the pose of driven body `name` at the start of the next window and its velocity
    /// over that window (origin velocity [m/s], angular velocity [rad/s]): a master that owns
    /// the body drives it this way.
    pub fn drive(
        &mut self,
        name: &str,
        pose: Isometry3<f64>,
        v: V3,
        w: V3,
    ) -> Result<(), InputError> {
        let i = self.link(name)?;
        let finite = v.iter().chain(w.iter()).all(|x| x.is_finite())
            && pose.translation.vector.iter().all(|x| x.is_finite())
            && pose.rotation.coords.iter().all(|x| x.is_finite());
        if !finite {
            return Err(InputError::NonFinite(name.to_string()));
        }
        let l = &mut self.links[i];
        if l.kind != BodyKind::Driven {
            return Err(InputError::WrongKind {
                name: name.to_string(),
                kind: l.kind,
                reason: "only driven bodies take a pose",
            });
        }
        l.command = Some((pose, v, w));
        Ok(())
    }

    /// Sets the motor target velocity of joint `name` [rad/s or m/s].
    pub fn set_motor_velocity(&mut self, name: &str, v: f64) -> Result<(), InputError> {
        let unknown = || InputError::Unknown {
            what: "joint with a motor",
            name: name.to_string(),
        };
        if !v.is_finite() {
            return Err(InputError::NonFinite(name.to_string()));
        }
        let j = self
            .joints
            .iter()
            .find(|j| j.name == name)
            .ok_or_else(unknown)?;
        let ax = j.axis.ok_or_else(unknown)?;
        let joint = self
            .world
            .impulse_joints
            .get_mut(j.handle, true)
            .ok_or_else(unknown)?;
        let m = joint.data.motor(ax).copied().ok_or_else(unknown)?;
        joint
            .data
            .set_motor(ax, m.target_pos, v, m.stiffness, m.damping);
        Ok(())
    }

    /// Start of a window at time `t` [s]: applies the masters' commands and reads every
    /// body's pose and twist into its walls. Returns how far any
    /// wall surface jumped from where its previous motion had put it [m].
    pub fn begin_window(&mut self, walls: &mut WallSet, t: f64, dt: f64) -> f64 {
        let h = self.substeps as f64 * dt;
        let mut jump: f64 = 0.0;
        for l in &mut self.links {
            let Some(rb) = self.world.bodies.get_mut(l.handle) else {
                continue;
            };
            if l.command.is_none()
                && let Some(p) = &l.program
            {
                // the window's start on the window clock, so that a master counting windows
                // computes the same instant
                l.command = Some(p.command(l.origin0, l.rot0, self.windows as f64 * h, h));
            }
            if let Some((pose, v, w)) = l.command.take() {
                let com = pose * nalgebra::Point3::from(l.local_com);
                let v_com = v + w.cross(&(com.coords - pose.translation.vector));
                rb.set_position(iso_to_rp(&pose), true);
                rb.set_linvel(to_rp(v_com), true);
                rb.set_angvel(to_rp(w), true);
                // rapier moves the body to where the twist takes it over the window
                let next = Isometry3::from_parts(
                    Translation3::from(pose.translation.vector + v * h),
                    UnitQuaternion::from_scaled_axis(w * h) * pose.rotation,
                );
                rb.set_next_kinematic_position(iso_to_rp(&next));
            } else if l.kind == BodyKind::Driven {
                // no new command: hold the last velocity
                let p = *rb.position();
                let (v, w) = (rb.linvel(), rb.angvel());
                let next = rp::Pose::from_parts(
                    p.translation + v * h,
                    rp::Rotation::from_scaled_axis(w * h) * p.rotation,
                );
                rb.set_next_kinematic_position(next);
            }
            if l.kind == BodyKind::Fixed {
                continue;
            }
            let p = rb.position();
            let rot = quat_from_rp(p.rotation);
            let com = from_rp(p.translation) + rot * l.local_com;
            let pose = Pose {
                displacement: com - l.com0,
                rotation: rot * l.rot0.inverse(),
                velocity: from_rp(rb.linvel()),
                omega: from_rp(rb.angvel()),
                pivot: l.com0,
            };
            for &wh in &l.walls {
                if let Some(d) = walls.drive(wh, t, pose) {
                    jump = jump.max(d);
                }
            }
        }
        jump
    }

    /// End of a window of `substeps · dt`: the mean particle wrench of each body over the
    /// window goes into rapier (dynamic bodies) and into [`BodyLink::force`]/`torque` (all),
    /// then rapier steps once.
    pub fn end_window(&mut self, walls: &mut WallSet, dt: f64) {
        let h = self.substeps as f64 * dt;
        for l in &mut self.links {
            let (mut f, mut tq) = (V3::zeros(), V3::zeros());
            for &wh in &l.walls {
                if let Some(w) = walls.walls.get(wh.0 as usize) {
                    f += w.impulse;
                    tq += w.angular_impulse;
                }
            }
            l.force = f / h;
            l.torque = tq / h;
            l.impulse = f;
            if l.kind == BodyKind::Dynamic
                && let Some(rb) = self.world.bodies.get_mut(l.handle)
            {
                rb.reset_forces(true);
                rb.reset_torques(true);
                rb.add_force(to_rp(l.force), true);
                rb.add_torque(to_rp(l.torque), true);
            }
        }
        walls.clear_impulses();
        self.world.integration_parameters.dt = h;
        self.world.step();
        self.windows += 1;
    }

    /// The dynamic bodies' states as floats, 13 per body in declaration order: position [m]
    /// (3), rotation quaternion (x, y, z, w), linear [m/s] and angular velocity [rad/s] (3
    /// each). What a decomposed run broadcasts from rank 0 after each window
    /// ([`Machine::set_dynamic_states`]).
    pub fn dynamic_states(&self) -> Vec<f64> {
        let mut out = Vec::new();
        for l in self.links.iter().filter(|l| l.kind == BodyKind::Dynamic) {
            let Some(rb) = self.world.bodies.get(l.handle) else {
                // no such body here: nothing a receiver may take
                out.extend_from_slice(&[f64::NAN; 13]);
                continue;
            };
            let (p, v, w) = (rb.position(), rb.linvel(), rb.angvel());
            let (t, q) = (p.translation, p.rotation);
            out.extend_from_slice(&[
                t.x, t.y, t.z, q.x, q.y, q.z, q.w, v.x, v.y, v.z, w.x, w.y, w.z,
            ]);
        }
        out
    }

    /// Sets the dynamic bodies' states from [`Machine::dynamic_states`]' floats (a slice of
    /// another length is ignored, and so is a body whose floats are not finite or whose
    /// quaternion is zero). Values equal to the body's own leave it untouched, so a rank whose
    /// rapier stepped like rank 0's keeps its state bit for bit.
    pub fn set_dynamic_states(&mut self, states: &[f64]) {
        let dynamic = self.links.iter().filter(|l| l.kind == BodyKind::Dynamic);
        if states.len() != 13 * dynamic.clone().count() {
            return;
        }
        for (l, c) in dynamic.zip(states.chunks_exact(13)) {
            let quat_norm2: f64 = c[3..7].iter().map(|x| x * x).sum();
            if !c.iter().all(|x| x.is_finite()) || quat_norm2 == 0.0 {
                continue;
            }
            let Some(rb) = self.world.bodies.get_mut(l.handle) else {
                continue;
            };
            let pose = rp::Pose::from_parts(
                rp::Vector::new(c[0], c[1], c[2]),
                rp::Rotation::from_xyzw(c[3], c[4], c[5], c[6]),
            );
            let (v, w) = (
                rp::Vector::new(c[7], c[8], c[9]),
                rp::Vector::new(c[10], c[11], c[12]),
            );
            if *rb.position() != pose {
                rb.set_position(pose, false);
            }
            if rb.linvel() != v {
                rb.set_linvel(v, false);
            }
            if rb.angvel() != w {
                rb.set_angvel(w, false);
            }
        }
    }

    /// Normal impulse rapier's contacts applied between bodies `a` and `b` (declaration
    /// indices) in the last step, on `a` [N·s] (zero when they do not touch; friction
    /// impulses are not included).
    pub fn contact_impulse(&self, a: usize, b: usize) -> V3 {
        let (Some(la), Some(lb)) = (self.links.get(a), self.links.get(b)) else {
            return V3::zeros();
        };
        let mut total = V3::zeros();
        for pair in self.world.narrow_phase.contact_pairs() {
            let (Some(c1), Some(c2)) = (
                self.world.colliders.get(pair.collider1),
                self.world.colliders.get(pair.collider2),
            ) else {
                continue;
            };
            let (p1, p2) = (c1.parent(), c2.parent());
            let sign = if p1 == Some(la.handle) && p2 == Some(lb.handle) {
                -1.0
            } else if p1 == Some(lb.handle) && p2 == Some(la.handle) {
                1.0
            } else {
                continue;
            };
            for m in pair.manifolds() {
                let n = from_rp(m.data.normal);
                let s: f64 = m.points.iter().map(|p| p.data.impulse).sum();
                // the normal points from collider 1 to collider 2: collider 1 is pushed along −n
                total += n * (s * sign);
            }
        }
        total
    }
}

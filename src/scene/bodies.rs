//! `[[bodies]]`, `[[joints]]` and `[coupling]` sections of a scene file: the rigid-body
//! machine beside the material (rapier3d, see [`crate::coupling`]). 3-D scenes only.
//!
//! ```toml
//! [coupling]
//! substeps = 10                 # DEM steps per rapier step (the coupling window)
//!
//! [[bodies]]
//! name = "plate"
//! kind = "dynamic"              # fixed | dynamic | kinematic | driven
//! position = [0.0, 0.0, 0.1]    # body origin at t = 0 [m]
//! rotation = [0.0, 0.0, 0.0]    # rotation vector: axis × angle [deg]
//! velocity = [0.0, 0.0, 0.0]    # of the body origin [m/s]
//! angular_velocity = [0.0, 0.0, 0.0]   # [rad/s]
//! # driven bodies: a motion table followed when no master commands the body
//! # motion = { times = [0, 1], displacement = [[0,0,0],[0.1,0,0]], angle = [0, 30], axis = [0, 1, 0] }
//! # or: motion = { file = "dig.csv" }   # columns t, dx, dy, dz [, angle_deg]; about the body origin
//! # interpolation = "monotone_cubic" in the table: a continuous velocity through the rows
//! # (no overshoot, at rest at the first and last row); default "linear"
//! [[bodies.colliders]]
//! shape = "cuboid"              # ball | cuboid | cylinder | capsule | convex_hull | mesh
//! half_extents = [0.05, 0.05, 0.01]    # cuboid [m]
//! # radius = 0.02; half_height = 0.05  # ball, cylinder, capsule (axis along local y) [m]
//! # points = [[x, y, z], ...]          # convex_hull [m]
//! # file = "part.stl"; scale = 0.001   # mesh
//! offset = [0.0, 0.0, 0.0]      # collider origin in the body frame [m]
//! density = 7800.0              # [kg/m³]
//! material = "steel"            # the DEM material particles see
//! friction = 0.5                # rapier body–body contacts [-]
//! surface_velocity = [1.0, 0.0, 0.0]   # belt speed in the body frame [m/s]
//!
//! [[joints]]
//! name = "hinge"
//! kind = "revolute"             # fixed | revolute | prismatic
//! bodies = ["world", "chute"]
//! anchor = [0.0, 0.0, 0.3]      # world frame at t = 0 [m]
//! axis = [0.0, 1.0, 0.0]        # revolute, prismatic (world frame at t = 0)
//! motor = { target_velocity = 0.0, target_position = 0.0, stiffness = 1e4, damping = 100.0, max_force = 1e3 }
//! ```

use super::{Scene, SceneError};
use crate::coupling::{
    BodyDef, BodyKind, BodyProgram, ColliderDef, ColliderShape, Interpolation, JointDef, JointKind,
    Machine, MotorDef,
};
use crate::data::MaterialSet;
use crate::geometry;
use crate::walls::WallSet;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

type V3 = Vector3<f64>;

/// `[coupling]`
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CouplingSection {
    /// DEM steps per rapier step (default 10)
    pub substeps: Option<u64>,
}

/// `[[bodies.colliders]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColliderSection {
    /// ball, cuboid, cylinder, capsule, convex_hull or mesh
    pub shape: String,
    /// ball, cylinder, capsule radius [m]
    pub radius: Option<f64>,
    /// cylinder, capsule half height along local y [m]
    pub half_height: Option<f64>,
    /// cuboid half extents [m]
    pub half_extents: Option<Vec<f64>>,
    /// convex hull points [m]
    pub points: Option<Vec<Vec<f64>>>,
    /// mesh file relative to the scene file (STL or OBJ)
    pub file: Option<String>,
    /// metres per mesh file unit (default 1)
    pub scale: Option<f64>,
    /// collider origin in the body frame [m]
    pub offset: Option<Vec<f64>>,
    /// collider rotation in the body frame, rotation vector [deg]
    pub rotation: Option<Vec<f64>>,
    /// density [kg/m³] (default 1000; 0 for a massless collider)
    pub density: Option<f64>,
    /// DEM material the particles see
    pub material: String,
    /// friction of rapier's body–body contacts [-] (default 0.5)
    pub friction: Option<f64>,
    /// restitution of rapier's body–body contacts [-] (default 0)
    pub restitution: Option<f64>,
    /// belt velocity of the surface in the body frame [m/s]
    pub surface_velocity: Option<Vec<f64>>,
    /// false when particles never touch it (default true)
    pub particles: Option<bool>,
}

/// `[[bodies]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySection {
    /// name
    pub name: String,
    /// fixed, dynamic, kinematic or driven
    pub kind: String,
    /// body origin at t = 0 [m]
    pub position: Vec<f64>,
    /// rotation vector [deg]
    pub rotation: Option<Vec<f64>>,
    /// velocity of the origin [m/s]
    pub velocity: Option<Vec<f64>>,
    /// angular velocity [rad/s]
    pub angular_velocity: Option<Vec<f64>>,
    /// rapier linear damping [1/s]
    pub linear_damping: Option<f64>,
    /// rapier angular damping [1/s]
    pub angular_damping: Option<f64>,
    /// driven bodies: a motion table the body follows when no master commands it (times [s],
    /// displacement of the body origin [m], angle [deg] about `axis` through the body origin;
    /// inline or a CSV file `t, dx, dy, dz[, angle_deg]`)
    pub motion: Option<super::MotionSection>,
    /// colliders
    pub colliders: Vec<ColliderSection>,
}

/// `[joints.motor]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSection {
    /// target velocity [rad/s or m/s]
    pub target_velocity: Option<f64>,
    /// target position [rad or m]
    pub target_position: Option<f64>,
    /// stiffness [N·m/rad or N/m]
    pub stiffness: Option<f64>,
    /// damping [N·m·s/rad or N·s/m]
    pub damping: Option<f64>,
    /// largest force or torque [N or N·m] (default unlimited)
    pub max_force: Option<f64>,
}

/// `[[joints]]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSection {
    /// name
    pub name: String,
    /// fixed, revolute or prismatic
    pub kind: String,
    /// the two bodies ("world" for the ground)
    pub bodies: [String; 2],
    /// joint point, world frame at t = 0 [m]
    pub anchor: Vec<f64>,
    /// free axis, world frame at t = 0
    pub axis: Option<Vec<f64>>,
    /// limits of the free coordinate [rad or m]
    pub limits: Option<[f64; 2]>,
    /// motor on the free axis
    pub motor: Option<MotorSection>,
}

impl Scene {
    fn v3_3d(&self, key: &str, v: &[f64]) -> Result<V3, SceneError> {
        if v.len() != 3 {
            return Err(self.err(key, format!("expected 3 components (got {})", v.len())));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(self.err(key, format!("must be finite (got {x})")));
        }
        Ok(V3::new(v[0], v[1], v[2]))
    }

    fn opt_v3_3d(&self, key: &str, v: &Option<Vec<f64>>) -> Result<V3, SceneError> {
        v.as_ref().map_or(Ok(V3::zeros()), |v| self.v3_3d(key, v))
    }

    fn rotation_deg(
        &self,
        key: &str,
        v: &Option<Vec<f64>>,
    ) -> Result<UnitQuaternion<f64>, SceneError> {
        Ok(UnitQuaternion::from_scaled_axis(
            self.opt_v3_3d(key, v)? * (std::f64::consts::PI / 180.0),
        ))
    }

    fn collider(
        &self,
        key: &str,
        c: &ColliderSection,
        mats: &MaterialSet,
    ) -> Result<ColliderDef, SceneError> {
        let k = |x: &str| format!("{key}.{x}");
        let need = |v: Option<f64>, x: &str| -> Result<f64, SceneError> {
            match v {
                Some(v) => self.positive(&k(x), v, "m"),
                None => Err(self.err(
                    k(x),
                    format!("missing: shape \"{}\" needs {x} [m]", c.shape),
                )),
            }
        };
        let shape = match c.shape.as_str() {
            "ball" => ColliderShape::Ball {
                radius: need(c.radius, "radius")?,
            },
            "cuboid" => {
                let Some(h) = &c.half_extents else {
                    return Err(self.err(
                        k("half_extents"),
                        "missing: a cuboid needs half_extents [m]",
                    ));
                };
                let h = self.v3_3d(&k("half_extents"), h)?;
                if h.iter().any(|x| *x <= 0.0) {
                    return Err(self.err(k("half_extents"), "must all be > 0 [m]"));
                }
                ColliderShape::Cuboid { half_extents: h }
            }
            "cylinder" => ColliderShape::Cylinder {
                half_height: need(c.half_height, "half_height")?,
                radius: need(c.radius, "radius")?,
            },
            "capsule" => ColliderShape::Capsule {
                half_height: need(c.half_height, "half_height")?,
                radius: need(c.radius, "radius")?,
            },
            "convex_hull" => {
                let Some(p) = &c.points else {
                    return Err(self.err(k("points"), "missing: a convex hull needs points [m]"));
                };
                if p.len() < 4 {
                    return Err(self.err(k("points"), "a convex hull needs at least 4 points"));
                }
                let pts: Result<Vec<V3>, _> =
                    p.iter().map(|q| self.v3_3d(&k("points"), q)).collect();
                ColliderShape::ConvexHull { points: pts? }
            }
            "mesh" => {
                let Some(file) = &c.file else {
                    return Err(self.err(k("file"), "missing: a mesh collider needs file"));
                };
                let path = self.relative(file);
                let (mesh, _) = geometry::load(&path, c.scale.unwrap_or(1.0)).map_err(|e| {
                    let key = if matches!(e, geometry::MeshError::InvalidScale { .. }) {
                        k("scale")
                    } else {
                        k("file")
                    };
                    self.err(key, e.to_string())
                })?;
                if mesh.triangles.is_empty() {
                    return Err(self.err(k("file"), format!("{}: no triangles", path.display())));
                }
                ColliderShape::TriMesh(mesh)
            }
            o => {
                return Err(self.err(
                    k("shape"),
                    format!(
                        "must be ball, cuboid, cylinder, capsule, convex_hull or mesh (got \"{o}\")"
                    ),
                ));
            }
        };
        let density = c.density.unwrap_or(1000.0);
        if !(density.is_finite() && density >= 0.0) {
            return Err(self.err(k("density"), format!("must be ≥ 0 (got {density} kg/m³)")));
        }
        let friction = c.friction.unwrap_or(0.5);
        if !(friction.is_finite() && friction >= 0.0) {
            return Err(self.err(k("friction"), format!("must be ≥ 0 (got {friction})")));
        }
        let restitution = self.range(
            &k("restitution"),
            c.restitution.unwrap_or(0.0),
            0.0,
            1.0,
            "[0, 1]",
        )?;
        let m = self.material_id(mats, &k("material"), &c.material)?;
        Ok(ColliderDef {
            shape,
            offset: Isometry3::from_parts(
                Translation3::from(self.opt_v3_3d(&k("offset"), &c.offset)?),
                self.rotation_deg(&k("rotation"), &c.rotation)?,
            ),
            density,
            friction,
            restitution,
            material: m.0,
            surface_velocity: self.opt_v3_3d(&k("surface_velocity"), &c.surface_velocity)?,
            touches_particles: c.particles.unwrap_or(true),
        })
    }

    /// Builds the machine of `[[bodies]]` and `[[joints]]` (None when the scene has no body),
    /// adding the bodies' walls to `walls`.
    pub(super) fn build_machine(
        &self,
        dim: usize,
        mats: &MaterialSet,
        gravity: V3,
        walls: &mut WallSet,
    ) -> Result<Option<Machine>, SceneError> {
        let f = &self.file;
        if f.bodies.is_empty() {
            if !f.joints.is_empty() {
                return Err(self.err("joints", "joints need [[bodies]]"));
            }
            return Ok(None);
        }
        if dim != 3 {
            return Err(self.err("bodies", "rigid bodies need a 3-D scene"));
        }
        let substeps = f.coupling.substeps.unwrap_or(10);
        if substeps == 0 {
            return Err(self.err("coupling.substeps", "must be ≥ 1"));
        }
        let mut defs = Vec::with_capacity(f.bodies.len());
        for (i, b) in f.bodies.iter().enumerate() {
            defs.push(self.body_def(i, b, mats)?);
        }
        let mut joints = Vec::with_capacity(f.joints.len());
        for (i, j) in f.joints.iter().enumerate() {
            joints.push(self.joint_def(i, j)?);
        }
        Machine::build(&defs, &joints, gravity, substeps, walls)
            .map(Some)
            .map_err(|e| self.err("bodies", e.to_string()))
    }

    /// `bodies[i]`: a rigid body with its kind, pose (position [m], rotation [°]), velocities
    /// [m/s, rad/s], colliders and damping [1/s].
    fn body_def(
        &self,
        i: usize,
        b: &BodySection,
        mats: &MaterialSet,
    ) -> Result<BodyDef, SceneError> {
        let f = &self.file;
        let k = |x: &str| format!("bodies[{i}].{x}");
        if f.bodies[..i].iter().any(|o| o.name == b.name) || b.name == "world" {
            return Err(self.err(k("name"), format!("\"{}\" is taken", b.name)));
        }
        let kind = match b.kind.as_str() {
            "fixed" => BodyKind::Fixed,
            "dynamic" => BodyKind::Dynamic,
            "kinematic" => BodyKind::Kinematic,
            "driven" => BodyKind::Driven,
            o => {
                return Err(self.err(
                    k("kind"),
                    format!("must be fixed, dynamic, kinematic or driven (got \"{o}\")"),
                ));
            }
        };
        if b.colliders.is_empty() {
            return Err(self.err(k("colliders"), "a body needs at least one collider"));
        }
        let mut cols = Vec::with_capacity(b.colliders.len());
        for (ci, c) in b.colliders.iter().enumerate() {
            cols.push(self.collider(&format!("bodies[{i}].colliders[{ci}]"), c, mats)?);
        }
        let damping = |v: Option<f64>, x: &str| -> Result<f64, SceneError> {
            let v = v.unwrap_or(0.0);
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(self.err(k(x), format!("must be ≥ 0 (got {v} 1/s)")))
            }
        };
        let def = BodyDef {
            name: b.name.clone(),
            kind,
            pose: Isometry3::from_parts(
                Translation3::from(self.v3_3d(&k("position"), &b.position)?),
                self.rotation_deg(&k("rotation"), &b.rotation)?,
            ),
            velocity: self.opt_v3_3d(&k("velocity"), &b.velocity)?,
            angular_velocity: self.opt_v3_3d(&k("angular_velocity"), &b.angular_velocity)?,
            colliders: cols,
            linear_damping: damping(b.linear_damping, "linear_damping")?,
            angular_damping: damping(b.angular_damping, "angular_damping")?,
            program: match &b.motion {
                None => None,
                Some(m) => Some(self.body_program(i, b, m, kind)?),
            },
        };
        if kind == BodyKind::Fixed
            && (def.velocity.norm() > 0.0 || def.angular_velocity.norm() > 0.0)
        {
            return Err(self.err(k("velocity"), "a fixed body cannot move; use kinematic"));
        }
        Ok(def)
    }

    /// `bodies[i].motion`: the motion table of a driven body (see [`BodyProgram`]).
    fn body_program(
        &self,
        i: usize,
        b: &BodySection,
        m: &super::MotionSection,
        kind: BodyKind,
    ) -> Result<BodyProgram, SceneError> {
        let k = |x: &str| format!("bodies[{i}].{x}");
        if kind != BodyKind::Driven {
            return Err(self.err(
                k("motion"),
                format!(
                    "only a driven body follows a motion table (body \"{}\" is {})",
                    b.name, b.kind
                ),
            ));
        }
        if m.pivot.is_some() {
            return Err(self.err(
                k("motion.pivot"),
                "a body's table turns it about its own origin (bodies[].position); give no pivot",
            ));
        }
        if b.velocity.is_some() || b.angular_velocity.is_some() {
            return Err(self.err(
                k("velocity"),
                "a body with a motion table takes its velocity from the table",
            ));
        }
        match self.table_motion::<crate::math::Spatial>(&format!("bodies[{i}]"), m, V3::zeros())? {
            crate::walls::Motion::Table {
                times,
                displacement,
                angle,
                axis,
                ..
            } => Ok(BodyProgram {
                times,
                displacement,
                angle,
                axis,
                interpolation: match m.interpolation.as_deref() {
                    None | Some("linear") => Interpolation::Linear,
                    Some("monotone_cubic") => Interpolation::MonotoneCubic,
                    Some(other) => {
                        return Err(self.err(
                            k("motion.interpolation"),
                            format!("unknown \"{other}\" (linear or monotone_cubic)"),
                        ));
                    }
                },
            }),
            _ => Err(self.err(k("motion"), "not a motion table")),
        }
    }

    /// `joints[i]`: a joint between two bodies (the first may be `"world"`) with its kind,
    /// axis, anchor [m], motor and limits.
    fn joint_def(&self, i: usize, j: &JointSection) -> Result<JointDef, SceneError> {
        let f = &self.file;
        let k = |x: &str| format!("joints[{i}].{x}");
        let find = |name: &str| -> Result<Option<usize>, SceneError> {
            if name == "world" {
                return Ok(None);
            }
            f.bodies
                .iter()
                .position(|b| b.name == name)
                .map(Some)
                .ok_or_else(|| self.err(k("bodies"), format!("no body named \"{name}\"")))
        };
        let b1 = find(&j.bodies[0])?;
        let Some(b2) = find(&j.bodies[1])? else {
            return Err(self.err(k("bodies"), "the second body cannot be \"world\""));
        };
        let axis = || -> Result<V3, SceneError> {
            let Some(a) = &j.axis else {
                return Err(self.err(k("axis"), "missing: this joint needs an axis"));
            };
            let a = self.v3_3d(&k("axis"), a)?;
            if a.norm() == 0.0 {
                return Err(self.err(k("axis"), "must not be the zero vector"));
            }
            Ok(a.normalize())
        };
        let kind = match j.kind.as_str() {
            "fixed" => JointKind::Fixed,
            "revolute" => JointKind::Revolute { axis: axis()? },
            "prismatic" => JointKind::Prismatic { axis: axis()? },
            o => {
                return Err(self.err(
                    k("kind"),
                    format!("must be fixed, revolute or prismatic (got \"{o}\")"),
                ));
            }
        };
        if j.motor.is_some() && kind == JointKind::Fixed {
            return Err(self.err(k("motor"), "a fixed joint has no free axis to drive"));
        }
        let motor = match &j.motor {
            None => None,
            Some(m) => Some(self.motor_def(i, m)?),
        };
        if let Some([a, b]) = j.limits
            && !(a.is_finite() && b.is_finite() && a <= b)
        {
            return Err(self.err(k("limits"), "must be [min, max] with min ≤ max"));
        }
        Ok(JointDef {
            name: j.name.clone(),
            kind,
            body1: b1,
            body2: b2,
            anchor: self.v3_3d(&k("anchor"), &j.anchor)?,
            motor,
            limits: j.limits,
        })
    }

    /// `joints[i].motor`: target velocity and position, stiffness, damping and force cap
    /// (unbounded by default).
    fn motor_def(&self, i: usize, m: &MotorSection) -> Result<MotorDef, SceneError> {
        let k = |x: &str| format!("joints[{i}].{x}");
        let nonneg = |v: Option<f64>, x: &str, d: f64| -> Result<f64, SceneError> {
            let v = v.unwrap_or(d);
            if v.is_finite() && v >= 0.0 || (x == "max_force" && v == f64::INFINITY) {
                Ok(v)
            } else {
                Err(self.err(k(&format!("motor.{x}")), format!("must be ≥ 0 (got {v})")))
            }
        };
        let tv = m.target_velocity.unwrap_or(0.0);
        let tp = m.target_position.unwrap_or(0.0);
        if !(tv.is_finite() && tp.is_finite()) {
            return Err(self.err(k("motor"), "targets must be finite"));
        }
        Ok(MotorDef {
            target_velocity: tv,
            target_position: tp,
            stiffness: nonneg(m.stiffness, "stiffness", 0.0)?,
            damping: nonneg(m.damping, "damping", 0.0)?,
            max_force: nonneg(m.max_force, "max_force", f64::INFINITY)?,
        })
    }
}

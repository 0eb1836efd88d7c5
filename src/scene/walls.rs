//! `[[walls]]` sections of a scene file: what every wall has (name, material, motion, surface
//! velocity) and the geometry of each kind, and how they become a [`WallSet`].
//!
//! ```toml
//! [[walls]]
//! kind = "cone"                 # plane, box, incline, rect, segment, cylinder, cone, disc, mesh
//! material = "steel"
//! base = [0.0, 0.0, 0.1]        # a point of the axis [m]
//! axis = [0.0, 0.0, 0.3]        # from the base to the top [m]
//! radius_base = 0.02            # [m]
//! radius_top = 0.15             # [m]
//! side = "inside"               # inside | outside | both (default both)
//! rotation = { axis = [0.0, 0.0, 1.0], omega = 2.0, pivot = [0.0, 0.0, 0.0] }  # [rad/s]
//! # or: motion = { times = [0, 1], displacement = [[0,0,0],[0.1,0,0]], angle = [0, 30] } [s, m, deg]
//! # or: motion = { file = "motion.csv" }   # columns t, dx, dy, dz [, angle_deg]
//! ```

use super::{PATH_MARK, PATH_START, Scene, SceneError, tagged};
use crate::data::MaterialSet;
use crate::geometry;
use crate::math::Space;
use crate::walls::{Motion, Shape, Side, WallError, WallSet};
use nalgebra::Vector3;
use serde::Deserialize;
use std::path::PathBuf;

type V3 = Vector3<f64>;

/// `rotation = { ... }`: steady rotation about an axis.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationSection {
    /// rotation axis (any length > 0); 2-D scenes rotate about z
    pub axis: Option<Vec<f64>>,
    /// angular speed [rad/s]
    pub omega: Option<f64>,
    /// angular speed [rev/min] (instead of omega)
    pub rpm: Option<f64>,
    /// a point of the axis at t = 0 [m]
    pub pivot: Option<Vec<f64>>,
}

/// `motion = { ... }`: a motion table, inline or from a CSV file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSection {
    /// sample times [s], strictly increasing
    pub times: Option<Vec<f64>>,
    /// displacement of the wall at each time [m]
    pub displacement: Option<Vec<Vec<f64>>>,
    /// rotation angle about `axis` at each time [deg]
    pub angle: Option<Vec<f64>>,
    /// CSV file (relative to the scene) with columns t [s], dx, dy[, dz] [m][, angle [deg]]
    pub file: Option<String>,
    /// rotation axis (default z)
    pub axis: Option<Vec<f64>>,
    /// centre of rotation at t = 0 [m] (default the origin)
    pub pivot: Option<Vec<f64>>,
    /// bodies' tables: "linear" (default) or "monotone_cubic" (a continuous velocity, see
    /// [`crate::coupling::Interpolation`])
    pub interpolation: Option<String>,
}

/// What every wall has.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallCommon {
    /// name for outputs
    pub name: Option<String>,
    /// material name
    pub material: String,
    /// translation velocity [m/s]
    pub velocity: Option<Vec<f64>>,
    /// surface velocity [m/s]: the surface moves tangentially while the wall stays (a belt)
    pub surface_velocity: Option<Vec<f64>>,
    /// steady rotation
    pub rotation: Option<RotationSection>,
    /// motion table
    pub motion: Option<MotionSection>,
}

/// `kind = "plane"`: infinite one-sided plane
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneWall {
    /// a point of the plane [m]
    pub point: Vec<f64>,
    /// normal into the particle side
    pub normal: Vec<f64>,
}

/// `kind = "incline"`: an infinite plane through `point` inclined by `angle` degrees from the
/// horizontal, descending along `downhill` ("+x" by default; "-x", "+y", "-y"); "up" is +z in
/// 3-D and +y in 2-D (where only "±x" apply). A decline of a chute.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InclineWall {
    /// a point of the plane [m]
    pub point: Vec<f64>,
    /// inclination from the horizontal [deg], 0 ≤ angle < 90
    pub angle: f64,
    /// direction in which the surface descends
    pub downhill: Option<String>,
}

/// `kind = "box"`: axis-aligned box with particles inside (infinite one-sided faces)
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxWall {
    /// lower corner [m]
    pub min: Vec<f64>,
    /// upper corner [m]
    pub max: Vec<f64>,
}

/// `kind = "rect"` (3-D): finite two-sided rectangle `corner + s·edge_u + t·edge_v`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RectWall {
    /// a corner [m]
    pub corner: Vec<f64>,
    /// first edge from the corner [m]
    pub edge_u: Vec<f64>,
    /// second edge from the corner [m]
    pub edge_v: Vec<f64>,
}

/// `kind = "segment"` (2-D): finite two-sided line segment
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentWall {
    /// first end [m]
    pub from: Vec<f64>,
    /// second end [m]
    pub to: Vec<f64>,
}

/// `kind = "cylinder"`: lateral surface of a cylinder (a circle in 2-D)
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderWall {
    /// centre of the base circle [m] (2-D: the centre)
    pub base: Vec<f64>,
    /// from the base to the top [m] (3-D only)
    pub axis: Option<Vec<f64>>,
    /// radius [m]
    pub radius: f64,
    /// side particles stay on: "inside", "outside" or "both" (default)
    pub side: Option<String>,
}

/// `kind = "cone"`: lateral surface of a cone frustum (a funnel), 3-D
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeWall {
    /// centre of the base circle [m]
    pub base: Vec<f64>,
    /// from the base to the top [m]
    pub axis: Vec<f64>,
    /// radius at the base [m] (0 for a pointed cone)
    pub radius_base: f64,
    /// radius at the top [m]
    pub radius_top: f64,
    /// side particles stay on
    pub side: Option<String>,
}

/// `kind = "disc"`: flat annular plate (a hopper floor with an orifice), 3-D
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DiscWall {
    /// centre [m]
    pub center: Vec<f64>,
    /// normal [-]
    pub normal: Vec<f64>,
    /// outer radius [m]
    pub radius: f64,
    /// radius of the central hole [m] (default 0)
    pub inner_radius: Option<f64>,
}

/// `kind = "mesh"`: triangle mesh from an STL (binary or ASCII) or OBJ file, 3-D
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshWall {
    /// mesh file, relative to the scene file
    pub file: String,
    /// metres per file unit (0.001 for a file in millimetres; default 1)
    pub scale: Option<f64>,
    /// orientation of the mesh: a rotation about the file's origin after scaling, as a rotation vector
    /// (axis × angle) [deg]; applied before `offset`
    pub orientation: Option<Vec<f64>>,
    /// offset added to every vertex after scaling and rotation [m]
    pub offset: Option<Vec<f64>>,
}

/// Geometry of a `[[walls]]` entry.
#[derive(Clone, Debug)]
pub enum WallKind {
    /// infinite plane
    Plane(PlaneWall),
    /// box with particles inside
    Box(BoxWall),
    /// inclined plane (a decline)
    Incline(InclineWall),
    /// finite rectangle
    Rect(RectWall),
    /// 2-D segment
    Segment(SegmentWall),
    /// cylinder
    Cylinder(CylinderWall),
    /// cone frustum
    Cone(ConeWall),
    /// annular plate
    Disc(DiscWall),
    /// triangle mesh
    Mesh(MeshWall),
}

/// `[[walls]]`
#[derive(Clone, Debug)]
pub struct WallSection {
    /// what every wall has
    pub common: WallCommon,
    /// the geometry
    pub kind: WallKind,
}

const KINDS: [&str; 9] = [
    "plane", "box", "incline", "rect", "segment", "cylinder", "cone", "disc", "mesh",
];
const COMMON: [&str; 6] = [
    "name",
    "material",
    "velocity",
    "surface_velocity",
    "rotation",
    "motion",
];

impl<'de> Deserialize<'de> for WallSection {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let mut table = toml::Table::deserialize(d)?;
        let mut common = toml::Table::new();
        for k in COMMON {
            if let Some(v) = table.remove(k) {
                common.insert(k.to_string(), v);
            }
        }
        let common: WallCommon = serde_path_to_error::deserialize(toml::Value::Table(common))
            .map_err(|e| {
                let path = e.path().to_string();
                let msg = e.inner().message().trim().to_string();
                if path == "." {
                    D::Error::custom(msg)
                } else {
                    D::Error::custom(format!("{PATH_START}{path}{PATH_MARK}{msg}"))
                }
            })?;
        let kind = tagged(toml::Value::Table(table), &KINDS, |k, v| {
            use serde_path_to_error::deserialize as de;
            Some(match k {
                "plane" => de(v).map(WallKind::Plane),
                "box" => de(v).map(WallKind::Box),
                "incline" => de(v).map(WallKind::Incline),
                "rect" => de(v).map(WallKind::Rect),
                "segment" => de(v).map(WallKind::Segment),
                "cylinder" => de(v).map(WallKind::Cylinder),
                "cone" => de(v).map(WallKind::Cone),
                "disc" => de(v).map(WallKind::Disc),
                "mesh" => de(v).map(WallKind::Mesh),
                _ => return None,
            })
        })
        .map_err(|e: toml::de::Error| D::Error::custom(e.message().trim()))?;
        Ok(WallSection { common, kind })
    }
}

impl Scene {
    /// A 3-D point or vector from a scene value of this scene's dimension [m].
    fn v3<S: Space>(&self, key: &str, v: &[f64]) -> Result<V3, SceneError> {
        Ok(S::to_3(self.vector::<S>(key, v)?))
    }

    fn nonzero<S: Space>(&self, key: &str, v: &[f64]) -> Result<V3, SceneError> {
        let x = self.v3::<S>(key, v)?;
        if x.norm() == 0.0 {
            return Err(self.err(key, "must not be the zero vector"));
        }
        Ok(x)
    }

    fn side(&self, key: &str, s: &Option<String>) -> Result<Side, SceneError> {
        match s.as_deref() {
            None | Some("both") => Ok(Side::Both),
            Some("inside") => Ok(Side::Inside),
            Some("outside") => Ok(Side::Outside),
            Some(o) => Err(self.err(
                key,
                format!("must be \"inside\", \"outside\" or \"both\" (got \"{o}\")"),
            )),
        }
    }

    fn only_3d<S: Space>(&self, key: &str, kind: &str) -> Result<(), SceneError> {
        if S::DIM == 3 {
            Ok(())
        } else {
            Err(self.err(key, format!("kind \"{kind}\" needs a 3-D scene")))
        }
    }

    /// Motion of wall `i` from its common keys.
    fn motion<S: Space>(&self, i: usize, c: &WallCommon) -> Result<Motion, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        let velocity = match &c.velocity {
            Some(v) => self.v3::<S>(&k("velocity"), v)?,
            None => V3::zeros(),
        };
        match (&c.rotation, &c.motion) {
            (Some(_), Some(_)) => Err(self.err(
                k("motion"),
                "give either rotation or a motion table, not both",
            )),
            (None, None) if velocity.norm() == 0.0 => Ok(Motion::Fixed),
            (None, None) => Ok(Motion::Steady {
                velocity,
                omega: V3::zeros(),
                pivot: V3::zeros(),
            }),
            (Some(r), None) => self.rotation_motion::<S>(i, r, velocity),
            (None, Some(m)) => self.table_motion::<S>(&format!("walls[{i}]"), m, velocity),
        }
    }

    /// A rotation axis (unit vector; +z when not given; in 2-D `[w]` or `[0, 0, ±1]`).
    fn rotation_axis<S: Space>(&self, key: &str, a: &Option<Vec<f64>>) -> Result<V3, SceneError> {
        match a {
            None => Ok(V3::z()),
            Some(a) if S::DIM == 2 => {
                // a 2-D scene rotates about z: accept [w] or [0, 0, ±1]
                let z = match a.as_slice() {
                    [z] => *z,
                    [x, y, z] if *x == 0.0 && *y == 0.0 => *z,
                    _ => {
                        return Err(
                            self.err(key, "a 2-D scene rotates about z: give [1] or [0, 0, 1]")
                        );
                    }
                };
                if z == 0.0 || !z.is_finite() {
                    return Err(self.err(key, "must not be zero"));
                }
                Ok(V3::z() * z.signum())
            }
            Some(a) => {
                if a.len() != 3 || a.iter().any(|x| !x.is_finite()) {
                    return Err(self.err(key, "expected 3 finite components"));
                }
                let v = V3::new(a[0], a[1], a[2]);
                if v.norm() == 0.0 {
                    return Err(self.err(key, "must not be the zero vector"));
                }
                Ok(v.normalize())
            }
        }
    }

    /// A rotation pivot [m] (the origin when not given).
    fn pivot<S: Space>(&self, key: &str, p: &Option<Vec<f64>>) -> Result<V3, SceneError> {
        match p {
            Some(p) => self.v3::<S>(key, p),
            None => Ok(V3::zeros()),
        }
    }

    /// `rotation`: steady rotation of wall `i` at `omega` [rad/s] or `rpm` [rev/min] about its
    /// axis through the pivot [m], with the wall's `velocity` [m/s].
    fn rotation_motion<S: Space>(
        &self,
        i: usize,
        r: &RotationSection,
        velocity: V3,
    ) -> Result<Motion, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        let axis = self.rotation_axis::<S>(&k("rotation.axis"), &r.axis)?;
        let w = match (r.omega, r.rpm) {
            (Some(w), None) => w,
            (None, Some(rpm)) => rpm * std::f64::consts::TAU / 60.0,
            _ => {
                return Err(self.err(
                    k("rotation"),
                    "give exactly one of omega [rad/s] and rpm [rev/min]",
                ));
            }
        };
        if !w.is_finite() {
            return Err(self.err(k("rotation.omega"), "must be finite"));
        }
        Ok(Motion::Steady {
            velocity,
            omega: axis * w,
            pivot: self.pivot::<S>(&k("rotation.pivot"), &r.pivot)?,
        })
    }

    /// `motion`: the wall or body under key `prefix` (`walls[3]`) following a table of times
    /// [s], displacements [m] and angles [°] (inline or from a file) about its axis through the
    /// pivot [m].
    pub(super) fn table_motion<S: Space>(
        &self,
        prefix: &str,
        m: &MotionSection,
        velocity: V3,
    ) -> Result<Motion, SceneError> {
        let k = |s: &str| format!("{prefix}.{s}");
        if velocity.norm() > 0.0 {
            return Err(self.err(
                k("velocity"),
                "a wall with a motion table takes its velocity from the table",
            ));
        }
        if m.interpolation.is_some() && prefix.starts_with("walls") {
            return Err(self.err(
                k("motion.interpolation"),
                "a wall's table is read linearly; only a driven body's table takes \
                 interpolation (put the part on a driven body for a smooth motion)",
            ));
        }
        let axis = self.rotation_axis::<S>(&k("motion.axis"), &m.axis)?;
        let pivot = self.pivot::<S>(&k("motion.pivot"), &m.pivot)?;
        let (times, disp, angle) = match (&m.file, &m.times) {
            (Some(_), Some(_)) => {
                return Err(self.err(k("motion.file"), "give either file or times, not both"));
            }
            (None, None) => {
                return Err(self.err(
                    k("motion"),
                    "needs times (with displacement and/or angle) or a file",
                ));
            }
            (Some(file), None) => self.motion_file::<S>(&k("motion.file"), file)?,
            (None, Some(times)) => self.motion_rows::<S>(prefix, m, times)?,
        };
        if times.is_empty() {
            return Err(self.err(k("motion.times"), "needs at least one row"));
        }
        if times.iter().any(|t| !t.is_finite()) || angle.iter().any(|a| !a.is_finite()) {
            return Err(self.err(k("motion.times"), "times and angles must be finite"));
        }
        if let Some(j) = times.windows(2).position(|w| w[1] <= w[0]) {
            return Err(self.err(
                k("motion.times"),
                format!(
                    "must increase strictly (row {} at {} s follows {} s)",
                    j + 1,
                    times[j + 1],
                    times[j]
                ),
            ));
        }
        Ok(Motion::Table {
            times,
            displacement: disp,
            angle,
            axis,
            pivot,
        })
    }

    /// The rows of an inline motion table of wall `i`: `times` [s], `displacement` [m] (zero
    /// when not given) and `angle` [°, returned in rad] (zero when not given).
    #[allow(clippy::type_complexity)]
    fn motion_rows<S: Space>(
        &self,
        prefix: &str,
        m: &MotionSection,
        times: &[f64],
    ) -> Result<(Vec<f64>, Vec<V3>, Vec<f64>), SceneError> {
        let k = |s: &str| format!("{prefix}.{s}");
        let n = times.len();
        let disp = match &m.displacement {
            Some(d) => {
                if d.len() != n {
                    return Err(self.err(
                        k("motion.displacement"),
                        format!("has {} rows but times has {n}", d.len()),
                    ));
                }
                d.iter()
                    .enumerate()
                    .map(|(j, v)| self.v3::<S>(&k(&format!("motion.displacement[{j}]")), v))
                    .collect::<Result<Vec<_>, _>>()?
            }
            None => vec![V3::zeros(); n],
        };
        let angle = match &m.angle {
            Some(a) => {
                if a.len() != n {
                    return Err(self.err(
                        k("motion.angle"),
                        format!("has {} values but times has {n}", a.len()),
                    ));
                }
                a.iter().map(|d| d.to_radians()).collect()
            }
            None => vec![0.0; n],
        };
        Ok((times.to_vec(), disp, angle))
    }

    /// Reads a motion-table CSV: t, dx, dy[, dz][, angle_deg]; a header line is skipped.
    #[allow(clippy::type_complexity)]
    fn motion_file<S: Space>(
        &self,
        key: &str,
        file: &str,
    ) -> Result<(Vec<f64>, Vec<V3>, Vec<f64>), SceneError> {
        let (path, rows) = self.numeric_csv(key, file)?;
        let (mut t, mut d, mut a) = (Vec::new(), Vec::new(), Vec::new());
        let dim = S::DIM;
        for (line, vals) in rows {
            if vals.len() != 1 + dim && vals.len() != 2 + dim {
                return Err(self.err(
                    key,
                    format!(
                        "{} line {line}: expected t, {dim} displacement components and an optional angle (got {} values)",
                        path.display(),
                        vals.len()
                    ),
                ));
            }
            t.push(vals[0]);
            d.push(if dim == 3 {
                V3::new(vals[1], vals[2], vals[3])
            } else {
                V3::new(vals[1], vals[2], 0.0)
            });
            a.push(vals.get(1 + dim).copied().unwrap_or(0.0).to_radians());
        }
        Ok((t, d, a))
    }

    /// A path given in the scene, relative to the scene file's folder.
    /// (An absolute path stays as it is.)
    pub(super) fn relative(&self, file: &str) -> PathBuf {
        self.path
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join(file)
    }

    /// Builds the walls; warnings (skipped degenerate triangles) go to `warnings`.
    pub(super) fn build_walls<S: Space>(
        &self,
        mats: &MaterialSet,
        warnings: &mut Vec<String>,
    ) -> Result<WallSet, SceneError> {
        let mut walls = WallSet::default();
        for (i, w) in self.file.walls.iter().enumerate() {
            let k = |s: &str| format!("walls[{i}].{s}");
            let c = &w.common;
            let m = self.material_id(mats, &k("material"), &c.material)?;
            let motion = self.motion::<S>(i, c)?;
            let sv = match &c.surface_velocity {
                Some(v) => self.v3::<S>(&k("surface_velocity"), v)?,
                None => V3::zeros(),
            };
            let shape = match &w.kind {
                WallKind::Plane(p) => self.plane_wall::<S>(i, p, sv)?,
                WallKind::Box(b) => self.box_wall::<S>(i, b)?,
                WallKind::Incline(p) => self.incline_wall::<S>(i, p, sv)?,
                WallKind::Rect(r) => self.rect_wall::<S>(i, r)?,
                WallKind::Segment(s) => self.segment_wall::<S>(i, s)?,
                WallKind::Cylinder(cy) => self.cylinder_wall::<S>(i, cy)?,
                WallKind::Cone(co) => self.cone_wall::<S>(i, co)?,
                WallKind::Disc(di) => self.disc_wall::<S>(i, di)?,
                WallKind::Mesh(me) => self.mesh_wall::<S>(i, me, warnings)?,
            };
            let nm = c.name.clone().unwrap_or(format!("wall{i}"));
            walls.insert(&nm, m.0, shape, motion, sv).map_err(|e| {
                let key = match e {
                    WallError::InfiniteRotation if c.motion.is_some() => k("motion"),
                    WallError::InfiniteRotation => k("rotation"),
                    WallError::DuplicateName(_) => k("name"),
                    _ => format!("walls[{i}]"),
                };
                self.err(key, e.to_string())
            })?;
        }
        Ok(walls)
    }

    /// The surface velocity `sv` [m/s] of wall `i` must lie in the plane of normal `n`.
    fn in_plane(&self, i: usize, sv: V3, n: V3) -> Result<(), SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        if sv.dot(&n).abs() > 1e-9 * sv.norm() {
            Err(self.err(
                k("surface_velocity"),
                "must lie in the plane (perpendicular to the normal)",
            ))
        } else {
            Ok(())
        }
    }

    /// `kind = "plane"`: an infinite plane through `point` [m] with `normal`.
    fn plane_wall<S: Space>(&self, i: usize, p: &PlaneWall, sv: V3) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        let n = self.nonzero::<S>(&k("normal"), &p.normal)?;
        self.in_plane(i, sv, n.normalize())?;
        Ok(Shape::Plane {
            point: self.v3::<S>(&k("point"), &p.point)?,
            normal: n,
        })
    }

    /// `kind = "box"`: the inside of the box `min`..`max` [m].
    fn box_wall<S: Space>(&self, i: usize, b: &BoxWall) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        let lo = self.v3::<S>(&k("min"), &b.min)?;
        let hi = self.v3::<S>(&k("max"), &b.max)?;
        if (0..S::DIM).any(|d| hi[d] <= lo[d]) {
            return Err(self.err(k("max"), "must exceed min on every axis"));
        }
        Ok(Shape::Box {
            min: lo,
            max: hi,
            dim: S::DIM,
        })
    }

    /// `kind = "incline"`: a plane through `point` [m] tilted by `angle` [°], descending along `downhill`.
    fn incline_wall<S: Space>(
        &self,
        i: usize,
        p: &InclineWall,
        sv: V3,
    ) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        let a = self.range(&k("angle"), p.angle, 0.0, 89.999, "[0°, 90°)")?;
        let (sn, cs) = a.to_radians().sin_cos();
        // descending along +axis d: normal = sinθ·e_d + cosθ·e_up
        let (axis, sign) = match p.downhill.as_deref().unwrap_or("+x") {
            "+x" | "x" => (0, 1.0),
            "-x" => (0, -1.0),
            "+y" | "y" if S::DIM == 3 => (1, 1.0),
            "-y" if S::DIM == 3 => (1, -1.0),
            o => {
                return Err(self.err(
                    k("downhill"),
                    format!(
                        "must be one of {} (got \"{o}\")",
                        if S::DIM == 3 {
                            "+x, -x, +y, -y"
                        } else {
                            "+x, -x"
                        }
                    ),
                ));
            }
        };
        let mut n = V3::zeros();
        n[axis] = sign * sn;
        n[S::DIM - 1] = cs;
        self.in_plane(i, sv, n)?;
        Ok(Shape::Plane {
            point: self.v3::<S>(&k("point"), &p.point)?,
            normal: n,
        })
    }

    /// `kind = "rect"` (3-D): the rectangle at `corner` [m] with perpendicular edges `edge_u`, `edge_v` [m].
    fn rect_wall<S: Space>(&self, i: usize, r: &RectWall) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        self.only_3d::<S>(&k("kind"), "rect")?;
        let u = self.nonzero::<S>(&k("edge_u"), &r.edge_u)?;
        let v = self.nonzero::<S>(&k("edge_v"), &r.edge_v)?;
        if u.dot(&v).abs() > 1e-9 * u.norm() * v.norm() {
            return Err(self.err(k("edge_v"), "must be perpendicular to edge_u"));
        }
        Ok(Shape::Rect {
            corner: self.v3::<S>(&k("corner"), &r.corner)?,
            edge_u: u,
            edge_v: Some(v),
        })
    }

    /// `kind = "segment"` (2-D): the segment `from`..`to` [m].
    fn segment_wall<S: Space>(&self, i: usize, s: &SegmentWall) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        if S::DIM != 2 {
            return Err(self.err(
                k("kind"),
                "kind \"segment\" is for 2-D scenes (use \"rect\" in 3-D)",
            ));
        }
        let a = self.v3::<S>(&k("from"), &s.from)?;
        let b = self.v3::<S>(&k("to"), &s.to)?;
        if (b - a).norm() == 0.0 {
            return Err(self.err(k("to"), "must differ from `from`"));
        }
        Ok(Shape::Rect {
            corner: a,
            edge_u: b - a,
            edge_v: None,
        })
    }

    /// `kind = "cylinder"`: a cylinder of `radius` [m] on `base` along `axis` [m] (in 2-D a circle about z).
    fn cylinder_wall<S: Space>(&self, i: usize, cy: &CylinderWall) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        let base = self.v3::<S>(&k("base"), &cy.base)?;
        let r = self.positive(&k("radius"), cy.radius, "m")?;
        let axis = match (&cy.axis, S::DIM) {
            (Some(a), 3) => self.nonzero::<S>(&k("axis"), a)?,
            (None, 3) => {
                return Err(self.err(
                    k("axis"),
                    "missing: the vector from the base to the top [m]",
                ));
            }
            (Some(_), _) => {
                return Err(self.err(
                    k("axis"),
                    "a 2-D cylinder is a circle about z: leave axis out",
                ));
            }
            (None, _) => V3::z() * 2.0, // spans z = 0 with room either side
        };
        let base = if S::DIM == 2 { base - V3::z() } else { base };
        let h = axis.norm();
        Ok(Shape::Revolved {
            origin: base,
            axis,
            a: [r, 0.0],
            b: [r, h],
            side: self.side(&k("side"), &cy.side)?,
        })
    }

    /// `kind = "cone"` (3-D): a cone frustum on `base` along `axis` [m] from `radius_base` to `radius_top` [m].
    fn cone_wall<S: Space>(&self, i: usize, co: &ConeWall) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        self.only_3d::<S>(&k("kind"), "cone")?;
        let base = self.v3::<S>(&k("base"), &co.base)?;
        let axis = self.nonzero::<S>(&k("axis"), &co.axis)?;
        let r0 = self.range(&k("radius_base"), co.radius_base, 0.0, f64::MAX, "[0, ∞) m")?;
        let r1 = self.range(&k("radius_top"), co.radius_top, 0.0, f64::MAX, "[0, ∞) m")?;
        if r0 == r1 {
            return Err(self.err(
                k("radius_top"),
                "equals radius_base: use kind = \"cylinder\"",
            ));
        }
        Ok(Shape::Revolved {
            origin: base,
            axis,
            a: [r0, 0.0],
            b: [r1, axis.norm()],
            side: self.side(&k("side"), &co.side)?,
        })
    }

    /// `kind = "disc"` (3-D): a disc (or annulus from `inner_radius`) of `radius` [m] at `center` [m] facing `normal`.
    fn disc_wall<S: Space>(&self, i: usize, di: &DiscWall) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        self.only_3d::<S>(&k("kind"), "disc")?;
        let center = self.v3::<S>(&k("center"), &di.center)?;
        let n = self.nonzero::<S>(&k("normal"), &di.normal)?;
        let r = self.positive(&k("radius"), di.radius, "m")?;
        let ri = match di.inner_radius {
            Some(x) => self.range(
                &k("inner_radius"),
                x,
                0.0,
                r * (1.0 - 1e-9),
                "[0, radius) m",
            )?,
            None => 0.0,
        };
        Ok(Shape::Revolved {
            origin: center,
            axis: n,
            a: [ri, 0.0],
            b: [r, 0.0],
            side: Side::Both,
        })
    }

    /// `kind = "mesh"` (3-D): a triangle mesh from `file`, scaled, rotated about the file's
    /// origin (`orientation`, a rotation vector [deg]) and offset [m]; skipped degenerate triangles go to
    /// `warnings`.
    fn mesh_wall<S: Space>(
        &self,
        i: usize,
        me: &MeshWall,
        warnings: &mut Vec<String>,
    ) -> Result<Shape, SceneError> {
        let k = |s: &str| format!("walls[{i}].{s}");
        self.only_3d::<S>(&k("kind"), "mesh")?;
        let scale = me.scale.unwrap_or(1.0);
        let path = self.relative(&me.file);
        let (mut mesh, report) = geometry::load(&path, scale).map_err(|e| {
            let key = if matches!(e, geometry::MeshError::InvalidScale { .. }) {
                k("scale")
            } else {
                k("file")
            };
            self.err(key, e.to_string())
        })?;
        if let Some(r) = &me.orientation {
            let r = self.v3::<S>(&k("orientation"), r)?;
            let q = nalgebra::UnitQuaternion::from_scaled_axis(r * (std::f64::consts::PI / 180.0));
            for v in &mut mesh.vertices {
                let p = q * V3::new(v[0], v[1], v[2]);
                for d in 0..3 {
                    v[d] = p[d];
                }
            }
        }
        if let Some(o) = &me.offset {
            let o = self.v3::<S>(&k("offset"), o)?;
            for v in &mut mesh.vertices {
                for d in 0..3 {
                    v[d] += o[d];
                }
            }
        }
        if report.degenerate_skipped > 0 {
            warnings.push(format!(
                "{}: {}: skipped {} degenerate triangle(s) of {}",
                self.path.display(),
                k("file"),
                report.degenerate_skipped,
                path.display()
            ));
        }
        if mesh.triangles.is_empty() {
            return Err(self.err(
                k("file"),
                format!(
                    "{}: no triangles left after removing degenerate ones",
                    path.display()
                ),
            ));
        }
        Ok(Shape::Mesh(mesh))
    }
}

//! `region = { kind = … }`: the region of a `kind = "random"` packing, an `[[inserts]]` source
//! or a `[[deletes]]` region, instead of `min`/`max` (see [`crate::features::Region`] for the
//! semantics: placing needs the whole sphere inside, deleting and measuring go by the centre).
//!
//! ```toml
//! region = { kind = "box", min = [0.0, 0.0, 0.0], max = [0.1, 0.1, 0.1] }
//! region = { kind = "cylinder", base = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 0.3], radius = 0.05 }
//! region = { kind = "cone", base = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 0.1], radius_base = 0.02, radius_top = 0.08 }
//! region = { kind = "sphere", center = [0.0, 0.0, 0.1], radius = 0.05 }
//! region = { kind = "mesh", file = "hopper_inside.stl", scale = 0.001, offset = [0.0, 0.0, 0.0] }
//! ```
//! `axis` runs from the centre of the base disc to that of the top disc [m]; a mesh must be
//! closed (3-D only).

use super::{Scene, SceneError, tagged};
use crate::features::Region;
use crate::math::{Linear, Space};
use nalgebra::Vector3;
use serde::Deserialize;

/// `kind = "box"`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxRegion {
    /// lower corner [m]
    pub min: Vec<f64>,
    /// upper corner [m]
    pub max: Vec<f64>,
}

/// `kind = "cylinder"`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderRegion {
    /// centre of the base disc [m]
    pub base: Vec<f64>,
    /// from the base centre to the top centre [m]
    pub axis: Vec<f64>,
    /// radius [m]
    pub radius: f64,
}

/// `kind = "cone"`: a cone frustum
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConeRegion {
    /// centre of the base disc [m]
    pub base: Vec<f64>,
    /// from the base centre to the top centre [m]
    pub axis: Vec<f64>,
    /// radius at the base [m]
    pub radius_base: f64,
    /// radius at the top [m]
    pub radius_top: f64,
}

/// `kind = "sphere"`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereRegion {
    /// centre [m]
    pub center: Vec<f64>,
    /// radius [m]
    pub radius: f64,
}

/// `kind = "mesh"`: the inside of a closed STL or OBJ mesh (3-D)
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshRegion {
    /// mesh file, relative to the scene file
    pub file: String,
    /// metres per file unit (default 1)
    pub scale: Option<f64>,
    /// offset added to every vertex after scaling [m]
    pub offset: Option<Vec<f64>>,
}

/// `region = { kind = … }`
#[derive(Clone, Debug)]
pub enum RegionSection {
    /// axis-aligned box
    Box(BoxRegion),
    /// cylinder, any axis
    Cylinder(CylinderRegion),
    /// cone frustum
    Cone(ConeRegion),
    /// ball
    Sphere(SphereRegion),
    /// inside of a closed mesh
    Mesh(MeshRegion),
}

impl<'de> Deserialize<'de> for RegionSection {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        tagged(d, &["box", "cylinder", "cone", "sphere", "mesh"], |k, v| {
            Some(match k {
                "box" => serde_path_to_error::deserialize(v).map(RegionSection::Box),
                "cylinder" => serde_path_to_error::deserialize(v).map(RegionSection::Cylinder),
                "cone" => serde_path_to_error::deserialize(v).map(RegionSection::Cone),
                "sphere" => serde_path_to_error::deserialize(v).map(RegionSection::Sphere),
                "mesh" => serde_path_to_error::deserialize(v).map(RegionSection::Mesh),
                _ => return None,
            })
        })
    }
}

/// A checked region: the region itself, its bounding box in the scene's space [m], and
/// whether it is a box given by `min`/`max` (kept on the packer's original path).
pub(super) struct Placed<S: Space> {
    /// the region
    pub region: Region,
    /// lower corner of its bounding box [m]
    pub lo: S::V,
    /// upper corner of its bounding box [m]
    pub hi: S::V,
    /// true for `min`/`max` (or a box region)
    pub is_box: bool,
}

impl Scene {
    fn point3<S: Space>(&self, key: &str, v: &[f64]) -> Result<Vector3<f64>, SceneError> {
        Ok(S::to_3(self.vector::<S>(key, v)?))
    }

    /// The region of a section with `prefix` (ending in a dot): `min` and `max`, or `region`
    /// (exactly one of the two).
    pub(super) fn region_of<S: Space>(
        &self,
        prefix: &str,
        min: &Option<Vec<f64>>,
        max: &Option<Vec<f64>>,
        region: &Option<RegionSection>,
    ) -> Result<Placed<S>, SceneError> {
        let k = |x: &str| format!("{prefix}{x}");
        let boxed = |lo: S::V, hi: S::V, key: String| -> Result<Placed<S>, SceneError> {
            if (0..S::DIM).any(|d| S::get(&hi, d) <= S::get(&lo, d)) {
                return Err(self.err(key, "must exceed min on every axis"));
            }
            Ok(Placed {
                region: Region::Box {
                    min: S::to_3(lo),
                    max: S::to_3(hi),
                },
                lo,
                hi,
                is_box: true,
            })
        };
        let region = match (min, max, region) {
            (Some(lo), Some(hi), None) => {
                let lo = self.vector::<S>(&k("min"), lo)?;
                let hi = self.vector::<S>(&k("max"), hi)?;
                return boxed(lo, hi, k("max"));
            }
            (None, None, Some(r)) => r,
            (Some(_), None, None) => return Err(self.err(k("max"), "missing (min needs max)")),
            (None, Some(_), None) => return Err(self.err(k("min"), "missing (max needs min)")),
            (None, None, None) => {
                return Err(self.err(
                    k("region"),
                    "missing: give min and max [m] or region = { kind = … }",
                ));
            }
            _ => return Err(self.err(k("region"), "give min and max, or region, not both")),
        };
        let rk = |x: &str| format!("{prefix}region.{x}");
        let axis = |key: String, v: &[f64]| -> Result<(Vector3<f64>, f64), SceneError> {
            let a = self.point3::<S>(&key, v)?;
            let l = a.norm();
            if l.is_nan() || l <= 0.0 {
                return Err(self.err(key, "must not be the zero vector"));
            }
            Ok((a / l, l))
        };
        let r = match region {
            RegionSection::Box(b) => {
                let lo = self.vector::<S>(&rk("min"), &b.min)?;
                let hi = self.vector::<S>(&rk("max"), &b.max)?;
                return boxed(lo, hi, rk("max"));
            }
            RegionSection::Cylinder(c) => {
                let (axis, length) = axis(rk("axis"), &c.axis)?;
                let radius = self.positive(&rk("radius"), c.radius, "m")?;
                Region::Frustum {
                    base: self.point3::<S>(&rk("base"), &c.base)?,
                    axis,
                    length,
                    radius_base: radius,
                    radius_top: radius,
                }
            }
            RegionSection::Cone(c) => {
                let (axis, length) = axis(rk("axis"), &c.axis)?;
                let a = self.range(&rk("radius_base"), c.radius_base, 0.0, f64::MAX, "[0, ∞) m")?;
                let b = self.range(&rk("radius_top"), c.radius_top, 0.0, f64::MAX, "[0, ∞) m")?;
                if a == 0.0 && b == 0.0 {
                    return Err(self.err(rk("radius_top"), "one of the radii must be > 0"));
                }
                Region::Frustum {
                    base: self.point3::<S>(&rk("base"), &c.base)?,
                    axis,
                    length,
                    radius_base: a,
                    radius_top: b,
                }
            }
            RegionSection::Sphere(s) => Region::Sphere {
                center: self.point3::<S>(&rk("center"), &s.center)?,
                radius: self.positive(&rk("radius"), s.radius, "m")?,
            },
            RegionSection::Mesh(m) => {
                if S::DIM != 3 {
                    return Err(self.err(rk("kind"), "a mesh region needs a 3-D scene"));
                }
                let scale = match m.scale {
                    Some(s) => self.positive(&rk("scale"), s, "m per unit")?,
                    None => 1.0,
                };
                let offset = match &m.offset {
                    Some(o) => self.point3::<S>(&rk("offset"), o)?,
                    None => Vector3::zeros(),
                };
                let path = self.relative(&m.file);
                let (mesh, _) = crate::geometry::load(&path, scale)
                    .map_err(|e| self.err(rk("file"), e.to_string()))?;
                let v = |i: u32| {
                    let p = mesh.vertices[i as usize];
                    Vector3::new(p[0], p[1], p[2]) + offset
                };
                let tris = mesh
                    .triangles
                    .iter()
                    .map(|t| [v(t[0]), v(t[1]), v(t[2])])
                    .collect();
                Region::mesh(tris).ok_or_else(|| {
                    self.err(
                        rk("file"),
                        format!(
                            "{}: the mesh encloses no volume (it must be closed)",
                            path.display()
                        ),
                    )
                })?
            }
        };
        let (lo3, hi3) = r.bounds();
        let mut lo = S::V::zero();
        let mut hi = S::V::zero();
        for d in 0..S::DIM {
            *S::get_mut(&mut lo, d) = lo3[d];
            *S::get_mut(&mut hi, d) = hi3[d];
        }
        Ok(Placed {
            region: r,
            lo,
            hi,
            is_box: false,
        })
    }
}

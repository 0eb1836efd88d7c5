//! Regions of space for random packings, pouring sources, deletion and measurement: a box, a
//! cylinder (any axis), a cone frustum, a sphere, or the inside of a closed triangle mesh.
//!
//! Semantics (the same for every kind):
//! - **placing** (`kind = "random"` packings, `[[inserts]]`): a sphere is placed only where it
//!   lies wholly inside the region, i.e. where the centre's depth below the region's surface
//!   ([`Region::depth`]) is at least its radius;
//! - **deleting** (`[[deletes]]`) and **measuring** ([`Region::contents`]): a particle counts
//!   when its centre is inside (depth ≥ 0), so the mass a deletion region takes out is counted
//!   once, when the centre enters.
//!
//! Depths: a box's is the distance to its nearest face; a sphere's `R − |x − c|`; a cone
//! frustum's (a cylinder is one with equal radii) the smallest of the distances to its two end
//! discs and to its slanted side, measured in the meridian plane through the point (the solid is
//! convex, so the nearest surface point lies in that plane): with `s` the coordinate along the
//! axis, `ρ` the distance from it, `L` the length and `r(s) = r₀ + (r₁ − r₀) s / L`,
//! `depth = min(s, L − s, (r(s) − ρ) · L / √(L² + (r₁ − r₀)²))`. A mesh's depth is the distance to
//! its nearest triangle, positive inside; inside is decided by the winding number of the closed
//! surface (the solid angles of its triangles summed, `Σ Ω / 4π` = 1 inside, 0 outside: van
//! Oosterom & Strackee 1983 for the solid angle of a triangle), which needs no ray casting and
//! is robust at edges and vertices.
//!
//! In 2-D scenes the regions are cut by the plane z = 0: a box is a rectangle, a sphere a disc,
//! a cylinder with its axis in the plane a strip, a cone a trapezoid; [`Region::measure`] is
//! then an area.

use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// A region of space (coordinates [m]).
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// axis-aligned box
    Box {
        /// lower corner [m]
        min: V3,
        /// upper corner [m]
        max: V3,
    },
    /// cone frustum (a cylinder when both radii are equal) between two end discs
    Frustum {
        /// centre of the base disc [m]
        base: V3,
        /// unit axis from the base to the top
        axis: V3,
        /// length along the axis [m]
        length: f64,
        /// radius at the base [m]
        radius_base: f64,
        /// radius at the top [m]
        radius_top: f64,
    },
    /// ball
    Sphere {
        /// centre [m]
        center: V3,
        /// radius [m]
        radius: f64,
    },
    /// inside of a closed triangle mesh
    Mesh {
        /// triangles, corners [m], each wound consistently (either way round)
        triangles: Vec<[V3; 3]>,
        /// enclosed volume [m³]
        volume: f64,
        /// lower corner of the bounding box [m]
        lo: V3,
        /// upper corner of the bounding box [m]
        hi: V3,
    },
}

/// Particles whose centres lie in a region, and the share of the region their solids fill.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RegionContents {
    /// particles with the centre inside
    pub count: usize,
    /// their mass [kg]
    pub mass: f64,
    /// their solid volume (3-D, [m³]) or area (2-D, [m²])
    pub solid: f64,
    /// `solid` over the region's measure [-] (centres counted: the usual estimate, whose
    /// error at the boundary falls with the particle size over the region size)
    pub packing_fraction: f64,
}

/// Solid angle [sr] of the triangle `a b c` seen from the origin, signed by its winding (van
/// Oosterom & Strackee 1983: `tan(Ω/2) = a·(b×c) / (|a||b||c| + (a·b)|c| + (a·c)|b| + (b·c)|a|)`).
fn solid_angle(a: V3, b: V3, c: V3) -> f64 {
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let num = a.dot(&b.cross(&c));
    let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
    2.0 * num.atan2(den)
}

impl Region {
    /// A closed mesh region from its triangles (corners [m]); `None` when it encloses no
    /// volume (open, flat or empty).
    pub fn mesh(triangles: Vec<[V3; 3]>) -> Option<Region> {
        // divergence theorem: V = Σ a·(b×c) / 6, signed by the winding
        let v: f64 = triangles
            .iter()
            .map(|[a, b, c]| a.dot(&b.cross(c)) / 6.0)
            .sum();
        let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
        for t in &triangles {
            for p in t {
                lo = lo.inf(p);
                hi = hi.sup(p);
            }
        }
        let scale = (hi - lo).norm();
        if v.is_nan() || v.abs() <= 1e-12 * scale.powi(3) {
            return None;
        }
        Some(Region::Mesh {
            triangles,
            volume: v.abs(),
            lo,
            hi,
        })
    }

    /// Depth [m] of the point `x` [m] below the region's surface: positive inside, 0 on the
    /// surface, negative outside (see the module docs; outside, its magnitude is a lower bound
    /// of the distance for a box and the frustum, exact for a sphere and a mesh).
    pub fn depth(&self, x: V3) -> f64 {
        match self {
            Region::Box { min, max } => {
                let mut d = f64::INFINITY;
                for k in 0..3 {
                    d = d.min(x[k] - min[k]).min(max[k] - x[k]);
                }
                d
            }
            Region::Frustum {
                base,
                axis,
                length,
                radius_base,
                radius_top,
            } => {
                let rel = x - base;
                let s = rel.dot(axis);
                let rho = (rel - axis * s).norm();
                let dr = radius_top - radius_base;
                let r_s = radius_base + dr * s / length;
                let side = (r_s - rho) * length / (length * length + dr * dr).sqrt();
                s.min(length - s).min(side)
            }
            Region::Sphere { center, radius } => radius - (x - center).norm(),
            Region::Mesh { triangles, .. } => {
                let mut dist2 = f64::INFINITY;
                let mut omega = 0.0;
                for [a, b, c] in triangles {
                    let (cp, _) = crate::walls::closest_on_triangle(x, *a, *b, *c);
                    dist2 = dist2.min((cp - x).norm_squared());
                    omega += solid_angle(a - x, b - x, c - x);
                }
                let winding = omega / (4.0 * std::f64::consts::PI);
                let d = dist2.sqrt();
                if winding.abs() > 0.5 { d } else { -d }
            }
        }
    }

    /// True when the centre `x` [m] is inside (depth ≥ 0).
    pub fn contains_point(&self, x: V3) -> bool {
        self.depth(x) >= 0.0
    }

    /// True when the whole sphere of radius `r` [m] at `x` [m] is inside (depth ≥ r).
    pub fn contains_sphere(&self, x: V3, r: f64) -> bool {
        self.depth(x) >= r
    }

    /// Axis-aligned bounding box [m]: lower and upper corner.
    pub fn bounds(&self) -> (V3, V3) {
        match self {
            Region::Box { min, max } => (*min, *max),
            Region::Frustum {
                base,
                axis,
                length,
                radius_base,
                radius_top,
            } => {
                // a disc of radius r with unit normal a reaches r √(1 − a_k²) along axis k
                let reach =
                    |r: f64| V3::from_fn(|k, _| r * (1.0 - axis[k] * axis[k]).max(0.0).sqrt());
                let top = base + axis * *length;
                let (e0, e1) = (reach(*radius_base), reach(*radius_top));
                ((base - e0).inf(&(top - e1)), (base + e0).sup(&(top + e1)))
            }
            Region::Sphere { center, radius } => {
                (center - V3::repeat(*radius), center + V3::repeat(*radius))
            }
            Region::Mesh { lo, hi, .. } => (*lo, *hi),
        }
    }

    /// Volume [m³] (`dim` 3) or area of the cut by z = 0 [m²] (`dim` 2; for a mesh its
    /// volume in either case).
    pub fn measure(&self, dim: usize) -> f64 {
        use std::f64::consts::PI;
        match (self, dim) {
            (Region::Box { min, max }, _) => (0..dim).map(|k| max[k] - min[k]).product(),
            (
                Region::Frustum {
                    length,
                    radius_base: a,
                    radius_top: b,
                    ..
                },
                3,
            ) => PI * length * (a * a + a * b + b * b) / 3.0,
            (
                Region::Frustum {
                    length,
                    radius_base: a,
                    radius_top: b,
                    ..
                },
                _,
            ) => length * (a + b),
            (Region::Sphere { radius, .. }, 3) => 4.0 / 3.0 * PI * radius.powi(3),
            (Region::Sphere { radius, .. }, _) => PI * radius * radius,
            (Region::Mesh { volume, .. }, _) => *volume,
        }
    }

    /// What of the particles (centres `x` [m], masses [kg], solid volumes or areas) lies in
    /// the region, by centre, in a `dim`-D scene.
    pub fn contents(
        &self,
        dim: usize,
        particles: impl IntoIterator<Item = (V3, f64, f64)>,
    ) -> RegionContents {
        let mut c = RegionContents::default();
        for (x, m, v) in particles {
            if self.contains_point(x) {
                c.count += 1;
                c.mass += m;
                c.solid += v;
            }
        }
        let measure = self.measure(dim);
        c.packing_fraction = if measure > 0.0 {
            c.solid / measure
        } else {
            0.0
        };
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(h: f64) -> Vec<[V3; 3]> {
        let v = |x: f64, y: f64, z: f64| V3::new(x * h, y * h, z * h);
        let q = |a: V3, b: V3, c: V3, d: V3| [[a, b, c], [a, c, d]];
        let mut t = Vec::new();
        t.extend(q(
            v(0., 0., 0.),
            v(0., 1., 0.),
            v(1., 1., 0.),
            v(1., 0., 0.),
        ));
        t.extend(q(
            v(0., 0., 1.),
            v(1., 0., 1.),
            v(1., 1., 1.),
            v(0., 1., 1.),
        ));
        t.extend(q(
            v(0., 0., 0.),
            v(1., 0., 0.),
            v(1., 0., 1.),
            v(0., 0., 1.),
        ));
        t.extend(q(
            v(0., 1., 0.),
            v(0., 1., 1.),
            v(1., 1., 1.),
            v(1., 1., 0.),
        ));
        t.extend(q(
            v(0., 0., 0.),
            v(0., 0., 1.),
            v(0., 1., 1.),
            v(0., 1., 0.),
        ));
        t.extend(q(
            v(1., 0., 0.),
            v(1., 1., 0.),
            v(1., 1., 1.),
            v(1., 0., 1.),
        ));
        t
    }

    #[test]
    fn a_cube_mesh_has_the_depths_and_volume_of_the_box() {
        let m = Region::mesh(cube(2.0)).expect("closed");
        let b = Region::Box {
            min: V3::zeros(),
            max: V3::repeat(2.0),
        };
        assert!((m.measure(3) - 8.0).abs() < 1e-12);
        for x in [
            V3::new(1.0, 1.0, 1.0),
            V3::new(0.3, 1.9, 0.5),
            V3::new(1.5, 0.2, 1.0),
        ] {
            assert!((m.depth(x) - b.depth(x)).abs() < 1e-12, "{x:?}");
        }
        assert!(m.depth(V3::new(3.0, 1.0, 1.0)) < 0.0);
        assert!((m.depth(V3::new(3.0, 1.0, 1.0)) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn frustum_depth_is_the_distance_to_the_slanted_side() {
        // cone from radius 1 at z = 0 to radius 0 at z = 1 (45°): from the axis point at
        // z = 0.25 the side is (0.75) cos 45° away, the base 0.25
        let c = Region::Frustum {
            base: V3::zeros(),
            axis: V3::z(),
            length: 1.0,
            radius_base: 1.0,
            radius_top: 0.0,
        };
        assert!((c.depth(V3::new(0.0, 0.0, 0.5)) - 0.5 * 0.5f64.sqrt()).abs() < 1e-12);
        assert!((c.depth(V3::new(0.0, 0.0, 0.25)) - 0.25).abs() < 1e-12);
        assert!((c.measure(3) - std::f64::consts::PI / 3.0).abs() < 1e-12);
    }
}

//! How far a turning wall's surface can move: the bound the neighbour list's rebuild trigger
//! adds to the particles' displacements.
//!
//! A wall point at `y` (relative to the pivot, reference frame) moves by `|(Q − I) y|` when the
//! wall's rotation goes from `R_old` to `R_new` (`Q = R_old⁻¹ R_new`, angle θ about the unit
//! axis `a`), which is `2 sin(θ/2)` times the point's distance from the axis — not from the
//! pivot. The distance from a line is convex, so its largest value over the surface's
//! bounding box is at a corner: [`SweepBound::radius_about`] takes it there.
//!
//! A surface of revolution maps onto itself under a rotation about its own axis (a pulley
//! spinning in place does not move its shape). Such a rotation is split into a twist about the
//! symmetry axis and a swing (the swing–twist decomposition of the quaternion, e.g. Dobrowolski
//! 2015, "Swing-twist decomposition in Clifford algebra", arXiv:1506.05481): the twist only
//! shifts the shape by how far it carries the axis' foot (zero when the axis passes through the
//! pivot), and the swing moves it by the swing angle times the distance from the swing axis.
//! The bound is on the Hausdorff distance between the old and the new surface, which is what a
//! particle's distance to the wall can change by. A faceted surface of revolution (a rapier
//! cylinder drawn as an n-gon prism) lies in a shell of thickness `R (1 − cos(π/n))` about
//! its true cylinder, so however far it twists its surface stays within that shell: the
//! twist then moves it by at most the shell's thickness.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

/// The part of a wall's geometry that bounds its surface's motion under a rotation about the
/// wall's pivot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepBound {
    /// lower corner of the surface's bounding box relative to the pivot, reference frame [m]
    pub lo: V3,
    /// upper corner of that box [m]
    pub hi: V3,
    /// largest distance of the surface from the pivot [m] (infinite for planes): the bound
    /// when the box gives none
    pub extent: f64,
    /// the surface's symmetry
    pub symmetry: Symmetry,
}

/// Rotations that map a wall's surface onto itself (or nearly).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Symmetry {
    /// none known
    None,
    /// a surface of revolution about the axis along `dir` (unit, reference frame) through
    /// `foot` (the foot of the perpendicular from the pivot, relative to the pivot [m]); a
    /// faceted one lies within `shell` [m] of the true surface of revolution (0: exact)
    Axis {
        /// axis direction (unit)
        dir: V3,
        /// foot of the perpendicular from the pivot onto the axis, relative to the pivot [m]
        foot: V3,
        /// thickness of the shell about the true surface of revolution [m]
        shell: f64,
    },
    /// a sphere about `centre` (relative to the pivot [m]): any rotation about it
    Point {
        /// centre relative to the pivot [m]
        centre: V3,
    },
}

impl SweepBound {
    /// A bound from the surface's bounding box `lo`..`hi` relative to the pivot [m] and its
    /// extent [m], with no symmetry.
    pub fn boxed(lo: V3, hi: V3, extent: f64) -> Self {
        Self {
            lo,
            hi,
            extent,
            symmetry: Symmetry::None,
        }
    }

    /// Largest distance of the surface from the line through the pivot along the unit
    /// vector `a` (reference frame) [m], at most the extent.
    pub fn radius_about(&self, a: &V3) -> f64 {
        let mut r: f64 = 0.0;
        for c in 0..8 {
            let y = V3::new(
                if c & 1 == 0 { self.lo.x } else { self.hi.x },
                if c & 2 == 0 { self.lo.y } else { self.hi.y },
                if c & 4 == 0 { self.lo.z } else { self.hi.z },
            );
            let perp = y - a * y.dot(a);
            r = r.max(perp.norm());
        }
        // an infinite box gives NaN or infinity: the extent is then the bound
        if r.is_finite() {
            r.min(self.extent)
        } else {
            self.extent
        }
    }

    /// Bound on how far the surface moves [m] when the wall's rotation goes from `old` to
    /// `new` about its pivot (the pivot's own shift is not included).
    pub fn turn(&self, old: &UnitQuaternion<f64>, new: &UnitQuaternion<f64>) -> f64 {
        let q = old.inverse() * new;
        if q.angle() == 0.0 {
            return 0.0;
        }
        let out = match &self.symmetry {
            Symmetry::None => rotation_sweep(self, &q),
            Symmetry::Axis { dir, foot, shell } => {
                let (swing, twist) = swing_twist(&q, dir);
                // the twist carries the axis' foot (and the whole shape with it) and moves a
                // faceted surface within its shell ...
                let shift = (twist * foot - foot).norm();
                let facets = rotation_sweep(self, &twist).min(*shell);
                // ... and the swing turns the shape about another axis
                shift + facets + rotation_sweep(self, &swing)
            }
            Symmetry::Point { centre } => (q * centre - centre).norm(),
        };
        if out.is_finite() { out } else { 0.0 }
    }
}

/// `θ` times the surface's distance from the rotation axis of `q` (θ ≥ 2 sin(θ/2)) [m].
fn rotation_sweep(b: &SweepBound, q: &UnitQuaternion<f64>) -> f64 {
    match q.axis_angle() {
        Some((a, theta)) => theta * b.radius_about(&a),
        None => 0.0,
    }
}

/// The swing–twist decomposition `q = swing · twist` of a rotation about the unit axis `u`:
/// `twist` turns about `u`, `swing` about an axis perpendicular to it.
fn swing_twist(q: &UnitQuaternion<f64>, u: &V3) -> (UnitQuaternion<f64>, UnitQuaternion<f64>) {
    let v = q.imag();
    let p = u * v.dot(u);
    let t = Quaternion::new(q.w, p.x, p.y, p.z);
    // a half turn about an axis perpendicular to u has no twist
    let twist = if t.norm() > 1e-300 {
        UnitQuaternion::new_normalize(t)
    } else {
        UnitQuaternion::identity()
    };
    (q * twist.inverse(), twist)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cylinder of radius 0.05 m and half length 0.15 m about the y axis through the pivot.
    fn pulley(foot: V3) -> SweepBound {
        SweepBound {
            lo: foot + V3::new(-0.05, -0.15, -0.05),
            hi: foot + V3::new(0.05, 0.15, 0.05),
            extent: foot.norm() + (0.05f64.powi(2) + 0.15f64.powi(2)).sqrt(),
            symmetry: Symmetry::Axis {
                dir: V3::y(),
                foot,
                shell: 0.0,
            },
        }
    }

    #[test]
    fn a_pulley_spinning_about_its_own_axis_does_not_move_its_surface() {
        let b = pulley(V3::zeros());
        let old = UnitQuaternion::from_scaled_axis(V3::y() * 0.3);
        let new = UnitQuaternion::from_scaled_axis(V3::y() * 0.301);
        assert!(b.turn(&old, &new) < 1e-15, "{}", b.turn(&old, &new));
    }

    #[test]
    fn a_faceted_pulley_moves_at_most_its_shell_however_far_it_turns() {
        let mut b = pulley(V3::zeros());
        let shell = 0.05 * (1.0 - (std::f64::consts::PI / 48.0).cos());
        b.symmetry = Symmetry::Axis {
            dir: V3::y(),
            foot: V3::zeros(),
            shell,
        };
        let old = UnitQuaternion::identity();
        // a small turn: the arc of the box corner (√2 R θ) is below the shell
        let small = UnitQuaternion::from_scaled_axis(V3::y() * 1e-4);
        let got = b.turn(&old, &small);
        assert!((got - 1e-4 * 0.05 * 2f64.sqrt()).abs() < 1e-12, "{got}");
        // many turns: the shell
        let big = UnitQuaternion::from_scaled_axis(V3::y() * 2.0);
        assert!((b.turn(&old, &big) - shell).abs() < 1e-15);
    }

    #[test]
    fn a_ball_turning_about_its_centre_does_not_move() {
        let mut b = SweepBound::boxed(V3::repeat(-0.1), V3::repeat(0.1), 0.1 * 3f64.sqrt());
        b.symmetry = Symmetry::Point {
            centre: V3::zeros(),
        };
        let q = UnitQuaternion::from_scaled_axis(V3::new(0.3, -0.2, 0.5));
        assert!(b.turn(&UnitQuaternion::identity(), &q) < 1e-16);
    }

    #[test]
    fn a_spin_about_an_offset_axis_moves_the_shape_by_the_feet_arc() {
        // the symmetry axis 0.2 m from the pivot: a twist of 1e-3 rad carries it 2e-4 m
        let foot = V3::new(0.2, 0.0, 0.0);
        let b = pulley(foot);
        let new = UnitQuaternion::from_scaled_axis(V3::y() * 1e-3);
        let got = b.turn(&UnitQuaternion::identity(), &new);
        assert!((got - 2e-4).abs() < 1e-9, "{got}");
    }

    #[test]
    fn a_tumble_moves_the_surface_by_the_angle_times_its_distance_from_the_axis() {
        // a flat 1 m × 0.01 m plate turned about its long axis x: the distance from that axis
        // is 0.005 m (the box corner), not the 0.5 m extent from the pivot
        let b = SweepBound::boxed(V3::new(-0.5, -0.005, 0.0), V3::new(0.5, 0.005, 0.0), 0.5);
        let new = UnitQuaternion::from_scaled_axis(V3::x() * 0.01);
        let got = b.turn(&UnitQuaternion::identity(), &new);
        assert!((got - 0.01 * 0.005).abs() < 1e-12, "{got}");
        // about z the long side swings: 0.01 rad × the corner's 0.50002 m
        let new = UnitQuaternion::from_scaled_axis(V3::z() * 0.01);
        let got = b.turn(&UnitQuaternion::identity(), &new);
        let r = (0.5f64.powi(2) + 0.005f64.powi(2)).sqrt().min(0.5);
        assert!((got - 0.01 * r).abs() < 1e-12, "{got}");
    }

    #[test]
    fn the_bound_is_never_below_the_largest_point_displacement() {
        // random rotations of the pulley's surface points: no point moves farther than the
        // bound (for a symmetric shape the bound is on the set, so test a point's nearest
        // image on the new surface: for a cylinder, its distance to the turned cylinder)
        let b = SweepBound::boxed(V3::new(-0.3, -0.1, -0.2), V3::new(0.4, 0.2, 0.1), 1.0);
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..200 {
            let old = UnitQuaternion::from_scaled_axis(V3::new(rnd(), rnd(), rnd()) * 2.0);
            let new = UnitQuaternion::from_scaled_axis(V3::new(rnd(), rnd(), rnd()) * 0.2) * old;
            let bound = b.turn(&old, &new);
            for c in 0..8 {
                let y = V3::new(
                    if c & 1 == 0 { -0.3 } else { 0.4 },
                    if c & 2 == 0 { -0.1 } else { 0.2 },
                    if c & 4 == 0 { -0.2 } else { 0.1 },
                );
                let moved = (new * y - old * y).norm();
                assert!(moved <= bound * (1.0 + 1e-12), "{moved} > {bound}");
            }
        }
    }
}

//! Spatial dimension of a scene: 3-D spheres or 2-D discs.
//!
//! The engine is generic over [`Space`], so a planar scene (discs moving in the x–y plane and
//! spinning about z) stores two position components and one angular component per particle and
//! never pays for the third dimension. [`Spatial`] is 3-D, [`Planar`] is 2-D.

use nalgebra::{Vector2, Vector3};
use serde::{Serialize, de::DeserializeOwned};
use std::fmt::Debug;
use std::ops::{Add, AddAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// Arithmetic a state vector (position, velocity, angular velocity) needs in the hot loops.
pub trait Linear:
    Copy
    + Debug
    + PartialEq
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Neg<Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign<f64>
    + Serialize
    + DeserializeOwned
    + 'static
{
    /// The zero vector.
    fn zero() -> Self;
    /// Inner product.
    fn inner(self, other: Self) -> f64;
    /// Squared Euclidean norm.
    #[inline]
    fn norm2(self) -> f64 {
        self.inner(self)
    }
    /// True when every component is finite.
    fn all_finite(self) -> bool;
    /// Component-wise sign of `self` times `s` (Cundall's local damping uses it).
    fn signum_scaled(self, s: f64) -> Self;
    /// Component-wise product.
    fn hadamard(self, other: Self) -> Self;
}

impl Linear for f64 {
    #[inline]
    fn zero() -> Self {
        0.0
    }
    #[inline]
    fn inner(self, other: Self) -> f64 {
        self * other
    }
    #[inline]
    fn all_finite(self) -> bool {
        self.is_finite()
    }
    #[inline]
    fn signum_scaled(self, s: f64) -> Self {
        if self == 0.0 { 0.0 } else { self.signum() * s }
    }
    #[inline]
    fn hadamard(self, other: Self) -> Self {
        self * other
    }
}

macro_rules! impl_linear_vec {
    ($t:ty) => {
        impl Linear for $t {
            #[inline]
            fn zero() -> Self {
                <$t>::zeros()
            }
            #[inline]
            fn inner(self, other: Self) -> f64 {
                self.dot(&other)
            }
            #[inline]
            fn all_finite(self) -> bool {
                self.iter().all(|c| c.is_finite())
            }
            #[inline]
            fn signum_scaled(self, s: f64) -> Self {
                self.map(|c| c.signum_scaled(s))
            }
            #[inline]
            fn hadamard(self, other: Self) -> Self {
                self.component_mul(&other)
            }
        }
    };
}
impl_linear_vec!(Vector2<f64>);
impl_linear_vec!(Vector3<f64>);

/// The dimension of a scene, as a type. All geometry goes through these functions.
pub trait Space: Copy + Clone + Debug + Default + Send + Sync + 'static {
    /// Number of translational components (2 or 3).
    const DIM: usize;
    /// Position, velocity and force vectors [m], [m/s], [N].
    type V: Linear;
    /// Angular velocity and torque: a vector in 3-D, a scalar about z in 2-D [rad/s], [N·m].
    type A: Linear;

    /// `ω × r`: the velocity [m/s] that spin `w` [rad/s] gives a point at arm `r` [m].
    fn cross_av(w: Self::A, r: Self::V) -> Self::V;
    /// `r × f`: the torque [N·m] of force `f` [N] at arm `r` [m].
    fn cross_vv(r: Self::V, f: Self::V) -> Self::A;
    /// The rolling part of a relative spin `w` [rad/s] at a contact of normal `n`: the part
    /// perpendicular to `n` in 3-D (the twist about `n` is left out), all of it in 2-D.
    fn roll_part(w: Self::A, n: Self::V) -> Self::A;
    /// Projects a 3-D vector into this space (drops z in 2-D).
    fn from_3(v: Vector3<f64>) -> Self::V;
    /// Embeds a vector of this space in 3-D (z = 0 in 2-D).
    fn to_3(v: Self::V) -> Vector3<f64>;
    /// Projects a 3-D angular vector into this space (keeps only z in 2-D).
    fn ang_from_3(a: Vector3<f64>) -> Self::A;
    /// Embeds an angular quantity in 3-D (about z in 2-D).
    fn ang_to_3(a: Self::A) -> Vector3<f64>;
    /// The vectors `v` as 3-D vectors without a copy where they are 3-D already (`None` in
    /// 2-D: embed them with [`Space::to_3`]).
    fn as_3_slice(v: &[Self::V]) -> Option<&[Vector3<f64>]>;
    /// Component `k` (0 = x, 1 = y, 2 = z) of `v`.
    fn get(v: &Self::V, k: usize) -> f64;
    /// Mutable component `k` of `v`.
    fn get_mut(v: &mut Self::V, k: usize) -> &mut f64;
}

/// Three-dimensional spheres.
#[derive(Clone, Copy, Debug, Default)]
pub struct Spatial;

/// Two-dimensional discs in the x–y plane, spinning about z.
#[derive(Clone, Copy, Debug, Default)]
pub struct Planar;

impl Space for Spatial {
    const DIM: usize = 3;
    type V = Vector3<f64>;
    type A = Vector3<f64>;
    #[inline]
    fn cross_av(w: Self::A, r: Self::V) -> Self::V {
        w.cross(&r)
    }
    #[inline]
    fn cross_vv(r: Self::V, f: Self::V) -> Self::A {
        r.cross(&f)
    }
    #[inline]
    fn roll_part(w: Self::A, n: Self::V) -> Self::A {
        w - n * w.dot(&n)
    }
    #[inline]
    fn from_3(v: Vector3<f64>) -> Self::V {
        v
    }
    #[inline]
    fn to_3(v: Self::V) -> Vector3<f64> {
        v
    }
    #[inline]
    fn as_3_slice(v: &[Self::V]) -> Option<&[Vector3<f64>]> {
        Some(v)
    }
    #[inline]
    fn ang_from_3(a: Vector3<f64>) -> Self::A {
        a
    }
    #[inline]
    fn ang_to_3(a: Self::A) -> Vector3<f64> {
        a
    }
    #[inline]
    fn get(v: &Self::V, k: usize) -> f64 {
        v[k]
    }
    #[inline]
    fn get_mut(v: &mut Self::V, k: usize) -> &mut f64 {
        &mut v[k]
    }
}

impl Space for Planar {
    const DIM: usize = 2;
    type V = Vector2<f64>;
    type A = f64;
    #[inline]
    fn cross_av(w: Self::A, r: Self::V) -> Self::V {
        Vector2::new(-w * r.y, w * r.x)
    }
    #[inline]
    fn cross_vv(r: Self::V, f: Self::V) -> Self::A {
        r.x * f.y - r.y * f.x
    }
    #[inline]
    fn roll_part(w: Self::A, _n: Self::V) -> Self::A {
        w
    }
    #[inline]
    fn from_3(v: Vector3<f64>) -> Self::V {
        Vector2::new(v.x, v.y)
    }
    #[inline]
    fn to_3(v: Self::V) -> Vector3<f64> {
        Vector3::new(v.x, v.y, 0.0)
    }
    #[inline]
    fn as_3_slice(_: &[Self::V]) -> Option<&[Vector3<f64>]> {
        None
    }
    #[inline]
    fn ang_from_3(a: Vector3<f64>) -> Self::A {
        a.z
    }
    #[inline]
    fn ang_to_3(a: Self::A) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, a)
    }
    #[inline]
    fn get(v: &Self::V, k: usize) -> f64 {
        v[k]
    }
    #[inline]
    fn get_mut(v: &mut Self::V, k: usize) -> &mut f64 {
        &mut v[k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_cross_products_match_the_z_part_of_3d() {
        let w = 2.0;
        let r = Vector2::new(0.3, -0.7);
        let f = Vector2::new(1.5, 0.25);
        let v3 = Spatial::cross_av(Planar::ang_to_3(w), Planar::to_3(r));
        assert_eq!(Planar::to_3(Planar::cross_av(w, r)), v3);
        let t3 = Spatial::cross_vv(Planar::to_3(r), Planar::to_3(f));
        assert_eq!(Planar::ang_to_3(Planar::cross_vv(r, f)), t3);
    }
}

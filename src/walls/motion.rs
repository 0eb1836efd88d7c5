//! How walls move: prescribed motions and poses.

use nalgebra::{Unit, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

type V3 = Vector3<f64>;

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
    pub(super) fn pose(&self, t: f64, dt: f64) -> Pose {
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

//! Walls: analytic boundaries that particles touch.
//!
//! A wall is one user object (an infinite plane or a box) made of plane primitives; each
//! primitive keeps the wall's handle so the reaction force sums per wall. Walls are fixed or
//! translate with a prescribed velocity. More geometry (meshes, cylinders, cones) plugs in here.

use crate::space::{Linear, Space};
use serde::{Deserialize, Serialize};

/// Handle of a wall in a [`WallSet`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct WallHandle(pub u16);

/// Geometry of a wall as the user declared it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub enum WallShape<S: Space> {
    /// Infinite plane through `point` [m]; particles stay on the side `normal` points to.
    Plane {
        /// a point of the plane [m]
        point: S::V,
        /// unit normal pointing into the particle side
        normal: S::V,
    },
    /// Axis-aligned box from `min` to `max` [m]; particles stay inside.
    Box {
        /// lower corner [m]
        min: S::V,
        /// upper corner [m]
        max: S::V,
    },
}

/// One wall.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Wall<S: Space> {
    /// name for outputs
    pub name: String,
    /// material index
    pub material: u16,
    /// declared geometry (at t = 0)
    pub shape: WallShape<S>,
    /// prescribed translation velocity [m/s]
    pub velocity: S::V,
    /// surface velocity [m/s]: the surface moves tangentially without moving the wall (a belt)
    pub surface_velocity: S::V,
    /// displacement since t = 0 [m]
    pub displacement: S::V,
    /// force the particles exerted on the wall in the last force evaluation [N]
    pub force: S::V,
}

/// A plane primitive, the unit of wall contact detection.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct PlanePrim<S: Space> {
    /// wall the primitive belongs to
    pub wall: u16,
    /// current point of the plane [m]
    pub point: S::V,
    /// unit normal into the particle side
    pub normal: S::V,
    /// velocity of the surface material in the plane [m/s] (a conveyor belt's surface moves
    /// while the wall stays put); the wall's surface velocity with its normal part removed
    pub surface_velocity: S::V,
}

/// The walls of a scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct WallSet<S: Space> {
    /// walls in handle order
    pub walls: Vec<Wall<S>>,
    /// plane primitives of all walls
    pub planes: Vec<PlanePrim<S>>,
}

impl<S: Space> Default for WallSet<S> {
    fn default() -> Self {
        Self {
            walls: Vec::new(),
            planes: Vec::new(),
        }
    }
}

impl<S: Space> WallSet<S> {
    /// Adds a wall; `normal` of a plane is normalised here. `surface_velocity` [m/s] is the
    /// tangential velocity of its surface (each plane keeps its in-plane part).
    pub fn insert(
        &mut self,
        name: &str,
        material: u16,
        shape: WallShape<S>,
        velocity: S::V,
        surface_velocity: S::V,
    ) -> WallHandle {
        let tangential = |n: S::V| surface_velocity - n * surface_velocity.inner(n);
        let h = self.walls.len() as u16;
        match &shape {
            WallShape::Plane { point, normal } => {
                let n = *normal * (1.0 / normal.norm2().sqrt());
                self.planes.push(PlanePrim {
                    wall: h,
                    point: *point,
                    normal: n,
                    surface_velocity: tangential(n),
                });
            }
            WallShape::Box { min, max } => {
                for k in 0..S::DIM {
                    let mut n = S::V::zero();
                    *S::get_mut(&mut n, k) = 1.0;
                    self.planes.push(PlanePrim {
                        wall: h,
                        point: *min,
                        normal: n,
                        surface_velocity: tangential(n),
                    });
                    self.planes.push(PlanePrim {
                        wall: h,
                        point: *max,
                        normal: -n,
                        surface_velocity: tangential(-n),
                    });
                }
            }
        }
        self.walls.push(Wall {
            name: name.to_string(),
            material,
            shape,
            velocity,
            surface_velocity,
            displacement: S::V::zero(),
            force: S::V::zero(),
        });
        WallHandle(h)
    }

    /// Moves every wall by its velocity over `dt` [s]; returns the largest displacement [m].
    pub fn advance(&mut self, dt: f64) -> f64 {
        let mut max2: f64 = 0.0;
        for w in &mut self.walls {
            let d = w.velocity * dt;
            w.displacement += d;
            max2 = max2.max(d.norm2());
        }
        if max2 > 0.0 {
            for p in &mut self.planes {
                let v = self.walls[p.wall as usize].velocity;
                p.point += v * dt;
            }
        }
        max2.sqrt()
    }

    /// Number of walls.
    pub fn len(&self) -> usize {
        self.walls.len()
    }

    /// True when the scene has no wall.
    pub fn is_empty(&self) -> bool {
        self.walls.is_empty()
    }

    /// Largest wall speed [m/s].
    pub fn max_speed(&self) -> f64 {
        self.walls
            .iter()
            .map(|w| w.velocity.norm2().sqrt())
            .fold(0.0, f64::max)
    }
}

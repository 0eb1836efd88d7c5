//! Material flow: particles poured into the model, particles leaving it, and measurement
//! planes that count the mass passing through them.
//!
//! - An [`InsertSpec`] pours particles into a box region at a rate in particles/s or kg/s,
//!   with radii from a size distribution and an initial velocity. At each insertion event (every
//!   `interval` seconds) it tops the inserted amount up to `rate × elapsed time`, placing each
//!   particle at a random position where it overlaps no particle and no wall; what does not fit
//!   waits for the next event and is reported as a shortfall.
//! - A [`DeleteSpec`] removes every particle whose centre enters its box.
//! - A [`PlaneSpec`] counts the particles whose centres cross it, as a net count and mass in the
//!   direction of its normal; with `remove` it is an outlet that takes out what crosses it.
//!
//! The ledger is exact by construction: every particle is counted once when it enters (at the
//! start or by insertion) and once when it leaves (deleted or through an outlet), so
//! `initial + inserted = in model + deleted + removed` holds as integers at every step (and for
//! the masses up to the round-off of summing them in another order).

use crate::data::SizeDistribution;
use crate::math::{Linear, Space};
use serde::{Deserialize, Serialize};

/// Pouring rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rate {
    /// particles per second [1/s]
    Particles(f64),
    /// mass per second [kg/s]
    Mass(f64),
}

/// A pouring source.
#[derive(Clone, Debug)]
pub struct InsertSpec<S: Space> {
    /// name for outputs
    pub name: String,
    /// lower corner of the region [m]
    pub min: S::V,
    /// upper corner of the region [m]
    pub max: S::V,
    /// the region, when it is not the box [`min`, `max`] (then its bounding box); particles
    /// are placed wholly inside it
    pub region: Option<crate::features::Region>,
    /// material index
    pub material: u16,
    /// density of the material [kg/m³]
    pub density: f64,
    /// disc thickness in 2-D [m]
    pub thickness: f64,
    /// radii
    pub sizes: SizeDistribution,
    /// initial velocity [m/s]
    pub velocity: S::V,
    /// rate
    pub rate: Rate,
    /// time the pouring starts [s]
    pub start: f64,
    /// time it stops [s]
    pub stop: f64,
    /// largest number of particles it inserts in all
    pub limit: u64,
    /// time between insertion events [s]
    pub interval: f64,
    /// random seed of this source
    pub seed: u64,
}

/// A region that deletes the particles whose centre enters it.
#[derive(Clone, Debug)]
pub struct DeleteSpec<S: Space> {
    /// name for outputs
    pub name: String,
    /// lower corner [m]
    pub min: S::V,
    /// upper corner [m]
    pub max: S::V,
    /// the region, when it is not the box [`min`, `max`] (then its bounding box)
    pub region: Option<crate::features::Region>,
}

impl<S: Space> DeleteSpec<S> {
    /// True when the centre `x` [m] is in the region.
    pub fn contains(&self, x: S::V) -> bool {
        match &self.region {
            Some(r) => r.contains_point(S::to_3(x)),
            None => in_box::<S>(x, self.min, self.max),
        }
    }
}

/// A measurement plane.
#[derive(Clone, Debug)]
pub struct PlaneSpec<S: Space> {
    /// name for outputs
    pub name: String,
    /// a point of the plane [m]
    pub point: S::V,
    /// unit normal: crossings along it count positive
    pub normal: S::V,
    /// only crossings within this distance of `point` count [m] (infinite: the whole plane)
    pub radius: f64,
    /// only crossings within this rectangle count (3-D): an in-plane unit axis `u` and the
    /// half widths [m] along `u` and along `normal × u`, centred on `point` (a bucket's
    /// mouth, a chute's outlet)
    pub rect: Option<PlaneRect<S>>,
    /// the wall (handle) the plane moves with: `point` and `normal` are given at t = 0 and
    /// carried by the wall's pose since then (a measurement plane across a bucket's mouth);
    /// `None`: fixed in space
    pub follows: Option<u16>,
    /// an outlet: particles that cross it along the normal leave the model
    pub remove: bool,
}

/// The rectangle of a measurement plane where crossings count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneRect<S: Space> {
    /// unit axis in the plane (at t = 0)
    pub u: S::V,
    /// half width along `u` [m]
    pub half_u: f64,
    /// half width along `normal × u` [m]
    pub half_v: f64,
}

/// A measurement plane where it is now: its point [m], unit normal, and for a rectangle its
/// two in-plane unit axes (the pipeline's scratch, set each flow stage from the walls' poses).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaneNow<S: Space> {
    /// a point of the plane (the rectangle's centre) [m]
    pub point: S::V,
    /// unit normal
    pub normal: S::V,
    /// rectangle axes `u`, `normal × u` and half widths [m], if the plane has a rectangle
    pub rect: Option<(S::V, S::V, f64, f64)>,
    /// disc radius [m] (infinite: the whole plane)
    pub radius: f64,
}

impl<S: Space> PlaneSpec<S> {
    /// The plane where it is now, given the walls' current poses.
    pub fn now(&self, walls: &crate::walls::WallSet) -> PlaneNow<S> {
        let pose = self
            .follows
            .and_then(|h| walls.walls.get(h as usize))
            .map(|w| w.pose);
        let (point, turn) = match pose {
            Some(p) => (S::from_3(p.to_world(S::to_3(self.point))), Some(p.rotation)),
            None => (self.point, None),
        };
        let rotate = |v: S::V| match turn {
            Some(q) => S::from_3(q * S::to_3(v)),
            None => v,
        };
        let normal = rotate(self.normal);
        let rect = self.rect.map(|r| {
            let u = rotate(r.u);
            let v = S::from_3(S::to_3(normal).cross(&S::to_3(u)));
            (u, v, r.half_u, r.half_v)
        });
        PlaneNow {
            point,
            normal,
            rect,
            radius: self.radius,
        }
    }
}

impl<S: Space> PlaneNow<S> {
    /// True when a centre at `x` [m] that just changed sides crossed within the plane's
    /// disc or rectangle (where crossings count).
    pub fn counts(&self, x: S::V) -> bool {
        let d = x - self.point;
        if let Some((u, v, hu, hv)) = self.rect {
            return d.inner(u).abs() <= hu && d.inner(v).abs() <= hv;
        }
        let dn = d.inner(self.normal);
        d.norm2() - dn * dn <= self.radius * self.radius
    }
}

/// What the model's flow features are (from the scene; not part of a checkpoint).
#[derive(Clone, Debug)]
pub struct FlowConfig<S: Space> {
    /// pouring sources
    pub inserts: Vec<InsertSpec<S>>,
    /// deletion regions
    pub deletes: Vec<DeleteSpec<S>>,
    /// measurement planes (at most 32)
    pub planes: Vec<PlaneSpec<S>>,
    /// measurement regions (outputs only; no state)
    pub regions: Vec<RegionProbe>,
}

/// A measurement region: the particles whose centre lies in it, for outputs.
#[derive(Clone, Debug)]
pub struct RegionProbe {
    /// name for outputs
    pub name: String,
    /// the region (for a region that follows a wall: where it is at t = 0)
    pub region: crate::features::Region,
    /// the wall (handle) the region moves with (the inside of a bucket); `None`: fixed
    pub follows: Option<u16>,
}

impl<S: Space> Default for FlowConfig<S> {
    fn default() -> Self {
        Self {
            inserts: Vec::new(),
            deletes: Vec::new(),
            planes: Vec::new(),
            regions: Vec::new(),
        }
    }
}

impl<S: Space> FlowConfig<S> {
    /// True when the scene has no flow feature (the step then skips the flow stage).
    pub fn is_empty(&self) -> bool {
        self.inserts.is_empty()
            && self.deletes.is_empty()
            && self.planes.is_empty()
            && self.regions.is_empty()
    }
}

/// A count and its mass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    /// particles
    pub count: i64,
    /// mass [kg]
    pub mass: f64,
}

impl Tally {
    /// Adds `sign` particles of mass `m` [kg] (`sign` −1 takes one away).
    pub fn add(&mut self, sign: i64, m: f64) {
        self.count += sign;
        self.mass += sign as f64 * m;
    }
}

/// The flow ledger (part of the world state and of checkpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FlowState {
    /// particles in the model at the start
    pub initial: Tally,
    /// inserted by each source
    pub inserted: Vec<Tally>,
    /// insertion events held by each source so far
    pub events: Vec<u64>,
    /// particles each source could not place at its last event (they wait for the next)
    pub shortfall: Vec<u64>,
    /// deleted by each region
    pub deleted: Vec<Tally>,
    /// net crossings of each plane along its normal
    pub crossed: Vec<Tally>,
    /// taken out by each outlet plane
    pub removed: Vec<Tally>,
    /// true once the initial tally and sides are set
    pub started: bool,
    /// feed rates set while running (a co-simulation input), by source; `None` keeps the
    /// source's constant rate
    #[serde(default)]
    pub feed: Vec<Option<FeedRamp>>,
}

/// A feed rate set while running, replacing a source's constant rate from `t0` on: the rate
/// is `rate + slope · (t − t0)` (particles/s or kg/s, as the source's rate), and what the
/// source owes at `t` is `owed0` plus its integral over the source's active time after `t0`.
/// Setting a new rate re-anchors at the current time, so the amount owed is continuous and
/// `∫ rate dt` is booked exactly however the rate varies.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeedRamp {
    /// time the ramp starts [s]
    pub t0: f64,
    /// amount owed at `t0`, before rounding to whole particles [1 or kg]
    pub owed0: f64,
    /// rate at `t0` [1/s or kg/s]
    pub rate: f64,
    /// its slope [1/s² or kg/s²]
    pub slope: f64,
}

/// A feed rate that cannot be set.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FeedRateError {
    /// no pouring source with this index
    #[error("no pouring source {0}")]
    UnknownSource(usize),
    /// a rate or slope that is not finite, or a rate below zero
    #[error(
        "feed rate {rate} with slope {slope} per second: the rate must be finite and at least 0"
    )]
    BadRate {
        /// rate [1/s or kg/s]
        rate: f64,
        /// slope [1/s² or kg/s²]
        slope: f64,
    },
}

impl FlowState {
    /// Particles and mass that entered: initial plus inserted.
    pub fn entered(&self) -> Tally {
        let mut t = self.initial;
        for x in &self.inserted {
            t.count += x.count;
            t.mass += x.mass;
        }
        t
    }

    /// Particles and mass that left: deleted plus removed at outlets.
    pub fn left(&self) -> Tally {
        let mut t = Tally::default();
        for x in self.deleted.iter().chain(&self.removed) {
            t.count += x.count;
            t.mass += x.mass;
        }
        t
    }
}

/// Side bits of a position: bit k set when the centre is on the normal side of plane k.
pub fn sides<S: Space>(planes: &[PlaneNow<S>], x: S::V) -> u32 {
    let mut b = 0u32;
    for (k, p) in planes.iter().enumerate().take(32) {
        if (x - p.point).inner(p.normal) > 0.0 {
            b |= 1 << k;
        }
    }
    b
}

/// True when `x` lies in the box [`lo`, `hi`].
pub fn in_box<S: Space>(x: S::V, lo: S::V, hi: S::V) -> bool {
    (0..S::DIM).all(|k| {
        let c = S::get(&x, k);
        c >= S::get(&lo, k) && c <= S::get(&hi, k)
    })
}

/// How many particles, or how much mass, a source should have inserted by time `t` [s].
pub fn target(spec: &InsertSpec<impl Space>, t: f64) -> f64 {
    let active = (t.min(spec.stop) - spec.start).max(0.0);
    match spec.rate {
        Rate::Particles(r) => (r * active + 1e-9).floor().min(spec.limit as f64),
        Rate::Mass(r) => r * active,
    }
}

/// What a source owes by time `t` [s] before rounding to whole particles: its constant rate
/// times its active time, or with a [`FeedRamp`] the ramp's `owed0` plus the integral of the
/// ramp's rate over the active time after `t0`.
pub fn owed_unrounded(spec: &InsertSpec<impl Space>, ramp: Option<&FeedRamp>, t: f64) -> f64 {
    let Some(r) = ramp else {
        let active = (t.min(spec.stop) - spec.start).max(0.0);
        return match spec.rate {
            Rate::Particles(x) | Rate::Mass(x) => x * active,
        };
    };
    let a = r.t0.max(spec.start);
    let b = t.min(spec.stop);
    if b <= a {
        return r.owed0;
    }
    let (ta, tb) = (a - r.t0, b - r.t0);
    r.owed0 + r.rate * (b - a) + 0.5 * r.slope * (tb * tb - ta * ta)
}

/// [`target`] with the feed rate set while running, if any.
pub fn owed(spec: &InsertSpec<impl Space>, ramp: Option<&FeedRamp>, t: f64) -> f64 {
    if ramp.is_none() {
        return target(spec, t);
    }
    let x = owed_unrounded(spec, ramp, t);
    match spec.rate {
        Rate::Particles(_) => (x + 1e-9).floor().min(spec.limit as f64),
        Rate::Mass(_) => x,
    }
}

//! `[[inserts]]`, `[[deletes]]` and `[[measure]]` sections of a scene file: pouring sources,
//! deletion regions and measurement planes (see [`crate::features`]).
//!
//! ```toml
//! [[inserts]]
//! name = "feed"
//! material = "grain"
//! min = [0.0, 0.0, 0.3]          # region the particles appear in [m]
//! max = [0.1, 0.1, 0.4]
//! # or region = { kind = "cylinder", base = [0.05, 0.05, 0.3], axis = [0.0, 0.0, 0.1], radius = 0.04 }
//! # (box, cylinder, cone, sphere or a closed mesh; see `src/scene/region.rs`): each particle
//! # is placed wholly inside
//! radius = 0.002                 # or radius_range = [a, b], or distribution = { ... }
//! rate = 2000.0                  # particles/s (or mass_rate [kg/s])
//! velocity = [0.0, 0.0, -0.5]    # [m/s]
//! start = 0.0                    # [s]
//! stop = 1.0                     # [s] (default: the end of the run)
//! count = 5000                   # at most this many in all (optional)
//! interval = 0.01                # time between insertion events [s]
//!
//! [[deletes]]
//! name = "bin"
//! min = [-1.0, -1.0, -1.0]
//! max = [1.0, 1.0, -0.1]
//! # or region = { kind = "sphere", center = [0.0, 0.0, -0.5], radius = 0.2 }: a particle is
//! # deleted when its centre enters
//!
//! [[measure]]
//! name = "orifice"
//! point = [0.0, 0.0, 0.0]
//! normal = [0.0, 0.0, -1.0]     # crossings along the normal count positive
//! radius = 0.05                  # only within this distance of the point (optional)
//! remove = true                  # an outlet: what crosses leaves the model
//! # half_widths = [0.08, 0.05]; width_axis = [0.0, 1.0, 0.0]: only crossings within this
//! # rectangle count (3-D; axes width_axis and normal × width_axis) [m]
//! # follows = "bucket": a wall or body name; the plane (given where it is at t = 0) moves
//! # with it, so crossings are counted relative to the body (a bucket's mouth)
//!
//! [[measure]]                    # a measurement region instead of a plane: energy.csv gets
//! name = "core"                  # core_count, core_mass_kg, core_packing_fraction
//! region = { kind = "cylinder", base = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 0.05], radius = 0.02 }
//! # follows = "bucket": the region moves with the body (what a bucket holds)
//! ```

use super::Scene;
use super::SceneError;
use crate::data::MaterialSet;
use crate::features::{DeleteSpec, FlowConfig, InsertSpec, PlaneRect, PlaneSpec, Rate};
use crate::math::{Linear, Space};
use serde::Deserialize;

/// `[[inserts]]`: a pouring source.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertSection {
    /// name for outputs
    pub name: Option<String>,
    /// material name
    pub material: String,
    /// lower corner of the box region [m] (or use region)
    pub min: Option<Vec<f64>>,
    /// upper corner of the box region [m]
    pub max: Option<Vec<f64>>,
    /// the region particles appear in, wholly inside (instead of min and max)
    pub region: Option<super::RegionSection>,
    /// radius [m]
    pub radius: Option<f64>,
    /// uniform radius range [min, max] [m]
    pub radius_range: Option<[f64; 2]>,
    /// size distribution
    pub distribution: Option<crate::data::DistributionSection>,
    /// particles per second [1/s]
    pub rate: Option<f64>,
    /// kilograms per second [kg/s]
    pub mass_rate: Option<f64>,
    /// initial velocity [m/s]
    pub velocity: Option<Vec<f64>>,
    /// start time [s]
    pub start: Option<f64>,
    /// stop time [s]
    pub stop: Option<f64>,
    /// largest number of particles in all
    pub count: Option<u64>,
    /// time between insertion events [s] (default 100 steps)
    pub interval: Option<f64>,
}

/// `[[deletes]]`: a region whose particles leave the model (when their centre enters).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeleteSection {
    /// name for outputs
    pub name: Option<String>,
    /// lower corner of the box [m] (or use region)
    pub min: Option<Vec<f64>>,
    /// upper corner of the box [m]
    pub max: Option<Vec<f64>>,
    /// the region (instead of min and max)
    pub region: Option<super::RegionSection>,
}

/// `[[measure]]`: a measurement plane, or with `region` a measurement region.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSection {
    /// name for outputs
    pub name: Option<String>,
    /// a point of the plane [m]
    pub point: Option<Vec<f64>>,
    /// normal: crossings along it count positive
    pub normal: Option<Vec<f64>>,
    /// a region whose particles (by centre) are counted, weighed and whose packing fraction
    /// is reported, instead of a plane
    pub region: Option<super::RegionSection>,
    /// only crossings within this distance of `point` count [m]
    pub radius: Option<f64>,
    /// an outlet: what crosses along the normal leaves the model
    pub remove: Option<bool>,
    /// only crossings within a rectangle count: its half widths [m] along `width_axis` and
    /// along `normal × width_axis`, centred on `point` (3-D; instead of `radius`)
    pub half_widths: Option<[f64; 2]>,
    /// the rectangle's first in-plane axis (with `half_widths`)
    pub width_axis: Option<Vec<f64>>,
    /// a wall or body name: the plane or region (given where it is at t = 0) moves with it
    pub follows: Option<String>,
}

impl Scene {
    /// The flow features of the scene (`dt` [s] sets the default insertion interval).
    pub(super) fn build_flow<S: Space>(
        &self,
        mats: &MaterialSet,
        thickness: f64,
        dt: f64,
        walls: &crate::walls::WallSet,
    ) -> Result<FlowConfig<S>, SceneError> {
        let f = &self.file;
        let mut cfg = FlowConfig::<S>::default();
        for (i, s) in f.inserts.iter().enumerate() {
            cfg.inserts
                .push(self.insert_spec::<S>(i, s, mats, thickness, dt)?);
        }
        for (i, s) in f.deletes.iter().enumerate() {
            let r = self.region_of::<S>(&format!("deletes[{i}]."), &s.min, &s.max, &s.region)?;
            cfg.deletes.push(DeleteSpec {
                name: s.name.clone().unwrap_or(format!("delete{i}")),
                min: r.lo,
                max: r.hi,
                region: (!r.is_box).then_some(r.region),
            });
        }
        if f.measure.iter().filter(|m| m.region.is_none()).count() > 32 {
            return Err(self.err("measure", "at most 32 measurement planes"));
        }
        for (i, s) in f.measure.iter().enumerate() {
            let k = |x: &str| format!("measure[{i}].{x}");
            let follows = match &s.follows {
                Some(name) => Some(self.followed_wall(&k("follows"), name, walls)?),
                None => None,
            };
            if s.region.is_some() {
                if s.point.is_some()
                    || s.normal.is_some()
                    || s.radius.is_some()
                    || s.remove.is_some()
                    || s.half_widths.is_some()
                    || s.width_axis.is_some()
                {
                    return Err(self.err(
                        k("region"),
                        "a measurement region takes no point, normal, radius, half_widths, \
                         width_axis or remove",
                    ));
                }
                let r = self.region_of::<S>(&k(""), &None, &None, &s.region)?;
                cfg.regions.push(crate::features::RegionProbe {
                    name: s.name.clone().unwrap_or(format!("region{i}")),
                    region: r.region,
                    follows,
                });
                continue;
            }
            let (Some(point), Some(normal)) = (&s.point, &s.normal) else {
                return Err(self.err(
                    k(if s.point.is_none() { "point" } else { "normal" }),
                    "missing: a measurement plane needs point and normal (or give region)",
                ));
            };
            let n = self.vector::<S>(&k("normal"), normal)?;
            if n.norm2() == 0.0 {
                return Err(self.err(k("normal"), "must not be the zero vector"));
            }
            let radius = match s.radius {
                Some(r) => self.positive(&k("radius"), r, "m")?,
                None => f64::INFINITY,
            };
            let normal = n * (1.0 / n.norm2().sqrt());
            let rect = self.plane_rect::<S>(i, s, normal)?;
            cfg.planes.push(PlaneSpec {
                name: s.name.clone().unwrap_or(format!("plane{i}")),
                point: self.vector::<S>(&k("point"), point)?,
                normal,
                radius,
                rect,
                follows,
                remove: s.remove.unwrap_or(false),
            });
        }
        // energy.csv names the flow columns after these names
        let unique = |what: &str, names: Vec<&str>| -> Result<(), SceneError> {
            for (i, n) in names.iter().enumerate() {
                if let Some(j) = names[..i].iter().position(|o| o == n) {
                    return Err(self.err(
                        format!("{what}[{i}].name"),
                        format!("\"{n}\" is taken by {what}[{j}] (energy.csv names its columns after it)"),
                    ));
                }
            }
            Ok(())
        };
        unique(
            "inserts",
            cfg.inserts.iter().map(|s| s.name.as_str()).collect(),
        )?;
        unique(
            "deletes",
            cfg.deletes.iter().map(|s| s.name.as_str()).collect(),
        )?;
        unique(
            "measure",
            cfg.planes.iter().map(|s| s.name.as_str()).collect(),
        )?;
        Ok(cfg)
    }

    /// `measure[i].half_widths` and `width_axis`: the rectangle of a plane where crossings
    /// count (3-D; the axis must lie in the plane, and is made a unit vector).
    fn plane_rect<S: Space>(
        &self,
        i: usize,
        s: &MeasureSection,
        normal: S::V,
    ) -> Result<Option<PlaneRect<S>>, SceneError> {
        let k = |x: &str| format!("measure[{i}].{x}");
        let (half, axis) = match (&s.half_widths, &s.width_axis) {
            (None, None) => return Ok(None),
            (Some(h), Some(a)) => (h, a),
            (Some(_), None) => {
                return Err(self.err(k("width_axis"), "missing: half_widths needs width_axis"));
            }
            (None, Some(_)) => {
                return Err(self.err(k("half_widths"), "missing: width_axis needs half_widths"));
            }
        };
        if S::DIM != 3 {
            return Err(self.err(
                k("half_widths"),
                "a rectangle needs a 3-D scene (in 2-D, radius bounds the line)",
            ));
        }
        if s.radius.is_some() {
            return Err(self.err(k("radius"), "give radius or half_widths, not both"));
        }
        let half_u = self.positive(&k("half_widths[0]"), half[0], "m")?;
        let half_v = self.positive(&k("half_widths[1]"), half[1], "m")?;
        let u = self.vector::<S>(&k("width_axis"), axis)?;
        let len = u.norm2().sqrt();
        if len == 0.0 || u.inner(normal).abs() > 1e-9 * len {
            return Err(self.err(
                k("width_axis"),
                "must be a non-zero vector in the plane (perpendicular to normal)",
            ));
        }
        Ok(Some(PlaneRect {
            u: u * (1.0 / len),
            half_u,
            half_v,
        }))
    }

    /// `follows`: the wall a measurement plane or region moves with, by wall name or by body
    /// name (a body's first collider that particles touch: its colliders move as one).
    fn followed_wall(
        &self,
        key: &str,
        name: &str,
        walls: &crate::walls::WallSet,
    ) -> Result<u16, SceneError> {
        let of_body = format!("{name}/");
        let found = (walls.walls.iter().position(|w| w.name == name)).or_else(|| {
            walls
                .walls
                .iter()
                .position(|w| w.name.starts_with(&of_body))
        });
        match found {
            Some(h) => Ok(h as u16),
            None => {
                let names: Vec<&str> = walls.walls.iter().map(|w| w.name.as_str()).collect();
                Err(self.err(
                    key,
                    format!(
                        "no wall or body \"{name}\" with a surface the particles touch (walls: {})",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ))
            }
        }
    }

    /// `inserts[i]`: a pouring source (region [m], sizes, rate [1/s] or mass rate [kg/s], start
    /// and stop [s], interval [s], default 100 `dt`), refused when it could pour more than
    /// [`super::MAX_GROUP_PARTICLES`].
    fn insert_spec<S: Space>(
        &self,
        i: usize,
        s: &InsertSection,
        mats: &MaterialSet,
        thickness: f64,
        dt: f64,
    ) -> Result<InsertSpec<S>, SceneError> {
        let f = &self.file;
        let duration = f.simulation.duration;
        let k = |x: &str| format!("inserts[{i}].{x}");
        let m = self.material_id(mats, &k("material"), &s.material)?;
        let density = mats.get(m).map_or(1.0, |x| x.density);
        let sizes = self.sizes::<S>(&k(""), s.radius, s.radius_range, &s.distribution)?;
        let r = self.region_of::<S>(&k(""), &s.min, &s.max, &s.region)?;
        let (lo, hi) = (r.lo, r.hi);
        let (_, rmax) = sizes.bounds();
        for d in 0..S::DIM {
            if S::get(&hi, d) - S::get(&lo, d) < 2.0 * rmax {
                return Err(self.err(
                    k("max"),
                    format!(
                        "the region must be at least one diameter ({:e} m) wide on every axis",
                        2.0 * rmax
                    ),
                ));
            }
        }
        let rate = match (s.rate, s.mass_rate) {
            (Some(r), None) => Rate::Particles(self.positive(&k("rate"), r, "1/s")?),
            (None, Some(r)) => Rate::Mass(self.positive(&k("mass_rate"), r, "kg/s")?),
            _ => {
                return Err(self.err(
                    k("rate"),
                    "give exactly one of rate [particles/s] and mass_rate [kg/s]",
                ));
            }
        };
        let start = match s.start {
            Some(t) => self.range(&k("start"), t, 0.0, f64::MAX, "[0, ∞) s")?,
            None => 0.0,
        };
        let stop = match s.stop {
            Some(t) => self.range(&k("stop"), t, start, f64::MAX, "[start, ∞) s")?,
            None => duration,
        };
        // a typo such as an extra zero in the rate should not exhaust the memory
        let most = match rate {
            Rate::Particles(r) => r * (stop - start),
            Rate::Mass(r) => {
                let (r0, _) = sizes.bounds();
                let (m0, _) = crate::data::mass_and_inertia(S::DIM, r0, density, thickness);
                r * (stop - start) / m0
            }
        };
        let limit = s.count.unwrap_or(u64::MAX);
        if most.min(limit as f64) > super::MAX_GROUP_PARTICLES as f64 {
            return Err(self.err(
                k("rate"),
                format!(
                    "would pour up to {most:.3e} particles, more than {} (lower the rate, shorten start–stop or set count)",
                    super::MAX_GROUP_PARTICLES
                ),
            ));
        }
        let interval = match s.interval {
            Some(t) => self.positive(&k("interval"), t, "s")?,
            None => 100.0 * dt,
        };
        Ok(InsertSpec {
            name: s.name.clone().unwrap_or(format!("insert{i}")),
            min: lo,
            max: hi,
            region: (!r.is_box).then_some(r.region),
            material: m.0,
            density,
            thickness,
            sizes,
            velocity: self.opt_vector::<S>(&k("velocity"), &s.velocity)?,
            rate,
            start,
            stop,
            limit,
            interval,
            seed: f.simulation.seed ^ (0xA5A5_0000_0000_0000u64.wrapping_add(i as u64)),
        })
    }
}

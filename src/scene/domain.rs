//! `[domain]` of a scene file: the box and its periodic axes, and the periodic lengths
//! against the neighbour cut-off.

use super::{Scene, SceneError};
use crate::collision::Domain;
use crate::math::{Linear, Space};
use crate::pipeline::World;

impl Scene {
    /// `[domain]`: the box [m] and its periodic axes (an empty box without the section).
    pub(super) fn build_domain<S: Space>(&self) -> Result<Domain<S>, SceneError> {
        let f = &self.file;
        // domain
        let mut domain = Domain::<S> {
            lo: S::V::zero(),
            hi: S::V::zero(),
            periodic: [false; 3],
        };
        if let Some(d) = &f.domain {
            domain.lo = self.vector::<S>("domain.min", &d.min)?;
            domain.hi = self.vector::<S>("domain.max", &d.max)?;
            for k in 0..S::DIM {
                if S::get(&domain.hi, k) <= S::get(&domain.lo, k) {
                    return Err(self.err("domain.max", "must exceed domain.min on every axis"));
                }
            }
            for a in &d.periodic {
                let k = match a.as_str() {
                    "x" => 0,
                    "y" => 1,
                    "z" if S::DIM == 3 => 2,
                    o => {
                        return Err(self.err(
                            "domain.periodic",
                            format!("unknown axis \"{o}\" for a {}-D scene", S::DIM),
                        ));
                    }
                };
                domain.periodic[k] = true;
            }
        }
        Ok(domain)
    }

    /// Each periodic length of `domain` [m] must be at least twice the neighbour cut-off
    /// `2 rmax + skin` [m].
    pub(super) fn check_periodic_cutoff<S: Space>(
        &self,
        domain: &Domain<S>,
        rmax: f64,
        skin: f64,
    ) -> Result<(), SceneError> {
        for k in 0..S::DIM {
            if domain.periodic[k] {
                let l = S::get(&domain.hi, k) - S::get(&domain.lo, k);
                if l < 2.0 * (2.0 * rmax + skin) {
                    return Err(self.err(
                        "domain.periodic",
                        format!(
                            "the periodic length {l} m along axis {k} must be at least twice the neighbour cut-off {} m",
                            2.0 * rmax + skin
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// With liquid bridges (`reach` [m] > 0), each periodic length must also hold twice the
    /// cut-off `2 rmax + skin + reach` [m].
    pub(super) fn check_periodic_reach<S: Space>(
        &self,
        world: &World<S>,
        rmax: f64,
        skin: f64,
        reach: f64,
    ) -> Result<(), SceneError> {
        for k in 0..S::DIM {
            let dom = &world.config.domain;
            if reach > 0.0 && dom.periodic[k] {
                let l = S::get(&dom.hi, k) - S::get(&dom.lo, k);
                if l < 2.0 * (2.0 * rmax + skin + reach) {
                    return Err(self.err(
                        "domain.periodic",
                        format!(
                            "the periodic length {l} m along axis {k} must be at least twice the neighbour cut-off with the liquid bridges' reach, {} m",
                            2.0 * rmax + skin + reach
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

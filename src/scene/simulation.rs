//! `[simulation]`, `[guard]` and `[output]` of a scene file: the engine's configuration and
//! the time step.

use super::{DtSpec, Scene, SceneError};
use crate::collision::Domain;
use crate::data::{MaterialId, ParticleDesc, mass_and_inertia};
use crate::math::{Linear, Space};
use crate::pipeline::{
    ADHESIVE_SAFETY_FRACTION, CriticalStep, DEFAULT_SAFETY_FRACTION, critical_step,
};
use crate::pipeline::{GuardConfig, Integrator, SimConfig, World};

/// The highest centre [m] (against `gravity`) of a sphere of radius `r` [m] wholly inside
/// `region` above the middle of its bounding box [`lo`, `hi`] (bisection along the vertical;
/// the middle itself when the sphere does not fit there or without gravity).
fn top_of_region<S: Space>(
    region: &crate::features::Region,
    (lo, hi): (S::V, S::V),
    r: f64,
    gravity: S::V,
) -> S::V {
    let mid = (lo + hi) * 0.5;
    let g = gravity.norm2().sqrt();
    let c = S::to_3(mid);
    if g == 0.0 || !region.contains_sphere(c, r) {
        return mid;
    }
    let up = gravity * (-1.0 / g);
    let (mut a, mut b) = (0.0, (hi - lo).norm2().sqrt());
    for _ in 0..60 {
        let t = 0.5 * (a + b);
        if region.contains_sphere(S::to_3(mid + up * t), r) {
            a = t;
        } else {
            b = t;
        }
    }
    mid + up * a
}

impl Scene {
    /// `simulation.impact_speed`: "planes", "all_walls" or a speed [m/s]; default
    /// "all_walls" in every scene (the largest speed the scene can produce against any wall
    /// kind, issue 19 item 5).
    pub(super) fn impact_speed(&self) -> Result<crate::pipeline::ImpactSpeed, SceneError> {
        use crate::pipeline::ImpactSpeed;
        let f = &self.file;
        let key = "simulation.impact_speed";
        Ok(match &f.simulation.impact_speed {
            None => ImpactSpeed::AllWalls,
            Some(toml::Value::String(s)) if s == "planes" => ImpactSpeed::Planes,
            Some(toml::Value::String(s)) if s == "all_walls" => ImpactSpeed::AllWalls,
            Some(toml::Value::Float(v)) => ImpactSpeed::Given(self.positive(key, *v, "m/s")?),
            Some(toml::Value::Integer(v)) => {
                ImpactSpeed::Given(self.positive(key, *v as f64, "m/s")?)
            }
            Some(other) => {
                return Err(self.err(
                    key,
                    format!("expected \"planes\", \"all_walls\" or a speed in m/s (got {other})"),
                ));
            }
        })
    }

    /// `[output]`: the intervals [s], when given, must be positive.
    pub(super) fn check_output_intervals(&self) -> Result<(), SceneError> {
        let f = &self.file;
        for (key, v) in [
            ("output.vtk_interval", f.output.vtk_interval),
            ("output.csv_interval", f.output.csv_interval),
            ("output.checkpoint_interval", f.output.checkpoint_interval),
        ] {
            if let Some(v) = v {
                self.positive(key, v, "s")?;
            }
        }
        if f.output.keep_last == Some(0) {
            return Err(self.err(
                "output.keep_last",
                "must be ≥ 1 (the newest periodic checkpoint is what a resume after a crash needs)",
            ));
        }
        Ok(())
    }

    /// `[guard]`: the limits of the run guard, defaults where not given.
    pub(super) fn guard_config(&self) -> Result<GuardConfig, SceneError> {
        let f = &self.file;
        let g = &f.guard;
        let defaults = GuardConfig::default();
        let guard = GuardConfig {
            max_overlap_ratio: self.positive(
                "guard.max_overlap_ratio",
                g.max_overlap_ratio.unwrap_or(defaults.max_overlap_ratio),
                "",
            )?,
            max_step_displacement_ratio: self.positive(
                "guard.max_step_displacement_ratio",
                g.max_step_displacement_ratio
                    .unwrap_or(defaults.max_step_displacement_ratio),
                "",
            )?,
            snapshot_interval: g.snapshot_interval.unwrap_or(defaults.snapshot_interval),
            max_energy_growth: self.positive(
                "guard.max_energy_growth",
                g.max_energy_growth.unwrap_or(defaults.max_energy_growth),
                "",
            )?,
            snapshot_store: g.snapshot_store.unwrap_or(defaults.snapshot_store),
        };
        Ok(guard)
    }

    /// `[simulation]` (gravity [m/s²], damping, integrator, threads) and `[guard]` as the engine's
    /// configuration in `domain`; the time step is set later (see [`Scene::time_step`]).
    pub(super) fn sim_config<S: Space>(
        &self,
        domain: Domain<S>,
    ) -> Result<SimConfig<S>, SceneError> {
        let f = &self.file;
        let sim = &f.simulation;
        let gravity = self.opt_vector::<S>("simulation.gravity", &sim.gravity)?;
        if !(sim.global_damping.is_finite() && sim.global_damping >= 0.0) {
            return Err(self.err(
                "simulation.global_damping",
                format!("must be ≥ 0 (got {} 1/s)", sim.global_damping),
            ));
        }
        self.range(
            "simulation.local_damping",
            sim.local_damping,
            0.0,
            0.999,
            "[0, 1)",
        )?;
        let guard = self.guard_config()?;
        let config = SimConfig {
            dt: 0.0,
            integrator: sim.integrator.unwrap_or(Integrator::VelocityVerlet),
            gravity,
            global_damping: sim.global_damping,
            local_damping: sim.local_damping,
            domain,
            sort_particles: sim.sort_particles,
            guard,
            threads: match sim.threads {
                Some(t) => {
                    crate::math::check_threads(t as usize)
                        .map_err(|reason| self.err("simulation.threads", reason))?;
                    t as usize
                }
                None => 1,
            },
            impact: self.impact_speed()?,
        };
        Ok(config)
    }

    /// The critical step of `world`, poured particles counted as if present (the smallest size
    /// of each source, at the top of its region, with its initial velocity).
    pub(super) fn critical_step_with_pours<S: Space>(world: &World<S>) -> CriticalStep {
        if world.flow.inserts.is_empty() {
            critical_step(world)
        } else {
            let mut probe = world.clone();
            for spec in &world.flow.inserts {
                let (r0, _) = spec.sizes.bounds();
                let (m, inertia) = mass_and_inertia(S::DIM, r0, spec.density, spec.thickness);
                // a box's upper corner; the highest place inside any other region (its
                // bounding box's corner may lie outside it, even inside a wall)
                let position = match &spec.region {
                    None => spec.max,
                    Some(region) => {
                        top_of_region::<S>(region, (spec.min, spec.max), r0, world.config.gravity)
                    }
                };
                probe.state.particles.push(ParticleDesc {
                    position,
                    velocity: spec.velocity,
                    angular_velocity: S::A::zero(),
                    radius: r0,
                    mass: m,
                    inertia,
                    material: MaterialId(spec.material),
                });
            }
            critical_step(&probe)
        }
    }

    /// `simulation.dt_fraction`: the fraction of the critical step `dt = "auto"` takes [-]
    /// (default: the adhesive or the plain safety fraction).
    pub(super) fn dt_fraction<S: Space>(&self, world: &World<S>) -> Result<f64, SceneError> {
        let sim = &self.file.simulation;
        let frac = match sim.dt_fraction {
            Some(fr) => {
                if matches!(sim.dt, DtSpec::Fixed(_)) {
                    return Err(self.err("simulation.dt_fraction", "only used with dt = \"auto\""));
                }
                self.range("simulation.dt_fraction", fr, 1e-6, 1.0, "(0, 1]")?
            }
            None if world.pairs.any_adhesive() => ADHESIVE_SAFETY_FRACTION,
            None => DEFAULT_SAFETY_FRACTION,
        };
        Ok(frac)
    }

    /// `simulation.dt`: the time step [s] and whether it exceeds the critical step `crit` (allowed
    /// only with `simulation.allow_unstable_dt`); `frac` is the fraction `"auto"` takes [-].
    pub(super) fn choose_dt(
        &self,
        crit: &CriticalStep,
        frac: f64,
    ) -> Result<(f64, bool), SceneError> {
        let sim = &self.file.simulation;
        if crit.dt.is_nan() || crit.dt <= 0.0 {
            // infinite is fine (no contact can form); NaN or zero means the stiffnesses or masses
            // overflowed or vanished, and no step can be checked against it
            return Err(self.err(
                "simulation.dt",
                format!(
                    "the critical step is {} s: the contact stiffness, the moduli or the masses give no finite contact time (an overflow such as kn = 1e308, or a zero mass); check contact.kn, contact.ks and the materials' youngs_modulus and density",
                    crit.dt
                ),
            ));
        }
        let (dt, overridden) = match sim.dt {
            DtSpec::Auto => {
                if !crit.dt.is_finite() {
                    return Err(self.err(
                        "simulation.dt",
                        "\"auto\" needs at least one particle to estimate a critical step; give dt in seconds",
                    ));
                }
                (frac * crit.dt, false)
            }
            DtSpec::Fixed(dt) => {
                self.positive("simulation.dt", dt, "s")?;
                if dt > crit.dt {
                    if !sim.allow_unstable_dt {
                        return Err(self.err(
                            "simulation.dt",
                            format!(
                                "{dt:.4e} s exceeds the {crit}; use a smaller dt, dt = \"auto\", or set simulation.allow_unstable_dt = true to run anyway (the guard will stop a diverging run)"
                            ),
                        ));
                    }
                    (dt, true)
                } else {
                    (dt, false)
                }
            }
        };
        Ok((dt, overridden))
    }

    /// The time step: `dt` [s] from `simulation.dt` against the critical step, set on `world`
    /// with the default interval of the pouring sources (100 steps); returns the critical step,
    /// `dt` [s] and whether `dt` exceeds the critical step.
    pub(super) fn time_step<S: Space>(
        &self,
        world: &mut World<S>,
    ) -> Result<(CriticalStep, f64, bool), SceneError> {
        let f = &self.file;
        let crit = Scene::critical_step_with_pours(world);
        let frac = self.dt_fraction(world)?;
        let (dt, overridden) = self.choose_dt(&crit, frac)?;
        world.set_time_step(dt, crit.dt);
        for (spec, sec) in world.flow.inserts.iter_mut().zip(&f.inserts) {
            if sec.interval.is_none() {
                spec.interval = 100.0 * dt;
            }
        }
        Ok((crit, dt, overridden))
    }
}

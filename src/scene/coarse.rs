//! `[coarse_graining]` of a scene file: fewer, larger particles standing for the real grains.
//!
//! ```toml
//! [coarse_graining]
//! factor = 2.0                  # K ≥ 1: every model particle is K times the grain's radius
//! materials = ["soil"]          # optional: only these materials (default: every material)
//! ```
//!
//! A model particle of radius `K r` stands for `K³` real grains of radius `r` (`K²` discs in
//! 2-D). The scene is written for the real grains; loading it applies the rules below to the
//! coarse-grained materials, so everything else in the scene (domain, walls, bodies, regions,
//! planes, outputs) stays as written.
//!
//! # Scaling rules and their sources
//! Under *stress similarity* (Bierwisch, Kraft, Riedel & Moseler 2009, J. Mech. Phys. Solids
//! 57, 10–31: a coarse-grained packing in the same container under the same gravity carries the
//! same stresses when the particles keep the bulk density and the contact law's
//! dimensionless groups), a model contact carries `K²` real contacts (`K` in 2-D), overlaps
//! grow as `K` (the same overlap per radius) and contact times as `K`:
//!
//! | quantity | rule | why (source) |
//! |---|---|---|
//! | radius, radius ranges, size distributions (median, mean, std, bounds, sieve classes) | × K | the definition of the model particle (Bierwisch et al. 2009; Radl, Radeke, Khinast & Sundaresan 2011, "Parcel-based approach for the simulation of gas–particle flows", 8th Int. Conf. CFD Oil Gas) |
//! | density, Young's modulus, Poisson's ratio, friction, restitution | unchanged | Hertz under stress similarity: `δ/R = (F/(E* R²))^{2/3}` is the same when `F ∝ K²` (Bierwisch et al. 2009) |
//! | rolling friction μ_r (constant torque `μ_r R* F_n`, rolling spring `k_r ∝ k_n R*²`) | unchanged | dimensionless; the torque scales as force × length, `K³`, as every moment under similarity does |
//! | linear stiffness `kn`, `ks` [N/m] | × K | `F ∝ K²` at `δ ∝ K` (Bierwisch et al. 2009) |
//! | `beta` of `C = βK` [s] | × K | keeps the damping ratio `β ω/2` when the contact frequency `ω ∝ 1/K` |
//! | Coulomb cohesion `cohesion` [N] (material or pair) | × K² (2-D: × K) | a force per contact: `K²` real contacts in one (Nasato, Goniva, Pirker & Kloss 2015, Procedia Eng. 102, 1484–1490: cohesive forces scaled with the contact count) |
//! | cohesion energy density `k` [J/m³] (`F = k π R* δ`) | unchanged | `R* δ ∝ K²` already gives `F ∝ K²` |
//! | liquid bridges: `equivalent_sphere_size_ratio` | × K | the capillary force `∝ R` of the model radius gains `K`, the ratio the other `K` to reach `K²` (Bierwisch et al. 2009's argument, as `crate::features` documents it); water content in % of the solid volume is unchanged |
//! | particle counts of `random` packings, lattice rows, `rate` [1/s], insert `count`, `[stop]` particle counts | ÷ K³ (2-D: ÷ K²), lattice rows ÷ K, at least 1 | the same mass in particles `K³` times heavier |
//! | `mass_rate` [kg/s], gravity, damping α [1/s], the time step rule | unchanged | mass and macroscopic time are the same; `dt = "auto"` follows the critical step, which grows as `K` (Rayleigh and Hertz times ∝ R; Radl et al. 2011) |
//! | a fixed `dt` [s], `skin` [m] | × K | the same fraction of the critical step and of the radius |
//!
//! So a run costs about `K⁻⁴` of the real-grain run in particle-steps (`K³` fewer particles,
//! `K` times longer steps; `K⁻³` in 2-D). Particles given one by one (`list`, `csv`), states
//! from checkpoints and clumps of a coarse-grained material cannot be coarsened and are refused;
//! so is a fruit material under `[bruising]` (a bruise is a property of one fruit).

use super::{DtSpec, ParticleSection, Scene, SceneError, SceneFile};
use crate::data::DistributionSection;
use serde::Deserialize;

/// Largest coarse-graining factor accepted [-] (a model particle of 100³ = 10⁶ grains is
/// already far beyond the published validations, which stop near K = 10–20).
pub const MAX_COARSE_FACTOR: f64 = 100.0;

/// `[coarse_graining]`: fewer, larger particles standing for the real grains.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoarseGrainingSection {
    /// K ≥ 1: model radius / grain radius [-]
    pub factor: f64,
    /// the materials whose particles are coarse-grained (default: every material)
    pub materials: Option<Vec<String>>,
}

/// What coarse graining did to a scene, for `demeter check` and run summaries.
#[derive(Clone, Debug, PartialEq)]
pub struct CoarseReport {
    /// K: model radius / grain radius [-]
    pub factor: f64,
    /// the coarse-grained materials, by name
    pub materials: Vec<String>,
    /// dimension of the scene (2 or 3)
    pub dim: u8,
    /// real grains one model particle stands for, `K^dim` [-]
    pub grains_per_particle: f64,
    /// particle-steps of the real-grain run per particle-step of the model, `K^(dim+1)`
    /// (`K^dim` fewer particles, steps `K` times longer) [-]
    pub saving: f64,
}

impl CoarseReport {
    /// One line for `demeter check`: the factor, the model's particle count `particles` (of
    /// which `coarse_particles` are coarse-grained) and the grains they stand for, and the
    /// saving in particle-steps.
    pub fn line(&self, particles: usize, coarse_particles: usize) -> String {
        let fine = particles.saturating_sub(coarse_particles);
        let grains = fine as f64 + coarse_particles as f64 * self.grains_per_particle;
        format!(
            "coarse graining: factor K = {} on {}: {particles} model particles stand for {grains:.4e} grains ({} per coarse particle); saving ≈ {:.4e}× in particle-steps (K^{}: K^{} fewer particles, steps K× longer)",
            self.factor,
            self.materials.join(", "),
            self.grains_per_particle,
            self.saving,
            self.dim + 1,
            self.dim,
        )
    }
}

/// Count `n` of grains as model particles: `n / K^dim`, rounded, at least 1 (0 stays 0).
fn fewer(n: f64, per: f64) -> f64 {
    if n <= 0.0 {
        n
    } else {
        (n / per).round().max(1.0)
    }
}

fn scale_distribution(d: &mut DistributionSection, k: f64) {
    match d {
        DistributionSection::Uniform { min, max } => {
            *min *= k;
            *max *= k;
        }
        DistributionSection::Normal {
            mean,
            std,
            min,
            max,
        } => {
            *mean *= k;
            *std *= k;
            if let Some(m) = min {
                *m *= k;
            }
            if let Some(m) = max {
                *m *= k;
            }
        }
        DistributionSection::Lognormal {
            median, min, max, ..
        } => {
            // σ of ln r is unchanged by a scale factor
            *median *= k;
            if let Some(m) = min {
                *m *= k;
            }
            if let Some(m) = max {
                *m *= k;
            }
        }
        DistributionSection::Sieve { radii, .. } => {
            for r in radii {
                *r *= k;
            }
        }
    }
}

impl Scene {
    /// This scene coarse-grained by a further factor `k` ≥ 1: the file as written
    /// ([`Scene::raw`]) with `[coarse_graining] factor` set to `k` times its own (1 without
    /// the section; its `materials` kept), coarse-grained afresh. A file written with that
    /// factor builds this very scene (the rules apply once, to the real grains, so the radii
    /// and counts are not rounded twice). Errors name the key and the reason, as when the
    /// section is in the file.
    pub fn coarsened(&self, k: f64) -> Result<Scene, SceneError> {
        let mut raw = self.raw.clone();
        let (base, materials) = match raw.coarse_graining.take() {
            Some(c) => (c.factor, c.materials),
            None => (1.0, None),
        };
        raw.coarse_graining = Some(CoarseGrainingSection {
            factor: base * k,
            materials,
        });
        let (file, coarse) = self.coarse_grained(&raw)?;
        // another factor is another scene: its checkpoints must not resume this one's
        let fingerprint = if k == 1.0 {
            self.fingerprint
        } else {
            self.fingerprint ^ (base * k).to_bits().rotate_left(17)
        };
        Ok(Scene {
            file,
            coarse,
            raw,
            path: self.path.clone(),
            fingerprint,
        })
    }

    /// Applies `[coarse_graining]` to the parsed file (see the module docs): returns the
    /// coarse-grained file and what was done, or the file unchanged and `None` without the
    /// section. Errors name the key and the reason.
    pub(super) fn coarse_grained(
        &self,
        file: &SceneFile,
    ) -> Result<(SceneFile, Option<CoarseReport>), SceneError> {
        let Some(cg) = &file.coarse_graining else {
            return Ok((file.clone(), None));
        };
        let k = cg.factor;
        if !(k.is_finite() && (1.0..=MAX_COARSE_FACTOR).contains(&k)) {
            return Err(self.err(
                "coarse_graining.factor",
                format!(
                    "must be in [1, {MAX_COARSE_FACTOR}] (got {k}): a model particle is K times a grain's radius"
                ),
            ));
        }
        let names = self.coarse_materials(file, cg.materials.as_deref())?;
        let dim: i32 = match file.simulation.dimension {
            2 => 2,
            _ => 3,
        };
        let per = k.powi(dim);
        let coarse = |m: &str| names.iter().any(|n| n == m);
        let mut f = file.clone();
        f.coarse_graining = None;
        scale_contacts(&mut f, k, dim, &coarse);
        self.scale_particles(&mut f, k, per, &coarse)?;
        self.scale_flow_and_stop(&mut f, k, per, &coarse)?;
        let materials = f
            .materials
            .iter()
            .filter(|m| coarse(&m.name))
            .map(|m| m.name.clone())
            .collect();
        Ok((
            f,
            Some(CoarseReport {
                factor: k,
                materials,
                dim: dim as u8,
                grains_per_particle: per,
                saving: per * k,
            }),
        ))
    }

    /// The materials `[coarse_graining]` names (all when `list` is `None`), checked: each
    /// defined, none twice.
    fn coarse_materials(
        &self,
        file: &SceneFile,
        list: Option<&[String]>,
    ) -> Result<Vec<String>, SceneError> {
        Ok(match list {
            None => file.materials.iter().map(|m| m.name.clone()).collect(),
            Some(list) => {
                if list.is_empty() {
                    return Err(self.err(
                        "coarse_graining.materials",
                        "must name at least one material (leave it out for every material)",
                    ));
                }
                for (i, n) in list.iter().enumerate() {
                    if !file.materials.iter().any(|m| &m.name == n) {
                        return Err(self.err(
                            format!("coarse_graining.materials[{i}]"),
                            format!("material \"{n}\" is not defined"),
                        ));
                    }
                    if list[..i].contains(n) {
                        return Err(self.err(
                            format!("coarse_graining.materials[{i}]"),
                            format!("material \"{n}\" is named twice"),
                        ));
                    }
                }
                list.to_vec()
            }
        })
    }

    /// Scales the particle sections of the coarse-grained materials by `k` (`per` = k^dim
    /// grains a particle); refuses sections that cannot be scaled (lists, CSV, states,
    /// clumps, fruit).
    fn scale_particles(
        &self,
        f: &mut SceneFile,
        k: f64,
        per: f64,
        coarse: &dyn Fn(&str) -> bool,
    ) -> Result<(), SceneError> {
        for (i, p) in f.particles.iter_mut().enumerate() {
            let key = |x: &str| format!("particles[{i}].{x}");
            match p {
                ParticleSection::Random(r) if coarse(&r.material) => {
                    r.count = fewer(r.count as f64, per) as u32;
                    if let Some(x) = &mut r.radius {
                        *x *= k;
                    }
                    if let Some([a, b]) = &mut r.radius_range {
                        *a *= k;
                        *b *= k;
                    }
                    if let Some(d) = &mut r.distribution {
                        scale_distribution(d, k);
                    }
                }
                ParticleSection::Lattice(l) if coarse(&l.material) => {
                    // the block keeps its extent: first centre one model radius inside its
                    // lower face, rows K times farther apart and K times fewer
                    let spacing = l.spacing.unwrap_or(2.0 * l.radius);
                    for o in &mut l.origin {
                        *o += (k - 1.0) * l.radius;
                    }
                    for c in &mut l.count {
                        *c = fewer(*c as f64, k) as u32;
                    }
                    l.radius *= k;
                    l.spacing = Some(spacing * k);
                    if let Some(j) = &mut l.jitter {
                        *j *= k;
                    }
                }
                ParticleSection::List(l) if coarse(&l.material) => {
                    return Err(self.err(
                        key("kind"),
                        format!(
                            "particles of material \"{}\" given one by one cannot be coarse-grained (coarse_graining.factor = {k}); use a random packing or a lattice, or leave the material out of coarse_graining.materials",
                            l.material
                        ),
                    ));
                }
                ParticleSection::Csv(c) if coarse(&c.material) => {
                    return Err(self.err(
                        key("kind"),
                        format!(
                            "particles of material \"{}\" from a CSV file cannot be coarse-grained (coarse_graining.factor = {k}); use a random packing or a lattice, or leave the material out of coarse_graining.materials",
                            c.material
                        ),
                    ));
                }
                ParticleSection::State(_) => {
                    return Err(self.err(
                        key("kind"),
                        "a state from a checkpoint cannot be coarse-grained: coarse-grain the scene that made it",
                    ));
                }
                _ => {}
            }
        }
        for (i, c) in f.clumps.iter().enumerate() {
            if coarse(&c.material) {
                return Err(self.err(
                    format!("clumps[{i}].material"),
                    format!(
                        "clumps of material \"{}\" cannot be coarse-grained; leave the material out of coarse_graining.materials",
                        c.material
                    ),
                ));
            }
        }
        if let Some(b) = &f.bruising {
            if let Some(m) = b.materials.iter().find(|m| coarse(m)) {
                return Err(self.err(
                    "coarse_graining.materials",
                    format!(
                        "fruit material \"{m}\" ([bruising]) cannot be coarse-grained: a bruise belongs to one fruit"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Scales the pouring sources and the `[stop]` counts of the coarse-grained materials.
    fn scale_flow_and_stop(
        &self,
        f: &mut SceneFile,
        k: f64,
        per: f64,
        coarse: &dyn Fn(&str) -> bool,
    ) -> Result<(), SceneError> {
        for ins in f.inserts.iter_mut().filter(|s| coarse(&s.material)) {
            if let Some(x) = &mut ins.radius {
                *x *= k;
            }
            if let Some([a, b]) = &mut ins.radius_range {
                *a *= k;
                *b *= k;
            }
            if let Some(d) = &mut ins.distribution {
                scale_distribution(d, k);
            }
            if let Some(r) = &mut ins.rate {
                *r /= per;
            }
            if let Some(c) = &mut ins.count {
                *c = fewer(*c as f64, per) as u64;
            }
        }
        if let Some(s) = &mut f.stop {
            let counts = s.particles_at_least.is_some()
                || s.particles_at_most.is_some()
                || s.left_at_least.is_some();
            if counts && f.materials.iter().any(|m| !coarse(&m.name)) {
                return Err(self.err(
                    "stop",
                    "particle counts in [stop] cannot be scaled when only some materials are coarse-grained; coarse-grain every material or stop on another condition",
                ));
            }
            for c in [
                &mut s.particles_at_least,
                &mut s.particles_at_most,
                &mut s.left_at_least,
            ]
            .into_iter()
            .flatten()
            {
                *c = fewer(*c as f64, per) as u64;
            }
        }
        Ok(())
    }
}

/// Scales the contact parameters and material properties of the coarse-grained materials by
/// `k` in `dim` dimensions (see the module docs).
fn scale_contacts(f: &mut SceneFile, k: f64, dim: i32, coarse: &dyn Fn(&str) -> bool) {
    // contact parameters of every coarse-grained pair follow the pair's real contacts
    if let Some(x) = &mut f.contact.kn {
        *x *= k;
    }
    if let Some(x) = &mut f.contact.ks {
        *x *= k;
    }
    if let Some(x) = &mut f.contact.beta {
        *x *= k;
    }
    if let DtSpec::Fixed(dt) = &mut f.simulation.dt {
        *dt *= k;
    }
    if let Some(s) = &mut f.simulation.skin {
        *s *= k;
    }
    let force_scale = k.powi(dim - 1);
    for m in f.materials.iter_mut().filter(|m| coarse(&m.name)) {
        m.cohesion *= force_scale;
        let preset = m.preset.as_deref().and_then(crate::features::preset);
        let bridge = m
            .liquid_bridge
            .or(preset.map(|p| p.liquid_bridge))
            .unwrap_or(m.surface_tension.is_some());
        if bridge {
            let ratio = m
                .equivalent_sphere_size_ratio
                .or(preset.and_then(|p| p.equivalent_sphere_size_ratio))
                .unwrap_or(1.0);
            m.equivalent_sphere_size_ratio = Some(ratio * k);
        }
    }
    for p in f
        .pairs
        .iter_mut()
        .filter(|p| coarse(&p.materials[0]) || coarse(&p.materials[1]))
    {
        if let Some(c) = &mut p.cohesion {
            *c *= force_scale;
        }
    }
}

//! Accuracy studies on a user's scene: each variant is the same scene with the integrator,
//! time step fraction and Young's moduli changed; the reference is a fine-step run (velocity
//! Verlet at 0.05 of the critical step, moduli as given). Observables:
//!
//! * `kinetic energy [J]` at the end,
//! * `<wall> force [N]` — the magnitude of each wall's force, averaged over the last quarter of
//!   the run,
//! * `front x [m]` — the largest particle x at the end (the runout of a flow along x),
//! * `<plane> mass flow [kg/s]` — through each measurement plane over the last quarter,
//! * `bruise energy [J]` and `bruise volume [m3]` — the energy the fruit's impacts absorbed and
//!   the bruise volume it made, for scenes with `[bruising]` (see [`crate::features`]).
//!
//! [`advise`] picks the cheapest variant whose error stays under a tolerance.

use super::{Law, StudyError, Variant, VariantResult, max_relative_error};
use crate::pipeline::Integrator;
use crate::scene::{DtSpec, Scene};
use std::time::Instant;

/// The fine-step reference variant of a scene study.
pub const REFERENCE: Variant = Variant {
    integrator: Integrator::VelocityVerlet,
    dt_fraction: 0.05,
    law: Law::Hertz,
    softening: 1.0,
    coarse: 1.0,
};

/// The scene with a variant applied.
///
/// [`Law::Linear`] on a Hertz scene replaces Hertz–Mindlin by linear springs with
/// `K_n = m* (π / t_c)²`, the stiffness whose undamped half period is the Hertz contact time of
/// the lightest particles at the scene's characteristic impact speed (what `check` prints),
/// and `K_s = K_n · 2(1−ν)/(2−ν)` (Mindlin's ratio). A linear scene keeps its law for
/// [`Law::Hertz`] (it has no moduli to derive Hertz from).
///
/// A coarse-graining factor other than 1 starts from [`Scene::coarsened`] (the rules applied
/// afresh to the scene as written for the real grains); it fails where the scene cannot be
/// coarse-grained.
pub fn apply(scene: &Scene, v: &Variant) -> Result<Scene, StudyError> {
    let mut s = if v.coarse == 1.0 {
        scene.clone()
    } else {
        scene.coarsened(v.coarse)?
    };
    if v.law == Law::Linear && s.file.contact.normal == "hertz" {
        if let Some((kn, ks)) = linear_equivalent(&s) {
            s.file.contact.normal = "linear".into();
            s.file.contact.kn = Some(kn);
            s.file.contact.ks = Some(ks);
        }
    }
    let sim = &mut s.file.simulation;
    sim.integrator = Some(v.integrator);
    sim.dt = DtSpec::Auto;
    sim.dt_fraction = Some(v.dt_fraction.min(1.0));
    sim.allow_unstable_dt = false;
    for m in &mut s.file.materials {
        if let Some(e) = m.youngs_modulus.as_mut() {
            *e *= v.softening;
        }
    }
    if let Some(k) = s.file.contact.kn.as_mut() {
        *k *= v.softening;
    }
    if let Some(k) = s.file.contact.ks.as_mut() {
        *k *= v.softening;
    }
    Ok(s)
}

/// What one scene run measured: observables (name, value), wall time [s], particle-steps,
/// and the guard's report if the run diverged.
pub type SceneRun = (Vec<(String, f64)>, f64, u64, Option<String>);

/// Linear stiffnesses (K_n, K_s) [N/m] equivalent to the scene's Hertz contacts (see [`apply`]).
pub fn linear_equivalent(scene: &Scene) -> Option<(f64, f64)> {
    let (sim, info) = scene.build_with_info().ok()?;
    let tc = info.critical.hertz_contact_time?;
    let f = sim.frame();
    // the lightest particle (its mass as built: discs in 2-D, mass overrides included)
    let (i, _) = f
        .mass
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let mat = sim
        .materials()
        .get(crate::data::MaterialId(f.material[i]))?;
    let m_eff = 0.5 * f.mass[i];
    let kn = m_eff * (std::f64::consts::PI / tc).powi(2);
    let nu = mat.poisson_ratio;
    Some((kn, kn * 2.0 * (1.0 - nu) / (2.0 - nu)))
}

/// Runs a scene variant for `duration` [s] and returns its observables and cost.
pub fn run_variant(scene: &Scene, v: &Variant, duration: f64) -> Result<SceneRun, StudyError> {
    let m = measure(&apply(scene, v)?, duration)?;
    Ok((m.observables, m.wall_seconds, m.particle_steps, m.failure))
}

/// What one run of a scene measured (see [`measure`]).
#[derive(Clone, Debug)]
pub struct Measured {
    /// each observable: (name, value in the unit its name gives)
    pub observables: Vec<(String, f64)>,
    /// wall-clock time of the steps [s] (the build is not counted)
    pub wall_seconds: f64,
    /// particle-steps of the run
    pub particle_steps: u64,
    /// the time step the scene ran at [s]
    pub dt: f64,
    /// the critical step of the scene as built [s]
    pub critical_dt: f64,
    /// the guard's report if the run diverged
    pub failure: Option<String>,
}

/// Runs a scene as it is for `duration` [s] and returns its observables (see the module docs)
/// and its cost. [`run_variant`] is this on the scene with a variant applied; a scene file
/// written with that variant (`demeter study advise --write`) measures the same, bit for bit.
pub fn measure(scene: &Scene, duration: f64) -> Result<Measured, StudyError> {
    let (mut sim, info) = scene.build_with_info()?;
    let dt = sim.dt();
    let steps = (duration / sim.dt()).round().max(1.0) as u64;
    let avg_from = steps - steps / 4;
    let nw = sim.wall_forces().len();
    let mut wall_sum = vec![0.0; nw];
    let mut samples = 0u64;
    let t0 = Instant::now();
    let mut failure = None;
    // mass through each measurement plane over the averaging window
    let mut flow_start = (sim.plane_crossings(), 0.0);
    for k in 0..steps {
        if k == avg_from {
            flow_start = (sim.plane_crossings(), sim.time());
        }
        if let Err(e) = sim.step() {
            failure = Some(e.to_string());
            break;
        }
        if k >= avg_from {
            for (acc, (_, f)) in wall_sum.iter_mut().zip(sim.wall_forces()) {
                *acc += (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
            }
            samples += 1;
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let frame = sim.frame();
    let mut obs = vec![("kinetic energy [J]".to_string(), sim.kinetic_energy())];
    for ((name, _), acc) in sim.wall_forces().iter().zip(&wall_sum) {
        obs.push((format!("{name} force [N]"), acc / samples.max(1) as f64));
    }
    obs.push((
        "front x [m]".to_string(),
        frame
            .position
            .iter()
            .map(|p| p[0])
            .fold(f64::NEG_INFINITY, f64::max),
    ));
    let span = (sim.time() - flow_start.1).max(1e-300);
    for ((name, end), (_, start)) in sim.plane_crossings().into_iter().zip(&flow_start.0) {
        obs.push((format!("{name} mass flow [kg/s]"), (end - start) / span));
    }
    if sim.bruising().is_on() {
        let r = sim.bruise_report();
        obs.push((
            "bruise energy [J]".to_string(),
            r.iter().map(|f| f.absorbed).sum(),
        ));
        obs.push((
            "bruise volume [m3]".to_string(),
            r.iter().map(|f| f.bruise_volume).sum(),
        ));
    }
    Ok(Measured {
        observables: obs,
        wall_seconds: secs,
        particle_steps: sim.steps() * sim.particle_count() as u64,
        dt,
        critical_dt: info.critical.dt,
        failure,
    })
}

/// Runs every variant of `variants` and the reference on the scene for `duration` [s].
///
/// The error is taken over every observable but the kinetic energy (see
/// [`study_observables`]).
pub fn study(
    scene: &Scene,
    variants: &[Variant],
    duration: f64,
) -> Result<Vec<VariantResult>, StudyError> {
    study_observables(scene, variants, duration, &[])
}

/// [`study`] with the error taken only over the observables whose names start with one of
/// `chosen` (e.g. `["front", "box force"]`); all are kept in the results. Empty: every
/// observable but the kinetic energy, whose end value in a settling or chaotic flow differs
/// between any two runs (measured: ±20–80 % between variants whose wall forces agree to 0.5 %),
/// so it measures chaos rather than accuracy; ask for it by name when the flow is steady.
pub fn study_observables(
    scene: &Scene,
    variants: &[Variant],
    duration: f64,
    chosen: &[String],
) -> Result<Vec<VariantResult>, StudyError> {
    let (reference, _, _, fail) = run_variant(scene, &REFERENCE, duration)?;
    if let Some(f) = fail {
        return Err(StudyError::Reference(f));
    }
    let mut out = Vec::new();
    for v in variants {
        let (obs, secs, ps, failure) = run_variant(scene, v, duration)?;
        let observables: Vec<(String, f64, f64)> = obs
            .into_iter()
            .zip(&reference)
            .map(|((n, m), (_, r))| (n, m, *r))
            .collect();
        let counted: Vec<(String, f64, f64)> = observables
            .iter()
            .filter(|(n, _, _)| counts(n, chosen))
            .cloned()
            .collect();
        let error = if failure.is_some() {
            f64::INFINITY
        } else {
            max_relative_error(&counted)
        };
        out.push(VariantResult {
            variant: *v,
            wall_seconds: secs,
            particle_steps: ps,
            particle_steps_per_s: ps as f64 / secs.max(1e-12),
            observables,
            error,
            failure,
        });
    }
    Ok(out)
}

/// Whether the observable `name` counts in the error when the user chose the observables
/// `chosen` (name prefixes; empty: every observable but the kinetic energy, see
/// [`study_observables`]).
pub fn counts(name: &str, chosen: &[String]) -> bool {
    if chosen.is_empty() {
        !name.starts_with("kinetic")
    } else {
        chosen.iter().any(|c| name.starts_with(c.as_str()))
    }
}

/// The cheapest (least wall time) result whose error is below `tol`, if any.
pub fn advise(results: &[VariantResult], tol: f64) -> Option<&VariantResult> {
    results
        .iter()
        .filter(|r| r.error < tol)
        .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
}

/// The scene fragment that selects a variant, to paste into the scene file.
pub fn fragment(scene: &Scene, v: &Variant) -> String {
    let mut s = format!(
        "[simulation]\nintegrator = \"{}\"\ndt = \"auto\"\ndt_fraction = {}\n",
        v.integrator.name(),
        v.dt_fraction
    );
    if v.law == Law::Linear && scene.file.contact.normal == "hertz" {
        if let Some((kn, ks)) = linear_equivalent(scene) {
            s.push_str(&format!(
                "[contact]\nnormal = \"linear\"\nkn = {:e}\nks = {:e}\n",
                kn * v.softening,
                ks * v.softening
            ));
            return s;
        }
    }
    if v.softening != 1.0 {
        s.push_str(&format!(
            "# and multiply youngs_modulus of every [[materials]] entry (or kn/ks) by {}\n",
            v.softening
        ));
    }
    s
}

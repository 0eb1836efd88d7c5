//! `demeter study advise`: the cheapest variant of a user's scene whose error stays under a
//! tolerance, with the evidence behind it.
//!
//! [`advise_scene`] runs, on the same scene and for the same simulated time, the reference
//! ([`scene_study::REFERENCE`]: velocity Verlet at 0.05 of the critical step, the scene's own
//! law and moduli), the scene as written and every variant of a sweep (integrator × dt fraction
//! × contact law × softening), and returns an [`AdviceReport`]: each run's cost (wall time,
//! particle-steps), its speed-up over the scene as written, its relative error on every
//! observable (see [`scene_study`]), the largest over the counted ones and the observable that
//! sets it, and the advice — the cheapest variant under the tolerance.
//!
//! Softening (Young's moduli, or `kn`/`ks`, scaled down) is tried only where the scene's
//! observables allow it ([`SofteningChoice::Auto`]): not in a scene with `[bruising]` (the
//! absorbed energy and the bruise volume follow the contact pressure, `p₀ ∝ E*^{4/5}` for a
//! Hertz impact) nor in one with rapier `[[bodies]]` (the machine takes the impact forces,
//! whose peaks fall with the stiffness, `F_max ∝ E*^{2/5}`); the report says why.
//!
//! Coarse graining (the scene's particles [`AdviseOptions::coarse_factors`] times larger,
//! [`Scene::coarsened`]: the rules of [`crate::scene::CoarseGrainingSection`] applied to the
//! scene as written) is tried with every integrator and dt fraction, the law and moduli as
//! written, where it applies ([`coarse_allowed`]): the scene can be coarse-grained (no
//! particle lists, states, clumps or fruit) and holds a bulk — at least
//! [`MIN_COARSE_PARTICLES`] particles at the start or poured — whose observables (wall
//! forces, mass flow, runout) are bulk properties; a few particles stand for themselves. Its
//! variants cost about `K⁻⁴` of the scene's, so they are the advice whenever they keep the
//! error under the tolerance.
//!
//! The runs are independent: [`AdviseOptions::threads`] runs that many at once (each keeps the
//! scene's own `simulation.threads`, so every run is the run the scene would make alone); their
//! wall times are then taken side by side on a shared machine.

use super::scene_study::{self, Measured, REFERENCE};
use super::{Law, StudyError, Variant};
use crate::pipeline::Integrator;
use crate::scene::Scene;
use rayon::prelude::*;

/// Whether stiffness softening is among the variants.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SofteningChoice {
    /// where the scene's observables allow it (not with `[bruising]` or `[[bodies]]`)
    #[default]
    Auto,
    /// always (the user takes responsibility for stiffness-sensitive observables)
    Always,
    /// never
    Never,
}

/// What [`advise_scene`] tries and how.
#[derive(Clone, Debug)]
pub struct AdviseOptions {
    /// tolerance on the largest relative error of the counted observables [-]
    pub tol: f64,
    /// simulated time of every run [s]; `None`: the scene's duration
    pub duration: Option<f64>,
    /// observables the error is taken over, by name prefix (empty: all but the kinetic energy,
    /// see [`scene_study::study_observables`])
    pub observables: Vec<String>,
    /// time steps tried, as fractions of each variant's critical step [-]
    pub fractions: Vec<f64>,
    /// integrators tried
    pub integrators: Vec<Integrator>,
    /// Young's modulus multipliers tried beside 1 where softening is allowed [-]
    pub softenings: Vec<f64>,
    /// whether softening is tried
    pub softening: SofteningChoice,
    /// coarse-graining factors tried on top of the scene's own, where allowed (≥ 1) [-]
    pub coarse_factors: Vec<f64>,
    /// whether coarse graining is tried ([`coarse_allowed`]; `Always` still needs a scene
    /// that can be coarse-grained)
    pub coarsening: SofteningChoice,
    /// runs made at once (≥ 1)
    pub threads: usize,
}

/// Particles (at the start, or poured by the scene's sources) a scene needs before
/// [`coarse_allowed`] tries coarse graining on its own: fewer stand for themselves, not for a
/// bulk [-].
pub const MIN_COARSE_PARTICLES: f64 = 1000.0;

impl Default for AdviseOptions {
    fn default() -> Self {
        AdviseOptions {
            tol: 0.05,
            duration: None,
            observables: Vec::new(),
            fractions: vec![0.1, 0.2, 0.4, 0.7, 1.0],
            integrators: vec![Integrator::VelocityVerlet, Integrator::SymplecticEuler],
            softenings: vec![0.1, 0.01],
            softening: SofteningChoice::Auto,
            coarse_factors: vec![2.0, 3.0],
            coarsening: SofteningChoice::Auto,
            threads: 1,
        }
    }
}

/// Told of each run as it ends (a progress bar); the no-op `()` ignores it.
pub trait Progress: Sync {
    /// the study is about to make `runs` runs
    fn start(&self, _runs: usize) {}
    /// a run ended; `label` names it
    fn finished(&self, _label: &str) {}
}

impl Progress for () {}

/// One run of an advice study: the reference, the scene as written or a variant.
#[derive(Clone, Debug)]
pub struct AdviceRow {
    /// name of the run, e.g. `velocity_verlet dt=0.700 linear E×0.1`
    pub label: String,
    /// the variant (`None`: the scene as written)
    pub variant: Option<Variant>,
    /// integration scheme
    pub integrator: Integrator,
    /// time step [s]
    pub dt: f64,
    /// time step over the run's own critical step [-]
    pub dt_over_critical: f64,
    /// normal contact law as run (`hertz`, `linear`, `walton_braun`)
    pub law: String,
    /// Young's modulus (or stiffness) multiplier [-]
    pub softening: f64,
    /// coarse-graining factor on top of the scene's own (1: the particles as written) [-]
    pub coarse: f64,
    /// wall-clock time of the steps [s]
    pub wall_seconds: f64,
    /// particle-steps of the run
    pub particle_steps: u64,
    /// wall time of the scene as written over this run's [-]
    pub speed_up: f64,
    /// each observable as measured (name, value)
    pub observables: Vec<(String, f64)>,
    /// relative error of each observable against the reference [-], in the order of
    /// [`AdviceReport::observables`]
    pub errors: Vec<f64>,
    /// largest relative error over the counted observables [-] (infinite when the run diverged)
    pub error: f64,
    /// the counted observable with the largest error
    pub limiting: Option<String>,
    /// the guard's report if the run diverged
    pub failure: Option<String>,
}

/// Whether softening was tried, and why.
#[derive(Clone, Debug)]
pub struct SofteningDecision {
    /// softening multipliers were among the variants
    pub tried: bool,
    /// the reason, for the report
    pub reason: String,
}

/// Which coarse-graining factors were tried, and why (see [`coarse_allowed`]).
#[derive(Clone, Debug)]
pub struct CoarseDecision {
    /// the factors among the variants (empty: none)
    pub factors: Vec<f64>,
    /// the reason, for the report
    pub reason: String,
}

/// The evidence behind an advice: every run with its cost and errors (see the module docs).
#[derive(Clone, Debug)]
pub struct AdviceReport {
    /// the scene file, as given
    pub scene: String,
    /// tolerance [-]
    pub tol: f64,
    /// simulated time of every run [s]
    pub duration: f64,
    /// runs made at once
    pub threads: usize,
    /// observable names, in the order of [`AdviceRow::errors`]
    pub observables: Vec<String>,
    /// whether each observable counts in the error
    pub counted: Vec<bool>,
    /// the fine-step reference run
    pub reference: AdviceRow,
    /// the scene as written
    pub as_written: AdviceRow,
    /// every variant tried, in sweep order
    pub variants: Vec<AdviceRow>,
    /// index into `variants` of the cheapest variant under the tolerance
    pub advice: Option<usize>,
    /// whether softening was tried
    pub softening: SofteningDecision,
    /// which coarse-graining factors were tried
    pub coarse: CoarseDecision,
}

impl AdviceReport {
    /// The advised variant's row.
    pub fn advised(&self) -> Option<&AdviceRow> {
        self.advice.and_then(|i| self.variants.get(i))
    }

    /// Indices of `variants` whose error is under the tolerance.
    pub fn within_tolerance(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.variants.len()).filter(|&i| self.variants[i].error < self.tol)
    }
}

/// Whether the scene's observables allow softening, and why (see [`SofteningChoice::Auto`]).
pub fn softening_allowed(scene: &Scene, choice: SofteningChoice) -> SofteningDecision {
    let stiff = if scene.file.bruising.is_some() {
        Some(
            "the scene has [bruising]: the absorbed energy and the bruise volume follow the \
             contact pressure, which falls with the modulus",
        )
    } else if !scene.file.bodies.is_empty() {
        Some(
            "the scene has [[bodies]]: the machine takes impact forces, whose peaks fall with \
             the stiffness (Hertz F_max ∝ E*^(2/5))",
        )
    } else {
        None
    };
    match (choice, stiff) {
        (SofteningChoice::Never, _) => SofteningDecision {
            tried: false,
            reason: "not tried (--soften no)".into(),
        },
        (SofteningChoice::Always, Some(why)) => SofteningDecision {
            tried: true,
            reason: format!("tried on request (--soften yes), although {why}"),
        },
        (SofteningChoice::Always, None) => SofteningDecision {
            tried: true,
            reason: "tried (--soften yes)".into(),
        },
        (SofteningChoice::Auto, Some(why)) => SofteningDecision {
            tried: false,
            reason: format!("not tried: {why} (--soften yes to try it anyway)"),
        },
        (SofteningChoice::Auto, None) => SofteningDecision {
            tried: true,
            reason: "tried: the observables (time-averaged wall forces, runout, mass flow) \
                     are set by momentum and friction, not by the contact stiffness"
                .into(),
        },
    }
}

/// Whether coarse graining by `factors` is tried on `scene` (see the module docs): never
/// with `Never`; otherwise the factors whose coarse-grained scene builds (the first that
/// does not gives the reason), and with `Auto` only in a scene of at least
/// [`MIN_COARSE_PARTICLES`] particles (at the start plus what its sources may pour).
pub fn coarse_allowed(scene: &Scene, choice: SofteningChoice, factors: &[f64]) -> CoarseDecision {
    let none = |reason: String| CoarseDecision {
        factors: Vec::new(),
        reason,
    };
    if choice == SofteningChoice::Never || factors.is_empty() {
        return none("not tried (--coarsen no)".into());
    }
    if choice == SofteningChoice::Auto {
        let at_start = scene.build().map_or(0.0, |s| s.particle_count() as f64);
        let poured: f64 = scene
            .file
            .inserts
            .iter()
            .map(|i| i.count.map_or(MIN_COARSE_PARTICLES, |c| c as f64))
            .fold(0.0, |a, b| a + b);
        if at_start + poured < MIN_COARSE_PARTICLES {
            return none(format!(
                "not tried: {at_start} particles at the start and at most {poured} poured stand \
                 for themselves, not for a bulk of grains (fewer than {MIN_COARSE_PARTICLES}; \
                 --coarsen yes to try it anyway)"
            ));
        }
    }
    let mut ok = Vec::new();
    for &k in factors {
        if let Err(e) = scene.coarsened(k).and_then(|s| s.build().map(|_| ())) {
            return none(format!(
                "not tried: the scene cannot be coarse-grained by {k}: {e}"
            ));
        }
        ok.push(k);
    }
    let list: Vec<String> = ok.iter().map(|k| format!("K × {k}")).collect();
    CoarseDecision {
        reason: format!(
            "tried {} (each integrator and dt fraction, law and moduli as written): the \
             observables are bulk properties, and a coarse run costs about K⁻⁴",
            list.join(", ")
        ),
        factors: ok,
    }
}

/// The variants [`advise_scene`] tries on `scene`: the linear law only on a Hertz scene (a
/// linear or Walton–Braun scene keeps its law), softening only where allowed, and for each
/// factor of `coarse` the integrators × dt fractions coarse-grained by it.
pub fn advise_variants(
    scene: &Scene,
    opts: &AdviseOptions,
    soften: bool,
    coarse: &[f64],
) -> Vec<Variant> {
    let laws: &[Law] = if scene.file.contact.normal == "hertz"
        && scene_study::linear_equivalent(scene).is_some()
    {
        &[Law::Hertz, Law::Linear]
    } else {
        &[Law::Hertz]
    };
    let mut softenings = vec![1.0];
    if soften {
        softenings.extend(opts.softenings.iter().copied().filter(|&s| s != 1.0));
    }
    let mut v = Variant::sweep(&opts.fractions, &opts.integrators, laws, &softenings);
    for &k in coarse.iter().filter(|&&k| k != 1.0) {
        v.extend(
            Variant::sweep(&opts.fractions, &opts.integrators, &[Law::Hertz], &[1.0])
                .into_iter()
                .map(|x| Variant { coarse: k, ..x }),
        );
    }
    v
}

/// One run of the study.
enum Job {
    Reference,
    AsWritten,
    Variant(Variant),
}

/// Runs the reference, the scene as written and every variant of [`advise_variants`] on
/// `scene`, and picks the cheapest variant under `opts.tol` (see the module docs).
pub fn advise_scene(
    scene: &Scene,
    opts: &AdviseOptions,
    progress: &dyn Progress,
) -> Result<AdviceReport, StudyError> {
    let duration = checked_duration(scene, opts)?;
    let softening = softening_allowed(scene, opts.softening);
    let coarse = coarse_allowed(scene, opts.coarsening, &opts.coarse_factors);
    let variants = advise_variants(scene, opts, softening.tried, &coarse.factors);
    let runs = run_jobs(scene, &variants, duration, opts.threads, progress)?;
    let mut runs = runs.into_iter();
    let mut next = || {
        runs.next()
            .unwrap_or_else(|| Err(StudyError::Invalid("a run went missing".into())))
    };
    let (_, ref_scene, reference) = next()?;
    if let Some(f) = &reference.failure {
        return Err(StudyError::Reference(f.clone()));
    }
    let observables: Vec<String> = reference
        .observables
        .iter()
        .map(|(n, _)| n.clone())
        .collect();
    let counted: Vec<bool> = observables
        .iter()
        .map(|n| scene_study::counts(n, &opts.observables))
        .collect();
    if !counted.iter().any(|&c| c) {
        return Err(StudyError::Invalid(format!(
            "no observable of the scene matches {:?} (it has: {})",
            opts.observables,
            observables.join(", ")
        )));
    }
    let row = |label: String, variant: Option<Variant>, s: &Scene, m: Measured| {
        advice_row(label, variant, s, m, &reference.observables, &counted)
    };
    let reference_row = row(
        "reference".into(),
        Some(REFERENCE),
        &ref_scene,
        reference.clone(),
    );
    let (l, s, m) = next()?;
    let mut as_written = row(l, None, &s, m);
    let mut rows = Vec::with_capacity(variants.len());
    for v in &variants {
        let (l, s, m) = next()?;
        rows.push(row(l, Some(*v), &s, m));
    }
    let base = as_written.wall_seconds;
    as_written.speed_up = 1.0;
    let mut reference_row = reference_row;
    reference_row.speed_up = base / reference_row.wall_seconds.max(1e-12);
    for r in &mut rows {
        r.speed_up = base / r.wall_seconds.max(1e-12);
    }
    let advice = (0..rows.len())
        .filter(|&i| rows[i].error < opts.tol)
        .min_by(|&a, &b| rows[a].wall_seconds.total_cmp(&rows[b].wall_seconds));
    Ok(AdviceReport {
        scene: scene.path.display().to_string(),
        tol: opts.tol,
        duration,
        threads: opts.threads.max(1),
        observables,
        counted,
        reference: reference_row,
        as_written,
        variants: rows,
        advice,
        softening,
        coarse,
    })
}

/// Checks the options of [`advise_scene`] and returns the study's duration [s].
fn checked_duration(scene: &Scene, opts: &AdviseOptions) -> Result<f64, StudyError> {
    if !(opts.tol.is_finite() && opts.tol > 0.0) {
        return Err(StudyError::Invalid(format!(
            "the tolerance must be > 0 (got {})",
            opts.tol
        )));
    }
    if let Some(f) = opts
        .fractions
        .iter()
        .find(|f| !(f.is_finite() && **f > 0.0))
    {
        return Err(StudyError::Invalid(format!(
            "dt fractions must be > 0 (got {f})"
        )));
    }
    if let Some(s) = opts
        .softenings
        .iter()
        .find(|s| !(s.is_finite() && **s > 0.0))
    {
        return Err(StudyError::Invalid(format!(
            "softening multipliers must be > 0 (got {s})"
        )));
    }
    if let Some(k) = opts
        .coarse_factors
        .iter()
        .find(|k| !(k.is_finite() && **k >= 1.0))
    {
        return Err(StudyError::Invalid(format!(
            "coarse-graining factors must be ≥ 1 (got {k})"
        )));
    }
    let duration = opts.duration.unwrap_or(scene.file.simulation.duration);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(StudyError::Invalid(format!(
            "the duration must be > 0 s (got {duration})"
        )));
    }
    Ok(duration)
}

/// One run of the study: its label, the scene it ran and what it measured.
type JobResult = Result<(String, Scene, Measured), StudyError>;

/// Runs the reference, the scene as written and every variant for `duration` [s], `threads`
/// at a time, in that order.
fn run_jobs(
    scene: &Scene,
    variants: &[Variant],
    duration: f64,
    threads: usize,
    progress: &dyn Progress,
) -> Result<Vec<JobResult>, StudyError> {
    let mut jobs = vec![Job::Reference, Job::AsWritten];
    jobs.extend(variants.iter().map(|v| Job::Variant(*v)));
    progress.start(jobs.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| StudyError::Invalid(format!("cannot start {} threads: {e}", threads)))?;
    let runs: Vec<JobResult> = pool.install(|| {
        jobs.par_iter()
            .map(|job| {
                let (label, s) = match job {
                    Job::Reference => (
                        "reference".to_string(),
                        scene_study::apply(scene, &REFERENCE)?,
                    ),
                    Job::AsWritten => ("scene as written".to_string(), scene.clone()),
                    Job::Variant(v) => (v.label(), scene_study::apply(scene, v)?),
                };
                let m = scene_study::measure(&s, duration)?;
                progress.finished(&label);
                Ok((label, s, m))
            })
            .collect()
    });
    Ok(runs)
}

/// The table row of a run `m` of scene `s`: its error per observable against the
/// `reference` values, the largest over the `counted` ones, and which one that is.
fn advice_row(
    label: String,
    variant: Option<Variant>,
    s: &Scene,
    m: Measured,
    reference: &[(String, f64)],
    counted: &[bool],
) -> AdviceRow {
    let errors: Vec<f64> = m
        .observables
        .iter()
        .zip(reference)
        .map(|((_, x), (_, r))| relative_error(*x, *r))
        .collect();
    let mut error = 0.0_f64;
    let mut limiting = None;
    for ((e, name), c) in errors
        .iter()
        .zip(reference.iter().map(|(n, _)| n))
        .zip(counted)
    {
        if *c && (limiting.is_none() || *e > error) {
            error = *e;
            limiting = Some(name.clone());
        }
    }
    if m.failure.is_some() {
        error = f64::INFINITY;
    }
    AdviceRow {
        label,
        variant,
        integrator: s
            .file
            .simulation
            .integrator
            .unwrap_or(Integrator::VelocityVerlet),
        dt: m.dt,
        dt_over_critical: m.dt / m.critical_dt,
        law: s.file.contact.normal.clone(),
        softening: variant.map_or(1.0, |v| v.softening),
        coarse: variant.map_or(1.0, |v| v.coarse),
        wall_seconds: m.wall_seconds,
        particle_steps: m.particle_steps,
        speed_up: f64::NAN,
        observables: m.observables,
        errors,
        error,
        limiting,
        failure: m.failure,
    }
}

/// Relative error of `measured` against `reference` (infinite when `measured` is not finite).
pub fn relative_error(measured: f64, reference: f64) -> f64 {
    if measured.is_finite() {
        (measured - reference).abs() / reference.abs().max(f64::MIN_POSITIVE)
    } else {
        f64::INFINITY
    }
}

/// The largest relative error of a run's observables against the reference's over the
/// counted ones (the names [`scene_study::counts`] selects with `chosen`), and the observable
/// that sets it. Observables are matched by name; one missing from either side is an error.
pub fn error_against(
    measured: &[(String, f64)],
    reference: &[(String, f64)],
    chosen: &[String],
) -> Result<(f64, String), StudyError> {
    let mut worst: Option<(f64, String)> = None;
    for (name, r) in reference {
        if !scene_study::counts(name, chosen) {
            continue;
        }
        let m = measured
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, m)| *m)
            .ok_or_else(|| StudyError::Invalid(format!("the run has no observable {name:?}")))?;
        let e = relative_error(m, *r);
        if worst.as_ref().is_none_or(|(w, _)| e > *w) {
            worst = Some((e, name.clone()));
        }
    }
    worst.ok_or_else(|| StudyError::Invalid("no observable counts in the error".into()))
}

/// `0.700` for an auto step of a variant, the ratio for the scene as written.
fn fraction_cell(r: &AdviceRow) -> String {
    format!("{:.3}", r.dt_over_critical)
}

impl std::fmt::Display for AdviceReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.write_header(f)?;
        self.write_table(f)?;
        self.write_advice(f)
    }
}

impl AdviceReport {
    /// The report's head: the tolerance, the reference, the scene as written, what was tried.
    fn write_header(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let counted: Vec<&str> = self
            .observables
            .iter()
            .zip(&self.counted)
            .filter(|(_, c)| **c)
            .map(|(n, _)| n.as_str())
            .collect();
        writeln!(
            f,
            "study advise: {} over {} s; tolerance {} on the largest relative error of: {}",
            self.scene,
            self.duration,
            self.tol,
            counted.join(", ")
        )?;
        let r = &self.reference;
        writeln!(
            f,
            "reference: {} at {} of the critical step (dt = {:.4e} s), {} law, moduli as given: \
             {:.3} s wall, {:.3e} particle-steps",
            r.integrator.name(),
            REFERENCE.dt_fraction,
            r.dt,
            r.law,
            r.wall_seconds,
            r.particle_steps as f64
        )?;
        let a = &self.as_written;
        writeln!(
            f,
            "scene as written: {} at dt = {:.4e} s ({} of its critical step), {} law: {:.3} s \
             wall, {:.3e} particle-steps, error {:.3e}{}",
            a.integrator.name(),
            a.dt,
            fraction_cell(a),
            a.law,
            a.wall_seconds,
            a.particle_steps as f64,
            a.error,
            a.limiting
                .as_deref()
                .map_or(String::new(), |l| format!(" (limiting: {l})"))
        )?;
        writeln!(f, "softening: {}", self.softening.reason)?;
        writeln!(f, "coarse graining: {}", self.coarse.reason)?;
        if let Some(fail) = &a.failure {
            writeln!(f, "the scene as written diverged: {fail}")?;
        }
        Ok(())
    }

    /// The table of the scene as written and every variant.
    fn write_table(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f)?;
        writeln!(
            f,
            "{} variants{}; speed-up = wall time of the scene as written / the variant's; * = \
             advice, + = under the tolerance:",
            self.variants.len(),
            if self.threads > 1 {
                format!(
                    ", {} run at a time (wall times taken side by side)",
                    self.threads
                )
            } else {
                String::new()
            }
        )?;
        let widths: Vec<usize> = self.observables.iter().map(|n| n.len().max(9)).collect();
        write!(
            f,
            "  {:<18} {:>8} {:>10} {:<12} {:>6} {:>4} {:>9} {:>8}",
            "integrator", "dt/dt_c", "dt [s]", "law", "E×", "K×", "wall [s]", "speed-up"
        )?;
        for (n, w) in self.observables.iter().zip(&widths) {
            write!(f, " {n:>w$}")?;
        }
        writeln!(f, " {:>9}  limiting", "error")?;
        let line = |f: &mut std::fmt::Formatter<'_>, mark: &str, r: &AdviceRow| {
            write!(
                f,
                "{mark:<2}{:<18} {:>8} {:>10.3e} {:<12} {:>6} {:>4} {:>9.3} {:>8.2}",
                r.integrator.name(),
                fraction_cell(r),
                r.dt,
                r.law,
                r.softening,
                r.coarse,
                r.wall_seconds,
                r.speed_up
            )?;
            for (e, w) in r.errors.iter().zip(&widths) {
                write!(f, " {:>w$.2e}", e)?;
            }
            match &r.failure {
                Some(fail) => writeln!(f, " {:>9}  diverged: {fail}", "inf"),
                None => writeln!(
                    f,
                    " {:>9.3e}  {}",
                    r.error,
                    r.limiting.as_deref().unwrap_or("-")
                ),
            }
        };
        line(f, "=", &self.as_written)?;
        for (i, r) in self.variants.iter().enumerate() {
            let mark = if Some(i) == self.advice {
                "*"
            } else if r.error < self.tol {
                "+"
            } else {
                ""
            };
            line(f, mark, r)?;
        }
        writeln!(f, "(= the scene as written)")?;
        writeln!(f)?;
        Ok(())
    }

    /// The advice and its caveats.
    fn write_advice(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = &self.as_written;
        match self.advised() {
            Some(r) => {
                writeln!(
                    f,
                    "advice: {} at {} of the critical step (dt = {:.4e} s), {} law, E × {}{}: \
                     error {:.3e} (limiting: {}) < {}; {:.3} s wall against {:.3} s as \
                     written: {:.2}× faster",
                    r.integrator.name(),
                    fraction_cell(r),
                    r.dt,
                    r.law,
                    r.softening,
                    if r.coarse == 1.0 {
                        String::new()
                    } else {
                        format!(", coarse-grained × {}", r.coarse)
                    },
                    r.error,
                    r.limiting.as_deref().unwrap_or("-"),
                    self.tol,
                    r.wall_seconds,
                    a.wall_seconds,
                    r.speed_up
                )?;
                if r.error < a.error {
                    writeln!(
                        f,
                        "note: the scene as written is itself {:.3e} from the reference: errors \
                         below that say more about the scatter of this flow between runs than \
                         about accuracy; trust the advice to the tolerance, not to its own error",
                        a.error
                    )?;
                }
                if a.error < self.tol && a.wall_seconds <= r.wall_seconds {
                    writeln!(
                        f,
                        "note: the scene as written is under the tolerance too and no slower: \
                         keeping it is as good"
                    )?;
                }
            }
            None => writeln!(
                f,
                "advice: none: no variant keeps the error under {:?} (the best: {:.3e})",
                self.tol,
                self.variants
                    .iter()
                    .map(|r| r.error)
                    .fold(f64::INFINITY, f64::min)
            )?,
        }
        Ok(())
    }
}

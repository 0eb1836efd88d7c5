//! What the studies write (feature `cli`): the CSVs and charts of an accuracy study, of an
//! advice study and the stability study with its charts.

use super::advise::{AdviceReport, AdviceRow};
use super::{StudyError, VariantResult, chart, stability, write_results_csv};
use crate::pipeline::Integrator;

/// Writes the outputs of an accuracy study into `dir`: `results.csv` (every variant and
/// observable), `points.csv` (cost, error, Pareto flag) and the chart `accuracy.png` /
/// `accuracy.svg` of error against cost with the Pareto front. The cost is counted, not timed:
/// the particle-steps of the run (for a single impact, its steps), which are exact and
/// repeatable where the wall time of a run of microseconds is mostly timer noise; the wall time
/// stays in `results.csv`. Diverged variants (infinite error) are kept in the CSVs and left out
/// of the chart.
pub fn write_accuracy_outputs(
    results: &[VariantResult],
    title: &str,
    dir: &std::path::Path,
    size: (u32, u32),
) -> Result<chart::ChartOutcome, StudyError> {
    std::fs::create_dir_all(dir)?;
    write_results_csv(results, &dir.join("results.csv"))?;
    let points: Vec<chart::StudyPoint> = results
        .iter()
        .map(|r| chart::StudyPoint {
            label: r.variant.label(),
            group: format!("{} {}", r.variant.integrator.name(), r.variant.law.name()),
            cost: r.particle_steps as f64,
            // an exact result would vanish on the log axis: floor at f64 round-off
            error: r.error.max(1e-16),
        })
        .collect();
    chart::write_points_csv(&points, &dir.join("points.csv"))
        .map_err(|e| StudyError::Chart(e.to_string()))?;
    let finite: Vec<chart::StudyPoint> =
        points.into_iter().filter(|p| p.error.is_finite()).collect();
    if finite.is_empty() {
        return Err(StudyError::Chart("every variant diverged".into()));
    }
    chart::error_cost_chart(
        &finite,
        title,
        "cost [particle-steps]",
        "largest relative error [-]",
        &dir.join("accuracy.png"),
        &dir.join("accuracy.svg"),
        size,
    )
    .map_err(|e| StudyError::Chart(e.to_string()))
}

/// Result of [`stability_study`]: the largest stable dt/dt_crit per case and scheme
/// (`None`: unstable at every step).
#[derive(Clone, Debug)]
pub struct StabilityReport {
    /// (case, scheme, limit, engine critical step [s])
    pub limits: Vec<(stability::StabilityCase, Integrator, Option<f64>, f64)>,
}

impl std::fmt::Display for StabilityReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "largest stable step, as a multiple of the engine's critical step:"
        )?;
        for (case, integ, lim, crit) in &self.limits {
            match lim {
                Some(l) => writeln!(
                    f,
                    "  {:10} {:20} {:.3} × {:.4e} s = {:.4e} s",
                    case.name(),
                    integ.name(),
                    l,
                    crit,
                    l * crit
                )?,
                None => writeln!(
                    f,
                    "  {:10} {:20} none: unstable at every step (energy × (1 + (ωΔt)²) per step)",
                    case.name(),
                    integ.name()
                )?,
            }
        }
        Ok(())
    }
}

/// The stability study: limits by bisection on the two-disc example and the dense bed, and the
/// charts `stability_<case>.png/.svg` of energy growth against dt/dt_crit (`ratios`), written
/// into `dir` with `limits.csv`.
pub fn stability_study(
    dir: &std::path::Path,
    ratios: &[f64],
    size: (u32, u32),
) -> Result<StabilityReport, StudyError> {
    use stability::StabilityCase;
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let mut limits = Vec::new();
    let mut csv = std::io::BufWriter::new(std::fs::File::create(dir.join("limits.csv"))?);
    writeln!(csv, "case,integrator,limit_over_dt_crit,dt_crit_s")?;
    for case in [StabilityCase::TwoDiscs, StabilityCase::DenseBed] {
        let crit = case.critical_step()?;
        let mut series = Vec::new();
        for integ in Integrator::ALL {
            let lim = stability::stability_limit(case, integ)?;
            writeln!(
                csv,
                "{},{},{},{:e}",
                case.name(),
                integ.name(),
                lim.map_or("none".to_string(), |l| format!("{l}")),
                crit
            )?;
            limits.push((case, integ, lim, crit));
            let pts = stability::growth_series(case, integ, ratios)?
                .into_iter()
                // a diverged run is drawn at the top of the axis
                .map(|(r, g)| (r, if g.is_finite() { g.max(1e-16) } else { 1e6 }))
                .collect();
            series.push(chart::Series {
                name: integ.name().to_string(),
                points: pts,
            });
        }
        let opts = chart::LineChartOptions {
            title: format!("energy created by the numerics, {}", case.name()),
            x_label: "dt / dt_crit [-]".into(),
            y_label: "created energy / energy scale [-]".into(),
            log_x: true,
            log_y: true,
            size,
            markers: vec![(1.0, "dt = dt_crit".into())],
        };
        chart::line_chart(
            &series,
            &opts,
            &dir.join(format!("stability_{}.png", case.name())),
            &dir.join(format!("stability_{}.svg", case.name())),
        )
        .map_err(|e| StudyError::Chart(e.to_string()))?;
    }
    Ok(StabilityReport { limits })
}

/// Writes the outputs of an advice study into `dir`:
///
/// * `advice.csv` — the table of the report: one row per run (`kind` = `reference`,
///   `as_written` or `variant`; `advised` = 1 on the advice; `under_tol` = 1 under the
///   tolerance), with integrator, dt/dt_crit, dt [s], law, softening, coarse-graining factor, wall time [s],
///   particle-steps, speed-up, the largest counted error, the limiting observable and the
///   relative error of every observable (`error:<name>`);
/// * `observables.csv` — every run's measured value of every observable beside the reference
///   value, its relative error and whether it counts (floats in their shortest exact form, so
///   a reader can recompute the errors);
/// * `report.txt` — the report as printed;
/// * `advice.png` / `advice.svg` — error against wall time of every variant that did not
///   diverge, with the Pareto front, the tolerance line, the scene as written and the advice
///   ringed.
pub fn write_advice_outputs(
    report: &AdviceReport,
    dir: &std::path::Path,
    size: (u32, u32),
) -> Result<chart::ChartOutcome, StudyError> {
    use std::io::Write;
    std::fs::create_dir_all(dir)?;
    let csv_cell = |s: &str| s.replace([',', '\n', '\r'], ";");
    let rows = [
        ("reference", &report.reference, false),
        ("as_written", &report.as_written, false),
    ]
    .into_iter()
    .chain(
        report
            .variants
            .iter()
            .enumerate()
            .map(|(i, r)| ("variant", r, Some(i) == report.advice)),
    );
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("advice.csv"))?);
    write!(
        f,
        "kind,label,integrator,dt_over_critical,dt_s,law,softening,coarse,wall_s,particle_steps,speed_up,error,limiting,under_tol,advised"
    )?;
    for n in &report.observables {
        write!(f, ",error:{}", csv_cell(n))?;
    }
    writeln!(f, ",failure")?;
    for (kind, r, advised) in rows.clone() {
        write!(
            f,
            "{kind},{},{},{:e},{:e},{},{:e},{:e},{:e},{},{:e},{:e},{},{},{}",
            csv_cell(&r.label),
            r.integrator.name(),
            r.dt_over_critical,
            r.dt,
            r.law,
            r.softening,
            r.coarse,
            r.wall_seconds,
            r.particle_steps,
            r.speed_up,
            r.error,
            csv_cell(r.limiting.as_deref().unwrap_or("")),
            u8::from(r.error < report.tol),
            u8::from(advised),
        )?;
        for e in &r.errors {
            write!(f, ",{e:e}")?;
        }
        writeln!(f, ",{}", csv_cell(r.failure.as_deref().unwrap_or("")))?;
    }
    f.flush()?;
    let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join("observables.csv"))?);
    writeln!(
        f,
        "kind,label,observable,measured,reference,relative_error,counted"
    )?;
    for (kind, r, _) in rows {
        for (((name, m), (_, re)), (e, c)) in r
            .observables
            .iter()
            .zip(&report.reference.observables)
            .zip(r.errors.iter().zip(&report.counted))
        {
            writeln!(
                f,
                "{kind},{},{},{m:e},{re:e},{e:e},{}",
                csv_cell(&r.label),
                csv_cell(name),
                u8::from(*c)
            )?;
        }
    }
    f.flush()?;
    std::fs::write(dir.join("report.txt"), report.to_string())?;

    advice_chart(report, dir, size)
}

/// The error-against-cost chart of an advice (PNG and SVG in `dir`), with the tolerance line
/// and the scene as written and the advice ringed.
fn advice_chart(
    report: &AdviceReport,
    dir: &std::path::Path,
    size: (u32, u32),
) -> Result<chart::ChartOutcome, StudyError> {
    // an exact result would vanish on the log axis: floor at f64 round-off
    let point = |r: &AdviceRow, group: String| chart::StudyPoint {
        label: r.label.clone(),
        group,
        cost: r.wall_seconds,
        error: r.error.max(1e-16),
    };
    let mut points: Vec<chart::StudyPoint> = report
        .variants
        .iter()
        .map(|r| point(r, format!("{} {}", r.integrator.name(), r.law)))
        .collect();
    points.push(point(&report.as_written, "scene as written".into()));
    let finite: Vec<chart::StudyPoint> =
        points.into_iter().filter(|p| p.error.is_finite()).collect();
    if finite.is_empty() {
        return Err(StudyError::Chart(
            "every variant and the scene as written diverged".into(),
        ));
    }
    let mut marks = chart::ChartMarks {
        threshold: Some((report.tol, format!("tolerance {}", report.tol))),
        highlights: Vec::new(),
    };
    let a = &report.as_written;
    if a.error.is_finite() {
        marks
            .highlights
            .push((a.wall_seconds, a.error.max(1e-16), "as written".into()));
    }
    if let Some(r) = report.advised() {
        marks.highlights.push((
            r.wall_seconds,
            r.error.max(1e-16),
            format!("advice ({:.1}x)", r.speed_up),
        ));
    }
    let name = std::path::Path::new(&report.scene)
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
    chart::error_cost_chart_marked(
        &finite,
        &format!("{name}: error against cost, every variant tried"),
        "wall time [s]",
        "largest relative error [-]",
        (&dir.join("advice.png"), &dir.join("advice.svg")),
        size,
        &marks,
    )
    .map_err(|e| StudyError::Chart(e.to_string()))
}

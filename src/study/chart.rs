//! Charts of studies (plotters).
//!
//! Two kinds of chart serve `demeter study`:
//!
//! * [`error_cost_chart`]: relative error against cost (wall time) of each measured variant, one
//!   colour and marker per group, with the Pareto front (see [`pareto_front`]) drawn as a line, on
//!   log–log axes;
//! * [`line_chart`]: named line series (e.g. energy drift against `dt/dt_crit`), optionally on
//!   log axes, with labelled vertical marker lines (e.g. at `dt/dt_crit = 1`).
//!
//! Each chart is written twice, as PNG and as SVG; [`write_points_csv`] writes the data behind an
//! error–cost chart.
//!
//! # Degenerate data
//!
//! A point with a non-finite coordinate (NaN, ±∞) is dropped from a chart, and so is a point
//! with a coordinate that is zero or negative on a log axis (e.g. the reference variant of a
//! study, whose error is 0); [`ChartOutcome::dropped_points`] counts them. A single point, or
//! points that all share a value, get an axis range widened around that value. Empty input is
//! [`ChartError::Empty`]; input of which nothing is left to draw is
//! [`ChartError::NoPlottableData`].
//!
//! # Fonts
//!
//! Plotters is built without its system-font feature (which needs fontconfig), so PNG text needs
//! a TrueType/OpenType font registered at run time. The first chart of a process looks for one,
//! once:
//!
//! 1. the file named by the environment variable `DEMETER_FONT` (`DEMETER_FONT=none` asks for no
//!    font: PNGs without text, the same on every machine);
//! 2. a short list of standard locations ([`FONT_PATHS`]: DejaVu Sans, Liberation Sans, Noto
//!    Sans, FreeSans, Arial).
//!
//! If none is found, charts are still drawn in full — axes, grid, markers, lines — but PNGs have
//! no text ([`ChartOutcome::png_has_text`] is false); text is then laid out with a built-in
//! metrics-only face (fixed advance, no glyph outlines) generated in code. SVGs always carry their
//! text as `<text>` elements in the `sans-serif` family, rendered by the viewer.

use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use plotters::style::FontStyle;

/// Smallest chart width or height accepted [px].
pub const MIN_SIZE: u32 = 160;
/// Largest chart width or height accepted [px].
pub const MAX_SIZE: u32 = 16_384;

/// Colours of the groups (error–cost chart) and series (line chart), as RGB, in order of first
/// appearance; cycled when there are more groups than colours.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
];

/// Font files tried, in order, after `DEMETER_FONT`.
pub const FONT_PATHS: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/liberation2/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/noto/NotoSans-Regular.ttf",
    "/usr/share/fonts/noto/NotoSans-Regular.ttf",
    "/usr/share/fonts/google-noto/NotoSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/usr/local/share/fonts/DejaVuSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
    "/Library/Fonts/Arial.ttf",
    "C:\\Windows\\Fonts\\arial.ttf",
];

/// Font family under which the chart font is registered (and named in SVGs).
const FAMILY: &str = "sans-serif";
/// Colour of the Pareto front line.
const FRONT_COLOUR: RGBColor = RGBColor(0, 0, 0);
/// Colour of vertical marker lines of line charts.
const MARKER_COLOUR: RGBColor = RGBColor(80, 80, 80);

/// Errors of charting.
#[derive(Debug, thiserror::Error)]
pub enum ChartError {
    /// there is nothing to chart or write
    #[error("nothing to chart: no {what}")]
    Empty {
        /// what is missing ("points", "series", "series points")
        what: &'static str,
    },
    /// every point was dropped: non-finite, or not positive on a log axis
    #[error("nothing to chart: all {dropped} points are non-finite or not positive on a log axis")]
    NoPlottableData {
        /// how many points were dropped
        dropped: usize,
    },
    /// the requested image size is outside [`MIN_SIZE`]..=[`MAX_SIZE`]
    #[error("chart size {width}×{height} px is outside {MIN_SIZE}..={MAX_SIZE} px")]
    InvalidSize {
        /// requested width [px]
        width: u32,
        /// requested height [px]
        height: u32,
    },
    /// plotters failed to draw or write a chart file
    #[error("{path}: drawing chart: {reason}")]
    Draw {
        /// the PNG or SVG file
        path: PathBuf,
        /// plotters' message
        reason: String,
    },
    /// a folder could not be created
    #[error("{path}: {source}")]
    Io {
        /// the folder
        path: PathBuf,
        /// the cause
        source: std::io::Error,
    },
    /// the CSV file could not be written
    #[error("{path}: CSV: {source}")]
    Csv {
        /// the CSV file
        path: PathBuf,
        /// the cause
        source: csv::Error,
    },
    /// not even the built-in metrics-only face could be registered with plotters
    #[error("no font could be registered for chart text")]
    Font,
}

/// What a chart call did, beside writing its files.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartOutcome {
    /// whether the PNG has its text (title, labels, legend): false when no font was found
    pub png_has_text: bool,
    /// the font file used for PNG text and text layout, if one was found
    pub font: Option<PathBuf>,
    /// points left out of the chart: non-finite, or not positive on a log axis
    pub dropped_points: usize,
}

/// One measured variant of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyPoint {
    /// name of the variant, e.g. `"velocity_verlet dt=0.2 hertz E×1"`
    pub label: String,
    /// series the variant belongs to (one colour and marker per group), e.g. the integrator
    pub group: String,
    /// cost: wall time of the run [s]
    pub cost: f64,
    /// relative error against the reference [-]
    pub error: f64,
}

/// A named line series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// name shown in the legend
    pub name: String,
    /// points `(x, y)` in the units of the chart's axes, drawn in the given order
    pub points: Vec<(f64, f64)>,
}

/// Options of [`line_chart`].
#[derive(Debug, Clone, PartialEq)]
pub struct LineChartOptions {
    /// chart title
    pub title: String,
    /// x axis label, with unit, e.g. `"dt/dt_crit [-]"`
    pub x_label: String,
    /// y axis label, with unit, e.g. `"energy drift [-]"`
    pub y_label: String,
    /// logarithmic x axis (non-positive x are then dropped)
    pub log_x: bool,
    /// logarithmic y axis (non-positive y are then dropped)
    pub log_y: bool,
    /// image size `(width, height)` [px], each within [`MIN_SIZE`]..=[`MAX_SIZE`]
    pub size: (u32, u32),
    /// vertical marker lines `(x, label)`, e.g. `(1.0, "dt = dt_crit")`; the x range is widened
    /// to show them; a non-finite x, or a non-positive one on a log x axis, is skipped
    pub markers: Vec<(f64, String)>,
}

/// Indices of the Pareto-optimal points, sorted by cost (then error, then index).
///
/// A point is Pareto-optimal when no other point has both lower-or-equal cost and
/// lower-or-equal error with at least one of them strictly lower; identical points are thus all
/// optimal. Points with a non-finite cost or error are never on the front and do not dominate.
pub fn pareto_front(points: &[StudyPoint]) -> Vec<usize> {
    let finite = |p: &StudyPoint| p.cost.is_finite() && p.error.is_finite();
    let mut front: Vec<usize> = (0..points.len())
        .filter(|&i| finite(&points[i]))
        .filter(|&i| {
            let p = &points[i];
            !points.iter().any(|q| {
                finite(q)
                    && q.cost <= p.cost
                    && q.error <= p.error
                    && (q.cost < p.cost || q.error < p.error)
            })
        })
        .collect();
    front.sort_by(|&a, &b| {
        let (pa, pb) = (&points[a], &points[b]);
        pa.cost
            .total_cmp(&pb.cost)
            .then(pa.error.total_cmp(&pb.error))
            .then(a.cmp(&b))
    });
    front
}

/// Marks drawn over an error–cost chart by [`error_cost_chart_marked`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ChartMarks {
    /// a horizontal dashed line at this error, with its label (e.g. the tolerance); the error
    /// axis is widened to show it
    pub threshold: Option<(f64, String)>,
    /// points ringed and labelled: `(cost, error, label)`, e.g. the advice and the scene as
    /// written (a point that cannot be placed on the log axes is skipped)
    pub highlights: Vec<(f64, f64, String)>,
}

/// Error-against-cost scatter chart of a study, written as PNG and SVG.
///
/// One colour and marker per group (in order of first appearance, see [`PALETTE`]) with a
/// legend, the Pareto front of the plotted points drawn as a black line through them, log–log
/// axes labelled `cost_label` (x) and `error_label` (y) — the caller gives the units, e.g.
/// `"wall time [s]"` — and a title. `size` is `(width, height)` [px] of both images.
///
/// Points with a non-finite or non-positive cost or error cannot be placed on log axes and are
/// dropped (counted in [`ChartOutcome::dropped_points`]); the front drawn is that of the points
/// kept, whereas [`write_points_csv`] flags the front of all points. Missing parent folders of
/// `png` and `svg` are created.
pub fn error_cost_chart(
    points: &[StudyPoint],
    title: &str,
    cost_label: &str,
    error_label: &str,
    png: &Path,
    svg: &Path,
    size: (u32, u32),
) -> Result<ChartOutcome, ChartError> {
    error_cost_chart_marked(
        points,
        title,
        cost_label,
        error_label,
        (png, svg),
        size,
        &ChartMarks::default(),
    )
}

/// [`error_cost_chart`] with [`ChartMarks`]: a threshold line and ringed, labelled points.
pub fn error_cost_chart_marked(
    points: &[StudyPoint],
    title: &str,
    cost_label: &str,
    error_label: &str,
    (png, svg): (&Path, &Path),
    size: (u32, u32),
    marks: &ChartMarks,
) -> Result<ChartOutcome, ChartError> {
    if points.is_empty() {
        return Err(ChartError::Empty { what: "points" });
    }
    check_size(size)?;
    let font = chart_font()?;

    let kept: Vec<StudyPoint> = points
        .iter()
        .filter(|p| positive_finite(p.cost) && positive_finite(p.error))
        .cloned()
        .collect();
    let dropped = points.len() - kept.len();
    if kept.is_empty() {
        return Err(ChartError::NoPlottableData { dropped });
    }

    let mut groups: Vec<(&str, Vec<(f64, f64)>)> = Vec::new();
    for p in &kept {
        let xy = (p.cost, p.error);
        match groups.iter_mut().find(|(g, _)| *g == p.group) {
            Some((_, v)) => v.push(xy),
            None => groups.push((p.group.as_str(), vec![xy])),
        }
    }
    let front: Vec<(f64, f64)> = pareto_front(&kept)
        .into_iter()
        .map(|i| (kept[i].cost, kept[i].error))
        .collect();
    let x = axis_range(kept.iter().map(|p| p.cost), true);
    let threshold = marks
        .threshold
        .as_ref()
        .map(|(t, _)| *t)
        .filter(|t| positive_finite(*t));
    let y = axis_range(kept.iter().map(|p| p.error).chain(threshold), true);
    let legend = Corner::emptiest(kept.iter().map(|p| (p.cost, p.error)), &x, &y, (true, true));
    let highlights: Vec<(f64, f64, &str)> = marks
        .highlights
        .iter()
        .filter(|(c, e, _)| positive_finite(*c) && positive_finite(*e))
        .map(|(c, e, l)| (*c, *e, l.as_str()))
        .collect();

    let scatter = Scatter {
        title,
        x_label: cost_label,
        y_label: error_label,
        x,
        y,
        groups: &groups,
        front: &front,
        legend,
        threshold: marks
            .threshold
            .as_ref()
            .filter(|(t, _)| positive_finite(*t))
            .map(|(t, l)| (*t, l.as_str())),
        highlights: &highlights,
    };
    create_parent(png)?;
    create_parent(svg)?;
    {
        let root = BitMapBackend::new(png, size).into_drawing_area();
        draw_scatter(&root, &scatter)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(png, e))?;
    }
    {
        let root = SVGBackend::new(svg, size).into_drawing_area();
        draw_scatter(&root, &scatter)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(svg, e))?;
    }
    Ok(font.outcome(dropped))
}

/// Line chart of several series, written as PNG and SVG.
///
/// Each series is drawn as a line with a small marker at each point, in the colours of
/// [`PALETTE`], with a legend by name; axes are labelled `opts.x_label` and `opts.y_label` (the
/// caller gives the units), optionally logarithmic, under the title `opts.title`; each of
/// `opts.markers` is a dashed vertical line with its label at the top.
///
/// Points with a non-finite coordinate, or a non-positive one on a log axis, are dropped
/// (counted in [`ChartOutcome::dropped_points`]); a series left without points keeps its legend
/// entry. Missing parent folders of `png` and `svg` are created.
pub fn line_chart(
    series: &[Series],
    opts: &LineChartOptions,
    png: &Path,
    svg: &Path,
) -> Result<ChartOutcome, ChartError> {
    if series.is_empty() {
        return Err(ChartError::Empty { what: "series" });
    }
    let total: usize = series.iter().map(|s| s.points.len()).sum();
    if total == 0 {
        return Err(ChartError::Empty {
            what: "series points",
        });
    }
    check_size(opts.size)?;
    let font = chart_font()?;

    let keep = |(x, y): (f64, f64)| {
        x.is_finite() && y.is_finite() && (!opts.log_x || x > 0.0) && (!opts.log_y || y > 0.0)
    };
    let lines: Vec<(&str, Vec<(f64, f64)>)> = series
        .iter()
        .map(|s| {
            let pts = s.points.iter().copied().filter(|&p| keep(p)).collect();
            (s.name.as_str(), pts)
        })
        .collect();
    let kept: usize = lines.iter().map(|(_, p)| p.len()).sum();
    let dropped = total - kept;
    if kept == 0 {
        return Err(ChartError::NoPlottableData { dropped });
    }
    let markers: Vec<(f64, &str)> = opts
        .markers
        .iter()
        .filter(|(x, _)| x.is_finite() && (!opts.log_x || *x > 0.0))
        .map(|(x, l)| (*x, l.as_str()))
        .collect();

    let all = || lines.iter().flat_map(|(_, p)| p.iter().copied());
    let x = axis_range(
        all().map(|p| p.0).chain(markers.iter().map(|m| m.0)),
        opts.log_x,
    );
    let y = axis_range(all().map(|p| p.1), opts.log_y);

    // marker labels sit at the top of their lines: keep the legend off them too
    let legend = Corner::emptiest(
        all().chain(markers.iter().map(|m| (m.0, y.end))),
        &x,
        &y,
        (opts.log_x, opts.log_y),
    );
    let plot = Lines {
        opts,
        x,
        y,
        lines: &lines,
        markers: &markers,
        legend,
    };
    create_parent(png)?;
    create_parent(svg)?;
    {
        let root = BitMapBackend::new(png, opts.size).into_drawing_area();
        draw_lines_any(&root, &plot)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(png, e))?;
    }
    {
        let root = SVGBackend::new(svg, opts.size).into_drawing_area();
        draw_lines_any(&root, &plot)
            .and_then(|()| root.present())
            .map_err(|e| draw_error(svg, e))?;
    }
    Ok(font.outcome(dropped))
}

/// Writes the points as CSV with the header `label,group,cost,error,on_front` (the cost in the
/// chart's unit: particle-steps for an accuracy study) — the data
/// behind [`error_cost_chart`]; `on_front` (`true`/`false`) is membership of
/// [`pareto_front`] of all the points. Numbers are written in full precision (`NaN`, `inf`
/// as such). A missing parent folder is created.
pub fn write_points_csv(points: &[StudyPoint], path: &Path) -> Result<(), ChartError> {
    if points.is_empty() {
        return Err(ChartError::Empty { what: "points" });
    }
    create_parent(path)?;
    let mut on_front = vec![false; points.len()];
    for i in pareto_front(points) {
        on_front[i] = true;
    }
    let csv_err = |source| ChartError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_path(path).map_err(csv_err)?;
    w.write_record(["label", "group", "cost", "error", "on_front"])
        .map_err(csv_err)?;
    for (p, front) in points.iter().zip(&on_front) {
        w.write_record([
            p.label.as_str(),
            p.group.as_str(),
            &p.cost.to_string(),
            &p.error.to_string(),
            if *front { "true" } else { "false" },
        ])
        .map_err(csv_err)?;
    }
    w.flush().map_err(|e| csv_err(e.into()))?;
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Drawing

/// Plotters' error of a drawing area over backend `DB`.
type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Data of an error–cost chart, ready to draw.
struct Scatter<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    x: Range<f64>,
    y: Range<f64>,
    groups: &'a [(&'a str, Vec<(f64, f64)>)],
    front: &'a [(f64, f64)],
    legend: Corner,
    threshold: Option<(f64, &'a str)>,
    highlights: &'a [(f64, f64, &'a str)],
}

/// Data of a line chart, ready to draw.
struct Lines<'a> {
    opts: &'a LineChartOptions,
    x: Range<f64>,
    y: Range<f64>,
    lines: &'a [(&'a str, Vec<(f64, f64)>)],
    markers: &'a [(f64, &'a str)],
    legend: Corner,
}

/// Marker shapes of groups, cycled (with an 8-colour palette, 40 groups are told apart).
const SHAPES: usize = 5;

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

fn draw_scatter<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Scatter<'_>,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(s.title, (FAMILY, 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(s.x.clone().log_scale(), s.y.clone().log_scale())?;
    chart
        .configure_mesh()
        .x_desc(s.x_label)
        .y_desc(s.y_label)
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| tick_label(*v, 0.0))
        .y_label_formatter(&|v| tick_label(*v, 0.0))
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .draw()?;

    chart
        .draw_series(LineSeries::new(
            s.front.iter().copied(),
            FRONT_COLOUR.stroke_width(2),
        ))?
        .label("Pareto front")
        .legend(|(x, y)| {
            PathElement::new(vec![(x - 8, y), (x + 8, y)], FRONT_COLOUR.stroke_width(2))
        });

    for (i, (name, pts)) in s.groups.iter().enumerate() {
        let style = colour(i).filled();
        let shape = i % SHAPES;
        chart
            .draw_series(
                pts.iter()
                    .map(|&p| EmptyElement::at(p) + marker(shape, style)),
            )?
            .label(*name)
            .legend(move |(x, y)| EmptyElement::at((x, y)) + marker(shape, style));
    }

    if let Some((t, label)) = s.threshold {
        chart.draw_series(DashedLineSeries::new(
            vec![(s.x.start, t), (s.x.end, t)],
            6,
            4,
            MARKER_COLOUR.stroke_width(1),
        ))?;
        chart.draw_series(std::iter::once(
            EmptyElement::at((s.x.start, t))
                + Text::new(
                    label.to_string(),
                    (6, -16),
                    (FAMILY, 13).into_font().color(&MARKER_COLOUR),
                ),
        ))?;
    }
    for &(c, e, label) in s.highlights {
        chart.draw_series(std::iter::once(
            EmptyElement::at((c, e))
                + Circle::new((0, 0), 10, FRONT_COLOUR.stroke_width(2))
                + Text::new(
                    label.to_string(),
                    (12, -18),
                    (FAMILY, 14).into_font().color(&FRONT_COLOUR),
                ),
        ))?;
    }

    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .position(s.legend.position())
        .draw()?;
    Ok(())
}

/// A marker of shape `shape` (circle, triangle, square, diamond, inverted triangle) centred on
/// its anchor; each is one filled element.
fn marker<DB: DrawingBackend>(
    shape: usize,
    style: ShapeStyle,
) -> DynElement<'static, DB, (i32, i32)> {
    match shape {
        0 => Circle::new((0, 0), 5, style).into_dyn(),
        1 => Polygon::new(vec![(0, -6), (6, 5), (-6, 5)], style).into_dyn(),
        2 => Rectangle::new([(-4, -4), (4, 4)], style).into_dyn(),
        3 => Polygon::new(vec![(0, -6), (6, 0), (0, 6), (-6, 0)], style).into_dyn(),
        _ => Polygon::new(vec![(0, 6), (6, -5), (-6, -5)], style).into_dyn(),
    }
}

fn draw_lines_any<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    l: &Lines<'_>,
) -> DrawResult<DB> {
    let (x, y) = (l.x.clone(), l.y.clone());
    match (l.opts.log_x, l.opts.log_y) {
        (false, false) => draw_lines(root, l, x, y),
        (true, false) => draw_lines(root, l, x.log_scale(), y),
        (false, true) => draw_lines(root, l, x, y.log_scale()),
        (true, true) => draw_lines(root, l, x.log_scale(), y.log_scale()),
    }
}

fn draw_lines<DB, X, Y>(root: &DrawingArea<DB, Shift>, l: &Lines<'_>, x: X, y: Y) -> DrawResult<DB>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    // tick values within rounding of zero are labelled "0" on linear axes
    let zero = |r: &Range<f64>, log: bool| {
        if log {
            0.0
        } else {
            1e-9 * r.start.abs().max(r.end.abs())
        }
    };
    let (zero_x, zero_y) = (zero(&l.x, l.opts.log_x), zero(&l.y, l.opts.log_y));
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(root)
        .caption(&l.opts.title, (FAMILY, 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x, y)?;
    chart
        .configure_mesh()
        .x_desc(&l.opts.x_label)
        .y_desc(&l.opts.y_label)
        .x_labels(12)
        .y_labels(12)
        .x_label_formatter(&|v| tick_label(*v, zero_x))
        .y_label_formatter(&|v| tick_label(*v, zero_y))
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .draw()?;

    let (y_lo, y_hi) = (l.y.start, l.y.end);
    for &(mx, label) in l.markers {
        chart.draw_series(DashedLineSeries::new(
            vec![(mx, y_lo), (mx, y_hi)],
            6,
            4,
            MARKER_COLOUR.stroke_width(1),
        ))?;
        chart.draw_series(std::iter::once(
            EmptyElement::at((mx, y_hi))
                + Text::new(
                    label.to_string(),
                    (4, 4),
                    (FAMILY, 13).into_font().color(&MARKER_COLOUR),
                ),
        ))?;
    }

    for (i, (name, pts)) in l.lines.iter().enumerate() {
        let c = colour(i);
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x - 8, y), (x + 8, y)], c.stroke_width(2))
            });
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, c.filled())))?;
    }

    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.5))
        .position(l.legend.position())
        .draw()?;
    Ok(())
}

fn draw_error<E: std::error::Error + Send + Sync>(
    path: &Path,
    e: DrawingAreaErrorKind<E>,
) -> ChartError {
    ChartError::Draw {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

// ---------------------------------------------------------------------------------------------
// Ranges and labels

/// Corner of the plot for the legend.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Corner {
    UpperRight,
    UpperLeft,
    LowerRight,
    LowerLeft,
}

impl Corner {
    fn position(self) -> SeriesLabelPosition {
        match self {
            Corner::UpperRight => SeriesLabelPosition::UpperRight,
            Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
            Corner::LowerRight => SeriesLabelPosition::LowerRight,
            Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
        }
    }

    /// The corner whose box (40 % of the width, 35 % of the height, in axis space) holds the
    /// fewest points; ties go to upper right, upper left, lower right, lower left in turn.
    fn emptiest(
        points: impl Iterator<Item = (f64, f64)>,
        x: &Range<f64>,
        y: &Range<f64>,
        (log_x, log_y): (bool, bool),
    ) -> Corner {
        let unit = |v: f64, r: &Range<f64>, log: bool| {
            if log {
                (v.ln() - r.start.ln()) / (r.end.ln() - r.start.ln())
            } else {
                (v - r.start) / (r.end - r.start)
            }
        };
        let corners = [
            Corner::UpperRight,
            Corner::UpperLeft,
            Corner::LowerRight,
            Corner::LowerLeft,
        ];
        let mut counts = [0usize; 4];
        for (px, py) in points {
            let (u, v) = (unit(px, x, log_x), unit(py, y, log_y));
            let (right, left, top, bottom) = (u >= 0.6, u <= 0.4, v >= 0.65, v <= 0.35);
            for (c, n) in corners.iter().zip(counts.iter_mut()) {
                let inside = match c {
                    Corner::UpperRight => right && top,
                    Corner::UpperLeft => left && top,
                    Corner::LowerRight => right && bottom,
                    Corner::LowerLeft => left && bottom,
                };
                *n += usize::from(inside);
            }
        }
        let mut best = 0;
        for i in 1..4 {
            if counts[i] < counts[best] {
                best = i;
            }
        }
        corners[best]
    }
}

fn positive_finite(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

/// Most decades a log axis spans; points further below its top are clipped.
const MAX_DECADES: f64 = 300.0;
/// Largest magnitude on a linear axis; larger values are clipped, so that the axis span stays
/// finite.
const LINEAR_LIMIT: f64 = f64::MAX / 4.0;

/// Axis range covering `values` (all finite, and positive when `log`) with a margin; a single
/// value, or equal (or nearly equal: within 1e-9 relative) values, get a range around them.
/// Falls back to 1..10 (log) or 0..1 when there are no values. Extreme data are clipped: a log
/// axis spans at most [`MAX_DECADES`], a linear one at most ±[`LINEAR_LIMIT`] (so plotters'
/// tick computation stays finite).
fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) || (log && lo <= 0.0) {
        return if log { 1.0..10.0 } else { 0.0..1.0 };
    }
    if log {
        let (lo, hi) = (lo.log10(), hi.log10());
        // margin of 5 % of the decades spanned, at least a factor 1.2 (0.08 decades) each side
        let pad = (0.05 * (hi - lo)).max(0.08);
        let b = (hi + pad).min(308.0);
        let a = (lo - pad).max(b - MAX_DECADES).max(-307.0).min(b - 0.16);
        10f64.powf(a)..10f64.powf(b)
    } else {
        let (lo, hi) = (
            lo.clamp(-LINEAR_LIMIT, LINEAR_LIMIT),
            hi.clamp(-LINEAR_LIMIT, LINEAR_LIMIT),
        );
        let scale = lo.abs().max(hi.abs());
        let span = hi - lo;
        if span > 1e-9 * scale {
            lo - 0.05 * span..hi + 0.05 * span
        } else {
            let mid = 0.5 * (lo + hi);
            let half = if scale > 1e-290 { 0.1 * scale } else { 1.0 };
            mid - half..mid + half
        }
    }
}

/// Short tick label: plain decimals between 1e-3 and 1e4, else `1e-5`, `2.5e6`; `0` for
/// `|v| <= zero`.
fn tick_label(v: f64, zero: f64) -> String {
    let a = v.abs();
    if a <= zero {
        "0".to_string()
    } else if (1e-3..1e4).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.2e}");
        match s.split_once('e') {
            Some((m, e)) => {
                let m = m.trim_end_matches('0').trim_end_matches('.');
                format!("{m}e{e}")
            }
            None => s,
        }
    }
}

fn check_size((width, height): (u32, u32)) -> Result<(), ChartError> {
    let ok = |v: u32| (MIN_SIZE..=MAX_SIZE).contains(&v);
    if ok(width) && ok(height) {
        Ok(())
    } else {
        Err(ChartError::InvalidSize { width, height })
    }
}

fn create_parent(path: &Path) -> Result<(), ChartError> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() && !dir.is_dir() => fs::create_dir_all(dir)
            .map_err(|source| ChartError::Io {
                path: dir.to_path_buf(),
                source,
            }),
        _ => Ok(()),
    }
}

// ---------------------------------------------------------------------------------------------
// Fonts

/// The font registered for this process.
#[derive(Debug, Clone)]
enum ChartFont {
    /// a real font file: PNGs have text
    File(PathBuf),
    /// the built-in metrics-only face: PNGs have no text
    MetricsOnly,
}

impl ChartFont {
    fn outcome(&self, dropped_points: usize) -> ChartOutcome {
        match self {
            ChartFont::File(p) => ChartOutcome {
                png_has_text: true,
                font: Some(p.clone()),
                dropped_points,
            },
            ChartFont::MetricsOnly => ChartOutcome {
                png_has_text: false,
                font: None,
                dropped_points,
            },
        }
    }
}

static FONT: OnceLock<Option<ChartFont>> = OnceLock::new();

/// Finds and registers the chart font, once per process (see the module documentation).
fn chart_font() -> Result<ChartFont, ChartError> {
    FONT.get_or_init(find_and_register_font)
        .clone()
        .ok_or(ChartError::Font)
}

fn find_and_register_font() -> Option<ChartFont> {
    let env = std::env::var_os("DEMETER_FONT").filter(|v| !v.is_empty());
    let wants_none = env
        .as_ref()
        .is_some_and(|v| v.to_string_lossy().eq_ignore_ascii_case("none"));
    if !wants_none {
        let candidates = env
            .map(PathBuf::from)
            .into_iter()
            .chain(FONT_PATHS.iter().map(PathBuf::from));
        for path in candidates {
            if register_file(&path) {
                return Some(ChartFont::File(path));
            }
        }
    }
    let bytes: &'static [u8] = Box::leak(metrics_only_face().into_boxed_slice());
    plotters::style::register_font(FAMILY, FontStyle::Normal, bytes)
        .ok()
        .map(|()| ChartFont::MetricsOnly)
}

/// Registers the font file at `path` as the chart family; false if it cannot be read or parsed.
/// Its bytes live for the rest of the process (plotters keeps a `'static` reference; this runs
/// at most once per font file tried that parses).
fn register_file(path: &Path) -> bool {
    let Ok(data) = fs::read(path) else {
        return false;
    };
    // Try to parse before leaking, so that a rejected file is freed.
    if looks_like_font(&data) {
        let bytes: &'static [u8] = Box::leak(data.into_boxed_slice());
        plotters::style::register_font(FAMILY, FontStyle::Normal, bytes).is_ok()
    } else {
        false
    }
}

/// Whether a file looks like a TrueType/OpenType font (or collection) by its magic.
fn looks_like_font(data: &[u8]) -> bool {
    matches!(
        data.get(0..4),
        Some([0, 1, 0, 0]) | Some(b"OTTO") | Some(b"true") | Some(b"ttcf")
    )
}

/// A minimal TrueType face with metrics only: `head`, `hhea`, `hmtx` and `maxp` tables, one
/// glyph (`.notdef`) with an advance of 0.55 em and no outline. Text laid out with it gets
/// plausible widths, and draws nothing in a bitmap.
fn metrics_only_face() -> Vec<u8> {
    let be16 = |v: u16| v.to_be_bytes();
    let units_per_em: u16 = 1000;
    let ascender: i16 = 800;
    let descender: i16 = -200;

    let mut head = Vec::with_capacity(54);
    head.extend(0x0001_0000u32.to_be_bytes()); // version
    head.extend(0x0001_0000u32.to_be_bytes()); // font revision
    head.extend(0u32.to_be_bytes()); // checksum adjustment
    head.extend(0x5F0F_3CF5u32.to_be_bytes()); // magic number
    head.extend(be16(0)); // flags
    head.extend(be16(units_per_em));
    head.extend(0u64.to_be_bytes()); // created
    head.extend(0u64.to_be_bytes()); // modified
    for v in [0i16, descender, 550, ascender] {
        head.extend(v.to_be_bytes()); // x_min, y_min, x_max, y_max
    }
    head.extend(be16(0)); // mac style
    head.extend(be16(8)); // lowest rec. PPEM
    head.extend(2i16.to_be_bytes()); // font direction hint
    head.extend(be16(0)); // index to loc format: short
    head.extend(be16(0)); // glyph data format

    let mut hhea = Vec::with_capacity(36);
    hhea.extend(0x0001_0000u32.to_be_bytes());
    hhea.extend(ascender.to_be_bytes());
    hhea.extend(descender.to_be_bytes());
    hhea.extend(0i16.to_be_bytes()); // line gap
    hhea.extend(be16(550)); // advance width max
    hhea.extend(0i16.to_be_bytes()); // min lsb
    hhea.extend(0i16.to_be_bytes()); // min rsb
    hhea.extend(550i16.to_be_bytes()); // x max extent
    hhea.extend(1i16.to_be_bytes()); // caret slope rise
    hhea.extend(0i16.to_be_bytes()); // caret slope run
    hhea.extend(0i16.to_be_bytes()); // caret offset
    hhea.extend([0u8; 8]); // reserved
    hhea.extend(0i16.to_be_bytes()); // metric data format
    hhea.extend(be16(1)); // number of h metrics

    let mut hmtx = Vec::with_capacity(4);
    hmtx.extend(be16(550)); // advance width
    hmtx.extend(0i16.to_be_bytes()); // lsb

    let mut maxp = Vec::with_capacity(6);
    maxp.extend(0x0000_5000u32.to_be_bytes()); // version 0.5
    maxp.extend(be16(1)); // number of glyphs

    let tables: [(&[u8; 4], Vec<u8>); 4] = [
        (b"head", head),
        (b"hhea", hhea),
        (b"hmtx", hmtx),
        (b"maxp", maxp),
    ];
    let n = tables.len() as u16;
    let mut out = Vec::new();
    out.extend(0x0001_0000u32.to_be_bytes()); // sfnt version: TrueType
    out.extend(be16(n));
    out.extend(be16(64)); // search range: 16 × 4
    out.extend(be16(2)); // entry selector: log2(4)
    out.extend(be16(0)); // range shift
    let mut offset = 12 + 16 * u32::from(n);
    let mut body = Vec::new();
    for (tag, data) in &tables {
        let len = data.len() as u32;
        out.extend(tag.iter());
        out.extend(checksum(data).to_be_bytes());
        out.extend(offset.to_be_bytes());
        out.extend(len.to_be_bytes());
        body.extend(data);
        while body.len() % 4 != 0 {
            body.push(0);
        }
        offset = 12 + 16 * u32::from(n) + body.len() as u32;
    }
    out.extend(body);
    out
}

/// TrueType table checksum: sum of big-endian u32 words, zero padded.
fn checksum(data: &[u8]) -> u32 {
    data.chunks(4).fold(0u32, |sum, c| {
        let mut w = [0u8; 4];
        w[..c.len()].copy_from_slice(c);
        sum.wrapping_add(u32::from_be_bytes(w))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_only_face_is_accepted_and_lays_out_text() {
        let bytes: &'static [u8] = Box::leak(metrics_only_face().into_boxed_slice());
        assert!(looks_like_font(bytes));
        assert!(
            plotters::style::register_font("demeter-metrics-test", FontStyle::Normal, bytes)
                .is_ok()
        );
        let font = ("demeter-metrics-test", 20).into_font();
        let (w1, h) = font.box_size("abc").expect("layout");
        let (w2, _) = font.box_size("abcdef").expect("layout");
        assert!(w1 > 0 && h > 0 && w2 > w1, "{w1} {w2} {h}");
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(0.001, 0.0), "0.001");
        assert_eq!(tick_label(1.0, 0.0), "1");
        assert_eq!(tick_label(250.0, 0.0), "250");
        assert_eq!(tick_label(-0.25, 0.0), "-0.25");
        assert_eq!(tick_label(1e-5, 0.0), "1e-5");
        assert_eq!(tick_label(2.5e6, 0.0), "2.5e6");
        assert_eq!(tick_label(-2.22e-16, 1e-9), "0");
    }

    #[test]
    fn ranges_widen_degenerate_data() {
        let r = axis_range([3.0, 3.0].into_iter(), true);
        assert!(r.start < 3.0 && r.end > 3.0 && r.start > 0.0);
        let r = axis_range([0.0].into_iter(), false);
        assert!(r.start < 0.0 && r.end > 0.0);
        let r = axis_range(std::iter::empty(), true);
        assert!(r.start > 0.0 && r.end > r.start);
        let r = axis_range([f64::MIN_POSITIVE, 1e300, f64::MAX].into_iter(), true);
        assert!(r.start > 0.0 && r.end.is_finite() && (r.end / r.start).log10() <= 300.5);
        let r = axis_range([-f64::MAX, f64::MAX].into_iter(), false);
        assert!((r.end - r.start).is_finite() && r.start < 0.0 && r.end > 0.0);
        let r = axis_range([1.0, 1.0 + 1e-15].into_iter(), false);
        assert!(r.start < 0.95 && r.end > 1.05);
    }
}

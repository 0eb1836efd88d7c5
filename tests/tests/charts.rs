//! Charts of studies (`demeter::study::chart`): the Pareto front, the PNG and SVG files of the
//! error–cost and line charts, the CSV behind them, degenerate input, and charts without a font.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use demeter::study::chart::{
    ChartError, LineChartOptions, PALETTE, Series, StudyPoint, error_cost_chart, line_chart,
    pareto_front, write_points_csv,
};

/// A temporary folder under `std::env::temp_dir()`, removed on drop (kept when the environment
/// variable `DEMETER_KEEP_CHARTS` is set, to look at the charts).
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("demeter-charts-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }
    fn path(&self, file: &str) -> PathBuf {
        self.0.join(file)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        if std::env::var_os("DEMETER_KEEP_CHARTS").is_none() {
            let _ = fs::remove_dir_all(&self.0);
        }
    }
}

fn point(label: &str, group: &str, cost: f64, error: f64) -> StudyPoint {
    StudyPoint {
        label: label.to_string(),
        group: group.to_string(),
        cost,
        error,
    }
}

/// A study of three integrators (4, 3 and 2 variants).
fn study() -> Vec<StudyPoint> {
    vec![
        point("euler dt=0.1", "euler", 0.5, 0.2),
        point("euler dt=0.05", "euler", 1.0, 0.09),
        point("euler dt=0.02", "euler", 2.5, 0.04),
        point("euler dt=0.01", "euler", 5.0, 0.021),
        point("verlet dt=0.1", "velocity_verlet", 0.6, 0.02),
        point("verlet dt=0.05", "velocity_verlet", 1.2, 0.005),
        point("verlet dt=0.02", "velocity_verlet", 3.0, 0.0008),
        point("gear dt=0.1", "gear", 1.5, 0.001),
        point("gear dt=0.05", "gear", 3.5, 0.00005),
    ]
}

/// Decoded RGB(A) PNG: (width, height, bytes per pixel, pixels).
fn decode_png(path: &Path) -> (u32, u32, usize, Vec<u8>) {
    let file = fs::File::open(path).expect("open PNG");
    let mut reader = png::Decoder::new(file).read_info().expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    buf.truncate(info.buffer_size());
    let bpp = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("unexpected PNG colour type {other:?}"),
    };
    (info.width, info.height, bpp, buf)
}

fn pixels(bpp: usize, data: &[u8]) -> impl Iterator<Item = (u8, u8, u8)> + '_ {
    data.chunks_exact(bpp).map(|p| (p[0], p[1], p[2]))
}

/// Asserts the PNG has the requested size and several colours, and that each colour of
/// `colours` is present (markers or lines drawn); returns the pixels.
fn check_png(path: &Path, size: (u32, u32), colours: &[(u8, u8, u8)]) -> (usize, Vec<u8>) {
    let (w, h, bpp, data) = decode_png(path);
    assert_eq!((w, h), size, "{}: PNG size", path.display());
    let first = pixels(bpp, &data).next().expect("a pixel");
    assert!(
        pixels(bpp, &data).any(|p| p != first),
        "{}: PNG is a single colour",
        path.display()
    );
    for &c in colours {
        assert!(
            pixels(bpp, &data).any(|p| p == c),
            "{}: no pixel of colour {c:?}",
            path.display()
        );
    }
    (bpp, data)
}

/// Whether the top band of the image (where the title is) has any dark pixel.
fn title_band_has_ink(width: u32, bpp: usize, data: &[u8]) -> bool {
    let row = width as usize * bpp;
    pixels(bpp, &data[..row * 30]).any(|(r, g, b)| u16::from(r) + u16::from(g) + u16::from(b) < 300)
}

fn hex((r, g, b): (u8, u8, u8)) -> String {
    format!("#{r:02X}{g:02X}{b:02X}")
}

/// The SVG's elements (one a line, as plotters writes them), checked to be well-formed enough:
/// starts with `<svg`, ends with `</svg>`, and every element line opens with `<`.
fn svg_elements(path: &Path) -> Vec<String> {
    let text = fs::read_to_string(path).expect("read SVG");
    let trimmed = text.trim();
    assert!(
        trimmed.starts_with("<svg"),
        "{}: not an SVG",
        path.display()
    );
    assert!(
        trimmed.ends_with("</svg>"),
        "{}: SVG not closed",
        path.display()
    );
    assert_eq!(
        text.matches("<text").count(),
        text.matches("</text>").count(),
        "{}: unbalanced <text>",
        path.display()
    );
    text.lines().map(str::to_string).collect()
}

/// Texts of the SVG's `<text>` elements.
fn svg_texts(lines: &[String]) -> Vec<String> {
    let mut texts = Vec::new();
    let mut open = false;
    for l in lines {
        if l.trim_start().starts_with("<text") {
            open = true;
        } else if l.trim_start().starts_with("</text>") {
            open = false;
        } else if open {
            texts.push(l.trim().to_string());
        }
    }
    texts
}

/// Number of filled marker elements (circle, polygon, rect) of a colour.
fn filled_markers(lines: &[String], colour: (u8, u8, u8)) -> usize {
    let fill = format!("fill=\"{}\"", hex(colour));
    lines
        .iter()
        .map(|l| l.trim_start())
        .filter(|l| l.starts_with("<circle") || l.starts_with("<polygon") || l.starts_with("<rect"))
        .filter(|l| l.contains(&fill))
        .count()
}

#[test]
fn pareto_front_of_known_set_is_exactly_the_expected_indices() {
    let pts = vec![
        point("a", "g", 1.0, 1.0),      // 0: front (cheapest)
        point("b", "g", 2.0, 0.5),      // 1: front
        point("c", "g", 2.0, 0.7),      // 2: dominated by 1 (same cost, higher error)
        point("d", "g", 3.0, 0.5),      // 3: dominated by 1 (same error, higher cost)
        point("e", "g", 4.0, 0.1),      // 4: front
        point("f", "g", 0.5, f64::NAN), // 5: not comparable: never on the front
        point("h", "g", 5.0, 0.2),      // 6: dominated by 4
        point("i", "g", 4.0, 0.1),      // 7: identical to 4: both on the front
        point("j", "g", 10.0, 0.0),     // 8: front (exact)
        point("k", "g", 0.9, 3.0),      // 9: front (cheaper than 0)
    ];
    assert_eq!(pareto_front(&pts), vec![9, 0, 1, 4, 7, 8]);
    assert_eq!(pareto_front(&pts[..1]), vec![0]);
    assert!(pareto_front(&[]).is_empty());
}

#[test]
fn error_cost_chart_writes_png_and_svg_with_title_labels_legend_and_markers() {
    let dir = TempDir::new("error-cost");
    let (png, svg) = (dir.path("study.png"), dir.path("sub/study.svg"));
    let pts = study();
    let size = (800, 600);
    let out = error_cost_chart(
        &pts,
        "Speed against accuracy",
        "wall time [s]",
        "relative error [-]",
        &png,
        &svg,
        size,
    )
    .expect("chart");
    assert_eq!(out.dropped_points, 0);

    let groups = ["euler", "velocity_verlet", "gear"];
    let colours: Vec<_> = (0..groups.len()).map(|i| PALETTE[i]).collect();
    let (bpp, data) = check_png(&png, size, &colours);
    assert_eq!(title_band_has_ink(size.0, bpp, &data), out.png_has_text);

    let lines = svg_elements(&svg);
    let texts = svg_texts(&lines);
    for want in [
        "Speed against accuracy",
        "wall time [s]",
        "relative error [-]",
        "Pareto front",
    ]
    .iter()
    .chain(&groups)
    {
        assert!(
            texts.iter().any(|t| t == want),
            "SVG lacks text {want:?}: {texts:?}"
        );
    }
    for (i, g) in groups.iter().enumerate() {
        let n = pts.iter().filter(|p| p.group == *g).count();
        // one marker per point plus one in the legend
        assert_eq!(filled_markers(&lines, PALETTE[i]), n + 1, "markers of {g}");
    }
    // the front is one polyline, in black
    let front_lines = lines
        .iter()
        .filter(|l| l.trim_start().starts_with("<polyline") && l.contains("stroke=\"#000000\""))
        .count();
    assert!(front_lines >= 1, "no Pareto front line");
}

#[test]
fn line_chart_writes_png_and_svg_with_series_names_log_axes_and_markers() {
    let dir = TempDir::new("line");
    let (png, svg) = (dir.path("stability.png"), dir.path("stability.svg"));
    let ratios: [f64; 8] = [0.1, 0.2, 0.5, 0.8, 1.0, 1.2, 1.5, 2.0];
    let drift = |k: f64| -> Vec<(f64, f64)> {
        ratios
            .iter()
            .map(|&r| (r, k * 1e-6 * (8.0 * r).exp()))
            .collect()
    };
    let series = vec![
        Series {
            name: "symplectic_euler".into(),
            points: drift(1.0),
        },
        Series {
            name: "velocity_verlet".into(),
            points: drift(0.1),
        },
    ];
    let opts = LineChartOptions {
        title: "Stability against time step".into(),
        x_label: "dt/dt_crit [-]".into(),
        y_label: "energy drift [-]".into(),
        log_x: true,
        log_y: true,
        size: (900, 500),
        markers: vec![(1.0, "dt = dt_crit".into())],
    };
    let out = line_chart(&series, &opts, &png, &svg).expect("chart");
    assert_eq!(out.dropped_points, 0);
    let (bpp, data) = check_png(&png, opts.size, &[PALETTE[0], PALETTE[1]]);
    assert_eq!(
        title_band_has_ink(opts.size.0, bpp, &data),
        out.png_has_text
    );

    let lines = svg_elements(&svg);
    let texts = svg_texts(&lines);
    for want in [
        "Stability against time step",
        "dt/dt_crit [-]",
        "energy drift [-]",
        "symplectic_euler",
        "velocity_verlet",
        "dt = dt_crit",
    ] {
        assert!(
            texts.iter().any(|t| t == want),
            "SVG lacks text {want:?}: {texts:?}"
        );
    }
    // log y: ticks are decades spanning 1e-7 .. 1e-1 (shown as 1e-n)
    for tick in ["1e-6", "1e-4"] {
        assert!(
            texts.iter().any(|t| t == tick),
            "no log tick {tick}: {texts:?}"
        );
    }
    for (i, &colour) in PALETTE.iter().enumerate().take(series.len()) {
        assert_eq!(
            filled_markers(&lines, colour),
            ratios.len(),
            "points of series {i}"
        );
        let stroke = format!("stroke=\"{}\"", hex(colour));
        let polylines = lines
            .iter()
            .filter(|l| l.trim_start().starts_with("<polyline") && l.contains(&stroke))
            .count();
        assert_eq!(polylines, 2, "line and legend icon of series {i}");
    }

    // linear axes, negative values and a single-point series
    let lin = LineChartOptions {
        log_x: false,
        log_y: false,
        markers: vec![(0.0, "zero".into())],
        ..opts.clone()
    };
    let series = vec![
        Series {
            name: "signed".into(),
            points: vec![(-1.0, -2.0), (0.0, 0.0), (1.0, 3.0)],
        },
        Series {
            name: "one".into(),
            points: vec![(0.5, 1.0)],
        },
    ];
    let (png, svg) = (dir.path("linear.png"), dir.path("linear.svg"));
    let out = line_chart(&series, &lin, &png, &svg).expect("linear chart");
    assert_eq!(out.dropped_points, 0);
    check_png(&png, lin.size, &[PALETTE[0], PALETTE[1]]);
    let texts = svg_texts(&svg_elements(&svg));
    assert!(texts.iter().any(|t| t == "0"), "no tick 0: {texts:?}");
    assert!(
        !texts.iter().any(|t| t.contains("e-1")),
        "rounding noise in ticks: {texts:?}"
    );
}

#[test]
fn csv_has_header_and_one_row_per_point_with_front_flags_of_pareto_front() {
    let dir = TempDir::new("csv");
    let path = dir.path("points.csv");
    let mut pts = study();
    pts.push(point("reference, exact", "gear", 20.0, 0.0));
    pts.push(point("broken", "euler", f64::NAN, 0.1));
    write_points_csv(&pts, &path).expect("csv");

    let text = fs::read_to_string(&path).expect("read csv");
    let mut rows = text.lines();
    assert_eq!(rows.next(), Some("label,group,cost,error,on_front"));
    let front = pareto_front(&pts);
    let rows: Vec<&str> = rows.collect();
    assert_eq!(rows.len(), pts.len());
    for (i, (row, p)) in rows.iter().zip(&pts).enumerate() {
        let want = if front.contains(&i) { "true" } else { "false" };
        assert!(row.ends_with(&format!(",{want}")), "row {i}: {row}");
        assert!(row.contains(&p.group), "row {i}: {row}");
    }
    assert!(rows[pts.len() - 2].starts_with("\"reference, exact\",gear,20,0,"));
    assert!(rows[pts.len() - 1].contains(",NaN,"));
    assert!(front.contains(&(pts.len() - 2)));
}

#[test]
fn degenerate_inputs_give_errors_or_widened_charts_not_panics() {
    let dir = TempDir::new("degenerate");
    let (png, svg) = (dir.path("d.png"), dir.path("d.svg"));
    let size = (400, 300);
    let chart = |pts: &[StudyPoint]| error_cost_chart(pts, "t", "c [s]", "e [-]", &png, &svg, size);

    assert!(matches!(chart(&[]), Err(ChartError::Empty { .. })));
    assert!(matches!(
        write_points_csv(&[], &dir.path("e.csv")),
        Err(ChartError::Empty { .. })
    ));
    let unplottable = [
        point("zero", "g", 0.0, 0.1),
        point("neg", "g", 1.0, -0.1),
        point("nan", "g", f64::NAN, 0.1),
        point("inf", "g", 1.0, f64::INFINITY),
    ];
    assert!(matches!(
        chart(&unplottable),
        Err(ChartError::NoPlottableData { dropped: 4 })
    ));
    assert!(matches!(
        error_cost_chart(&study(), "t", "c", "e", &png, &svg, (0, 300)),
        Err(ChartError::InvalidSize { width: 0, .. })
    ));

    // a single point, and all-equal points, chart fine
    let out = chart(&[point("only", "g", 2.0, 0.01)]).expect("single point");
    assert_eq!(out.dropped_points, 0);
    check_png(&png, size, &[PALETTE[0]]);
    let same = vec![point("a", "g", 1.0, 1.0); 3];
    chart(&same).expect("all equal");
    check_png(&png, size, &[PALETTE[0]]);
    // mixed: the unplottable points are dropped and counted
    let mut mixed = study();
    mixed.extend(unplottable.iter().cloned());
    let out = chart(&mixed).expect("mixed");
    assert_eq!(out.dropped_points, 4);

    let opts = LineChartOptions {
        title: "t".into(),
        x_label: "x [-]".into(),
        y_label: "y [-]".into(),
        log_x: false,
        log_y: true,
        size,
        markers: vec![(f64::NAN, "nan".into())],
    };
    assert!(matches!(
        line_chart(&[], &opts, &png, &svg),
        Err(ChartError::Empty { .. })
    ));
    let empty = [Series {
        name: "none".into(),
        points: vec![],
    }];
    assert!(matches!(
        line_chart(&empty, &opts, &png, &svg),
        Err(ChartError::Empty { .. })
    ));
    let negative = [Series {
        name: "neg".into(),
        points: vec![(1.0, -1.0), (2.0, 0.0), (f64::NAN, 1.0)],
    }];
    assert!(matches!(
        line_chart(&negative, &opts, &png, &svg),
        Err(ChartError::NoPlottableData { dropped: 3 })
    ));
    let flat = [Series {
        name: "flat".into(),
        points: vec![(1.0, 5.0), (1.0, 5.0)],
    }];
    line_chart(&flat, &opts, &png, &svg).expect("flat series");
    check_png(&png, size, &[PALETTE[0]]);
    let extreme = [
        point("tiny", "a", f64::MIN_POSITIVE, 1e-300),
        point("huge", "b", f64::MAX, 1e300),
    ];
    chart(&extreme).expect("extreme scatter");
    // extreme magnitudes on linear and log axes draw without overflow trouble
    let extreme = [Series {
        name: "extreme".into(),
        points: vec![
            (-1e308, -1e308),
            (1e308, 1e308),
            (f64::MIN_POSITIVE, 1e-300),
        ],
    }];
    line_chart(&extreme, &opts, &png, &svg).expect("extreme log y");
    let linear = LineChartOptions {
        log_y: false,
        ..opts.clone()
    };
    line_chart(&extreme, &linear, &png, &svg).expect("extreme linear");
    let small = LineChartOptions {
        size: (10, 10),
        ..opts
    };
    assert!(matches!(
        line_chart(&flat, &small, &png, &svg),
        Err(ChartError::InvalidSize { .. })
    ));
}

/// Environment variable that makes [`no_font_child`] run (in a child process).
const CHILD: &str = "DEMETER_CHARTS_NO_FONT_DIR";

#[test]
fn without_a_font_the_png_is_drawn_without_text_and_the_svg_keeps_its_text() {
    let dir = TempDir::new("no-font");
    let exe = std::env::current_exe().expect("test executable");
    let out = Command::new(exe)
        .args([
            "--exact",
            "no_font_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("DEMETER_FONT", "none")
        .env(CHILD, &dir.0)
        .output()
        .expect("run child test");
    assert!(
        out.status.success(),
        "child test failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.path("done").exists(), "child test did not run");
}

/// Runs only in the child process of the test above, where `DEMETER_FONT=none`: the font is
/// chosen once per process, so this cannot share a process with the other tests.
#[test]
fn no_font_child() {
    let Some(dir) = std::env::var_os(CHILD).map(PathBuf::from) else {
        return;
    };
    let (png, svg) = (dir.join("nofont.png"), dir.join("nofont.svg"));
    let size = (640, 480);
    let out = error_cost_chart(
        &study(),
        "No font",
        "wall time [s]",
        "relative error [-]",
        &png,
        &svg,
        size,
    )
    .expect("chart without a font");
    assert!(!out.png_has_text);
    assert_eq!(out.font, None);
    let (bpp, data) = check_png(&png, size, &[PALETTE[0], PALETTE[1], PALETTE[2]]);
    assert!(
        !title_band_has_ink(size.0, bpp, &data),
        "title drawn without a font?"
    );
    let texts = svg_texts(&svg_elements(&svg));
    for want in [
        "No font",
        "wall time [s]",
        "relative error [-]",
        "euler",
        "gear",
    ] {
        assert!(texts.iter().any(|t| t == want), "SVG lacks text {want:?}");
    }
    fs::write(dir.join("done"), "ok").expect("write marker");
}

//! Tests of the `demeter` binary: error messages, the time-step rule, the stability guard,
//! determinism of outputs and bit-identical resume from checkpoints.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_demeter");

/// A temporary folder under the system temp dir, removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let p = std::env::temp_dir().join(format!("demeter-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        TempDir(p)
    }

    fn path(&self) -> &Path {
        &self.0
    }

    /// Writes `text` to `name` inside the folder and returns its path.
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).expect("write scene");
        p
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn demeter(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN)
        .args(args)
        .output()
        .expect("run the demeter binary")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn two_disc_scene() -> String {
    std::fs::read_to_string(repo("scenes/cundall_strack_two_discs.toml")).expect("two-disc scene")
}

/// The two-disc scene with `dt = 0.08` replaced by `line`.
fn two_disc_with(line: &str) -> String {
    let text = two_disc_scene();
    assert!(text.contains("\ndt = 0.08"), "two-disc scene changed");
    text.replacen("\ndt = 0.08", &format!("\n{line}"), 1)
}

/// A small valid 2-D scene; `particle` is the `[[particles]]` table body.
fn small_scene(particle: &str) -> String {
    format!(
        r#"
[simulation]
dimension = 2
duration = 0.01
dt = 1.0e-4
gravity = [0.0, -9.81]

[contact]
normal = "linear"
kn = 1000.0
ks = 800.0

[[materials]]
name = "sand"
density = 2600.0
restitution = 0.5
friction = 0.5

[[particles]]
{particle}

[[walls]]
kind = "plane"
name = "floor"
material = "sand"
point = [0.0, 0.0]
normal = [0.0, 1.0]
"#
    )
}

/// Asserts a one-line `error: ` message on stderr naming every `needle`, non-zero exit, no panic.
fn assert_one_line_error(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert!(!o.status.success(), "expected failure, stderr: {err}");
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "panicked: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(
        lines.len(),
        1,
        "expected exactly one stderr line, got: {err}"
    );
    assert!(lines[0].starts_with("error: "), "{err}");
    for n in needles {
        assert!(lines[0].contains(n), "error should name {n:?}: {err}");
    }
}

/// A few hundred Hertz spheres dropped on a plane: 2000 steps of 1e-5 s, checkpoint at half way.
const FALLING_SPHERES: &str = r#"
[simulation]
dimension = 3
duration = 0.02
dt = 1.0e-5
gravity = [0.0, 0.0, -9.81]
seed = 3

[contact]
normal = "hertz"

[[materials]]
name = "glass"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.5

[[particles]]
kind = "lattice"
material = "glass"
radius = 0.001
origin = [0.0011, 0.0011, 0.0012]
count = [10, 10, 3]
spacing = 0.0022
jitter = 0.0001

[[walls]]
kind = "plane"
name = "floor"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]

[output]
csv_interval = 0.001
checkpoint_interval = 0.01
vtk_interval = 0.005
"#;

#[test]
fn negative_radius_is_one_line_error_naming_the_radius_key() {
    let dir = TempDir::new("negative-radius");
    let scene = dir.write(
        "neg.toml",
        &small_scene(
            r#"kind = "list"
material = "sand"
entries = [{ position = [0.0, 0.01], radius = -0.001 }]"#,
        ),
    );
    let o = demeter(&["check".as_ref(), scene.as_os_str()]);
    assert_one_line_error(&o, &["neg.toml", "radius", "-0.001"]);
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert_one_line_error(&o, &["neg.toml", "radius"]);
}

#[test]
fn misspelled_key_is_one_line_error_naming_the_key() {
    let dir = TempDir::new("unknown-key");
    let scene = dir.write(
        "typo.toml",
        &small_scene(
            r#"kind = "list"
material = "sand"
entries = [{ position = [0.0, 0.01], raduis = 0.001 }]"#,
        ),
    );
    let o = demeter(&["check".as_ref(), scene.as_os_str()]);
    assert_one_line_error(&o, &["typo.toml", "raduis"]);
}

#[test]
fn undefined_material_is_one_line_error_naming_the_material() {
    let dir = TempDir::new("undefined-material");
    let scene = dir.write(
        "mat.toml",
        &small_scene(
            r#"kind = "list"
material = "granite"
entries = [{ position = [0.0, 0.01], radius = 0.001 }]"#,
        ),
    );
    let o = demeter(&["check".as_ref(), scene.as_os_str()]);
    assert_one_line_error(&o, &["mat.toml", "granite", "material"]);
}

#[test]
fn missing_scene_file_is_one_line_error_naming_the_file() {
    let dir = TempDir::new("missing-file");
    let scene = dir.path().join("nowhere.toml");
    let o = demeter(&["run".as_ref(), scene.as_os_str(), "--quiet".as_ref()]);
    assert_one_line_error(&o, &["nowhere.toml"]);
}

#[test]
fn check_prints_the_two_disc_critical_step() {
    let o = demeter(&[
        "check".as_ref(),
        repo("scenes/cundall_strack_two_discs.toml").as_os_str(),
    ]);
    let out = stdout(&o);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    assert!(out.contains("critical step 1.0000e-1 s"), "{out}");
    assert!(out.contains("dt 8.0000e-2 s"), "{out}");
    assert!(out.contains("central_difference"), "{out}");
    assert!(out.contains("left") && out.contains("right"), "{out}");
}

#[test]
fn check_accepts_the_shipped_default_scene() {
    let o = demeter(&["check".as_ref(), repo("scenes/default.toml").as_os_str()]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    assert!(stdout(&o).contains("particles: 2000"), "{}", stdout(&o));
}

#[test]
fn dt_above_the_critical_step_is_refused_naming_the_override() {
    let dir = TempDir::new("dt-refused");
    let scene = dir.write("discs.toml", &two_disc_with("dt = 0.1732"));
    let needles = ["simulation.dt", "critical step", "allow_unstable_dt"];
    let o = demeter(&["check".as_ref(), scene.as_os_str()]);
    assert_one_line_error(&o, &needles);
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert_one_line_error(&o, &needles);
    assert!(!dir.path().join("final.ckpt").exists());
}

#[test]
fn unstable_run_exits_3_with_report_and_saves_last_good_state() {
    let dir = TempDir::new("unstable");
    let scene = dir.write(
        "discs.toml",
        &two_disc_with("dt = 0.1732\nallow_unstable_dt = true"),
    );
    let out = dir.path().join("out");
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("unstable"), "{err}");
    assert!(err.contains("unstable-last-good.ckpt"), "{err}");
    let ckpt = out.join("unstable-last-good.ckpt");
    assert!(
        std::fs::metadata(&ckpt)
            .map(|m| m.len() > 8)
            .unwrap_or(false)
    );
    assert!(!out.join("final.ckpt").exists());
    // the saved state is a valid checkpoint of this scene: a stable resume is not possible at
    // this dt, but loading must succeed and the run must trip the guard again (exit 3, not 2)
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--resume".as_ref(),
        ckpt.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(3), "stderr: {}", stderr(&o));
}

#[test]
fn identical_runs_write_byte_identical_energy_csv() {
    let dir = TempDir::new("determinism");
    let scene = dir.write("spheres.toml", FALLING_SPHERES);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for out in [&a, &b] {
        let o = demeter(&[
            "run".as_ref(),
            scene.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ]);
        assert!(o.status.success(), "stderr: {}", stderr(&o));
    }
    let ca = std::fs::read(a.join("energy.csv")).expect("csv a");
    let cb = std::fs::read(b.join("energy.csv")).expect("csv b");
    assert_eq!(ca, cb);
    let text = String::from_utf8_lossy(&ca);
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "time_s,kinetic_energy_J,elastic_energy_J,potential_energy_J,total_energy_J,particle_contacts,wall_contacts,front_x_m,mean_x_m,floor_fx_N,floor_fy_N,floor_fz_N"
        )
    );
    // t = 0 plus one row per 100 steps
    assert_eq!(lines.count(), 21);
    let fa = std::fs::read(a.join("final.ckpt")).expect("final a");
    let fb = std::fs::read(b.join("final.ckpt")).expect("final b");
    assert_eq!(fa, fb);
}

#[test]
fn run_writes_vtk_frames_listed_with_their_times_in_the_pvd() {
    let dir = TempDir::new("vtk");
    let scene = dir.write("spheres.toml", FALLING_SPHERES);
    let out = dir.path().join("out");
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let pvd = std::fs::read_to_string(out.join("particles.pvd")).expect("pvd");
    // frames every 500 steps of 1e-5 s: t = 0, 0.005, …, 0.02
    assert_eq!(pvd.matches("<DataSet").count(), 5, "{pvd}");
    assert!(pvd.contains("timestep=\"5e-3\""), "{pvd}");
    assert!(pvd.contains("file=\"particles_0000002000.vtp\""), "{pvd}");
    let vtp = std::fs::read_to_string(out.join("particles_0000002000.vtp")).expect("vtp");
    assert!(vtp.contains("type=\"PolyData\""));
    assert!(
        vtp.contains("NumberOfPoints=\"300\""),
        "{}",
        &vtp[..300.min(vtp.len())]
    );
    for name in [
        "id",
        "radius",
        "velocity",
        "angular_velocity",
        "force",
        "material",
    ] {
        assert!(vtp.contains(&format!("Name=\"{name}\"")), "missing {name}");
    }
    // the floor goes with every frame, as two triangles, in its own collection
    let walls = std::fs::read_to_string(out.join("walls.pvd")).expect("walls.pvd");
    assert_eq!(walls.matches("<DataSet").count(), 5, "{walls}");
    assert!(walls.contains("file=\"walls_0000002000.vtp\""), "{walls}");
    let w = std::fs::read_to_string(out.join("walls_0000002000.vtp")).expect("walls vtp");
    assert!(w.contains("NumberOfPolys=\"2\"") && w.contains("NumberOfPoints=\"6\""));
    assert!(w.contains("Name=\"wall\"") && w.contains("Name=\"wall_force\""));
}

#[test]
fn resumed_run_matches_the_uninterrupted_run_bit_for_bit() {
    let dir = TempDir::new("resume");
    let scene = dir.write("spheres.toml", FALLING_SPHERES);
    let (full, resumed) = (dir.path().join("full"), dir.path().join("resumed"));
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        full.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let half = full.join("checkpoint_0000001000.ckpt");
    assert!(half.exists(), "half-way checkpoint missing");
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        resumed.as_os_str(),
        "--resume".as_ref(),
        half.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let a = std::fs::read(full.join("final.ckpt")).expect("final full");
    let b = std::fs::read(resumed.join("final.ckpt")).expect("final resumed");
    assert!(a == b, "final checkpoints differ after resume");
    let csv_full = std::fs::read_to_string(full.join("energy.csv")).expect("csv full");
    let csv_res = std::fs::read_to_string(resumed.join("energy.csv")).expect("csv resumed");
    // the resumed series starts at the checkpoint and matches the tail of the full one
    assert!(csv_res.lines().count() > 2);
    let tail: Vec<&str> = csv_full.lines().skip(11).collect();
    let res: Vec<&str> = csv_res.lines().skip(1).collect();
    assert_eq!(tail, res);

    // resuming in place keeps the rows before the checkpoint: the file equals the full run's
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        full.as_os_str(),
        "--resume".as_ref(),
        half.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let again = std::fs::read_to_string(full.join("energy.csv")).expect("csv again");
    assert_eq!(again, csv_full);
    let pvd = std::fs::read_to_string(full.join("particles.pvd")).expect("pvd");
    assert_eq!(pvd.matches("<DataSet").count(), 5, "{pvd}");
}

#[test]
fn checkpoint_of_another_scene_is_refused() {
    let dir = TempDir::new("foreign-ckpt");
    let spheres = dir.write("spheres.toml", FALLING_SPHERES);
    let reseeded = dir.write(
        "reseeded.toml",
        &FALLING_SPHERES.replace("seed = 3", "seed = 4"),
    );
    let discs = dir.write("discs.toml", &two_disc_scene());
    let run = |scene: &Path, out: &str, resume: Option<&Path>| {
        let out = dir.path().join(out);
        let mut args = vec![
            "run".as_ref(),
            scene.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ];
        if let Some(r) = resume {
            args.push("--resume".as_ref());
            args.push(r.as_os_str());
        }
        demeter(&args)
    };
    let o = run(&discs, "discs", None);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let o = run(&spheres, "spheres", None);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    // same dimension and particle count, different scene text
    let ckpt = dir.path().join("spheres").join("final.ckpt");
    let o = run(&reseeded, "reseeded", Some(&ckpt));
    assert_one_line_error(&o, &["final.ckpt", "another scene"]);
    // another dimension
    let ckpt = dir.path().join("discs").join("final.ckpt");
    let o = run(&spheres, "spheres2", Some(&ckpt));
    assert_one_line_error(&o, &["final.ckpt"]);
}

/// Runs a shipped scene from the CLI into `dir` and returns its energy.csv as (header, rows).
fn run_shipped(dir: &TempDir, scene: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let out = dir.path().join(scene);
    let o = demeter(&[
        "run".as_ref(),
        repo(&format!("scenes/{scene}.toml")).as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    assert!(o.status.success(), "{scene}: {}", stderr(&o));
    let text = std::fs::read_to_string(out.join("energy.csv")).expect("energy.csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (header, rows)
}

/// The column `name` of a CSV from [`run_shipped`].
fn column(h: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    let k = h
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {h:?}"));
    rows.iter().map(|r| r[k]).collect()
}

#[test]
fn dry_declines_run_out_and_the_steeper_one_runs_farther() {
    let dir = TempDir::new("declines");
    let mut mean_at = Vec::new();
    for scene in ["dry_decline_20", "dry_decline_30"] {
        let (h, rows) = run_shipped(&dir, scene);
        let mean = column(&h, &rows, "mean_x_m");
        let front = column(&h, &rows, "front_x_m");
        // at 0.3 s (row 30 of a 0.01 s series), before grains reach the chute's end
        let (m0, m1, f1) = (mean[0], mean[30], front[30]);
        eprintln!("{scene}: mean x {m0:.4} → {m1:.4} m, front {f1:.4} m at 0.3 s");
        assert!(
            m1 > m0 + 0.02,
            "{scene}: the block must run out ({m0} → {m1})"
        );
        assert!(
            front.windows(2).take(30).all(|w| w[1] >= w[0] - 1e-3),
            "{scene}: the front retreats"
        );
        mean_at.push(m1 - m0);
    }
    // steeper: faster (sliding acceleration g(sinθ − μ cosθ) is 1.5 vs 3.2 m/s²)
    assert!(mean_at[1] > 1.3 * mean_at[0], "{mean_at:?}");
}

#[test]
fn every_shipped_scene_passes_check_and_wet_ones_report_their_adhesion() {
    let mut names: Vec<PathBuf> = std::fs::read_dir(repo("scenes"))
        .expect("scenes folder")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.iter().any(|p| p.ends_with("wet_decline_30.toml")));
    for path in &names {
        let o = demeter(&["check".as_ref(), path.as_os_str()]);
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        let wet = path
            .file_name()
            .is_some_and(|n| n.to_string_lossy().starts_with("wet_"));
        assert_eq!(
            stdout(&o).contains("adhesion:"),
            wet,
            "{}: the adhesion line belongs to the wet scenes only",
            path.display()
        );
    }
    eprintln!("checked {} shipped scenes", names.len());
}

#[test]
fn wet_declines_hold_back_where_the_dry_ones_run_out_and_keep_their_liquid() {
    let dir = TempDir::new("wet-declines");
    for angle in ["20", "30"] {
        let (hd, dry) = run_shipped(&dir, &format!("dry_decline_{angle}"));
        let (hw, wet) = run_shipped(&dir, &format!("wet_decline_{angle}"));
        let (dm, wm) = (column(&hd, &dry, "mean_x_m"), column(&hw, &wet, "mean_x_m"));
        let (df, wf) = (
            column(&hd, &dry, "front_x_m"),
            column(&hw, &wet, "front_x_m"),
        );
        let bridges = column(&hw, &wet, "liquid_bridges");
        let wall_bridges = column(&hw, &wet, "wall_bridges");
        let free = column(&hw, &wet, "free_liquid_m3");
        let held = column(&hw, &wet, "bridge_liquid_m3");
        // at 0.3 s (row 30), before the dry grains reach the chute's end
        let (d_run, w_run) = (dm[30] - dm[0], wm[30] - wm[0]);
        eprintln!(
            "{angle}°: mean x advance at 0.3 s dry {d_run:.4} m, wet {w_run:.4} m; front dry {:.4} m, wet {:.4} m; wet bridges {} + {} on walls",
            df[30], wf[30], bridges[30], wall_bridges[30]
        );
        assert!(w_run < 0.5 * d_run, "{angle}°: wet {w_run} vs dry {d_run}");
        assert!(bridges[30] > 100.0 && wall_bridges[30] > 10.0);
        // the liquid on the grains and in the bridges stays the initial liquid (no grain leaves)
        let total0 = free[0] + held[0];
        for (f, h) in free.iter().zip(&held) {
            assert!(
                (f + h - total0).abs() < 1e-12 * total0,
                "liquid {f} + {h} vs {total0}"
            );
        }
    }
}

#[test]
fn hopper_discharges_through_its_orifice_at_a_steady_rate() {
    let dir = TempDir::new("hopper");
    let (h, rows) = run_shipped(&dir, "hopper");
    let out = column(&h, &rows, "orifice_crossed_mass_kg");
    let n = column(&h, &rows, "particles_in_model");
    let count = column(&h, &rows, "orifice_crossed_count");
    eprintln!(
        "hopper: {} of {} grains out after 0.8 s; mass out at 0.3/0.4/0.5 s: {:.3e} {:.3e} {:.3e} kg",
        count.last().unwrap(),
        n[0],
        out[30],
        out[40],
        out[50]
    );
    // the ledger: in the model + out = initial, at every row
    for (a, b) in n.iter().zip(&count) {
        assert_eq!(a + b, n[0]);
    }
    // steady (Beverloo) regime between 0.3 s and 0.5 s: equal mass in equal times within 25 %
    let (r1, r2) = (out[40] - out[30], out[50] - out[40]);
    assert!(
        r1 > 0.0 && r2 > 0.0 && (r1 - r2).abs() < 0.25 * r1.max(r2),
        "{r1} {r2}"
    );
}

#[test]
fn l_box_and_funnel_scene_carries_the_grains_through_the_funnel() {
    let dir = TempDir::new("lbox");
    let (h, rows) = run_shipped(&dir, "l_box_funnel");
    let through = column(&h, &rows, "funnel_out_crossed_count");
    let deleted = column(&h, &rows, "floor_below_deleted_count");
    let front = column(&h, &rows, "front_x_m");
    eprintln!(
        "l-box: {} through the funnel, {} missed it; front reached {:.3} m",
        through.last().unwrap(),
        deleted.last().unwrap(),
        front.iter().cloned().fold(0.0, f64::max)
    );
    assert!(
        front.iter().cloned().fold(0.0, f64::max) > 0.12,
        "the grains must leave the leg"
    );
    assert!(
        *through.last().unwrap() > 400.0,
        "most grains drain through the funnel"
    );
}

#[test]
fn fault_motion_scene_moves_the_hanging_wall_under_the_layer() {
    let dir = TempDir::new("fault");
    let (h, rows) = run_shipped(&dir, "fault_motion");
    let fy = column(&h, &rows, "hanging_wall_fy_N");
    let pe = column(&h, &rows, "potential_energy_J");
    // the layer presses on the block while it moves (rows every 0.01 s; motion 0.2–1.2 s)
    assert!(
        fy[60] < 0.0,
        "the layer must press on the hanging wall ({})",
        fy[60]
    );
    // the discs above the block (half of the 640, 0.51 g each) go down with it by up to
    // 17.3 mm: the layer loses potential energy of the order of m g Δy ≈ 2.8e-2 J (less for
    // the wedge the footwall holds back, more where the square lattice collapses into the
    // opening gap); a block that did not move would leave it unchanged
    let drop = pe[20] - pe[120];
    let full = 320.0 * std::f64::consts::PI * 0.0025f64.powi(2) * 0.01 * 2600.0 * 9.81 * 0.01732;
    eprintln!(
        "fault: layer's potential energy fell by {drop:.4e} J while the block moved (all discs above it moving with it: {full:.4e} J)"
    );
    assert!(drop > 0.3 * full && drop < 3.0 * full, "{drop} vs {full}");
    // nothing happens before the block moves (settled at 0.1–0.2 s)
    assert!(
        (pe[10] - pe[20]).abs() < 0.05 * full,
        "{} {}",
        pe[10],
        pe[20]
    );
}

#[test]
fn pear_drop_scene_bruises_the_dropped_pear_and_not_the_resting_ones() {
    let dir = TempDir::new("pear_drop");
    let (h, rows) = run_shipped(&dir, "pear_drop");
    let share = column(&h, &rows, "bruised_share");
    let belt = column(&h, &rows, "belt_Fz_N");
    let text = std::fs::read_to_string(dir.path().join("pear_drop").join("bruise.csv"))
        .expect("bruise.csv");
    eprintln!("{text}");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "fruit,impacts,absorbed_energy_J,bruise_volume_m3,peak_force_N,peak_pressure_Pa,significant"
    );
    assert_eq!(lines.len(), 4, "three pears");
    let field = |l: &str, k: usize| {
        l.split(',')
            .nth(k)
            .and_then(|x| x.parse::<f64>().ok())
            .expect("number")
    };
    // the dropped pear (clump 2) takes a 0.5 m fall: a bruise above 500 mm³; the two resting
    // pears only settle and get knocked
    assert!(
        lines[3].starts_with("clump 2") && lines[3].ends_with(",1"),
        "{}",
        lines[3]
    );
    assert!(field(lines[3], 3) > 5e-7 && field(lines[3], 4) > 300.0);
    for l in &lines[1..3] {
        assert!(l.ends_with(",0"), "{l}");
    }
    assert!((share.last().copied().unwrap_or(0.0) - 1.0 / 3.0).abs() < 1e-12);
    // before the drop lands (0.32 s) the belt carries the two resting pears (0.214 kg each):
    // mean down-force on the belt body over 0.2–0.3 s (rows every 2 ms)
    let mean = belt[100..150].iter().sum::<f64>() / 50.0;
    eprintln!("belt carries {:.3} N before the drop", -mean);
    assert!((-mean - 4.2).abs() < 0.3, "belt force {mean}");
}

#[test]
fn apple_bin_scene_fills_the_bin_and_reports_the_bruised_share() {
    let dir = TempDir::new("apple_bin");
    let (h, rows) = run_shipped(&dir, "apple_bin");
    let share = *column(&h, &rows, "bruised_share").last().expect("rows");
    let bin = *column(&h, &rows, "bin_Fz_N").last().expect("rows");
    let weight = 24.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.04f64.powi(3) * 840.0 * 9.81;
    eprintln!(
        "apple bin: bruised share {share:.3}; bin carries {:.2} N of {weight:.2} N",
        -bin
    );
    assert!(share > 0.0 && share < 1.0, "share {share}");
    assert!(
        -bin > 0.9 * weight,
        "the apples must end in the bin ({bin} N)"
    );
    let text = std::fs::read_to_string(dir.path().join("apple_bin").join("bruise.csv"))
        .expect("bruise.csv");
    assert_eq!(text.lines().count(), 25, "one row per apple");
}

#[test]
fn conveyor_transfer_scene_moves_material_over_the_transfer_and_loads_the_chute() {
    let dir = TempDir::new("conveyor");
    let (h, rows) = run_shipped(&dir, "conveyor_transfer");
    let crossed = column(&h, &rows, "transfer_crossed_mass_kg");
    let chute = column(&h, &rows, "chute_Fz_N");
    let pulley = column(&h, &rows, "head_pulley_Ty_Nm");
    let last = *crossed.last().expect("rows");
    eprintln!("conveyor: {last:.3} kg over the transfer in 3 s");
    assert!(last > 1.2 && last < 2.0, "{last} kg");
    assert!(
        chute.iter().any(|&f| f < -0.5),
        "the throw must hit the chute"
    );
    assert!(pulley.iter().all(|t| t.is_finite()));
}

/// A bed of 150 glass beads settling in a box at a step far below the critical one: the scene
/// `study advise` is tested on (0.03 s, a few seconds for the whole study).
const ADVISE_SCENE: &str = r#"# a small bed of glass beads settling in a box
[simulation]
duration = 0.03
dt = 2.0e-6   # s: far below the critical step
gravity = [0.0, 0.0, -9.81]
seed = 3

[contact]
normal = "hertz"

[[materials]]
name = "glass"
youngs_modulus = 1.0e8
density = 2500.0
restitution = 0.5
friction = 0.5

[[particles]]
kind = "random"
material = "glass"
count = 150
radius = 0.001
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.02]

[[walls]]
kind = "box"
name = "box"
material = "glass"
min = [0.0, 0.0, 0.0]
max = [0.012, 0.012, 0.03]
"#;

/// The rows of a CSV file as maps from column name to cell.
fn csv_rows(path: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

#[test]
fn advised_scene_passes_check_and_its_run_reproduces_the_reported_error_under_the_tolerance() {
    use demeter::study::{advise, scene_study};
    let dir = TempDir::new("advise");
    let scene = dir.write("bed.toml", ADVISE_SCENE);
    let out = dir.path().join("evidence");
    // in another folder than the scene: relative paths would be rebased
    let advised = dir.path().join("advised").join("bed_advised.toml");
    let tol = 0.05;
    let o = demeter(&[
        "study".as_ref(),
        "advise".as_ref(),
        scene.as_os_str(),
        "--tol".as_ref(),
        "0.05".as_ref(),
        "--fractions".as_ref(),
        "0.3,1.0".as_ref(),
        "--threads".as_ref(),
        "2".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--write".as_ref(),
        advised.as_os_str(),
    ]);
    let text = stdout(&o);
    eprintln!("{text}");
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    for needle in [
        "reference: velocity_verlet at 0.05 of the critical step",
        "scene as written: velocity_verlet at dt = 2.0000e-6 s",
        "softening: tried",
        "coarse graining: not tried: 150 particles",
        "24 variants",
        "limiting",
        "advice: ",
    ] {
        assert!(text.contains(needle), "the report lacks {needle:?}");
    }
    // the evidence: the table (reference, as written, 24 variants), the values behind it, the
    // chart with its tolerance line
    let table = csv_rows(&out.join("advice.csv"));
    assert_eq!(table.len(), 2 + 24);
    let png = std::fs::read(out.join("advice.png")).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(out.join("advice.svg")).expect("svg");
    assert!(svg.contains("<svg") && svg.contains("tolerance 0.05") && svg.contains("advice ("));

    let advised_text = std::fs::read_to_string(&advised).expect("advised scene written");
    assert!(advised_text.starts_with("# Advised by `demeter study advise`"));
    assert!(
        advised_text.contains("# advised: was 2.0e-6"),
        "{advised_text}"
    );
    assert!(
        advised_text.contains("# a small bed of glass beads"),
        "comments kept"
    );
    let c = demeter(&["check".as_ref(), advised.as_os_str()]);
    assert!(c.status.success(), "check refused it: {}", stderr(&c));

    let pick: Vec<_> = table.iter().filter(|r| r["advised"] == "1").collect();
    assert_eq!(pick.len(), 1, "one advice");
    let reported: f64 = pick[0]["error"].parse().expect("error");
    let speed_up: f64 = pick[0]["speed_up"].parse().expect("speed-up");
    let reference = reference_observables(&out);
    // run the advised scene as `demeter run` would build it, measure it as the study does
    let s = demeter::scene::Scene::load(&advised).expect("loads");
    let m = scene_study::measure(&s, s.file.simulation.duration).expect("runs");
    assert!(m.failure.is_none(), "{:?}", m.failure);
    let (error, limiting) = advise::error_against(&m.observables, &reference, &[]).expect("error");
    eprintln!(
        "advised {}: rerun error {error:.6e} ({limiting}), reported {reported:.6e}, {speed_up:.1}× faster",
        pick[0]["label"]
    );
    assert!(
        (error - reported).abs() <= 1e-12 * reported.abs(),
        "rerun {error} vs reported {reported}"
    );
    assert!(error < tol);
    assert!(
        speed_up > 1.0,
        "the advice is slower than the scene as written"
    );
}

#[test]
fn advise_without_a_variant_under_the_tolerance_exits_2_and_still_writes_the_evidence() {
    let dir = TempDir::new("advise-none");
    let scene = dir.write("bed.toml", ADVISE_SCENE);
    let out = dir.path().join("evidence");
    let o = demeter(&[
        "study".as_ref(),
        "advise".as_ref(),
        scene.as_os_str(),
        "--tol".as_ref(),
        "1e-9".as_ref(),
        "--fractions".as_ref(),
        "1.0".as_ref(),
        "--soften".as_ref(),
        "no".as_ref(),
        "--duration".as_ref(),
        "0.01".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--write".as_ref(),
        dir.path().join("never.toml").as_os_str(),
    ]);
    assert_one_line_error(&o, &["no variant keeps the error under 1e-9"]);
    assert!(stdout(&o).contains("softening: not tried (--soften no)"));
    assert!(out.join("advice.csv").exists() && out.join("advice.svg").exists());
    assert!(!dir.path().join("never.toml").exists());
}

/// FALLING_SPHERES, 5000 steps, with outputs every few steps: csv every 10 steps, VTK every
/// 50, checkpoints every 100 (the newest three kept).
fn frequent_outputs() -> String {
    FALLING_SPHERES.replace("duration = 0.02", "duration = 0.05").replace(
        "csv_interval = 0.001\ncheckpoint_interval = 0.01\nvtk_interval = 0.005",
        "csv_interval = 0.0001\ncheckpoint_interval = 0.001\nvtk_interval = 0.0005\nkeep_last = 3",
    )
}

/// `demeter run SCENE --out OUT EXTRA…`.
fn run_into(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ];
    args.extend(extra.iter().map(|a| std::ffi::OsStr::new(*a)));
    demeter(&args)
}

/// The files of a run folder that an uninterrupted run and a killed-and-resumed one must share
/// byte for byte: energy.csv, the collections, every frame and the final checkpoint.
fn run_files(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .expect("run folder")
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            let keep = name == "energy.csv"
                || name == "final.ckpt"
                || name.ends_with(".pvd")
                || name.ends_with(".vtp");
            keep.then(|| (name, std::fs::read(e.path()).expect("read output")))
        })
        .collect()
}

#[test]
fn twenty_kills_at_random_moments_each_resume_to_the_uninterrupted_outputs() {
    let dir = TempDir::new("kill");
    let text = frequent_outputs();
    assert!(text.contains("keep_last = 3"), "scene template changed");
    let scene = dir.write("spheres.toml", &text);
    let reference = dir.path().join("reference");
    let t0 = std::time::Instant::now();
    let o = run_into(&scene, &reference, &["--quiet"]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    // a second run times the warm case (the first one pays for cold caches)
    let t1 = std::time::Instant::now();
    let again = dir.path().join("again");
    let o = run_into(&scene, &again, &["--quiet"]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let full = t1.elapsed().min(t1 - t0);
    let want = run_files(&reference);
    assert!(run_files(&again) == want, "two uninterrupted runs differ");
    assert!(want.len() > 40, "{} output files", want.len());
    // keep_last: the three newest periodic checkpoints and the final one
    let ckpts: Vec<String> = std::fs::read_dir(&reference)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().into_string().unwrap())
        .filter(|n| n.ends_with(".ckpt"))
        .collect();
    assert_eq!(ckpts.len(), 4, "{ckpts:?}");
    for n in [
        "checkpoint_0000004900",
        "checkpoint_0000004800",
        "checkpoint_0000004700",
    ] {
        assert!(ckpts.contains(&format!("{n}.ckpt")), "{ckpts:?}");
    }

    // kill moments spread over the whole run, from a fixed seed: after a random number of
    // frames (0–95 of 101, read from the collection), plus a random 0–10 ms, so that the
    // moments follow the run's progress however loaded the machine is
    let mut x: u64 = 0x2545F4914F6CDD1D;
    let mut resumed_from_checkpoint = 0;
    let mut finished_before_kill = 0;
    for trial in 0..20 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let frames_before = (x % 96) as usize;
        let extra = std::time::Duration::from_micros((x >> 32) % 10_000);
        let out = dir.path().join(format!("killed{trial}"));
        let mut child = std::process::Command::new(BIN)
            .args([
                "run".as_ref(),
                scene.as_os_str(),
                "--out".as_ref(),
                out.as_os_str(),
            ])
            .arg("--quiet")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .expect("start the run");
        let pvd = out.join("particles.pvd");
        let listed = || std::fs::read_to_string(&pvd).map_or(0, |s| s.matches("<DataSet").count());
        let waited = std::time::Instant::now();
        while listed() < frames_before && waited.elapsed() < 20 * full {
            std::thread::sleep(std::time::Duration::from_micros(500));
        }
        std::thread::sleep(extra);
        let at = waited.elapsed();
        // SIGKILL: no chance to flush or clean up
        let _ = child.kill();
        let _ = child.wait();
        if out.join("final.ckpt").exists() {
            finished_before_kill += 1;
        }
        let o = run_into(&scene, &out, &["--resume", "latest"]);
        assert!(o.status.success(), "trial {trial}: stderr: {}", stderr(&o));
        if stdout(&o).contains("resumed from") {
            resumed_from_checkpoint += 1;
        }
        let got = run_files(&out);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            want.keys().collect::<Vec<_>>(),
            "trial {trial} (killed after {at:?}): other files"
        );
        for (name, bytes) in &want {
            assert!(
                got[name] == *bytes,
                "trial {trial} (killed after {at:?}): {name} differs from the uninterrupted run"
            );
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    eprintln!(
        "uninterrupted run {full:?}; of 20 kills {resumed_from_checkpoint} resumed from a checkpoint, {finished_before_kill} came after the run had ended"
    );
    // most kills land after the first checkpoint (a tenth of the run) and before the end
    assert!(
        finished_before_kill <= 5,
        "{finished_before_kill} of 20 kills after the end"
    );
    assert!(
        resumed_from_checkpoint >= 5,
        "{resumed_from_checkpoint} of 20 resumed from a checkpoint"
    );
}

#[test]
fn a_torn_last_row_of_energy_csv_is_dropped_on_resume() {
    let dir = TempDir::new("torn");
    let scene = dir.write("spheres.toml", &frequent_outputs());
    let out = dir.path().join("run");
    let run = |resume: Option<&str>| match resume {
        Some(r) => run_into(&scene, &out, &["--quiet", "--resume", r]),
        None => run_into(&scene, &out, &["--quiet"]),
    };
    let o = run(None);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("energy.csv")).unwrap();
    // as a run killed while writing row 4950 would leave it: the checkpoint of step 4900 is the
    // newest, and the last row is cut in the middle of a number
    std::fs::remove_file(out.join("final.ckpt")).unwrap();
    let cut = csv.find("\n0.0495").expect("row at 0.0495 s") + 12;
    std::fs::write(out.join("energy.csv"), &csv[..cut]).unwrap();
    let o = run(Some("latest"));
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("energy.csv")).unwrap(),
        csv
    );
}

#[test]
fn endless_inputs_on_the_command_line_are_refused_with_the_file_and_reason() {
    let dir = TempDir::new("endless");
    let scene = dir.write("spheres.toml", FALLING_SPHERES);
    let zero_scene = dir.path().join("zero.toml");
    std::os::unix::fs::symlink("/dev/zero", &zero_scene).unwrap();
    let o = demeter(&["check".as_ref(), zero_scene.as_os_str()]);
    assert_one_line_error(&o, &["zero.toml", "not a regular file"]);
    let out = dir.path().join("out");
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--resume".as_ref(),
        "/dev/zero".as_ref(),
    ]);
    assert_one_line_error(&o, &["/dev/zero", "not a regular file"]);
    let o = demeter(&["bench".as_ref(), "--cache".as_ref(), "/dev/zero".as_ref()]);
    assert_one_line_error(&o, &["/dev/zero", "not a regular file"]);
}

#[test]
fn absurd_counts_and_paths_on_the_command_line_are_refused_with_the_reason() {
    let dir = TempDir::new("absurd");
    let scene = dir.write("spheres.toml", FALLING_SPHERES);
    for t in ["0", "100000"] {
        let o = demeter(&[
            "bench".as_ref(),
            "--scene".as_ref(),
            scene.as_os_str(),
            "--threads".as_ref(),
            t.as_ref(),
            "--steps".as_ref(),
            "10".as_ref(),
        ]);
        assert_one_line_error(&o, &["--threads", t]);
    }
    // a billion spheres: refused before any allocation, not aborted by one
    let cache = dir.path().join("bed.ckpt");
    let o = demeter(&[
        "bench".as_ref(),
        "--n".as_ref(),
        "1000000000".as_ref(),
        "--cache".as_ref(),
        cache.as_os_str(),
    ]);
    assert_one_line_error(&o, &["--n 1000000000", "GiB"]);
    // an output folder that is a file
    let afile = dir.write("afile", "not a folder");
    let o = demeter(&[
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        afile.as_os_str(),
    ]);
    assert_one_line_error(&o, &["afile", "not a folder"]);
}

/// `scenes/silo/fill.toml` and `discharge.toml` at reduced size (300 grains), edited as text.
fn silo_scene(name: &str, edits: &[(&str, &str)]) -> String {
    let mut text =
        std::fs::read_to_string(repo(&format!("scenes/silo/{name}.toml"))).expect("silo scene");
    for (from, to) in edits {
        assert!(text.contains(from), "{name}.toml: no `{from}` to edit");
        text = text.replacen(from, to, 1);
    }
    text
}

#[test]
fn silo_fill_then_discharge_from_its_state_runs_from_the_cli() {
    let dir = TempDir::new("silo");
    let fill = dir.write(
        "fill.toml",
        &silo_scene(
            "fill",
            &[
                ("count = 1500", "count = 300"),
                ("min_time = 0.5", "min_time = 0.15"),
                ("vtk_interval = 0.05\n", ""),
            ],
        ),
    );
    let fill_out = dir.path().join("fill");
    let o = demeter(&[
        "run".as_ref(),
        fill.as_os_str(),
        "--out".as_ref(),
        fill_out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    // the fill ends on its kinetic-energy condition, long before its 2 s duration
    assert!(out.contains("stopped by: kinetic energy"), "{out}");
    let ckpt = fill_out.join("final.ckpt");
    assert!(ckpt.exists());
    let discharge = dir.write(
        "discharge.toml",
        &silo_scene(
            "discharge",
            &[
                ("crossed_mass = 0.15 ", "crossed_mass = 0.005 "),
                ("vtk_interval = 0.05\n", ""),
            ],
        ),
    );
    let dis_out = dir.path().join("discharge");
    let o = demeter(&[
        "run".as_ref(),
        discharge.as_os_str(),
        "--from".as_ref(),
        ckpt.as_os_str(),
        "--out".as_ref(),
        dis_out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("state: 300 particles"), "{out}");
    // the floor changed from a plane to a disc with an orifice: its contacts are dropped and
    // reported; the silo wall keeps its history
    let err = stderr(&o);
    assert!(err.contains("were dropped"), "{err}");
    let line = out
        .lines()
        .find(|l| l.starts_with("state:"))
        .expect("state line");
    assert!(!line.contains(" 0 particle–wall"), "{line}");
    assert!(
        out.contains("stopped by: ") && out.contains("through plane \"orifice\""),
        "{out}"
    );
    // check reports the same hand-over for the scene's own `file` key
    let with_file = dir.write(
        "discharge_file.toml",
        &silo_scene(
            "discharge",
            &[(
                "file = \"../../out/silo_fill/final.ckpt\"",
                &format!("file = \"{}\"", ckpt.display()),
            )],
        ),
    );
    let o = demeter(&["check".as_ref(), with_file.as_os_str()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("state: 300 particles"),
        "{}",
        stdout(&o)
    );
}

/// A particle's start position [m], velocity [m/s], spin [rad/s] and radius [m].
type Drift = ([f64; 3], [f64; 3], [f64; 3], f64);

/// A wall-less scene of two particles with known velocities and spins and no gravity.
fn drift_scene(dim: u8) -> String {
    let (g, e) = if dim == 3 {
        (
            "[0.0, 0.0, 0.0]",
            r#"{ position = [0.0, 0.0, 0.0], radius = 0.01, velocity = [1.0, -2.0, 0.5], angular_velocity = [3.0, 0.0, -1.0] },
  { position = [0.5, 0.5, 0.5], radius = 0.02, velocity = [0.0, 0.25, 0.0], angular_velocity = [0.0, 2.0, 0.0] }"#,
        )
    } else {
        (
            "[0.0, 0.0]",
            r#"{ position = [0.0, 0.0], radius = 0.01, velocity = [1.0, -2.0], angular_velocity = [3.0] },
  { position = [0.5, 0.5], radius = 0.02, velocity = [0.0, 0.25], angular_velocity = [-1.0] }"#,
        )
    };
    format!(
        r#"
[simulation]
dimension = {dim}
duration = 0.01
dt = 1.0e-3
integrator = "velocity_verlet"
gravity = {g}

[contact]
normal = "linear"
kn = 1000.0
ks = 800.0

[[materials]]
name = "bead"
density = 1000.0
restitution = 0.5
friction = 0.5

[[particles]]
kind = "list"
material = "bead"
entries = [
  {e},
]
"#
    )
}

#[test]
fn export_writes_a_checkpoint_as_csv_and_vtk() {
    let dir = TempDir::new("export");
    for dim in [3u8, 2] {
        let scene = dir.write(&format!("drift{dim}.toml"), &drift_scene(dim));
        let out = dir.path().join(format!("run{dim}"));
        let o = demeter(&[
            "run".as_ref(),
            scene.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let csv = dir.path().join(format!("state{dim}.csv"));
        let vtp = dir.path().join(format!("state{dim}.vtp"));
        let o = demeter(&[
            "export".as_ref(),
            out.join("final.ckpt").as_os_str(),
            "--csv".as_ref(),
            csv.as_os_str(),
            "--vtk".as_ref(),
            vtp.as_os_str(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stdout(&o).contains("exported 2 particles"),
            "{}",
            stdout(&o)
        );
        let text = std::fs::read_to_string(&csv).expect("csv");
        let mut lines = text.lines();
        assert_eq!(
            lines.next(),
            Some(
                "id,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,wx_rad_s,wy_rad_s,wz_rad_s,radius_m,mass_kg,material"
            )
        );
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), 2);
        let t = 0.01;
        // (x0, v, ω, radius) of each particle in 3-D components; a free particle drifts
        let want: [Drift; 2] = if dim == 3 {
            [
                ([0.0; 3], [1.0, -2.0, 0.5], [3.0, 0.0, -1.0], 0.01),
                ([0.5; 3], [0.0, 0.25, 0.0], [0.0, 2.0, 0.0], 0.02),
            ]
        } else {
            [
                ([0.0; 3], [1.0, -2.0, 0.0], [0.0, 0.0, 3.0], 0.01),
                ([0.5, 0.5, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, -1.0], 0.02),
            ]
        };
        for (row, (x0, v, w, r)) in rows.iter().zip(want) {
            assert_eq!(row.len(), 13, "{row:?}");
            let num = |k: usize| row[k].parse::<f64>().expect("number");
            for k in 0..3 {
                assert!((num(1 + k) - (x0[k] + v[k] * t)).abs() < 1e-12, "{row:?}");
                assert_eq!(num(4 + k), v[k], "{row:?}");
                assert_eq!(num(7 + k), w[k], "{row:?}");
            }
            assert_eq!(num(10), r);
            assert!(num(11) > 0.0);
            assert_eq!(row[12], "bead");
        }
        assert_eq!((rows[0][0], rows[1][0]), ("0", "1"));
        let vtk = std::fs::read_to_string(&vtp).expect("vtp");
        assert!(vtk.contains("NumberOfPoints=\"2\""), "{vtk}");
        assert!(vtk.contains("angular_velocity") && vtk.contains("radius"));
    }
    // a file that is not a checkpoint: one line naming it
    let bad = dir.write("bad.ckpt", "not a checkpoint");
    let o = demeter(&[
        "export".as_ref(),
        bad.as_os_str(),
        "--csv".as_ref(),
        dir.path().join("x.csv").as_os_str(),
    ]);
    assert_one_line_error(&o, &["bad.ckpt", "checkpoint"]);
}

/// `mpirun -np 2 demeter run` (feature `mpi`, Open MPI's `mpirun` on the PATH).
#[cfg(feature = "mpi")]
mod mpi;

/// A build without the `mpi` feature started by `mpirun -np 2` refuses to run two copies.
#[cfg(not(feature = "mpi"))]
#[test]
fn a_build_without_mpi_started_as_several_processes_refuses_with_the_fix() {
    let o = Command::new(BIN)
        .args(["run", "--quiet"])
        .env("OMPI_COMM_WORLD_SIZE", "2")
        .env("OMPI_COMM_WORLD_RANK", "0")
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("built without MPI") && err.contains("--features mpi"),
        "{err}"
    );
}

/// A bed of 1 152 glass beads resting as a cubic lattice in a box (a bulk: coarse graining
/// applies): [`ADVISE_SCENE`] with its random 150 beads replaced; the observable is the box's
/// load, the beads' weight.
fn advise_bulk() -> String {
    let t = ADVISE_SCENE.replace(
        "# a small bed of glass beads settling in a box",
        "# a lattice of glass beads resting in a box",
    );
    let t = t.replace("duration = 0.03", "duration = 0.02");
    let t = t.replace(
        "kind = \"random\"\nmaterial = \"glass\"\ncount = 150\nradius = 0.001\nmin = [0.0, 0.0, 0.0]\nmax = [0.012, 0.012, 0.02]",
        "kind = \"lattice\"\nmaterial = \"glass\"\nradius = 0.001\norigin = [0.001, 0.001, 0.001]\ncount = [12, 12, 8]",
    );
    let t = t.replace("max = [0.012, 0.012, 0.03]", "max = [0.024, 0.024, 0.03]");
    assert!(
        t.contains("count = [12, 12, 8]") && t.contains("0.024, 0.024"),
        "{t}"
    );
    t
}

/// The reference run's observables of an advice study's `observables.csv` in `out`.
fn reference_observables(out: &Path) -> Vec<(String, f64)> {
    csv_rows(&out.join("observables.csv"))
        .into_iter()
        .filter(|r| r["kind"] == "reference")
        .map(|r| {
            (
                r["observable"].clone(),
                r["measured"].parse().expect("value"),
            )
        })
        .collect()
}

/// `study advise` tries coarse graining on a bulk scene: the beads twice as large (8× fewer)
/// carry the same load, so a coarse-grained variant is under the tolerance and, costing about
/// K⁻⁴, is the advice; the advised file sets `[coarse_graining] factor = 2.0` (the rest of the
/// scene still written for the real beads), passes `check`, and its run reproduces the
/// reported error bit for bit. The small 150-bead bed of the other advise tests is left alone,
/// and says why.
#[test]
fn advise_proposes_coarse_graining_for_a_bulk_and_its_advised_file_reproduces_the_error() {
    use demeter::study::{advise, scene_study};
    let dir = TempDir::new("advise-coarse");
    let scene = dir.write("bulk.toml", &advise_bulk());
    let out = dir.path().join("evidence");
    let advised = dir.path().join("bulk_advised.toml");
    let o = demeter(&[
        "study".as_ref(),
        "advise".as_ref(),
        scene.as_os_str(),
        "--tol".as_ref(),
        "0.05".as_ref(),
        "--fractions".as_ref(),
        "0.3,1.0".as_ref(),
        "--soften".as_ref(),
        "no".as_ref(),
        "--coarse-factors".as_ref(),
        "2".as_ref(),
        "--threads".as_ref(),
        "2".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
        "--write".as_ref(),
        advised.as_os_str(),
    ]);
    let text = stdout(&o);
    eprintln!("{text}");
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    assert!(text.contains("coarse graining: tried K × 2"), "{text}");
    assert!(
        text.contains("12 variants"),
        "8 as before and 4 coarse-grained"
    );
    let table = csv_rows(&out.join("advice.csv"));
    let pick: Vec<_> = table.iter().filter(|r| r["advised"] == "1").collect();
    assert_eq!(pick.len(), 1, "one advice");
    assert_eq!(
        pick[0]["coarse"], "2e0",
        "the advice is coarse-grained: {:?}",
        pick[0]
    );
    let reported: f64 = pick[0]["error"].parse().expect("error");
    let advised_text = std::fs::read_to_string(&advised).expect("advised scene written");
    assert!(
        advised_text.contains("[coarse_graining]") && advised_text.contains("factor = 2.0"),
        "{advised_text}"
    );
    assert!(
        advised_text.contains("count = [12, 12, 8]"),
        "still the real beads"
    );
    let c = demeter(&["check".as_ref(), advised.as_os_str()]);
    assert!(c.status.success(), "check refused it: {}", stderr(&c));
    assert!(stdout(&c).contains("coarse graining: factor K = 2"));
    let reference = reference_observables(&out);
    let s = demeter::scene::Scene::load(&advised).expect("loads");
    let m = scene_study::measure(&s, s.file.simulation.duration).expect("runs");
    let (error, _) = advise::error_against(&m.observables, &reference, &[]).expect("error");
    eprintln!(
        "advised {}: rerun error {error:.6e}, reported {reported:.6e}, {} particle-steps",
        pick[0]["label"], m.particle_steps
    );
    assert!(
        (error - reported).abs() <= 1e-12 * reported.abs(),
        "rerun {error} vs reported {reported}"
    );
    // the small bed: not a bulk
    let small = demeter::scene::Scene::from_str(ADVISE_SCENE, "bed.toml").expect("parses");
    let d = advise::coarse_allowed(&small, advise::SofteningChoice::Auto, &[2.0]);
    assert!(
        d.factors.is_empty() && d.reason.contains("stand for themselves"),
        "{}",
        d.reason
    );
    let forced = advise::coarse_allowed(&small, advise::SofteningChoice::Always, &[2.0]);
    assert_eq!(forced.factors, vec![2.0], "{}", forced.reason);
}

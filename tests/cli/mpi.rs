//! The decomposition under `mpirun` (issue 16): 2 ranks give the 1-rank `energy.csv` to
//! round-off, repeat it byte for byte, write VTK frames as `.pvtp` pieces, and a scene the
//! decomposition cannot split stops with one message and a non-zero exit on every rank.

use super::{BIN, TempDir};
use std::process::{Command, Output};

/// 1500 spheres falling into a box (the scene of `tests/tests/ranks.rs`), 400 steps, with
/// VTK frames.
fn pour() -> String {
    include_str!("../scenes/pour_box.toml").replace("duration = 1.0", "duration = 0.008")
        + "[output]\nvtk_interval = 0.004\n"
}

/// `mpirun -np <ranks> demeter <args>` (as root where CI runs as root; more ranks than
/// cores allowed).
fn mpirun(ranks: usize, args: &[&std::ffi::OsStr]) -> Output {
    let mut c = Command::new("mpirun");
    c.args(["--oversubscribe", "--allow-run-as-root", "-np"])
        .arg(ranks.to_string())
        .arg(BIN)
        .args(args)
        // Open MPI's root check, for the runtime it starts
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    c.output().expect("mpirun runs (Debian openmpi-bin)")
}

/// The numeric columns of `energy.csv` rows (time, kinetic, elastic, potential, total, then
/// the wall forces; the contact counts and front columns are left out: they are per rank).
fn energy_rows(dir: &std::path::Path) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(dir.join("energy.csv")).expect("energy.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let keep: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.contains("energy") || h.starts_with("time") || h.ends_with("_N"))
        .map(|(k, _)| k)
        .collect();
    assert!(keep.len() >= 5, "columns of {header:?}");
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            keep.iter()
                .map(|&k| v[k].parse().expect("a number"))
                .collect()
        })
        .collect()
}

fn run_in(dir: &TempDir, ranks: usize, name: &str) -> std::path::PathBuf {
    let scene = dir.write("pour.toml", &pour());
    let out = dir.path().join(name);
    let o = mpirun(
        ranks,
        &[
            "run".as_ref(),
            scene.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ],
    );
    assert!(
        o.status.success(),
        "{ranks} ranks: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

#[test]
fn two_mpi_ranks_write_the_one_rank_energy_series_to_round_off_and_repeat_it() {
    let dir = TempDir::new("mpi-pour");
    let one = energy_rows(&run_in(&dir, 1, "one"));
    let two_dir = run_in(&dir, 2, "two");
    let again_dir = run_in(&dir, 2, "again");
    let csv = |d: &std::path::Path| std::fs::read(d.join("energy.csv")).expect("csv");
    assert_eq!(
        csv(&two_dir),
        csv(&again_dir),
        "2 ranks twice: the same bytes"
    );
    let two = energy_rows(&two_dir);
    assert_eq!(one.len(), two.len(), "the same rows");
    // the tolerance of tests/tests/ranks.rs: the sums differ in order only (1e-16 per step)
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        for (c, (x, y)) in a.iter().zip(b).enumerate() {
            let scale = one.iter().map(|r| r[c].abs()).fold(1e-30, f64::max);
            assert!(
                (x - y).abs() / scale < 1e-9,
                "row {k} column {c}: {x} on 1 rank, {y} on 2"
            );
        }
    }
    assert!(
        !two_dir.join(".energy.rank1.csv").exists(),
        "rank 1 leaves nothing behind"
    );
    // the VTK series lists parallel frames whose two pieces hold every particle once
    let pvd = std::fs::read_to_string(two_dir.join("particles.pvd")).expect("particles.pvd");
    let frames: Vec<&str> = pvd
        .lines()
        .filter_map(|l| l.split("file=\"").nth(1)?.split('"').next())
        .collect();
    assert!(!frames.is_empty(), "frames listed: {pvd}");
    for f in &frames {
        assert!(f.ends_with(".pvtp"), "a parallel frame: {f}");
        let pvtp = std::fs::read_to_string(two_dir.join(f)).expect("the .pvtp");
        let pieces: Vec<&str> = pvtp
            .lines()
            .filter_map(|l| l.split("Source=\"").nth(1)?.split('"').next())
            .collect();
        assert_eq!(pieces.len(), 2, "{f}: two pieces");
        let points: usize = pieces
            .iter()
            .map(|p| {
                let text = std::fs::read_to_string(two_dir.join(p)).expect("a piece");
                text.split("NumberOfPoints=\"")
                    .nth(1)
                    .and_then(|t| t.split('"').next())
                    .and_then(|n| n.parse::<usize>().ok())
                    .expect("NumberOfPoints")
            })
            .sum();
        assert_eq!(points, 1500, "{f}: every particle in one piece");
    }
}

#[test]
fn a_scene_the_ranks_cannot_split_stops_on_every_rank_with_one_message() {
    let dir = TempDir::new("mpi-refuse");
    // 1 particle cannot be split over 2 ranks
    let one_grain = pour().replace("count = 1500", "count = 1");
    let scene = dir.write("one.toml", &one_grain);
    let out = dir.path().join("out");
    let o = mpirun(
        2,
        &[
            "run".as_ref(),
            scene.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ],
    );
    assert!(!o.status.success(), "a non-zero exit");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.matches("cannot split").count(),
        1,
        "one message (rank 0's): {err}"
    );
}

#[test]
fn a_two_rank_run_resumed_in_place_on_two_ranks_writes_the_uninterrupted_run_bit_for_bit() {
    let dir = TempDir::new("mpi-resume");
    let text = pour() + "checkpoint_interval = 0.004\n";
    let scene = dir.write("pour.toml", &text);
    let out = dir.path().join("out");
    let args = |resume: Option<&std::path::Path>| {
        let mut a: Vec<std::ffi::OsString> = vec![
            "run".into(),
            scene.clone().into(),
            "--out".into(),
            out.clone().into(),
            "--quiet".into(),
        ];
        if let Some(r) = resume {
            a.push("--resume".into());
            a.push(r.into());
        }
        a
    };
    let run = |resume: Option<&std::path::Path>| {
        let a = args(resume);
        let refs: Vec<&std::ffi::OsStr> = a.iter().map(|s| s.as_os_str()).collect();
        let o = mpirun(2, &refs);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(None);
    let half = out.join("checkpoint_0000000200.ckpt");
    assert!(half.exists(), "the half-way checkpoint of the 2-rank run");
    let csv = std::fs::read(out.join("energy.csv")).expect("csv");
    let fin = std::fs::read(out.join("final.ckpt")).expect("final checkpoint");
    run(Some(&half));
    assert_eq!(
        std::fs::read(out.join("energy.csv")).expect("csv again"),
        csv,
        "energy.csv after the resume equals the uninterrupted run's"
    );
    assert_eq!(
        std::fs::read(out.join("final.ckpt")).expect("final again"),
        fin,
        "and the final checkpoint too"
    );
}

/// `mpirun -np <ranks> demeter run <scene> --out <dir>/<name>` (quiet unless `report`): the
/// output folder and what rank 0 printed.
fn run_scene(
    dir: &TempDir,
    ranks: usize,
    scene: &std::path::Path,
    name: &str,
    report: bool,
) -> (std::path::PathBuf, String) {
    let out = dir.path().join(name);
    let mut args = vec![
        "run".as_ref(),
        scene.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ];
    if !report {
        args.push("--quiet".as_ref());
    }
    let o = mpirun(ranks, &args);
    assert!(
        o.status.success(),
        "{ranks} ranks: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (out, String::from_utf8_lossy(&o.stdout).into_owned())
}

/// The columns `names` of every row of the CSV file `file` in `dir` (the first column, the
/// row's key, as text: a time or a fruit).
fn csv_columns(dir: &std::path::Path, file: &str, names: &[&str]) -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(dir.join(file)).expect("the csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let at: Vec<usize> = names
        .iter()
        .map(|n| {
            header
                .iter()
                .position(|h| h == n)
                .unwrap_or_else(|| panic!("column {n} in {header:?}"))
        })
        .collect();
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            let row = at
                .iter()
                .map(|&k| v[k].parse().expect("a number"))
                .collect();
            (v[0].to_string(), row)
        })
        .collect()
}

/// Asserts that every value of `b` is within `tol` of `a`'s, relative to the largest of its
/// column in `a`.
fn assert_columns_close(a: &[(String, Vec<f64>)], b: &[(String, Vec<f64>)], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: the same rows");
    for ((ka, ra), (kb, rb)) in a.iter().zip(b) {
        assert_eq!(ka, kb, "{what}: the same row keys");
        for (c, (x, y)) in ra.iter().zip(rb).enumerate() {
            let scale = a.iter().map(|r| r.1[c].abs()).fold(1e-300, f64::max);
            assert!(
                (x - y).abs() / scale <= tol,
                "{what} row {ka} column {c}: {x} on 1 rank, {y} on 2"
            );
        }
    }
}

/// The wet lattice of `tests/tests/ranks.rs` (600 grains, 340 liquid bridges, some across the
/// cut) for 400 steps under mpirun: 2 ranks write the 1-rank wet columns of `energy.csv` —
/// the bridge counts exactly, the free and bridge liquid and the kinetic energy within 1e-9
/// of the largest value (the tolerance of the thread-rank test: summation order only) — and
/// repeat them byte for byte.
#[test]
fn a_wet_scene_on_two_mpi_ranks_writes_the_one_rank_bridges_and_liquid() {
    let dir = TempDir::new("mpi-wet");
    let text = include_str!("../scenes/wet_lattice.toml")
        .replace("duration = 1.0", "duration = 0.004")
        + "[output]\ncsv_interval = 0.0002\n";
    let scene = dir.write("wet.toml", &text);
    let cols = [
        "kinetic_energy_J",
        "liquid_bridges",
        "wall_bridges",
        "free_liquid_m3",
        "bridge_liquid_m3",
    ];
    let one = csv_columns(
        &run_scene(&dir, 1, &scene, "one", false).0,
        "energy.csv",
        &cols,
    );
    let two_dir = run_scene(&dir, 2, &scene, "two", false).0;
    let again_dir = run_scene(&dir, 2, &scene, "again", false).0;
    let bytes = |d: &std::path::Path| std::fs::read(d.join("energy.csv")).expect("csv");
    assert_eq!(
        bytes(&two_dir),
        bytes(&again_dir),
        "2 ranks twice: the same bytes"
    );
    let two = csv_columns(&two_dir, "energy.csv", &cols);
    assert!(one.len() >= 20, "rows: {}", one.len());
    let last = &one[one.len() - 1].1;
    assert!(last[1] > 300.0, "bridges formed: {last:?}");
    for ((_, a), (_, b)) in one.iter().zip(&two) {
        assert_eq!((a[1], a[2]), (b[1], b[2]), "bridge counts");
    }
    assert_columns_close(&one, &two, 1e-9, "energy.csv");
}

/// The shipped pear drop (three pear clumps, one falling 0.5 m onto the rapier belt beside
/// the other two, bruising on) for 0.45 s under mpirun: the ranks cut across the fall, so the
/// falling pear's members migrate between ranks in flight and the impact is seen across the
/// cut. 2 ranks write the 1-rank `bruise.csv` (the same impacts per pear; absorbed energy,
/// bruise volume, peak force and pressure within 1e-6 of the largest: 22 500 steps of
/// summation-order round-off, amplified by the contacts, stay far below it while a lost
/// member load or a pair sampled twice shows at percents), repeat it byte for byte, and rank 0
/// alone reports the bruising.
#[test]
fn the_pear_drop_on_two_mpi_ranks_bruises_as_on_one() {
    let dir = TempDir::new("mpi-pears");
    let text = include_str!("../../scenes/pear_drop.toml")
        .replace("duration = 1.0 ", "duration = 0.45")
        .replace("vtk_interval = 0.01", "vtk_interval = 0.15");
    assert!(text.contains("duration = 0.45"), "the scene's duration");
    let scene = dir.write("pears.toml", &text);
    let cols = [
        "impacts",
        "absorbed_energy_J",
        "bruise_volume_m3",
        "peak_force_N",
        "peak_pressure_Pa",
    ];
    let one = csv_columns(
        &run_scene(&dir, 1, &scene, "one", false).0,
        "bruise.csv",
        &cols,
    );
    let (two_dir, said) = run_scene(&dir, 2, &scene, "two", true);
    let again_dir = run_scene(&dir, 2, &scene, "again", false).0;
    let bytes = |d: &std::path::Path| std::fs::read(d.join("bruise.csv")).expect("bruise.csv");
    assert_eq!(
        bytes(&two_dir),
        bytes(&again_dir),
        "2 ranks twice: the same bytes"
    );
    let two = csv_columns(&two_dir, "bruise.csv", &cols);
    assert_eq!(one.len(), 3, "three pears: {one:?}");
    let dropped = one.iter().map(|(_, r)| r[2]).fold(0.0, f64::max);
    assert!(dropped > 0.0, "the dropped pear bruises: {one:?}");
    for ((k, a), (_, b)) in one.iter().zip(&two) {
        assert_eq!(a[0], b[0], "impacts of {k}");
    }
    assert_columns_close(&one, &two, 1e-6, "bruise.csv");
    assert_eq!(
        said.matches("bruising: 3 fruit").count(),
        1,
        "rank 0 reports: {said}"
    );
}

/// The pour stretched along x four times (four slabs: the end ranks are not neighbours, so
/// migrants and new ghosts go point to point to one or two peers with their lengths sent
/// first) for 500 steps under `mpirun -np 4`: the 1-rank `energy.csv` to 1e-9 of the largest
/// value (summation order only; measured 3e-15).
#[test]
fn four_mpi_ranks_in_slabs_write_the_one_rank_energy_series() {
    let dir = TempDir::new("mpi-slabs");
    let text = include_str!("../scenes/pour_box.toml")
        .replace("max = [0.03, 0.03, 0.03]", "max = [0.12, 0.03, 0.03]")
        .replace("max = [0.03, 0.03, 0.05]", "max = [0.12, 0.03, 0.05]")
        .replace("duration = 1.0", "duration = 0.01");
    let scene = dir.write("long.toml", &text);
    let cols = ["kinetic_energy_J", "elastic_energy_J", "box_fz_N"];
    let one = csv_columns(
        &run_scene(&dir, 1, &scene, "one", false).0,
        "energy.csv",
        &cols,
    );
    let four = csv_columns(
        &run_scene(&dir, 4, &scene, "four", false).0,
        "energy.csv",
        &cols,
    );
    assert!(one.len() > 50, "rows: {}", one.len());
    assert_columns_close(&one, &four, 1e-9, "energy.csv");
}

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

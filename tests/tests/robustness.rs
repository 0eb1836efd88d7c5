//! Issue 21, "nothing lost, nothing hangs", through the library API: checked checkpoints, a
//! fingerprint of the parsed scene, bounded inputs and counts, initial overlaps, duplicate
//! names and the wall surfaces a viewer shows.

use demeter::pipeline::{CheckpointError, Simulation};
use demeter::scene::{Scene, SceneError};

const FILE: &str = "scenes/robust.toml";

/// Ten Hertz spheres with friction and rolling history above a floor.
const SMALL: &str = r#"
[simulation]
dimension = 3
duration = 0.01
dt = 1e-6
gravity = [0.0, 0.0, -9.81]
seed = 5
[contact]
normal = "hertz"
[[materials]]
name = "glass"
youngs_modulus = 1e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.4
[[particles]]
kind = "lattice"
material = "glass"
radius = 0.001
origin = [0.001, 0.001, 0.0011]
count = [5, 2, 1]
spacing = 0.00199
[[walls]]
kind = "plane"
name = "floor"
material = "glass"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;

fn build(text: &str) -> Result<Simulation, SceneError> {
    Scene::from_str(text, FILE)?.build()
}

fn invalid(text: &str) -> (String, String) {
    match Scene::from_str(text, FILE).and_then(|s| s.build()) {
        Err(SceneError::Invalid { file, key, reason }) => {
            assert_eq!(file, FILE);
            (key, reason)
        }
        Err(e) => panic!("expected an invalid-value error, got {e}"),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

#[test]
fn every_single_bit_flip_of_a_checkpoint_is_refused() {
    let scene = Scene::from_str(SMALL, FILE).unwrap();
    let mut sim = scene.build().unwrap();
    // touching spheres: the checkpoint carries contact history
    sim.run_steps(200).unwrap();
    assert!(
        sim.contact_count().0 > 0,
        "no contacts: no history in the checkpoint"
    );
    let mut bytes = Vec::new();
    sim.save_checkpoint(&mut bytes, scene.fingerprint).unwrap();
    let mut fresh = scene.build().unwrap();
    fresh
        .load_checkpoint_bytes(&bytes, scene.fingerprint)
        .unwrap();
    assert_eq!(fresh.state_digest(), sim.state_digest());
    let mut refused = 0usize;
    let mut target = scene.build().unwrap();
    let before = target.state_digest();
    for bit in 0..bytes.len() * 8 {
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            target.load_checkpoint_bytes(&b, scene.fingerprint)
        }));
        match r {
            Ok(Err(_)) => refused += 1,
            Ok(Ok(())) => panic!("bit {bit} of {} flipped and accepted", bytes.len() * 8),
            Err(_) => panic!("bit {bit} flipped: the loader panicked"),
        }
        // a refused checkpoint leaves the state untouched
        assert_eq!(target.state_digest(), before);
    }
    assert_eq!(refused, bytes.len() * 8);
    eprintln!(
        "{} bit flips of a {}-byte checkpoint refused",
        refused,
        bytes.len()
    );
}

#[test]
fn random_bytes_behind_the_magic_are_a_damaged_checkpoint_not_a_scene_mismatch() {
    let scene = Scene::from_str(SMALL, FILE).unwrap();
    let mut sim = scene.build().unwrap();
    let mut bytes = b"DEMETERC".to_vec();
    let mut x: u64 = 0x9e3779b97f4a7c15;
    for _ in 0..4096 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        bytes.push(x as u8);
    }
    let e = sim
        .load_checkpoint_bytes(&bytes, scene.fingerprint)
        .unwrap_err();
    assert!(matches!(e, CheckpointError::Damaged(_)), "{e}");
    assert!(e.to_string().contains("checksum"), "{e}");
    // a checkpoint of the format before checksums names what it is
    let e = sim
        .load_checkpoint_bytes(b"DEMETER3\x03\x00\x00", scene.fingerprint)
        .unwrap_err();
    assert!(e.to_string().contains("older Demeter"), "{e}");
}

#[test]
fn the_fingerprint_ignores_comments_layout_and_output_settings_but_not_values() {
    let fp = |t: &str| Scene::from_str(t, FILE).unwrap().fingerprint;
    let base = fp(SMALL);
    // comments, blank lines, spacing, key order, number spelling, inline tables
    let reformatted = SMALL
        .replace(
            "[simulation]\n",
            "# a comment\n[simulation]   # trailing\n\n",
        )
        .replace("dt = 1e-6\n", "")
        .replace("seed = 5\n", "seed   =   5\ndt = 0.000001\n")
        .replace("restitution = 0.5", "restitution = 5e-1");
    assert_eq!(fp(&reformatted), base);
    let with_output = format!("{SMALL}\n[output]\ncsv_interval = 0.001\nkeep_last = 2\n");
    assert_eq!(fp(&with_output), base, "[output] does not change the state");
    assert_ne!(fp(&SMALL.replace("seed = 5", "seed = 6")), base);
    assert_ne!(
        fp(&SMALL.replace("friction = 0.4", "friction = 0.41")),
        base
    );
    // a checkpoint of the scene loads into the reformatted one
    let scene = Scene::from_str(SMALL, FILE).unwrap();
    let mut sim = scene.build().unwrap();
    sim.run_steps(10).unwrap();
    let mut bytes = Vec::new();
    sim.save_checkpoint(&mut bytes, scene.fingerprint).unwrap();
    let other = Scene::from_str(&reformatted, FILE).unwrap();
    let mut resumed = other.build().unwrap();
    resumed
        .load_checkpoint_bytes(&bytes, other.fingerprint)
        .unwrap();
    assert_eq!(resumed.state_digest(), sim.state_digest());
}

#[test]
fn a_run_of_more_than_a_trillion_steps_is_refused_naming_the_duration() {
    let (key, reason) = invalid(&SMALL.replace("duration = 0.01", "duration = 1e308"));
    assert_eq!(key, "simulation.duration");
    assert!(reason.contains("steps"), "{reason}");
    // 10¹² steps of 1 µs is 10⁶ s: still accepted
    build(&SMALL.replace("duration = 0.01", "duration = 1e6")).unwrap();
}

#[test]
fn thread_counts_of_zero_or_beyond_the_limit_are_refused_naming_the_key() {
    for t in [0u64, 1025, 100_000] {
        let (key, reason) =
            invalid(&SMALL.replace("seed = 5", &format!("seed = 5\nthreads = {t}")));
        assert_eq!(key, "simulation.threads", "{t}");
        assert!(reason.contains(&t.to_string()), "{reason}");
    }
    // more than 4 × the cores runs (a count from another machine gives the same results) and
    // says why it is slow
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let t = (4 * cores + 1).min(1024);
    let scene = Scene::from_str(
        &SMALL.replace("seed = 5", &format!("seed = 5\nthreads = {t}")),
        FILE,
    )
    .unwrap();
    let (_, info) = scene.build_with_info().unwrap();
    if t > 4 * cores {
        assert!(
            info.warnings
                .iter()
                .any(|w| w.contains("simulation.threads")),
            "{:?}",
            info.warnings
        );
    }
}

/// SMALL with its lattice replaced by a CSV of `rows` (x, y, z, radius).
fn csv_scene(dir: &std::path::Path, rows: &str, extra: &str) -> String {
    let csv = dir.join("p.csv");
    std::fs::write(&csv, rows).unwrap();
    let start = SMALL.find("[[particles]]").unwrap();
    let end = SMALL.find("[[walls]]").unwrap();
    format!(
        "{}[[particles]]\nkind = \"csv\"\nmaterial = \"glass\"\nfile = \"{}\"\n{}\n{}",
        SMALL[..start].replace("seed = 5", &format!("seed = 5\n{extra}")),
        csv.display(),
        "",
        &SMALL[end..]
    )
}

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("demeter-robust-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn coincident_particles_are_refused_for_a_run_and_counted_by_check() {
    let dir = temp("coincident");
    // 50 spheres at one point (what a duplicated CSV gives), and one apart
    let mut rows = String::from("x,y,z,radius\n");
    for _ in 0..50 {
        rows.push_str("0.01,0.01,0.01,0.001\n");
    }
    rows.push_str("0.03,0.01,0.01,0.001\n");
    let (key, reason) = invalid(&csv_scene(&dir, &rows, ""));
    assert_eq!(key, "particles[0]");
    assert!(reason.contains("1225 overlapping pair"), "{reason}");
    assert!(reason.contains("1225 with coincident centres"), "{reason}");
    assert!(reason.contains("allow_overlaps"), "{reason}");
    // allowed explicitly: it builds, and the report counts them
    let scene = Scene::from_str(&csv_scene(&dir, &rows, "allow_overlaps = true"), FILE).unwrap();
    let (_, info) = scene.build_with_info().unwrap();
    assert_eq!(info.overlaps.pairs, 1225);
    assert_eq!(info.overlaps.coincident, 1225);
    assert!((info.overlaps.worst_ratio - 2.0).abs() < 1e-12);
    // a slight overlap (a settled bed from another code) is reported, not refused
    let slight = "x,y,z,radius\n0.01,0.01,0.01,0.001\n0.01198,0.01,0.01,0.001\n";
    let (_, info) = Scene::from_str(&csv_scene(&dir, slight, ""), FILE)
        .unwrap()
        .build_with_info()
        .unwrap();
    assert_eq!(info.overlaps.pairs, 1);
    assert!(
        (info.overlaps.worst_ratio - 0.02).abs() < 1e-9,
        "{}",
        info.overlaps.worst_ratio
    );
    // a deep one (30 % of the radius) is refused
    let deep = "x,y,z,radius\n0.01,0.01,0.01,0.001\n0.0117,0.01,0.01,0.001\n";
    let (_, reason) = invalid(&csv_scene(&dir, deep, ""));
    assert!(reason.contains("0.300 of the smaller radius"), "{reason}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn duplicate_wall_and_flow_names_are_refused_naming_the_second() {
    let twice = format!(
        "{SMALL}\n[[walls]]\nkind = \"plane\"\nname = \"floor\"\nmaterial = \"glass\"\npoint = [0.0, 0.0, 0.1]\nnormal = [0.0, 0.0, -1.0]\n"
    );
    let (key, reason) = invalid(&twice);
    assert_eq!(key, "walls[1].name");
    assert!(reason.contains("\"floor\" is taken"), "{reason}");
    // an explicit name equal to another wall's default name
    let default_name = twice
        .replacen("name = \"floor\"\n", "", 1)
        .replace("name = \"floor\"", "name = \"wall0\"");
    let (key, _) = invalid(&default_name);
    assert_eq!(key, "walls[1].name");
    let insert =
        "\n[[deletes]]\nname = \"sink\"\nmin = [-1.0, -1.0, -1.0]\nmax = [1.0, 1.0, -0.5]\n";
    let (key, reason) = invalid(&format!("{SMALL}{insert}{insert}"));
    assert_eq!(key, "deletes[1].name");
    assert!(reason.contains("deletes[0]"), "{reason}");
}

#[test]
fn endless_and_device_inputs_are_refused_before_they_are_read() {
    let dir = temp("endless");
    let zero = |name: &str| {
        let p = dir.join(name);
        std::os::unix::fs::symlink("/dev/zero", &p).unwrap();
        p
    };
    // the scene itself
    let e = Scene::load(&zero("scene.toml")).unwrap_err().to_string();
    assert!(
        e.contains("scene.toml") && e.contains("not a regular file"),
        "{e}"
    );
    // a particle CSV
    let csv = zero("particles.csv");
    let start = SMALL.find("[[particles]]").unwrap();
    let end = SMALL.find("[[walls]]").unwrap();
    let text = format!(
        "{}[[particles]]\nkind = \"csv\"\nmaterial = \"glass\"\nfile = \"{}\"\n{}",
        &SMALL[..start],
        csv.display(),
        &SMALL[end..]
    );
    let (key, reason) = invalid(&text);
    assert!(key.starts_with("particles[0]"), "{key}");
    assert!(reason.contains("not a regular file"), "{reason}");
    // a mesh
    let stl = zero("zero.stl");
    let text = format!(
        "{SMALL}\n[[walls]]\nkind = \"mesh\"\nname = \"m\"\nmaterial = \"glass\"\nfile = \"{}\"\n",
        stl.display()
    );
    let e = build(&text)
        .map(|_| ())
        .expect_err("accepted a device as a mesh")
        .to_string();
    assert!(
        e.contains("zero.stl") && e.contains("not a regular file"),
        "{e}"
    );
    // a checkpoint
    let scene = Scene::from_str(SMALL, FILE).unwrap();
    let mut sim = scene.build().unwrap();
    let e = sim
        .load_checkpoint_file(&zero("c.ckpt"), scene.fingerprint)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not a regular file"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn box_walls_are_drawn_as_their_faces_and_planes_inside_the_view() {
    let scene = Scene::from_str(demeter::scene::DEFAULT_SCENE, "default.toml").unwrap();
    let mut sim = scene.build().unwrap();
    sim.run_steps(2).unwrap();
    let f = sim.wall_frame();
    // the default scene's box [0, 0.04]² × [0, 0.08]: six rectangles, two triangles each
    assert_eq!(f.triangles.len(), 12);
    let hi = [0.04, 0.04, 0.08];
    let mut area = 0.0;
    for t in &f.triangles {
        for p in t {
            for k in 0..3 {
                assert!(
                    p[k] >= -1e-12 && p[k] <= hi[k] + 1e-12,
                    "{p:?} outside the box"
                );
            }
        }
        let a = nalgebra::Vector3::from(t[1]) - nalgebra::Vector3::from(t[0]);
        let b = nalgebra::Vector3::from(t[2]) - nalgebra::Vector3::from(t[0]);
        area += 0.5 * a.cross(&b).norm();
    }
    let box_area = 2.0 * (0.04 * 0.04 + 2.0 * 0.04 * 0.08);
    assert!((area - box_area).abs() < 1e-12, "area {area} vs {box_area}");
    // a lone floor is drawn under the particles only, not as a huge square
    let sim = build(SMALL).unwrap();
    let f = sim.wall_frame();
    let fr = sim.frame();
    let (mut lo, mut hi) = ([f64::MAX; 3], [f64::MIN; 3]);
    for p in &fr.position {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let span = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max) + 0.002;
    for t in &f.triangles {
        for p in t {
            assert!(p[2].abs() < 1e-15);
            for k in 0..2 {
                assert!(
                    p[k] > lo[k] - span && p[k] < hi[k] + span,
                    "{p:?} far from the particles"
                );
            }
        }
    }
}

#[test]
fn a_duplicated_clump_is_refused_while_one_clump_s_own_members_may_overlap() {
    // one clump of two overlapping members is fine; the same clump twice at one place is not
    let clump = "\n[[clumps]]\nmaterial = \"glass\"\nshape = \"spheres\"\nspheres = [[0.0, 0.0, 0.0, 0.002], [0.002, 0.0, 0.0, 0.002]]\nposition = [0.02, 0.02, 0.01]\n";
    let start = SMALL.find("[[particles]]").unwrap();
    let end = SMALL.find("[[walls]]").unwrap();
    let base = format!("{}{}", &SMALL[..start], &SMALL[end..]);
    let (_, info) = Scene::from_str(&format!("{base}{clump}"), FILE)
        .unwrap()
        .build_with_info()
        .unwrap();
    assert_eq!(info.overlaps.pairs, 0, "members of one clump counted");
    let (key, reason) = invalid(&format!("{base}{clump}{clump}"));
    assert_eq!(key, "clumps");
    assert!(reason.contains("coincident"), "{reason}");
}

#[test]
fn an_endless_motion_table_is_refused_naming_its_key() {
    let dir = temp("motion");
    let table = dir.join("motion.csv");
    std::os::unix::fs::symlink("/dev/zero", &table).unwrap();
    let text = SMALL.replace(
        "normal = [0.0, 0.0, 1.0]\n",
        &format!(
            "normal = [0.0, 0.0, 1.0]\nmotion = {{ file = \"{}\" }}\n",
            table.display()
        ),
    );
    let (key, reason) = invalid(&text);
    assert_eq!(key, "walls[0].motion.file");
    assert!(reason.contains("not a regular file"), "{reason}");
    std::fs::remove_dir_all(&dir).unwrap();
}

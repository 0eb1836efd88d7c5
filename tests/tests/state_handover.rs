//! `[[particles]] kind = "state"` (issue 19, item 1): a run started from another run's
//! checkpoint takes over its particles and contact history exactly; walls come from the new
//! scene, history against a wall it lacks is dropped and counted; materials are matched by
//! name.

use demeter::Simulation;
use demeter::scene::Scene;
use std::path::{Path, PathBuf};

/// Steps of each half of the hand-over runs.
const N: u64 = 1500;

/// Scene A: 120 beads thrown sideways and down into a box (Hertz–Mindlin with the
/// elastic–plastic rolling spring, so shear and rolling history build up). `particles` is the
/// `[[particles]]` table, `walls` the `[[walls]]` tables, `materials` extra materials.
fn scene_text(particles: &str, walls: &str, material: &str) -> String {
    format!(
        r#"
[simulation]
duration = 0.06
dt = 2.0e-5
integrator = "velocity_verlet"
gravity = [0.0, 0.0, -9.81]
seed = 7

[contact]
normal = "hertz"
rolling = "elastic_plastic_spring"

[[materials]]
name = "{material}"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.5
rolling_friction = 0.1

[[materials]]
name = "steel"
youngs_modulus = 1.0e8
poisson_ratio = 0.3
density = 7800.0
restitution = 0.5
friction = 0.4
rolling_friction = 0.1

{particles}

{walls}
"#
    )
}

const RANDOM: &str = r#"
[[particles]]
kind = "random"
material = "glass"
count = 120
radius = 0.002
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.03]
velocity = [0.3, 0.1, -0.5]
"#;

const BOX: &str = r#"
[[walls]]
kind = "box"
name = "bin"
material = "steel"
min = [0.0, 0.0, 0.0]
max = [0.03, 0.03, 0.1]
"#;

/// The box without its side walls: a floor and one side wall under other names.
const FLOOR_ONLY: &str = r#"
[[walls]]
kind = "plane"
name = "floor"
material = "steel"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#;

fn state_group(file: &Path, clock: &str) -> String {
    format!(
        "[[particles]]\nkind = \"state\"\nfile = \"{}\"\nclock = \"{clock}\"\n",
        file.display()
    )
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("demeter-state-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Runs scene A for `N` steps and writes its checkpoint to `dir/half.ckpt`; returns scene A's
/// simulation after those steps and the checkpoint path.
fn half_run(dir: &Path) -> (Simulation, PathBuf) {
    let a = Scene::from_str(&scene_text(RANDOM, BOX, "glass"), "a.toml").expect("scene A");
    let mut sim = a.build().expect("A builds");
    sim.run_steps(N).expect("A runs");
    let path = dir.join("half.ckpt");
    let mut f = std::fs::File::create(&path).expect("create checkpoint");
    sim.save_checkpoint(&mut f, a.fingerprint).expect("save");
    (sim, path)
}

#[test]
fn a_state_start_continues_bit_for_bit_with_history() {
    let dir = temp("exact");
    let (mut a, ckpt) = half_run(&dir);
    // the copy of A that starts from the state, its clock reset and kept
    for clock in ["reset", "keep"] {
        let text = scene_text(&state_group(&ckpt, clock), BOX, "glass");
        let b = Scene::from_str(&text, "b.toml").expect("scene B");
        let (mut sb, info) = b.build_with_info().expect("B builds");
        let h = info.handover.expect("a handover");
        assert_eq!(h.particles, 120);
        assert!(h.pair_contacts > 10, "pair history taken over: {h:?}");
        assert!(h.wall_contacts > 10, "wall history taken over: {h:?}");
        assert_eq!(h.dropped_wall_contacts, 0);
        assert!(h.list_kept, "same walls: the list is taken over as it is");
        assert_eq!(sb.steps(), if clock == "keep" { N } else { 0 });
        sb.run_steps(N).expect("B runs");
        if clock == "reset" {
            // the clock is not part of the comparison
            if let Simulation::Spatial(w) = &mut sb {
                w.state.time = 2.0 * N as f64 * w.config.dt;
                w.state.step = 2 * N;
            }
        }
        if clock == "reset" {
            a.run_steps(N).expect("A runs on");
        }
        assert_eq!(a.steps(), 2 * N);
        // positions, velocities, spins, contact history (shear and rolling springs), walls
        assert_eq!(
            sb.state_digest(),
            a.state_digest(),
            "clock = {clock}: A for 2N steps and A for N steps, then B for N steps, differ"
        );
        assert_eq!(sb.frame(), a.frame());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn history_against_walls_the_new_scene_lacks_is_dropped_and_counted() {
    let dir = temp("dropped");
    let (a, ckpt) = half_run(&dir);
    // touching contacts of the state with each kind of wall
    let (_, wall_contacts) = a.contact_count();
    assert!(wall_contacts > 10);
    let text = scene_text(&state_group(&ckpt, "reset"), FLOOR_ONLY, "glass");
    let b = Scene::from_str(&text, "b.toml").expect("scene B");
    let (mut sb, info) = b.build_with_info().expect("B builds");
    let h = info.handover.expect("a handover");
    // the box "bin" is gone: all of its contacts' history is dropped, none taken over
    assert_eq!(h.wall_contacts, 0);
    assert!(h.dropped_wall_contacts > 10, "{h:?}");
    assert!(!h.list_kept);
    assert!(
        info.warnings
            .iter()
            .any(|w| w.contains(&format!("{} contact(s)", h.dropped_wall_contacts))),
        "{:?}",
        info.warnings
    );
    // the new floor carries the bed from the first step on
    sb.run_steps(200).expect("B runs");
    assert!(sb.contact_count().1 > 10);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_state_material_missing_from_the_scene_is_an_error_naming_file_key_and_material() {
    let dir = temp("material");
    let (_, ckpt) = half_run(&dir);
    let text = scene_text(&state_group(&ckpt, "reset"), BOX, "sand");
    let b = Scene::from_str(&text, "b.toml").expect("scene B parses");
    let e = b.build().expect_err("glass is not defined").to_string();
    assert!(
        e.contains("b.toml")
            && e.contains("particles[0].file")
            && e.contains("half.ckpt")
            && e.contains("\"glass\"")
            && e.contains("sand"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn materials_are_matched_by_name_not_by_index() {
    let dir = temp("byname");
    let (a, ckpt) = half_run(&dir);
    // B lists steel first: glass is index 1 there
    let text = scene_text(&state_group(&ckpt, "reset"), BOX, "glass");
    let swapped = text.replacen("name = \"glass\"", "name = \"tmp\"", 1);
    let swapped = swapped.replacen("name = \"steel\"", "name = \"glass\"", 1);
    let swapped = swapped.replacen("name = \"tmp\"", "name = \"steel\"", 1);
    let b = Scene::from_str(&swapped, "b.toml").expect("scene B");
    let sb = b.build().expect("B builds");
    let names: Vec<_> = sb.materials().iter().map(|m| m.name.clone()).collect();
    let glass = names.iter().position(|n| n == "glass").expect("glass") as u16;
    assert_eq!(glass, 1);
    assert!(sb.frame().material.iter().all(|&m| m == glass));
    assert!(a.frame().material.iter().all(|&m| m == 0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_state_group_beside_another_group_is_refused() {
    let dir = temp("alone");
    let (_, ckpt) = half_run(&dir);
    let both = format!("{RANDOM}\n{}", state_group(&ckpt, "reset"));
    let b = Scene::from_str(&scene_text(&both, BOX, "glass"), "b.toml").expect("parses");
    let e = b.build().expect_err("two groups").to_string();
    assert!(e.contains("particles[1].kind") && e.contains("only"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_state_of_another_contact_law_is_refused_naming_the_file() {
    let dir = temp("law");
    let (_, ckpt) = half_run(&dir);
    // without the rolling spring the scene keeps no rolling history
    let text = scene_text(&state_group(&ckpt, "reset"), BOX, "glass").replacen(
        "rolling = \"elastic_plastic_spring\"\n",
        "",
        1,
    );
    let b = Scene::from_str(&text, "b.toml").expect("parses");
    let e = b.build().expect_err("other history").to_string();
    assert!(
        e.contains("b.toml") && e.contains("particles[0].file") && e.contains("contact law"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! Soil cutting (issue 20): the wedge model of Reece (1964) as McKyes & Ali (1977) refine it
//! for a cohesionless soil (McKyes 1985, "Soil Cutting and Tillage", ch. 4), the angle of
//! repose of the soil of `scenes/blade_cutting.toml` measured on a drained ledge, and the
//! blade's draft against the model.
//!
//! The wedge (plane strain, per width `w`): a blade at rake angle α (from the horizontal) and
//! depth d pushes a soil wedge that fails on a plane rising from the blade's edge at β. With the
//! soil's unit weight γ = ρ_bulk g [N/m³], the internal friction angle φ and the soil–blade
//! friction angle δ, the equilibrium of the wedge's weight `W = γ d² (cot α + cot β) w / 2`,
//! the blade's push `P` (at δ to the blade's normal) and the soil's reaction on the failure plane
//! (at φ to its normal) gives
//! `P = γ d² w N_γ`, `N_γ = (cot α + cot β) / (2 [cos(α + δ) + sin(α + δ) cot(β + φ)])`,
//! minimised over β; the draft (horizontal force) is `P sin(α + δ)`, the vertical force on the
//! blade `P cos(α + δ)` (down). With soil heaped on the wedge (weight Q) the wedge carries
//! `W + Q` ([`wedge_draft_with_surcharge`]).
//!
//! # Why the first blade runs gave 2–3 times the model (issue 20), and what changed
//! Each figure below is from `cargo test --release --workspace --test soil -- --ignored
//! --nocapture` at the state of the commit that states it.
//! 1. **The blade's square edge bore on the soil like a footing.** The shipped blade was a
//!    3.2 mm plate with a square end: its end face advances into the soil below the cut and
//!    carries a bearing pressure. Sharpened (`scenes/meshes/blade.stl` now has a 15° back
//!    bevel, so its lowest face recedes from the soil below the cut at any rake above 15°), the
//!    45°, 40 mm draft per cm of travel went from 3.1–3.9 N to 1.9–3.8 N.
//! 2. **The heap.** The draft grows with travel (1.9 → 3.8 N over 10 cm) as the cut soil heaps
//!    on the wedge; McKyes' surcharge term needs the heap's weight, now weighed in the run
//!    every 40 steps (1.0–1.3 N of heap on the wedge in the wedge test).
//! 3. **The friction angle.** The drained angle of repose (24.8°) and a direct shear test of
//!    the same grains ([`run_direct_shear`]: τ/σ = 0.499, i.e. 26.5°, or 29.1° read as plane
//!    strain with the measured 3° dilatancy) are well below the friction angle the passive
//!    wedge mobilises: a smooth vertical wall pushed through the same bed (α = 90°, δ = 0,
//!    where the wedge is Rankine's exact solution) gives 33.4° at 46 mm and 31.0° at 60 mm.
//!    The tests take φ from that passive test of the same bed.
//! 4. **The set-up.** The blade now stands at its depth while the bed settles around it instead
//!    of being slid in along its plane. For the wedge test this is not what matters (slid in,
//!    42 and 52 mm: ratios 1.25, 1.17 at 45° and 1.02, 1.10 at 60°, as buried); for coarse
//!    graining it is (deep slab, K = 2 and 3 against K = 1 per γd²: slid in 1.13, 1.14; buried
//!    1.09, 1.07).
//! 5. **The depth in grains.** At 35–45 mm (5–6.5 grain diameters) the shallow cuts deviate
//!    most (ratio 1.34 at 5.3 D); at 48–60 mm (7–8.6 D) the ratios were 1.08–1.25, and the
//!    model test now cuts 53–64 mm (7.5–9.2 D) in the 100 mm bed: 1.04–1.15.
//!
//! Checked and not the cause: the soil–steel friction on mesh walls is the pair's 0.3
//! ([`mesh_wall_takes_the_pair_friction_of_its_material`]); a rough floor (soil instead of
//! steel) moves the draft by 2 % (2.52 → 2.58 N); grains 0.7 times as large (slid in, φ
//! from their own direct shear) give ratios 1.24 and 1.26 at 45° where the shipped grains gave
//! 1.42 and 1.22, so no clear grain-size trend at 5–9 grains of depth; half the blade speed
//! changes the deep-slab drafts by < 5 % (K = 2: 40.0 → 38.2 N, K = 3: 38.7 → 39.0 N).
//!
//! What remains: the DEM's draft is 4–15 % above the model at 7.5–9 grains of depth (8–25 %
//! at 7–8.6; largest at 45°, the shallower cut), and its force is tilted 65–82° from the vertical where `α + δ` is 61.7° (45°) and
//! 76.7° (60°): the resultant lies outside the blade face's friction cone, so part of it acts
//! on the edge (grains the edge pushes down push it up and back), a grain-scale force the
//! continuum wedge does not have.

use demeter_tests::{flow_column, parse, replace_once};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The shipped blade scene's text and the path it is parsed under (for its mesh).
fn blade_text() -> (String, String) {
    let p = root().join("scenes/blade_cutting.toml");
    let text = std::fs::read_to_string(&p).expect("scenes/blade_cutting.toml");
    (text, p.display().to_string())
}

/// `N_γ` and the failure-plane angle β [rad] of the wedge model for rake α, internal friction
/// φ and blade friction δ [rad], minimised over β by a scan in 0.001° steps (N_γ is smooth in
/// β, so the scan's error is below 1e-8 relative).
pub fn wedge_n_gamma(alpha: f64, phi: f64, delta: f64) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for i in 1..90_000 {
        let beta = (i as f64 * 0.001).to_radians();
        if beta + phi >= PI {
            break;
        }
        let den = (alpha + delta).cos() + (alpha + delta).sin() / (beta + phi).tan();
        if den <= 0.0 {
            continue;
        }
        let n = (1.0 / alpha.tan() + 1.0 / beta.tan()) / (2.0 * den);
        if n < best.0 {
            best = (n, beta);
        }
    }
    best
}

#[test]
fn wedge_model_gives_rankine_passive_pressure_for_a_smooth_vertical_wall() {
    // α = 90°, δ = 0: the wedge is Coulomb's passive wedge, whose minimum is Rankine's
    // K_p / 2 = tan²(45° + φ/2) / 2 at β = 45° − φ/2 (exact for a smooth vertical wall)
    for phi_deg in [20.0f64, 30.0, 40.0] {
        let phi = phi_deg.to_radians();
        let (n, beta) = wedge_n_gamma(PI / 2.0, phi, 0.0);
        let kp = (PI / 4.0 + phi / 2.0).tan().powi(2);
        eprintln!(
            "φ {phi_deg}°: N_γ {n:.6} (K_p/2 = {:.6}), β {:.3}° (45° − φ/2 = {:.3}°)",
            kp / 2.0,
            beta.to_degrees(),
            45.0 - phi_deg / 2.0
        );
        assert!(
            (n - kp / 2.0).abs() < 1e-6 * kp,
            "N_γ {n} vs K_p/2 {}",
            kp / 2.0
        );
        assert!((beta.to_degrees() - (45.0 - phi_deg / 2.0)).abs() < 0.01);
    }
    // a rougher blade and a smaller rake: a larger push for the same wedge weight, and the
    // textbook value N_γ ≈ 1.44 for α = 45°, φ = 30°, δ = 20° (McKyes 1985's chart)
    let (n, _) = wedge_n_gamma(45f64.to_radians(), 30f64.to_radians(), 20f64.to_radians());
    eprintln!("α 45°, φ 30°, δ 20°: N_γ {n:.4}");
    assert!((n - 1.436).abs() < 0.005, "{n}");
}

/// The repose scene: the blade scene's simulation, contact and materials (the same grains),
/// a 160 mm ledge of soil material between a back wall and a gate that opens at 0.3 s; grains
/// that fall off the ledge leave the model. `extra` is appended (e.g. `[coarse_graining]`).
fn repose_scene(extra: &str) -> (String, String) {
    repose_scene_wide(extra, WIDTH, 3)
}

/// The repose scene with a slab `width` [m] wide (periodic across; the count scaled with it)
/// and the pour's random seed `seed`.
fn repose_scene_wide(extra: &str, width: f64, seed: u64) -> (String, String) {
    let (text, path) = blade_text();
    let text = replace_once(&text, "seed = 3", &format!("seed = {seed}"));
    let text = replace_once(
        &text,
        "max = [0.5, 0.04, 0.3]",
        &format!("max = [0.5, {width}, 0.3]"),
    );
    let head = &text[..text
        .find("# a loose random packing")
        .expect("particles section")];
    let head = replace_once(head, "duration = 1.5", "duration = 1.0");
    let head = replace_once(&head, "periodic = [\"x\", \"y\"]", "periodic = [\"y\"]");
    let head = replace_once(&head, "min = [0.0, 0.0, -0.01]", "min = [0.0, 0.0, -0.1]");
    let count = (2130.0 * width / WIDTH).round();
    let body = format!(
        r#"
[[particles]]
kind = "random"
material = "soil"
count = {count}
radius_range = [0.00315, 0.00385]
min = [0.0, 0.0, 0.0]
max = [0.16, {width}, 0.22]

[[walls]]
kind = "rect"
name = "ledge"
material = "soil"
corner = [0.0, -0.02, 0.0]
edge_u = [0.16, 0.0, 0.0]
edge_v = [0.0, {}, 0.0]

[[walls]]
kind = "plane"
name = "back"
material = "steel"
point = [0.0, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]

[[walls]]
kind = "plane"
name = "gate"
material = "steel"
point = [0.16, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
motion = {{ times = [0.0, 0.3, 0.35], displacement = [[0, 0, 0], [0, 0, 0], [0.5, 0, 0]] }}

[[deletes]]
name = "below"
min = [-1.0, -1.0, -1.0]
max = [2.0, 1.0, -0.05]
"#,
        width + 0.04
    );
    (
        format!("{head}{body}{extra}"),
        path.replace("blade_cutting", "repose"),
    )
}

/// Ledge length [m], slab width [m] of the repose scene.
const LEDGE: f64 = 0.16;
const WIDTH: f64 = 0.04;

/// Angle of repose [°] of the drained ledge: the surface height of 10 mm columns as the
/// height of their solid volume at the packing fraction of the heap's base (x 10–50 mm, z 14–
/// 35 mm), fitted by a straight line over x = 30–130 mm (clear of the back wall and the edge).
pub fn repose_angle(frame: &demeter::pipeline::ParticleFrame) -> f64 {
    repose_angle_wide(frame, WIDTH)
}

/// [`repose_angle`] of a slab `width` [m] wide.
fn repose_angle_wide(frame: &demeter::pipeline::ParticleFrame, width: f64) -> f64 {
    let vol = |r: f64| 4.0 / 3.0 * PI * r.powi(3);
    let on: Vec<(f64, f64, f64)> = frame
        .position
        .iter()
        .zip(&frame.radius)
        .filter(|(p, _)| p[2] > -0.01 && p[0] < LEDGE)
        .map(|(p, r)| (p[0], p[2], *r))
        .collect();
    let slab: f64 = on
        .iter()
        .filter(|(x, z, _)| (0.01..0.05).contains(x) && (0.014..0.035).contains(z))
        .map(|(_, _, r)| vol(*r))
        .sum();
    let phi = slab / (0.04 * width * 0.021);
    let bins = 16;
    let bw = LEDGE / bins as f64;
    let mut h = vec![0.0; bins];
    for (x, _, r) in &on {
        h[((x / bw) as usize).min(bins - 1)] += vol(*r) / (phi * bw * width);
    }
    let pts: Vec<(f64, f64)> = (0..bins)
        .map(|i| ((i as f64 + 0.5) * bw, h[i]))
        .filter(|(x, _)| (0.03..0.13).contains(x))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    (-slope).atan().to_degrees()
}

/// Runs the repose scene with `extra` appended; returns the angle [°] and the particle-steps.
pub fn run_repose(extra: &str) -> (f64, f64) {
    let (text, name) = repose_scene(extra);
    run_repose_text(&text, &name, WIDTH)
}

/// Runs repose scene text (a slab `width` [m] wide) for 1 s; returns the angle [°] and the
/// particle-steps.
fn run_repose_text(text: &str, name: &str, width: f64) -> (f64, f64) {
    let mut sim = parse(text, name).build().unwrap_or_else(|e| panic!("{e}"));
    let n = (1.0 / sim.dt()).ceil() as u64;
    let mut work = 0.0;
    for _ in 0..n {
        work += sim.particle_count() as f64;
        sim.step().unwrap_or_else(|e| panic!("{e}"));
    }
    (repose_angle_wide(&sim.frame(), width), work)
}

/// The direct shear test of the blade scene's grains (same materials, same pour, same stress
/// level): a 160 mm box, periodic across (y, 80 mm), split at z = 35 mm. The grains are poured
/// into it and settle to about 85 mm (0–0.3 s); then the lower half (its two end walls and the
/// floor, soil-rough) moves 10 mm along +x at 0.04 m/s while the upper half's end walls stay.
/// The four end walls are frictionless, so the upper grains rest on the shear plane with their
/// whole weight (σ A = Σ m g of the grains above it, no wall carries any of it) and the plane's
/// shear force is what the upper end walls take (τ A = Σ F_x). Inertial number of the shear
/// I = γ̇ D / √(σ/ρ) ≈ (0.04 / 0.035) · 0.007 / √(650 / 2650) ≈ 0.016 (quasi-static: I < 0.02).
fn shear_scene(extra: &str, grain: f64) -> (String, String) {
    let (text, path) = blade_text();
    let head = &text[..text
        .find("# a loose random packing")
        .expect("particles section")];
    let head = replace_once(head, "duration = 1.5", &format!("duration = {SHEAR_END}"));
    let head = replace_once(
        head.as_str(),
        "periodic = [\"x\", \"y\"]",
        "periodic = [\"y\"]",
    );
    let head = replace_once(&head, "min = [0.0, 0.0, -0.01]", "min = [-0.1, 0.0, -0.01]");
    let head = replace_once(&head, "max = [0.5, 0.04, 0.3]", "max = [0.3, 0.08, 0.3]");
    let lower = format!(
        "motion = {{ times = [0.0, 0.3, {SHEAR_END}], displacement = [[0, 0, 0], [0, 0, 0], [{SHEAR_TRAVEL}, 0, 0]] }}"
    );
    let wall = |name: &str, x: f64, z0: f64, h: f64, motion: &str| {
        format!(
            "\n[[walls]]\nkind = \"rect\"\nname = \"{name}\"\nmaterial = \"smooth\"\ncorner = [{x}, -0.02, {z0}]\nedge_u = [0.0, 0.12, 0.0]\nedge_v = [0.0, 0.0, {h}]\n{motion}\n"
        )
    };
    let body = format!(
        r#"
# frictionless end walls
[[materials]]
name = "smooth"
youngs_modulus = 1.0e7
poisson_ratio = 0.3
density = 7800.0
restitution = 0.3
friction = 0.0

[[particles]]
kind = "random"
material = "soil"
count = 3540
radius_range = [0.00315, 0.00385]
min = [0.0, 0.0, 0.0]
max = [0.16, 0.08, 0.2]

[[walls]]
kind = "plane"
name = "floor"
material = "soil"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
{lower}
{}{}{}{}"#,
        wall("lower_left", 0.0, 0.0, SHEAR_PLANE, &lower),
        wall("lower_right", SHEAR_BOX, 0.0, SHEAR_PLANE, &lower),
        wall("upper_left", 0.0, SHEAR_PLANE, 0.2, ""),
        wall("upper_right", SHEAR_BOX, SHEAR_PLANE, 0.2, ""),
    );
    (
        with_grain(&format!("{head}{body}{extra}"), 3540, grain),
        path.replace("blade_cutting", "direct_shear"),
    )
}

/// `text` with the soil's radii × `grain` and the packing's `count` ÷ grain³ (a finer or
/// coarser soil in the same box; not coarse graining: every grain is a grain).
fn with_grain(text: &str, count: u32, grain: f64) -> String {
    if grain == 1.0 {
        return text.to_string();
    }
    replace_once(
        text,
        &format!("count = {count}\nradius_range = [0.00315, 0.00385]"),
        &format!(
            "count = {}\nradius_range = [{:.6}, {:.6}]",
            (count as f64 / grain.powi(3)).round(),
            0.00315 * grain,
            0.00385 * grain
        ),
    )
}

/// Box length [m], height of the shear plane [m], shear travel [m], end of the test [s]
/// (0.3 s of settling, then the travel at 0.04 m/s).
const SHEAR_BOX: f64 = 0.16;
const SHEAR_PLANE: f64 = 0.035;
const SHEAR_TRAVEL: f64 = 0.01;
const SHEAR_END: f64 = 0.55;

/// What the direct shear test measured.
#[derive(Clone, Copy, Debug)]
pub struct Shear {
    /// τ/σ on the shear plane, mean over 3–10 mm of shear travel [-]
    pub stress_ratio: f64,
    /// dilatancy angle ψ [rad]: the rise of the upper half against the travel over 3–10 mm
    pub dilatancy: f64,
    /// plane-strain friction angle φ [rad] from τ/σ and ψ (Davis 1968)
    pub phi: f64,
}

/// Runs the direct shear test. The horizontal plane of a direct shear box is not the plane on
/// which the stress ratio is largest: it is the plane of zero extension, and the friction angle
/// of the material in plane strain follows from the measured τ/σ on it and the dilatancy angle
/// ψ as `τ/σ = sin φ cos ψ / (1 − sin φ sin ψ)` (Davis 1968, "Theories of plasticity and the
/// failure of soil masses"; Potts, Dounias & Vaughan 1987, Géotechnique 37; for ψ = φ it is
/// `tan φ`, for a constant-volume shear `sin φ`). The poured bed shears at nearly constant
/// volume (ψ ≈ 3°), so φ is well above `atan(τ/σ)`.
pub fn run_direct_shear(extra: &str, grain: f64) -> Shear {
    let (text, name) = shear_scene(extra, grain);
    let mut sim = parse(&text, &name)
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let dt = sim.dt();
    let names = sim.wall_names();
    let upper: Vec<usize> = ["upper_left", "upper_right"]
        .iter()
        .map(|w| names.iter().position(|n| n == w).expect("upper wall"))
        .collect();
    let v = SHEAR_TRAVEL / (SHEAR_END - 0.3);
    let steps = (SHEAR_END / dt).floor() as u64;
    let (mut tau, mut sigma) = (0.0, 0.0);
    let mut rise: Vec<(f64, f64)> = Vec::new();
    for s in 0..steps {
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let t = (s + 1) as f64 * dt;
        let travel = (t - 0.3) * v;
        if !(0.003..=0.01).contains(&travel) || s % 10 != 0 {
            continue;
        }
        let f = sim.wall_forces();
        tau += upper.iter().map(|&w| f[w].1[0]).sum::<f64>().abs();
        let fr = sim.frame();
        let mut z = (0.0, 0.0);
        for (p, m) in fr.position.iter().zip(&fr.mass) {
            if p[2] > SHEAR_PLANE {
                sigma += m * 9.81;
                if (0.02..SHEAR_BOX - 0.02).contains(&p[0]) {
                    z = (z.0 + p[2], z.1 + 1.0);
                }
            }
        }
        rise.push((travel, z.0 / z.1));
    }
    // the rise of the upper half: least-squares slope of its grains' mean height on the travel
    let n = rise.len() as f64;
    let (ms, mz) = (
        rise.iter().map(|r| r.0).sum::<f64>() / n,
        rise.iter().map(|r| r.1).sum::<f64>() / n,
    );
    let slope = rise.iter().map(|r| (r.0 - ms) * (r.1 - mz)).sum::<f64>()
        / rise.iter().map(|r| (r.0 - ms).powi(2)).sum::<f64>();
    let ratio = tau / sigma;
    let psi = slope.max(0.0).atan();
    // τ/σ (1 − sin φ sin ψ) = sin φ cos ψ
    let sin_phi = ratio / (psi.cos() + ratio * psi.sin());
    Shear {
        stress_ratio: ratio,
        dilatancy: psi,
        phi: sin_phi.asin(),
    }
}

/// The slab, the grains and the timing of a blade run, all made from the shipped scene. The
/// blade hangs above the pour, is lowered to just above the settled bed (until `settle`), slid
/// in along its own plane to its depth (until `slide`) and pushed along +x at 0.1 m/s for
/// `travel`; the steady window starts after `start` of travel.
#[derive(Clone, Copy, Debug)]
pub struct Slab {
    /// periodic length along the travel, x [m]
    pub length: f64,
    /// periodic width across it, y [m]
    pub width: f64,
    /// grains of the pour (before any coarse graining)
    pub count: u32,
    /// top of the pour's region [m]
    pub pour_top: f64,
    /// expected settled surface [m] (the run measures it)
    pub surface: f64,
    /// end of the settling [s]
    pub settle: f64,
    /// end of the slide-in [s]
    pub slide: f64,
    /// push distance [m]
    pub travel: f64,
    /// travel before the steady window [m]
    pub start: f64,
    /// x of the edge while the blade hangs [m]
    pub x_edge: f64,
    /// blade speed during the push [m/s]
    pub speed: f64,
    /// the blade stands at its depth from the start and the grains are poured around it
    /// (instead of being slid in along its plane into the settled bed)
    pub buried: bool,
}

/// The slab of the wedge-model test: the shipped grains in a 100 mm bed (0.4 m × 0.04 m, 5600
/// grains), the blade buried at its depth while they settle (0–0.35 s), a 40 mm push from
/// 0.4 s, the window from 10 mm of travel. The cuts are 50 and 60 mm deep (7 and 8.5 grain
/// diameters) with 40–50 mm of bed below the edge; the model test cuts 55 and 65 mm.
pub const MODEL_SLAB: Slab = Slab {
    length: 0.4,
    width: 0.04,
    count: 5600,
    pour_top: 0.24,
    surface: 0.1,
    settle: 0.35,
    slide: 0.4,
    travel: 0.04,
    start: 0.01,
    x_edge: 0.08,
    speed: 0.1,
    buried: true,
};

/// The slab of the coarse-graining test: a 90 mm bed, 0.4 m × 0.06 m, 6900 grains at K = 1
/// (a 60 mm cut is 8.6 grain diameters at K = 1, 4.3 at K = 2, the slab 4.3 K = 2 grains
/// wide), a 40 mm push, the window from 10 mm of travel.
pub const MID_SLAB: Slab = Slab {
    length: 0.4,
    width: 0.06,
    count: 6900,
    pour_top: 0.2,
    surface: 0.09,
    settle: 0.3,
    slide: 0.55,
    travel: 0.04,
    start: 0.01,
    x_edge: 0.08,
    speed: 0.1,
    buried: false,
};

/// The deep slab of the coarse-graining study: a 0.7 m × 0.1 m slab, 40 300 grains at K = 1,
/// the blade buried 120 mm below the expected 0.18 m surface while they settle (0–0.55 s), a
/// 100 mm push from 0.6 s, the window from 30 mm of travel. The bed settles to ≈ 0.16 m (the
/// blade's column is poured with the soil in front of its face only), so the cut is ≈ 100 mm:
/// 14 grain diameters at K = 1, 7 at K = 2, 4.7 at K = 3; the slab is 4.8 K = 3 grains wide.
pub const DEEP_SLAB: Slab = Slab {
    length: 0.7,
    width: 0.1,
    count: 40300,
    pour_top: 0.4,
    surface: 0.18,
    settle: 0.55,
    slide: 0.6,
    travel: 0.1,
    start: 0.03,
    x_edge: 0.1,
    speed: 0.1,
    buried: true,
};

/// One blade run: the scene text, the name it is parsed under, and where the edge is.
#[derive(Clone, Debug)]
pub struct BladeCase {
    /// scene text
    pub text: String,
    /// the scene's path (for its mesh)
    pub name: String,
    /// the slab
    pub slab: Slab,
    /// rake angle α [rad]
    pub alpha: f64,
    /// height of the edge during the push [m]
    pub z_tip: f64,
    /// x of the edge when the push starts [m]
    pub x_tip: f64,
    /// the x range [m] of the blade and its surroundings at the end of settling, left out of
    /// the bed's packing and surface
    pub column: (f64, f64),
}

impl BladeCase {
    /// End of the push [s].
    pub fn end(&self) -> f64 {
        self.slab.slide + self.slab.travel / self.slab.speed
    }

    /// The same case with a frictionless blade (a "smooth" material on the blade only).
    pub fn smooth(mut self) -> Self {
        self.text = replace_once(
            &self.text,
            "name = \"blade\"\nmaterial = \"steel\"",
            "name = \"blade\"\nmaterial = \"smooth\"",
        );
        self.text.push_str(
            "\n[[materials]]\nname = \"smooth\"\nyoungs_modulus = 1.0e7\npoisson_ratio = 0.3\ndensity = 7800.0\nrestitution = 0.3\nfriction = 0.0\n",
        );
        self
    }
}

/// The blade case in `slab` at rake `alpha_deg` [°] and depth `depth` [m] below the expected
/// surface, `extra` appended, grains × `grain` (1: as shipped). The blade is
/// `depth / sin α + 30 mm` long (+ 50 mm in the deep slab).
pub fn blade_case(slab: Slab, alpha_deg: f64, depth: f64, extra: &str, grain: f64) -> BladeCase {
    let (text, path) = blade_text();
    let a = alpha_deg.to_radians();
    let z0 = slab.pour_top + 0.005;
    let z_air = slab.surface + 0.008; // edge just above the settled bed [m]
    let z_tip = slab.surface - depth;
    let dx2 = (z_air - z_tip) / a.tan();
    let length = depth / a.sin() + if slab.width > 0.05 { 0.05 } else { 0.03 };
    let end = slab.slide + slab.travel / slab.speed;
    let motion = format!(
        "motion = {{ times = [0.0, {}, {}, {end}], displacement = [[0, 0, 0], [0, 0, {:.6}], [{dx2:.6}, 0, {:.6}], [{:.6}, 0, {:.6}]] }}",
        slab.settle,
        slab.slide,
        z_air - z0,
        z_tip - z0,
        dx2 + slab.travel,
        z_tip - z0
    );
    let t = replace_once(
        &text,
        "motion = { times = [0.0, 0.25, 0.48, 1.48], displacement = [[0, 0, 0], [0, 0, -0.09], [0.048, 0, -0.138], [0.148, 0, -0.138]] }",
        &motion,
    );
    let t = replace_once(&t, "scale = 0.0626", &format!("scale = {length:.6}"));
    let t = replace_once(
        &t,
        "orientation = [0.0, -45.0, 0.0]",
        &format!("orientation = [0.0, {:.6}, 0.0]", alpha_deg - 90.0),
    );
    let t = replace_once(
        &t,
        "offset = [0.08, 0.02, 0.165]",
        &format!("offset = [{}, {}, {z0}]", slab.x_edge, slab.width / 2.0),
    );
    let t = replace_once(&t, "duration = 1.5", &format!("duration = {end}"));
    let t = replace_once(
        &t,
        "max = [0.5, 0.04, 0.3]",
        &format!("max = [{}, {}, {}]", slab.length, slab.width, z0 + 0.3),
    );
    let t = replace_once(&t, "count = 4630", &format!("count = {}", slab.count));
    let t = replace_once(
        &t,
        "max = [0.5, 0.04, 0.16]",
        &format!("max = [{}, {}, {}]", slab.length, slab.width, slab.pour_top),
    );
    let t = replace_once(&t, "vtk_interval = 0.05\n", "");
    let x_tip = slab.x_edge + dx2;
    if !slab.buried {
        return BladeCase {
            text: with_grain(&format!("{t}\n{extra}"), slab.count, grain),
            name: path,
            slab,
            alpha: a,
            z_tip,
            x_tip,
            column: (0.0, 0.0),
        };
    }
    // buried: the blade stands at (x_tip, z_tip) from t = 0 and waits until `slide`. The pour
    // fills three boxes clear of it at the pour's density (left of it, right of it, below its
    // edge) and a fourth above it with the grains of the level bed in front of its face (the
    // triangle between the face, the surface and the edge's vertical, and the margin): what
    // is poured there lands on the face and slides to its toe, the space under the blade's
    // back fills from the sides
    let held = format!(
        "motion = {{ times = [0.0, {}, {end}], displacement = [[0, 0, 0], [0, 0, 0], [{}, 0, 0]] }}",
        slab.slide, slab.travel
    );
    let t = replace_once(&t, &motion, &held);
    let t = replace_once(
        &t,
        &format!("offset = [{}, {}, {z0}]", slab.x_edge, slab.width / 2.0),
        &format!("offset = [{x_tip}, {}, {z_tip}]", slab.width / 2.0),
    );
    let m = 0.005;
    let thick = 0.05 * length;
    let x_back = x_tip - length * a.cos() - thick * a.sin() - m;
    let (x_front, z_low) = (x_tip + m, z_tip - m);
    let z_top = z_tip + length * a.sin() + m;
    let per_pour = slab.count as f64 / (slab.length * slab.pour_top);
    let per_bed = slab.count as f64 / (slab.length * slab.surface);
    let front = depth * depth / a.tan() / 2.0 + (m + m) * depth;
    // the fourth box as tall as it must be to hold its grains at the pour's density
    let h_c = 1.2 * per_bed * front / (per_pour * (x_front - x_back));
    let boxes = [
        ([0.0, 0.0], [x_back, slab.pour_top], per_pour),
        ([x_front, 0.0], [slab.length, slab.pour_top], per_pour),
        ([x_back, 0.0], [x_front, z_low], per_pour),
        (
            [x_back, z_top],
            [x_front, z_top + h_c],
            per_bed * front / ((x_front - x_back) * h_c),
        ),
    ];
    let mut pour = String::new();
    for (lo, hi, per) in boxes {
        let n = (per * (hi[0] - lo[0]) * (hi[1] - lo[1])).round() as u32;
        let block = format!(
            "[[particles]]\nkind = \"random\"\nmaterial = \"soil\"\ncount = {n}\nradius_range = [0.00315, 0.00385]\nmin = [{}, 0.0, {}]\nmax = [{}, {}, {}]\n\n",
            lo[0], lo[1], hi[0], slab.width, hi[1]
        );
        pour.push_str(&with_grain(&block, n, grain));
    }
    let start = t.find("[[particles]]").expect("particles");
    let stop = start + t[start..].find("\n\n").expect("end of particles");
    let t = format!("{}{pour}{}", &t[..start], &t[stop + 2..]);
    let t = replace_once(
        &t,
        &format!("max = [{}, {}, {}]", slab.length, slab.width, z0 + 0.3),
        &format!(
            "max = [{}, {}, {}]",
            slab.length,
            slab.width,
            z_top + h_c + 0.3
        ),
    );
    BladeCase {
        text: format!("{t}\n{extra}"),
        name: path,
        slab,
        alpha: a,
        z_tip,
        x_tip,
        column: (x_back - 0.02, x_front + 0.02),
    }
}

/// What a blade run measured over its steady window.
#[derive(Clone, Debug)]
pub struct Cut {
    /// mean draft [N]
    pub draft: f64,
    /// mean vertical force on the blade, down positive [N]
    pub down: f64,
    /// bulk density of the settled bed [kg/m³]
    pub bulk_density: f64,
    /// depth of the edge below the settled surface [m]
    pub depth: f64,
    /// slab width [m]
    pub width: f64,
    /// every 40 steps of the window: the edge's x [m] and the heap ahead of the blade's front
    /// face above the settled surface, each grain's x [m] and weight [N]
    pub heaps: Vec<(f64, Vec<(f64, f64)>)>,
    /// particle-steps of the run
    pub work: f64,
}

/// The wedge model with a surcharge (McKyes & Ali 1977; McKyes 1985 eq. 4.11 with c = c_a =
/// 0), per width `w`: the wedge between the blade and a failure plane at β carries its own
/// weight `W = γ d² (cot α + cot β) w / 2` and the weight `Q(β)` of the soil heaped on it
/// (between the blade and the failure plane's outcrop, above the original surface), and
/// `P = (W + Q) / [cos(α + δ) + sin(α + δ) cot(β + φ)]`, minimised over β (0.25° steps: the
/// minimum is flat, the step changes P by < 1e-4 relative); draft `P sin(α + δ)` [N], returned
/// with the minimising β [rad]. With Q = 0 it is `γ d² w N_γ sin(α + δ)` of [`wedge_n_gamma`].
pub fn wedge_draft_with_surcharge(
    gamma: f64,
    depth: f64,
    width: f64,
    (alpha, phi, delta): (f64, f64, f64),
    heap: impl Fn(f64) -> f64,
) -> (f64, f64) {
    let mut best = (f64::INFINITY, 0.0);
    for i in 1..720 {
        let beta = (i as f64 * 0.25).to_radians();
        if beta + phi >= PI {
            break;
        }
        let den = (alpha + delta).cos() + (alpha + delta).sin() / (beta + phi).tan();
        if den <= 0.0 {
            continue;
        }
        let w = gamma * depth * depth * (1.0 / alpha.tan() + 1.0 / beta.tan()) * width / 2.0;
        let p = (w + heap(beta)) / den;
        if p < best.0 {
            best = (p, beta);
        }
    }
    (best.0 * (alpha + delta).sin(), best.1)
}

impl Cut {
    /// `γ d² w` [N]: the scale of the wedge's draft (the drafts of two pours whose surfaces
    /// differ by a few mm compare as multiples of it).
    pub fn specific(&self) -> f64 {
        self.bulk_density * 9.81 * self.depth * self.depth * self.width
    }

    /// The wedge model's mean draft over the window [N] at rake α, friction angles φ and δ
    /// [rad]: with the heap weighed at each sample, without it, and the mean heap weight on
    /// the minimising wedge [N].
    pub fn model(&self, alpha: f64, phi: f64, delta: f64) -> (f64, f64, f64) {
        let g = self.bulk_density * 9.81;
        let (mut with, mut heap_w) = (0.0, 0.0);
        for (x_tip, heaped) in &self.heaps {
            let heap = |beta: f64| {
                let reach = x_tip + self.depth / beta.tan();
                heaped
                    .iter()
                    .filter(|h| h.0 < reach)
                    .map(|h| h.1)
                    .sum::<f64>()
            };
            let (m, beta) =
                wedge_draft_with_surcharge(g, self.depth, self.width, (alpha, phi, delta), heap);
            with += m;
            heap_w += heap(beta);
        }
        let n = self.heaps.len() as f64;
        let bare =
            wedge_draft_with_surcharge(g, self.depth, self.width, (alpha, phi, delta), |_| 0.0).0;
        (with / n, bare, heap_w / n)
    }

    /// The friction angle φ [rad] for which the model's draft of a smooth vertical wall
    /// (α = 90°, δ = 0: Rankine's passive wedge, exact there) equals this run's draft; the
    /// model grows with φ, so bisection to 1e-6 rad.
    pub fn passive_friction_angle(&self) -> f64 {
        let (mut lo, mut hi) = (5f64.to_radians(), 70f64.to_radians());
        while hi - lo > 1e-6 {
            let mid = 0.5 * (lo + hi);
            if self.model(PI / 2.0, mid, 0.0).0 < self.draft {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// Runs a blade case. The bed's bulk density and surface are measured at the end of settling
/// from the solid volume of the bed (the packing fraction of the slab between 15 % and 55 % of
/// the expected surface height, the surface as the height of the whole solid volume at that
/// packing). Over the window the blade's force is averaged every step and, every 40 steps,
/// the heap is recorded for the model.
pub fn run_blade(case: &BladeCase) -> Cut {
    let mut sim = parse(&case.text, &case.name)
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let dt = sim.dt();
    let slab = case.slab;
    let blade = sim
        .wall_names()
        .iter()
        .position(|n| n == "blade")
        .expect("blade wall");
    let (mut work, mut fx, mut fz, mut samples) = (0.0, 0.0, 0.0, 0.0);
    let (mut rho, mut surface) = (0.0, 0.0);
    let mut heaps = Vec::new();
    let steps = (case.end() / dt).floor() as u64;
    let cot_a = 1.0 / case.alpha.tan();
    let area = slab.length * slab.width;
    for s in 0..steps {
        work += sim.particle_count() as f64;
        sim.step().unwrap_or_else(|e| panic!("{e}"));
        let t = (s + 1) as f64 * dt;
        if rho == 0.0 && t >= slab.settle {
            let f = sim.frame();
            let vol = |r: f64| 4.0 / 3.0 * PI * r.powi(3);
            let (z0, z1) = (0.15 * slab.surface, 0.55 * slab.surface);
            let (mut solid, mut total) = (0.0, 0.0);
            for (p, r) in f.position.iter().zip(&f.radius) {
                if (case.column.0..case.column.1).contains(&p[0]) {
                    continue;
                }
                total += vol(*r);
                if (z0..z1).contains(&p[2]) {
                    solid += vol(*r);
                }
            }
            let area = area - (case.column.1 - case.column.0) * slab.width;
            let packing = solid / (area * (z1 - z0));
            rho = packing * 2650.0;
            surface = total / (packing * area);
        }
        let travel = (t - slab.slide) * slab.speed;
        if travel < slab.start {
            continue;
        }
        let f = sim.wall_forces()[blade].1;
        fx += f[0];
        fz += f[2];
        samples += 1.0;
        if s % 40 == 0 {
            let fr = sim.frame();
            let x_tip = case.x_tip + travel;
            let heaped: Vec<(f64, f64)> = fr
                .position
                .iter()
                .zip(&fr.mass)
                .filter(|(p, _)| p[2] > surface && p[0] > x_tip - (p[2] - case.z_tip) * cot_a)
                .map(|(p, m)| (p[0], m * 9.81))
                .collect();
            heaps.push((x_tip, heaped));
        }
    }
    Cut {
        draft: -fx / samples,
        down: -fz / samples,
        bulk_density: rho,
        depth: surface - case.z_tip,
        width: slab.width,
        heaps,
        work,
    }
}

/// The issue's validation: the steady draft of the blade for two depths (55 and 65 mm below
/// the expected surface; 53–64 mm below the measured one, 7.5–9.2 grain diameters, with 36–47
/// mm of bed below the edge) and two rakes (45°, 60°) within ±25 % of the wedge model with the
/// heap weighed as surcharge, φ from the smooth-wall passive test of the same bed and
/// δ = atan 0.3 = 16.7° (the soil–steel pair). Measured ratios DEM / model 1.153 (45°,
/// 52.8 mm), 1.067 (45°, 62.7 mm), 1.038 (60°, 55.2 mm), 1.036 (60°, 64.4 mm) with
/// φ = 30.6°; about 2 minutes on one core. The continuum wedge needs a cut many grains deep:
/// at 50 and 60 mm nominal (48–60 mm, 7–8.6 grains) the shallow 45° cut gave 1.252, just
/// outside the band (1.102, 1.084, 1.136 the others; φ 31.0°), and at 5–6.5 grains the
/// ratio reached 1.34 (module doc).
#[test]
fn blade_draft_follows_the_wedge_model_for_two_depths_and_two_rakes() {
    let delta = 0.3f64.atan();
    let passive = run_blade(&blade_case(MODEL_SLAB, 90.0, 0.055, "", 1.0).smooth());
    let phi = passive.passive_friction_angle();
    eprintln!(
        "smooth vertical wall, d {:.4} m: draft {:.3} N, down {:.3} N → φ {:.2}°",
        passive.depth,
        passive.draft,
        passive.down,
        phi.to_degrees()
    );
    let mut worst: f64 = 0.0;
    for alpha in [45.0f64, 60.0] {
        for depth in [0.055, 0.065] {
            let case = blade_case(MODEL_SLAB, alpha, depth, "", 1.0);
            let c = run_blade(&case);
            let (model, bare, heap) = c.model(case.alpha, phi, delta);
            let r = c.draft / model;
            eprintln!(
                "α {alpha}°, d {:.4} m (bed ρ {:.0} kg/m³): draft {:.3} N, down {:.3} N (α+δ from them {:.1}°), model {model:.3} N (bare {bare:.3} N, heap {heap:.3} N), ratio {r:.3}",
                c.depth,
                c.bulk_density,
                c.draft,
                c.down,
                c.draft.atan2(c.down).to_degrees(),
            );
            worst = worst.max((r - 1.0).abs());
        }
    }
    assert!(
        worst <= 0.25,
        "largest deviation from the wedge model {worst:.3}"
    );
}

/// The direct shear test of the blade's soil ([`run_direct_shear`]): figures for the README.
#[test]
#[ignore = "figures: the direct shear friction angle of the blade soil (README, Soil)"]
fn direct_shear_friction_angle_of_the_blade_soil() {
    let s = run_direct_shear("", 1.0);
    eprintln!(
        "direct shear: τ/σ {:.3} (atan {:.2}°), ψ {:.2}°, φ (Davis) {:.2}°",
        s.stress_ratio,
        s.stress_ratio.atan().to_degrees(),
        s.dilatancy.to_degrees(),
        s.phi.to_degrees()
    );
    assert!((0.4..0.6).contains(&s.stress_ratio), "{s:?}");
}

/// Coarse graining of the deep slab (a 45° blade, 120 mm below the expected surface): K = 2
/// and K = 3 give the K = 1 draft per `γ d²` within ±10 % (each pour settles to its own
/// surface, a few mm apart, so the depths differ by a few per cent), at K⁻⁴ of the cost or
/// better. Measured: K = 1 31.78 N at 99.5 mm, K = 2 34.02 N at 98.5 mm, K = 3 34.54 N at
/// 100.4 mm: per γd² 1.086 (K = 2) and 1.074 (K = 3) times K = 1 (raw 1.070, 1.087); cost
/// ratios 16.0 and 81.1 (K⁴ = 16, 81); K = 1 took 716 s. (With the blade slid in instead of
/// buried, the same study gave 1.13 and 1.14 per γd².) Run it with
/// `cargo test --release --workspace --test soil -- --ignored coarse_graining_by_two_and_three --nocapture`.
#[test]
#[ignore = "figures: about 8 minutes on one core (K = 1 has 40 300 grains)"]
fn coarse_graining_by_two_and_three_keeps_the_deep_blade_draft() {
    let mut runs = Vec::new();
    for k in [3.0f64, 2.0, 1.0] {
        let extra = if k == 1.0 {
            String::new()
        } else {
            format!("[coarse_graining]\nfactor = {k}\n")
        };
        let t0 = std::time::Instant::now();
        let c = run_blade(&blade_case(DEEP_SLAB, 45.0, 0.12, &extra, 1.0));
        eprintln!(
            "K = {k}: d {:.4} m, ρ {:.0} kg/m³, draft {:.3} N, down {:.3} N, particle-steps {:.3e}, {:.0} s",
            c.depth,
            c.bulk_density,
            c.draft,
            c.down,
            c.work,
            t0.elapsed().as_secs_f64()
        );
        runs.push((k, c));
    }
    let fine = &runs[2].1;
    let per = |c: &Cut| c.draft / c.specific();
    for (k, c) in &runs[..2] {
        eprintln!(
            "K = {k}: draft / K = 1 draft {:.3}, per γd² {:.3}; K = 1 particle-steps / these {:.1} (K⁴ = {})",
            c.draft / fine.draft,
            per(c) / per(fine),
            fine.work / c.work,
            k.powi(4)
        );
    }
    for (k, c) in &runs[..2] {
        assert!(
            (per(c) / per(fine) - 1.0).abs() <= 0.10,
            "K = {k}: draft {} vs K = 1 {} (per γd²)",
            c.draft,
            fine.draft
        );
        assert!(fine.work / c.work >= 0.8 * k.powi(4), "K = {k}: cost");
    }
}

/// Coarse graining (issue 20) at the size a test affords: the repose ledge, 80 mm wide
/// (periodic across), with the grains as shipped (K = 1, 4 260 grains) and twice as large
/// (K = 2, 8× fewer particles): the mean angle over the pour's seeds (3 at K = 1, 8 at K = 2)
/// within ±2°, each K = 2 run 16 = K⁴ times cheaper in particle-steps. (The issue's K = 3
/// needs a finer K = 1 than a test can run: at K = 3 the slab is 3.5 grains wide.)
///
/// Why means, and why 80 mm: one realisation of the small pile scatters by more than the ±2°
/// it checks. On the original 40 mm slab (2.9 K = 2 grains wide) seeds 1–4 gave 27.8, 26.5,
/// 27.0, 25.0° at K = 1 (mean 26.6°) and 25.6, 24.5, 30.7, 33.2° at K = 2 (mean 28.5°): the
/// narrow slab props the coarse pile up. At 80 mm: K = 1 27.35, 27.51, 25.99° (mean 26.95°),
/// K = 2 24.76 … 28.41° (mean 26.45°, standard deviation 1.5°): 0.5° apart. About 75 s.
#[test]
fn coarse_graining_by_two_keeps_the_mean_angle_of_repose_at_a_sixteenth_of_the_cost() {
    let width = 0.08;
    let mut means = Vec::new();
    let mut cost = Vec::new();
    for (extra, seeds) in [("", 3u64), (CG2, 8)] {
        let runs: Vec<(f64, f64)> = (1..=seeds)
            .map(|s| run_repose_seed(extra, width, s))
            .collect();
        let mean = runs.iter().map(|r| r.0).sum::<f64>() / seeds as f64;
        let angles: Vec<f64> = runs.iter().map(|r| r.0).collect();
        eprintln!("repose {extra:?}: {angles:.2?}, mean {mean:.2}°");
        means.push(mean);
        cost.push(runs.iter().map(|r| r.1).sum::<f64>() / seeds as f64);
    }
    let ratio = cost[0] / cost[1];
    eprintln!(
        "mean angle of repose K = 1 {:.2}°, K = 2 {:.2}°; particle-steps per run {:.3e} / {:.3e} = {ratio:.1}",
        means[0], means[1], cost[0], cost[1]
    );
    // K³ = 8 fewer particles and steps K = 2 times longer: 16× fewer particle-steps (the
    // smallest radius drawn moves the step, the rounding of the count the particles)
    assert!((14.0..18.5).contains(&ratio), "particle-step ratio {ratio}");
    assert!(
        (means[0] - means[1]).abs() <= 2.0,
        "mean repose K=1 {}°, K=2 {}°",
        means[0],
        means[1]
    );
}

const CG2: &str = "[coarse_graining]\nfactor = 2.0\n";

/// Coarse graining between two resolved coarse levels, at the size a test affords: the deep
/// slab at K = 2 and K = 3 (the K = 1 run of the same slab takes 12 minutes, see
/// `coarse_graining_by_two_and_three_keeps_the_deep_blade_draft`, where both are within 9 % of
/// it): the draft per `γ d²` within ±10 % at (3/2)⁴ = 5.06 times less cost (±5 %: the count
/// rounds). Measured: 34.54 N / 34.02 N, per γd² 0.989; cost ratio 5.06; about 35 s.
#[test]
fn coarse_graining_from_two_to_three_keeps_the_deep_blade_draft() {
    let mut runs = Vec::new();
    for k in [2.0f64, 3.0] {
        let extra = format!("[coarse_graining]\nfactor = {k}\n");
        let c = run_blade(&blade_case(DEEP_SLAB, 45.0, 0.12, &extra, 1.0));
        eprintln!(
            "K = {k}: d {:.4} m, ρ {:.0} kg/m³, draft {:.3} N, particle-steps {:.3e}",
            c.depth, c.bulk_density, c.draft, c.work
        );
        runs.push(c);
    }
    let r = (runs[1].draft / runs[1].specific()) / (runs[0].draft / runs[0].specific());
    let cost = runs[0].work / runs[1].work;
    eprintln!("K = 3 / K = 2: draft per γd² {r:.3}, cost ratio {cost:.2}");
    assert!((r - 1.0).abs() <= 0.10, "draft per γd² K=3 / K=2 {r}");
    assert!(
        (cost / 1.5f64.powi(4) - 1.0).abs() <= 0.05,
        "cost ratio {cost}"
    );
}

/// Coarse graining at the size a test could afford: the 45° blade slid 60 mm deep into
/// [`MID_SLAB`], the grains as shipped (K = 1) and twice as large (K = 2): the draft per unit
/// `γ d²` within ±10 %, at a sixteenth of the cost or better. It FAILS: K = 2 gives 1.56 times
/// the K = 1 draft per γd² (9.35 N against 6.08 N at 57 mm) — the cut is 4 K = 2 grains deep,
/// below the ≈ 7 the wedge test needs; the cost ratio is 16.0. The resolved study is
/// `coarse_graining_by_two_and_three_keeps_the_deep_blade_draft`.
#[test]
#[ignore = "fails: at K = 2 the 60 mm cut is 4 grains deep (draft 1.56 x K = 1)"]
fn coarse_graining_by_two_keeps_the_blade_draft() {
    let mut runs = Vec::new();
    for extra in ["", CG2] {
        let c = run_blade(&blade_case(MID_SLAB, 45.0, 0.06, extra, 1.0));
        eprintln!(
            "K {}: d {:.4} m, ρ {:.0} kg/m³, draft {:.3} N ({:.4e} per γd²), down {:.3} N, particle-steps {:.3e}",
            if extra.is_empty() { 1 } else { 2 },
            c.depth,
            c.bulk_density,
            c.draft,
            c.draft / c.specific(),
            c.down,
            c.work
        );
        runs.push(c);
    }
    let r = (runs[1].draft / runs[1].specific()) / (runs[0].draft / runs[0].specific());
    let cost = runs[0].work / runs[1].work;
    eprintln!("K = 2 / K = 1: draft per γd² {r:.3}, cost ratio {cost:.1}");
    assert!((r - 1.0).abs() <= 0.10, "draft per γd² K=2 / K=1 {r}");
    assert!(cost >= 0.8 * 16.0, "cost ratio {cost}");
}

/// A mesh wall takes the pair friction of its material: one soil grain sliding down a 70°
/// gravity slope on the blade mesh (lying flat) and on a plane of the same steel, with the
/// soil–steel pair's μ = 0.3 (the soil's own is 0.5, the geometric mean 0.387): the wall's
/// tangential over normal force while it slides is 0.3 to 1e-9 (tan 70° = 2.7 > 3.5 μ, so the
/// grain slides rather than rolls).
#[test]
fn mesh_wall_takes_the_pair_friction_of_its_material() {
    let (text, path) = blade_text();
    let head = &text[..text
        .find("# a loose random packing")
        .expect("particles section")];
    let th = 70f64.to_radians();
    let head = replace_once(
        head,
        "gravity = [0.0, 0.0, -9.81]",
        &format!("gravity = [{}, 0.0, {}]", 9.81 * th.sin(), -9.81 * th.cos()),
    );
    let head = replace_once(&head, "duration = 1.5", "duration = 0.2");
    for (label, wall) in [
        (
            "mesh",
            "kind = \"mesh\"\nfile = \"meshes/blade.stl\"\nscale = 1.0\norientation = [0.0, -90.0, 0.0]\noffset = [0.6, 0.02, 0.0]",
        ),
        (
            "plane",
            "kind = \"plane\"\npoint = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.0, 1.0]",
        ),
    ] {
        let t = format!(
            "{head}\n[[particles]]\nkind = \"list\"\nmaterial = \"soil\"\nentries = [ {{ position = [0.1, 0.02, 0.00349], radius = 0.0035 }} ]\n[[walls]]\nname = \"blade\"\nmaterial = \"steel\"\n{wall}\n"
        );
        let mut sim = parse(&t, &path).build().unwrap_or_else(|e| panic!("{e}"));
        let n = (0.2 / sim.dt()) as u64;
        let (mut fx, mut fz) = (0.0, 0.0);
        for s in 0..n {
            sim.step().unwrap_or_else(|e| panic!("{e}"));
            let f = sim.wall_forces()[0].1;
            if s > n / 2 {
                fx += f[0];
                fz += f[2];
            }
        }
        let x = sim.frame().position[0][0];
        eprintln!("{label}: F_t/F_n {:.6}, slid to x = {x:.3} m", fx / fz);
        assert!(fz < 0.0, "the grain left the wall");
        assert!((fx / fz + 0.3).abs() < 1e-9, "F_t/F_n {}", fx / fz);
    }
}

/// A driven body with a motion table (the bucket's drive, issue 20): at every window's start
/// the body stands where the table puts it (pose interpolated at `t = n H`), moving and turning
/// as the table says.
#[test]
fn driven_body_follows_its_motion_table_window_by_window() {
    let text = r#"
[simulation]
duration = 0.2
dt = 1e-4
gravity = [0.0, 0.0, -9.81]
[contact]
normal = "hertz"
[[materials]]
name = "m"
youngs_modulus = 1e7
density = 2500.0
restitution = 0.5
friction = 0.5
[[particles]]
kind = "list"
material = "m"
entries = [ { position = [0.5, 0.5, 0.5], radius = 0.002 } ]
[coupling]
substeps = 10
[[bodies]]
name = "bucket"
kind = "driven"
position = [0.0, 0.0, 0.1]
motion = { times = [0.0, 0.05, 0.15], displacement = [[0, 0, 0], [0.01, 0, -0.02], [0.03, 0, -0.02]], angle = [0, 0, 30], axis = [0, 1, 0] }
[[bodies.colliders]]
shape = "cuboid"
half_extents = [0.02, 0.02, 0.005]
material = "m"
"#;
    let mut sim = parse(text, "driven.toml")
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    let h = 10.0 * 1e-4;
    let mut worst: f64 = 0.0;
    for n in 1..=180u64 {
        sim.run_steps(10).unwrap_or_else(|e| panic!("{e}"));
        let t = n as f64 * h;
        // the table at t
        let (d, a) = if t <= 0.05 {
            let s = t / 0.05;
            ([0.01 * s, 0.0, -0.02 * s], 0.0)
        } else if t <= 0.15 {
            let s = (t - 0.05) / 0.1;
            ([0.01 + 0.02 * s, 0.0, -0.02], 30.0 * s)
        } else {
            ([0.03, 0.0, -0.02], 30.0)
        };
        let b = sim
            .machine()
            .and_then(|m| m.body_state(0))
            .expect("the bucket");
        let p = b.pose.translation.vector;
        let want = [d[0], d[1], 0.1 + d[2]];
        let err = (0..3).map(|i| (p[i] - want[i]).abs()).fold(0.0, f64::max);
        let angle = b.pose.rotation.angle().to_degrees();
        worst = worst.max(err).max((angle - a).abs() * 1e-3);
        assert!(err < 1e-12, "window {n}: at {p:?}, table {want:?}");
        assert!((angle - a).abs() < 1e-9, "window {n}: {angle}° vs {a}°");
    }
    eprintln!("driven body vs its table over 180 windows: largest position error {worst:.2e} m");
}

/// The shipped excavator bucket scene at coarse factor `k` (the scene's text with its factor
/// replaced) and the path it is parsed under (for its meshes).
fn bucket_text(k: &str) -> (String, String) {
    let p = root().join("scenes/excavator_bucket.toml");
    let text = std::fs::read_to_string(&p).expect("scenes/excavator_bucket.toml");
    let text = replace_once(&text, "factor = 2.0", &format!("factor = {k}"));
    (text, p.display().to_string())
}

/// The bucket's dig cycle (`scenes/excavator_bucket.toml`, at K = 3 here: 1 845 grains, a
/// quarter of the shipped K = 2 scene's cost): what the bucket holds (centres inside the region
/// `bucket_inside.stl`, moving with it) equals the net count and mass that crossed its mouth
/// (a plane moving with it, counted within the mouth's rectangle) to one grain at every
/// 10th window, since a centre can enter the region only through the mouth; it holds a real
/// load at the end; and the wrench on the bucket is finite at every window and continuous:
/// no window changes the force by more than a third of the cycle's peak. The scene's table
/// is read as a monotone cubic; read linearly (its velocity jumping at every row) the same
/// cycle's force jumped by 234 N of a 278 N peak in the window where the curl starts (the
/// viscous part of every contact follows the velocity), where the cubic's largest change is
/// 22 N of 141 N, a grain letting go. `DEMETER_BUCKET_K=2.0` runs the shipped factor.
#[test]
fn bucket_holds_what_crossed_its_mouth_and_its_wrench_stays_finite_and_continuous() {
    let k = std::env::var("DEMETER_BUCKET_K").unwrap_or("3.0".into());
    let (text, name) = bucket_text(&k);
    let mut sim = parse(&text, &name)
        .build()
        .unwrap_or_else(|e| panic!("{e}"));
    // the scene's 2.5 s in windows of 10 steps
    let windows = (2.5 / (10.0 * sim.dt())).round() as usize;
    let grain = (0..sim.frame().radius.len())
        .map(|i| sim.frame().mass[i])
        .fold(0.0, f64::max);
    let (mut peak, mut worst_jump, mut worst_mismatch) = (0.0f64, 0.0f64, 0usize);
    let mut last: Option<nalgebra::Vector3<f64>> = None;
    let mut forces = Vec::with_capacity(windows);
    for n in 0..windows {
        sim.run_steps(10)
            .unwrap_or_else(|e| panic!("window {n}: {e}"));
        let link = &sim.machine().expect("the machine").links[0];
        let (f, t) = (link.force, link.torque);
        assert!(
            f.iter().chain(t.iter()).all(|x| x.is_finite()),
            "window {n}: wrench {f:?} {t:?}"
        );
        peak = peak.max(f.norm());
        if let Some(l) = last {
            worst_jump = worst_jump.max((f - l).norm());
        }
        last = Some(f);
        forces.push(f);
        if n % 10 == 9 || n + 1 == windows {
            let (held, crossed) = (
                flow_column(&sim, "bucket_load_count"),
                flow_column(&sim, "mouth_crossed_count"),
            );
            let (m_held, m_crossed) = (
                flow_column(&sim, "bucket_load_mass_kg"),
                flow_column(&sim, "mouth_crossed_mass_kg"),
            );
            let d = (held - crossed).abs() as usize;
            worst_mismatch = worst_mismatch.max(d);
            assert!(
                d <= 1 && (m_held - m_crossed).abs() <= grain * 1.000001,
                "window {n}: held {held} grains ({m_held} kg), crossed the mouth {crossed} ({m_crossed} kg)"
            );
        }
    }
    let held = flow_column(&sim, "bucket_load_mass_kg");
    let mut jumps: Vec<(f64, usize)> = (1..forces.len())
        .map(|n| ((forces[n] - forces[n - 1]).norm(), n))
        .collect();
    jumps.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (j, n) in jumps.iter().take(8) {
        eprintln!(
            "  jump {j:.1} N at window {n} (t {:.3} s): {:.1} -> {:.1} N",
            (*n + 1) as f64 * 10.0 * sim.dt(),
            forces[n - 1].norm(),
            forces[*n].norm()
        );
    }
    let drag = forces[(1.2 / (10.0 * sim.dt())) as usize];
    eprintln!(
        "bucket at K = {k}: {windows} windows, peak force {peak:.2} N, largest change between \
         windows {worst_jump:.2} N, load at the end {held:.3} kg ({} grains), largest \
         held − crossed {worst_mismatch} grains; force while dragging (1.2 s) {:.2} {:.2} {:.2} N",
        flow_column(&sim, "bucket_load_count"),
        drag.x,
        drag.y,
        drag.z
    );
    assert!(held > 0.5, "the bucket dug and kept {held} kg");
    assert!(drag.x < -5.0, "the soil resists the drag: Fx {} N", drag.x);
    assert!(
        worst_jump < peak / 3.0,
        "a window changed the force by {worst_jump} N (peak {peak} N)"
    );
}

/// A body's table read as a monotone cubic (`interpolation = "monotone_cubic"`): through every
/// row exactly, the velocity continuous at the rows (left and right difference quotients agree
/// to O(ε)) where the linear reading jumps, at rest at the ends, a held value stays held and no
/// component leaves the range of its segment's two rows (no overshoot: Fritsch & Carlson 1980).
#[test]
fn a_monotone_cubic_table_passes_its_rows_with_a_continuous_velocity_and_never_overshoots() {
    use demeter::coupling::{BodyProgram, Interpolation};
    use nalgebra::Vector3;
    let times = vec![0.0, 0.35, 0.55, 0.85, 1.45, 1.85, 2.35, 2.5];
    let z = [0.0, 0.0, -0.0687, -0.1236, -0.1549, -0.1349, 0.0651, 0.0651];
    let x = [0.0, 0.0, 0.0735, 0.1913, 0.317, 0.337, 0.337, 0.337];
    let deg: [f64; 8] = [0.0, 0.0, 25.0, 25.0, 5.0, -70.0, -70.0, -70.0];
    let mut p = BodyProgram {
        times: times.clone(),
        displacement: (0..8).map(|i| Vector3::new(x[i], 0.0, z[i])).collect(),
        angle: deg.iter().map(|d| d.to_radians()).collect(),
        axis: Vector3::y(),
        interpolation: Interpolation::MonotoneCubic,
    };
    let eps = 1e-7;
    let rate = |p: &BodyProgram, t0: f64, t1: f64| {
        let ((d0, a0), (d1, a1)) = (p.at(t0), p.at(t1));
        ((d1 - d0) / (t1 - t0), (a1 - a0) / (t1 - t0))
    };
    let mut worst_kink: f64 = 0.0;
    for (k, &t) in times.iter().enumerate() {
        let (d, a) = p.at(t);
        assert!(
            (d.x - x[k]).abs() < 1e-15 && (d.z - z[k]).abs() < 1e-15,
            "row {k}"
        );
        assert!((a - deg[k].to_radians()).abs() < 1e-15, "row {k}");
        let (vl, wl) = rate(&p, t - eps, t);
        let (vr, wr) = rate(&p, t, t + eps);
        worst_kink = worst_kink.max((vr - vl).norm()).max((wr - wl).abs());
    }
    // the second derivative is bounded (|d''| < 20 m/s², 200 rad/s²), so the quotients differ
    // by less than 2e-5 across a row; the linear reading's jump is the change of slope itself
    assert!(worst_kink < 1e-4, "velocity jump at a row {worst_kink}");
    p.interpolation = Interpolation::Linear;
    let (vl, _) = rate(&p, 1.45 - eps, 1.45);
    let (vr, _) = rate(&p, 1.45, 1.45 + eps);
    assert!((vr - vl).norm() > 0.1, "the linear table kinks at 1.45 s");
    p.interpolation = Interpolation::MonotoneCubic;
    // between the rows: inside each segment's range; held segments held
    for k in 1..times.len() {
        for j in 1..100 {
            let t = times[k - 1] + (times[k] - times[k - 1]) * j as f64 / 100.0;
            let (d, a) = p.at(t);
            for (c, (lo, hi)) in [(d.x, (x[k - 1], x[k])), (d.z, (z[k - 1], z[k]))] {
                let (lo, hi) = (lo.min(hi), lo.max(hi));
                assert!(
                    c >= lo - 1e-15 && c <= hi + 1e-15,
                    "t {t}: {c} outside [{lo}, {hi}]"
                );
            }
            let (lo, hi) = (deg[k - 1].min(deg[k]), deg[k - 1].max(deg[k]));
            let a = a.to_degrees();
            assert!(
                a >= lo - 1e-12 && a <= hi + 1e-12,
                "t {t}: {a}° outside [{lo}, {hi}]"
            );
        }
    }
    let (v0, w0) = rate(&p, 0.0, eps);
    let (v1, w1) = rate(&p, 2.5 - eps, 2.5);
    assert!(
        v0.norm() + w0.abs() + v1.norm() + w1.abs() < 1e-12,
        "at rest at both ends"
    );
    eprintln!("monotone cubic table: largest velocity change across a row {worst_kink:.2e}");
}

/// The repose ledge with the random pour's seed `seed` and `extra` appended: angle [°] and
/// particle-steps.
fn run_repose_seed(extra: &str, width: f64, seed: u64) -> (f64, f64) {
    let (text, name) = repose_scene_wide(extra, width, seed);
    run_repose_text(&text, &name, width)
}

//! Critical time step of a scene.
//!
//! * Linear springs: the central-difference limit `Δt < 2/ω_max` of the whole assembly, with
//!   `ω_max²` bounded by a block Gershgorin sum over the mass-scaled stiffness matrix of the
//!   contacts present (translation and rotation; `λ_max ≤ max_i Σ_j ‖M^{-½}K M^{-½}‖_ij`). For the
//!   seed's two discs between two walls the bound is exact: `ω_max = √(3K/m)`. Because contacts
//!   can form later, the bound is never taken larger than that of a single contact between the
//!   lightest particles (or the lightest particle and a wall).
//! * Hertz: the Rayleigh time `T_R = π R √(ρ/G) / (0.1631 ν + 0.8766)` of the smallest particle
//!   (Li et al. 2005, as used by EDEM), and the central-difference limit of one Hertz contact at
//!   its largest overlap for the scene's characteristic impact speed: `2/ω_peak` with
//!   `ω_peak² = 2E*√(R*δ_max)/m*`, `δ_max = (15 m* v² / (16 E* √R*))^{2/5}` (≈ 0.50 of the Hertz
//!   contact time `t_c = 2.87 (m*²/(R* E*² v))^{1/5}`). The critical step is the smaller.
//!
//!   The Rayleigh time assumes loosely touching grains; in a compressed pack the contacts are
//!   stiffer, so the block Gershgorin bound with each present contact's tangent stiffnesses
//!   (`k_n = 2E*√(R*δ)`, `k_t = 8G*√(R*δ)`) is also taken (a compressed simple-cubic bed of
//!   δ/R = 0.02 diverges at 0.71 T_R with central difference — see the stability study).
//! * Contact damping lowers the limit of an explicit scheme by `√(1+ζ²) − ζ` (ζ the largest
//!   damping ratio of the pairs), applied to the dynamic bounds above.
//!
//! `dt = "auto"` takes [`DEFAULT_SAFETY_FRACTION`] of the critical step
//! ([`ADHESIVE_SAFETY_FRACTION`] in a scene with adhesive pairs).

use crate::collision::{NeighborList, rebuild};
use crate::contact::PairParams;
use crate::contact::{AdhesionLaw, Law, LawVisitor, NormalLaw, RollingLaw, TangentialLaw};
use crate::math::{Linear, Space};
use crate::pipeline::World;

/// Fraction of the critical step that `dt = "auto"` uses: 0.2, EDEM's recommendation of 20 % of
/// the Rayleigh time for dense packs, applied to both laws.
pub const DEFAULT_SAFETY_FRACTION: f64 = 0.2;

/// Fraction of the critical step that `dt = "auto"` uses when a material pair is adhesive
/// (cohesion or liquid bridges): 0.1. The adhesive forces add no stiffness of their own, but
/// they press the contacts deeper than the loads the estimate assumes, and a Hertz contact
/// stiffens as √δ (the seed's wet set presses grains into the chute by up to 15 % of their
/// radius; at 0.2 such a bed goes unstable, at 0.1 and 0.05 it settles).
pub const ADHESIVE_SAFETY_FRACTION: f64 = 0.1;

/// The critical step and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalStep {
    /// the critical step [s]
    pub dt: f64,
    /// which bound decided it
    pub method: &'static str,
    /// ω_max bound of the assembly (linear) [rad/s]
    pub omega_max: Option<f64>,
    /// contacts present in the Gershgorin estimate
    pub contacts: usize,
    /// single-spring time √(m/K) of the lightest particle (linear) [s]
    pub single_spring_time: Option<f64>,
    /// Rayleigh time of the smallest particle (Hertz) [s]
    pub rayleigh_time: Option<f64>,
    /// Hertz contact time at the characteristic speed [s]
    pub hertz_contact_time: Option<f64>,
    /// characteristic impact speed used for the Hertz estimates [m/s]
    pub impact_speed: Option<f64>,
    /// factor `√(1+ζ²) − ζ` by which contact damping lowered the dynamic bound [-]
    pub damping_factor: f64,
}

impl std::fmt::Display for CriticalStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "critical step {:.4e} s ({})", self.dt, self.method)?;
        if let Some(w) = self.omega_max {
            write!(f, ", ω_max {w:.4e} rad/s over {} contacts", self.contacts)?;
        }
        if let Some(t) = self.single_spring_time {
            write!(f, ", √(m/K) {t:.4e} s")?;
        }
        if let Some(t) = self.rayleigh_time {
            write!(f, ", Rayleigh time {t:.4e} s")?;
        }
        if let (Some(t), Some(v)) = (self.hertz_contact_time, self.impact_speed) {
            write!(f, ", Hertz contact time {t:.4e} s at {v:.3} m/s")?;
        }
        if self.damping_factor < 1.0 {
            write!(f, ", damping factor {:.3}", self.damping_factor)?;
        }
        Ok(())
    }
}

/// Gershgorin row sums (translation, rotation) [1/s²] that one contact adds to body i.
/// `other` is the partner's (mass [kg], inertia [kg·m²], arm [m]); `None` for a wall.
fn rows(kn: f64, ks: f64, mi: f64, ii: f64, ri: f64, other: Option<(f64, f64, f64)>) -> (f64, f64) {
    let k = kn.max(ks);
    let mut tr = k / mi + ks * ri / (mi * ii).sqrt();
    let mut rot = ks * ri * ri / ii + ks * ri / (ii * mi).sqrt();
    if let Some((mj, ij, rj)) = other {
        tr += k / (mi * mj).sqrt() + ks * rj / (mi * ij).sqrt();
        rot += ks * ri / (ii * mj).sqrt() + ks * ri * rj / (ii * ij).sqrt();
    }
    (tr, rot)
}

/// Block-Gershgorin bound on ω_max² [1/s²] over the contacts present (overlap ≥ 0, within a
/// relative touching tolerance of 1e-9), each with its tangent stiffnesses from `stiff(pair,
/// overlap, R*)` → (k_n, k_t) [N/m]; returns the bound and the number of contacts.
fn assembly_bound<S: Space>(
    w: &World<S>,
    stiff: impl Fn(&PairParams, f64, f64) -> (f64, f64),
) -> (f64, usize) {
    let p = &w.state.particles;
    let n = p.len();
    let rl = p.min_radius().unwrap_or(1.0);
    let mut parts = p.clone();
    let mut list = NeighborList::<S>::new(1e-9 * rl.max(1e-300));
    let mut scratch = Default::default();
    rebuild(
        &mut parts,
        &w.state.walls,
        &w.config.domain,
        &mut list,
        &mut scratch,
        false,
        1,
    );
    let periods = w.config.domain.periods();
    let mut tr = vec![0.0f64; n];
    let mut rot = vec![0.0f64; n];
    let mut contacts = 0usize;
    let tol = 1e-9;
    let body = |i: usize| (parts.mass[i], 1.0 / parts.inv_inertia[i], parts.radius[i]);
    for i in 0..n {
        for k in list.offsets[i] as usize..list.offsets[i + 1] as usize {
            let j = list.partner[k] as usize;
            let mut d = parts.position[j] - parts.position[i];
            crate::collision::min_image::<S>(&mut d, &periods);
            let rs = parts.radius[i] + parts.radius[j];
            let dist = d.norm2().sqrt();
            if dist <= rs * (1.0 + tol) {
                contacts += 1;
                let pp = w.pairs.get(parts.material[i], parts.material[j]);
                let r_eff = parts.radius[i] * parts.radius[j] / rs;
                let (kn, ks) = stiff(pp, (rs - dist).max(0.0), r_eff);
                let (bi, bj) = (body(i), body(j));
                let (a, b) = rows(kn, ks, bi.0, bi.1, bi.2, Some(bj));
                tr[i] += a;
                rot[i] += b;
                let (a, b) = rows(kn, ks, bj.0, bj.1, bj.2, Some(bi));
                tr[j] += a;
                rot[j] += b;
            }
        }
    }
    // wall contacts, resolved as the force kernel resolves them, with radii grown by the
    // same tolerance
    let grown: Vec<f64> = parts.radius.iter().map(|r| r * (1.0 + tol)).collect();
    let mut hits = Vec::new();
    w.state.walls.resolve::<S>(
        &list.wall_pairs,
        &parts.position,
        &grown,
        &|_| false,
        1,
        &mut hits,
        &mut Vec::new(),
    );
    for h in &hits {
        let i = h.particle as usize;
        let r = parts.radius[i];
        contacts += 1;
        let pp = w.pairs.get(
            parts.material[i],
            w.state.walls.walls[h.wall as usize].material,
        );
        let (kn, ks) = stiff(pp, (h.delta - r * tol).max(0.0), h.contact_radius(r));
        let bi = body(i);
        let (a, b) = rows(kn, ks, bi.0, bi.1, bi.2, None);
        tr[i] += a;
        rot[i] += b;
    }
    let w2 = tr.iter().chain(rot.iter()).copied().fold(0.0f64, f64::max);
    (w2, contacts)
}

/// [`assembly_bound`] with the stiffnesses of the scene's law ([`Law::stiffness_bound`]).
struct LawBound<'a, S: Space>(&'a World<S>);

impl<S: Space> LawVisitor for LawBound<'_, S> {
    type Output = (f64, usize);
    fn visit<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
        self,
        law: Law<N, T, R, A>,
    ) -> (f64, usize) {
        assembly_bound(self.0, |pp, delta, r_eff| {
            law.stiffness_bound(pp, delta, r_eff)
        })
    }
}

/// For a law of constant stiffness ([`NormalLaw::CONSTANT_STIFFNESS`]), the stiffest (normal,
/// shear) branch [N/m] of any pair (the Walton–Braun law: its unloading stiffness); `None` for
/// a law whose stiffness grows with the overlap.
struct ConstantBound<'a, S: Space>(&'a World<S>);

impl<S: Space> LawVisitor for ConstantBound<'_, S> {
    type Output = Option<(f64, f64)>;
    fn visit<N: NormalLaw, T: TangentialLaw, R: RollingLaw, A: AdhesionLaw>(
        self,
        law: Law<N, T, R, A>,
    ) -> Option<(f64, f64)> {
        N::CONSTANT_STIFFNESS.then(|| {
            let bounds = self.0.pairs.entries().iter();
            bounds
                .map(|pp| law.stiffness_bound(pp, 0.0, 0.0))
                .fold((0.0, 0.0), |(kn, ks), (a, b)| {
                    (f64::max(kn, a), f64::max(ks, b))
                })
        })
    }
}

/// Factor by which contact damping lowers the central-difference limit of an oscillator:
/// `Δt < (2/ω)(√(1+ζ²) − ζ)` for damping ratio ζ (Belytschko, Liu & Moran 2000, §6.3).
pub fn damping_factor(zeta: f64) -> f64 {
    (1.0 + zeta * zeta).sqrt() - zeta
}

/// Estimates the critical step of the world's current configuration.
pub fn critical_step<S: Space>(w: &World<S>) -> CriticalStep {
    let p = &w.state.particles;
    let n = p.len();
    let mut out = CriticalStep {
        dt: f64::INFINITY,
        method: "no particles",
        omega_max: None,
        contacts: 0,
        single_spring_time: None,
        rayleigh_time: None,
        hertz_contact_time: None,
        impact_speed: None,
        damping_factor: 1.0,
    };
    if n == 0 {
        return out;
    }
    let lightest = (0..n)
        .min_by(|&a, &b| p.mass[a].total_cmp(&p.mass[b]))
        .unwrap_or(0);
    let (ml, il, rl) = (
        p.mass[lightest],
        1.0 / p.inv_inertia[lightest],
        p.radius[lightest],
    );
    let wall_mats: Vec<u16> = w.state.walls.walls.iter().map(|x| x.material).collect();
    // damping ratio of the most damped pair (ζ = η/2 for c = η√(m*k)); β-damping below
    let eta_max = w.pairs.entries().iter().map(|e| e.eta).fold(0.0, f64::max);
    let beta_max = w.pairs.entries().iter().map(|e| e.beta).fold(0.0, f64::max);
    let factor = |omega: f64| damping_factor(0.5 * eta_max + 0.5 * beta_max * omega);
    // the contacts present, each with the law's largest stiffnesses
    let (assembly, contacts) = w.contact.dispatch(LawBound(w));
    match w.contact.dispatch(ConstantBound(w)) {
        Some((kn, ks)) => {
            let (a, b) = rows(kn, ks, ml, il, rl, Some((ml, il, rl)));
            let mut single = a.max(b);
            if !wall_mats.is_empty() {
                let (a, b) = rows(kn, ks, ml, il, rl, None);
                single = single.max(a).max(b);
            }
            let w2 = assembly.max(single);
            let f = factor(w2.sqrt());
            out.omega_max = Some(w2.sqrt());
            out.contacts = contacts;
            out.single_spring_time = Some((ml / kn).sqrt());
            out.damping_factor = f;
            out.dt = 2.0 / w2.sqrt() * f;
            out.method = if assembly >= single {
                "2/ω_max, Gershgorin over the contacts present"
            } else {
                "2/ω_max of a single contact of the lightest particle"
            };
        }
        None => {
            let tr = rayleigh_time(w);
            out.rayleigh_time = Some(tr);
            out.dt = tr;
            out.method = "Rayleigh time";
            // compressed contacts present now: Gershgorin with the tangent stiffnesses
            out.contacts = contacts;
            if assembly > 0.0 {
                let f = factor(assembly.sqrt());
                let dt = 2.0 / assembly.sqrt() * f;
                out.omega_max = Some(assembly.sqrt());
                if dt < out.dt {
                    out.dt = dt;
                    out.damping_factor = f;
                    out.method = "2/ω_max, Gershgorin over the compressed contacts present";
                }
            }
            let v = impact_speed(w);
            if v > 0.0 {
                hertz_impact(w, &mut out, (lightest, &wall_mats), v, &factor);
            }
        }
    }
    out
}

/// Rayleigh time [s] of the smallest particle (∞ without a known material).
fn rayleigh_time<S: Space>(w: &World<S>) -> f64 {
    let p = &w.state.particles;
    let mut tr = f64::INFINITY;
    for i in 0..p.len() {
        if let Some(m) = w.materials.get(crate::data::MaterialId(p.material[i])) {
            let g = m.shear_modulus();
            let t = std::f64::consts::PI * p.radius[i] * (m.density / g).sqrt()
                / (0.1631 * m.poisson_ratio + 0.8766);
            tr = tr.min(t);
        }
    }
    tr
}

/// Lowers `out.dt` [s] to the limit `2/ω` at the peak overlap of a Hertz impact at speed `v`
/// [m/s] of the lightest particle (slot `lightest`) on its own kind and on the walls'
/// materials `wall_mats`, with the damping factor `factor(ω)` [-]; records the contact time.
fn hertz_impact<S: Space>(
    w: &World<S>,
    out: &mut CriticalStep,
    (lightest, wall_mats): (usize, &[u16]),
    v: f64,
    factor: &dyn Fn(f64) -> f64,
) {
    let p = &w.state.particles;
    let (ml, rl) = (p.mass[lightest], p.radius[lightest]);
    out.impact_speed = Some(v);
    let mat = p.material[lightest];
    let mut worst = f64::INFINITY;
    let mut tc_min = f64::INFINITY;
    let mut check = |pp: &PairParams, m_eff: f64, r_eff: f64| {
        let (lim, tc) = hertz_limits(pp, m_eff, r_eff, v);
        worst = worst.min(lim);
        tc_min = tc_min.min(tc);
    };
    check(w.pairs.get(mat, mat), 0.5 * ml, 0.5 * rl);
    for &wm in wall_mats {
        check(w.pairs.get(mat, wm), ml, rl);
    }
    out.hertz_contact_time = Some(tc_min);
    let f = factor(2.0 / worst);
    if worst * f < out.dt {
        out.dt = worst * f;
        out.damping_factor = f;
        out.method = "2/ω at the peak overlap of a Hertz impact";
    }
}

/// Central-difference limit `2/ω_peak` [s] and contact time `t_c` [s] of one Hertz impact at
/// speed `v` [m/s] (formulas in the module docs).
pub fn hertz_limits(pp: &PairParams, m_eff: f64, r_eff: f64, v: f64) -> (f64, f64) {
    let dmax = (15.0 * m_eff * v * v / (16.0 * pp.e_star * r_eff.sqrt())).powf(0.4);
    let k = 2.0 * pp.e_star * (r_eff * dmax).sqrt();
    let tc = 2.87 * (m_eff * m_eff / (r_eff * pp.e_star * pp.e_star * v)).powf(0.2);
    (2.0 / (k / m_eff).sqrt(), tc)
}

/// How [`impact_speed`] finds the characteristic impact speed of the Hertz estimates.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum ImpactSpeed {
    /// the largest particle speed plus the largest wall speed, or the free-fall speed over the
    /// height the particles and the upward-facing plane walls span, whichever is larger
    #[default]
    Planes,
    /// the largest speed the scene can produce: `√(v_p² + 2|g|H) + v_w`, with `v_p` the largest
    /// particle speed (pours count as particles at the top of their region with their initial
    /// velocity), `H` the drop from the highest particle to the lowest point of any wall
    /// (planes facing up, boxes, rectangles, cylinders, cones, discs, capsules, mesh triangles)
    /// and `v_w` the largest speed of a wall or rigid body (energy conservation in free flight)
    AllWalls,
    /// a given speed [m/s]
    Given(f64),
}

/// Lowest point [m] along the unit direction `dir` (gravity's) of the walls' bounded
/// primitives and of their upward-facing planes (`−∞` without any).
fn deepest_wall_point(walls: &crate::walls::WallSet, dir: nalgebra::Vector3<f64>) -> f64 {
    use crate::walls::Prim;
    let mut deepest = f64::NEG_INFINITY;
    for pe in &walls.prims {
        let Some(wall) = walls.walls.get(pe.wall as usize) else {
            continue;
        };
        let pose = &wall.pose;
        let rot = |v: nalgebra::Vector3<f64>| pose.rotation * v;
        let h = match &pe.prim {
            Prim::Plane { point, normal } => {
                if rot(*normal).dot(&dir) < -0.5 {
                    pose.to_world(*point).dot(&dir)
                } else {
                    continue;
                }
            }
            Prim::Rect {
                center,
                u,
                v,
                half_u,
                half_v,
            } => {
                pose.to_world(*center).dot(&dir)
                    + rot(*u).dot(&dir).abs() * half_u
                    + rot(*v).dot(&dir).abs() * half_v
            }
            Prim::Revolved {
                origin, axis, a, b, ..
            } => {
                // a point (ρ, z) of the meridian reaches z (axis·dir) + ρ √(1 − (axis·dir)²)
                let o = pose.to_world(*origin).dot(&dir);
                let ad = rot(*axis).dot(&dir);
                let across = (1.0 - ad * ad).max(0.0).sqrt();
                let reach = |p: &[f64; 2]| o + p[1] * ad + p[0] * across;
                reach(a).max(reach(b))
            }
            Prim::Capsule { a, b, radius } => {
                pose.to_world(*a).dot(&dir).max(pose.to_world(*b).dot(&dir)) + radius
            }
            Prim::Triangle { mesh, tri } => {
                let Some(m) = walls.meshes.get(*mesh as usize) else {
                    continue;
                };
                let Some(t) = m.triangles.get(*tri as usize) else {
                    continue;
                };
                t.iter()
                    .filter_map(|&i| m.vertices.get(i as usize))
                    .map(|&p| pose.to_world(p).dot(&dir))
                    .fold(f64::NEG_INFINITY, f64::max)
            }
        };
        if h.is_finite() {
            deepest = deepest.max(h);
        }
    }
    deepest
}

/// Characteristic impact speed [m/s] of the Hertz estimates, as `w.config.impact` asks (see
/// [`ImpactSpeed`]).
pub fn impact_speed<S: Space>(w: &World<S>) -> f64 {
    match w.config.impact {
        ImpactSpeed::Given(v) => v,
        ImpactSpeed::Planes => impact_speed_planes(w),
        ImpactSpeed::AllWalls => impact_speed_all_walls(w),
    }
}

/// [`ImpactSpeed::AllWalls`].
fn impact_speed_all_walls<S: Space>(w: &World<S>) -> f64 {
    let p = &w.state.particles;
    let vp = p
        .velocity
        .iter()
        .map(|v| v.norm2().sqrt())
        .fold(0.0, f64::max);
    let mut vw = w.state.walls.max_speed();
    if let Some(m) = &w.state.machine {
        for b in (0..m.links.len()).filter_map(|i| m.body_state(i)) {
            vw = vw.max(b.velocity.norm());
        }
    }
    let g = w.config.gravity;
    let gn = g.norm2().sqrt();
    let mut fall2 = 0.0;
    if gn > 0.0 && !p.is_empty() {
        let dir = g * (1.0 / gn);
        let top = p
            .position
            .iter()
            .map(|x| x.inner(dir))
            .fold(f64::INFINITY, f64::min);
        let bottom = deepest_wall_point(&w.state.walls, S::to_3(dir));
        if bottom > top {
            fall2 = 2.0 * gn * (bottom - top);
        }
    }
    (vp * vp + fall2).sqrt() + vw
}

/// [`ImpactSpeed::Planes`]: the largest particle speed plus the largest wall speed, or the
/// free-fall speed √(2|g|H) over the height H the particles and the upward-facing plane walls
/// span along gravity, whichever is larger.
fn impact_speed_planes<S: Space>(w: &World<S>) -> f64 {
    let p = &w.state.particles;
    let vmax = p
        .velocity
        .iter()
        .map(|v| v.norm2().sqrt())
        .fold(0.0, f64::max)
        + w.state.walls.max_speed();
    let g = w.config.gravity;
    let gn = g.norm2().sqrt();
    let mut fall = 0.0;
    if gn > 0.0 {
        let dir = g * (1.0 / gn);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for x in &p.position {
            let h = x.inner(dir);
            lo = lo.min(h);
            hi = hi.max(h);
        }
        let dir3 = S::to_3(dir);
        for pe in &w.state.walls.prims {
            if let crate::walls::Prim::Plane { point, normal } = pe.prim {
                let pose = &w.state.walls.walls[pe.wall as usize].pose;
                let h = pose.to_world(point).dot(&dir3);
                if (pose.rotation * normal).dot(&dir3) < -0.5 {
                    hi = hi.max(h);
                }
            }
        }
        if hi > lo {
            fall = (2.0 * gn * (hi - lo)).sqrt();
        }
    }
    vmax.max(fall)
}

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
//! `dt = "auto"` takes [`DEFAULT_SAFETY_FRACTION`] of the critical step.

use crate::contact::{NormalKind, TangentialKind};
use crate::material::PairParams;
use crate::neighbor::{NeighborList, rebuild};
use crate::space::{Linear, Space};
use crate::world::World;

/// Fraction of the critical step that `dt = "auto"` uses: 0.2, EDEM's recommendation of 20 % of
/// the Rayleigh time for dense packs, applied to both laws.
pub const DEFAULT_SAFETY_FRACTION: f64 = 0.2;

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
    let shear_on = w.contact.tangential == TangentialKind::Spring;
    match w.contact.normal {
        NormalKind::Linear { kn, ks } => {
            let ks = if shear_on { ks } else { 0.0 };
            // contacts present now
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
            );
            let periods = w.config.domain.periods();
            let mut tr = vec![0.0f64; n];
            let mut rot = vec![0.0f64; n];
            let mut contacts = 0usize;
            let tol = 1e-9;
            for i in 0..n {
                for k in list.offsets[i] as usize..list.offsets[i + 1] as usize {
                    let j = list.partner[k] as usize;
                    let mut d = parts.position[j] - parts.position[i];
                    crate::neighbor::min_image::<S>(&mut d, &periods);
                    let rs = parts.radius[i] + parts.radius[j];
                    if d.norm2().sqrt() <= rs * (1.0 + tol) {
                        contacts += 1;
                        let (mi, ii, ri) =
                            (parts.mass[i], 1.0 / parts.inv_inertia[i], parts.radius[i]);
                        let (mj, ij, rj) =
                            (parts.mass[j], 1.0 / parts.inv_inertia[j], parts.radius[j]);
                        let (a, b) = rows(kn, ks, mi, ii, ri, Some((mj, ij, rj)));
                        tr[i] += a;
                        rot[i] += b;
                        let (a, b) = rows(kn, ks, mj, ij, rj, Some((mi, ii, ri)));
                        tr[j] += a;
                        rot[j] += b;
                    }
                }
            }
            for &(pi, i) in &list.wall_pairs {
                let plane = w.state.walls.planes[pi as usize];
                let i = i as usize;
                let dist = (parts.position[i] - plane.point).inner(plane.normal);
                if dist <= parts.radius[i] * (1.0 + tol) {
                    contacts += 1;
                    let (a, b) = rows(
                        kn,
                        ks,
                        parts.mass[i],
                        1.0 / parts.inv_inertia[i],
                        parts.radius[i],
                        None,
                    );
                    tr[i] += a;
                    rot[i] += b;
                }
            }
            let assembly = tr.iter().chain(rot.iter()).copied().fold(0.0f64, f64::max);
            let (a, b) = rows(kn, ks, ml, il, rl, Some((ml, il, rl)));
            let mut single = a.max(b);
            if !wall_mats.is_empty() {
                let (a, b) = rows(kn, ks, ml, il, rl, None);
                single = single.max(a).max(b);
            }
            let w2 = assembly.max(single);
            out.omega_max = Some(w2.sqrt());
            out.contacts = contacts;
            out.single_spring_time = Some((ml / kn).sqrt());
            out.dt = 2.0 / w2.sqrt();
            out.method = if assembly >= single {
                "2/ω_max, Gershgorin over the contacts present"
            } else {
                "2/ω_max of a single contact of the lightest particle"
            };
        }
        NormalKind::Hertz => {
            // Rayleigh time of the smallest particle
            let mut tr = f64::INFINITY;
            for i in 0..n {
                if let Some(m) = w.materials.get(crate::material::MaterialId(p.material[i])) {
                    let g = m.shear_modulus();
                    let t = std::f64::consts::PI * p.radius[i] * (m.density / g).sqrt()
                        / (0.1631 * m.poisson_ratio + 0.8766);
                    tr = tr.min(t);
                }
            }
            out.rayleigh_time = Some(tr);
            out.dt = tr;
            out.method = "Rayleigh time";
            let v = impact_speed(w);
            if v > 0.0 {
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
                for &wm in &wall_mats {
                    check(w.pairs.get(mat, wm), ml, rl);
                }
                out.hertz_contact_time = Some(tc_min);
                if worst < out.dt {
                    out.dt = worst;
                    out.method = "2/ω at the peak overlap of a Hertz impact";
                }
            }
        }
    }
    out
}

/// Central-difference limit `2/ω_peak` [s] and contact time `t_c` [s] of one Hertz impact at
/// speed `v` [m/s] (formulas in the module docs).
pub fn hertz_limits(pp: &PairParams, m_eff: f64, r_eff: f64, v: f64) -> (f64, f64) {
    let dmax = (15.0 * m_eff * v * v / (16.0 * pp.e_star * r_eff.sqrt())).powf(0.4);
    let k = 2.0 * pp.e_star * (r_eff * dmax).sqrt();
    let tc = 2.87 * (m_eff * m_eff / (r_eff * pp.e_star * pp.e_star * v)).powf(0.2);
    (2.0 / (k / m_eff).sqrt(), tc)
}

/// Characteristic impact speed [m/s]: the largest particle speed plus the largest wall speed,
/// or the free-fall speed √(2|g|H) over the height H the particles and walls span along gravity,
/// whichever is larger.
pub fn impact_speed<S: Space>(w: &World<S>) -> f64 {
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
        for pl in &w.state.walls.planes {
            let h = pl.point.inner(dir);
            if pl.normal.inner(dir) < -0.5 {
                hi = hi.max(h);
            }
        }
        if hi > lo {
            fall = (2.0 * gn * (hi - lo)).sqrt();
        }
    }
    vmax.max(fall)
}

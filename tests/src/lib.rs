//! Shared helpers of Demeter's integration tests: scene text surgery, building, analytic
//! Hertz values (Hertz 1882; the formulas of Chung & Ooi 2011 as in the physics notes) and a
//! small deterministic random source, so tests need no extra dependencies.
// units are written in brackets (`[m/s]`), not intra-doc links
#![allow(rustdoc::broken_intra_doc_links)]

use demeter::pipeline::Simulation;
use demeter::scene::{BuildInfo, Scene, SceneError};

/// The seed's numerical model (Cundall & Strack 1979): two discs between two closing walls.
pub const SEED_SCENE: &str = include_str!("../../scenes/cundall_strack_two_discs.toml");

/// Replaces exactly one occurrence of `from` in `text` by `to`; panics (a test bug) when `from`
/// does not occur exactly once, so a scene edit can never silently do nothing.
pub fn replace_once(text: &str, from: &str, to: &str) -> String {
    let n = text.matches(from).count();
    assert_eq!(
        n, 1,
        "expected exactly one {from:?} in the scene text, found {n}"
    );
    text.replacen(from, to, 1)
}

/// Parses scene text named `name`; panics with the scene error's one-line message.
pub fn parse(text: &str, name: &str) -> Scene {
    Scene::from_str(text, name).unwrap_or_else(|e| panic!("scene {name} does not parse: {e}"))
}

/// Parses and builds scene text; panics with the scene error's one-line message.
pub fn build(text: &str, name: &str) -> (Simulation, BuildInfo) {
    try_build(text, name).unwrap_or_else(|e| panic!("scene {name} does not build: {e}"))
}

/// Parses and builds scene text.
pub fn try_build(text: &str, name: &str) -> Result<(Simulation, BuildInfo), SceneError> {
    Scene::from_str(text, name)?.build_with_info()
}

/// The flow column `key` of a simulation ([`Simulation::flow_columns`]: counts, masses [kg],
/// packing fractions); panics naming it when the scene has no such column.
pub fn flow_column(sim: &Simulation, key: &str) -> f64 {
    sim.flow_columns()
        .into_iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v)
        .unwrap_or_else(|| panic!("no flow column {key}"))
}

/// |got − want| / |want|.
pub fn rel_err(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs()
}

/// E* = [(1−ν1²)/E1 + (1−ν2²)/E2]⁻¹ [Pa].
pub fn e_star(e1: f64, nu1: f64, e2: f64, nu2: f64) -> f64 {
    1.0 / ((1.0 - nu1 * nu1) / e1 + (1.0 - nu2 * nu2) / e2)
}

/// Mass of a homogeneous sphere [kg].
pub fn sphere_mass(r: f64, rho: f64) -> f64 {
    4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * rho
}

/// Analytic elastic Hertz impact (physics notes, "Time step"; Chung & Ooi 2011):
/// `δ_max = (15 m* v² / (16 E* √R*))^{2/5}`, `F_max = 4/3 E* √R* δ_max^{3/2}`,
/// `t_c = 2.87 (m*² / (R* E*² v))^{1/5}` with `v` the relative normal approach speed.
#[derive(Clone, Copy, Debug)]
pub struct HertzImpact {
    /// effective modulus [Pa]
    pub e_star: f64,
    /// effective radius [m]
    pub r_eff: f64,
    /// effective mass [kg]
    pub m_eff: f64,
    /// relative approach speed [m/s]
    pub v: f64,
}

impl HertzImpact {
    /// Largest overlap [m].
    pub fn delta_max(&self) -> f64 {
        (15.0 * self.m_eff * self.v * self.v / (16.0 * self.e_star * self.r_eff.sqrt())).powf(0.4)
    }
    /// Peak normal force [N].
    pub fn f_max(&self) -> f64 {
        4.0 / 3.0 * self.e_star * self.r_eff.sqrt() * self.delta_max().powf(1.5)
    }
    /// Contact duration [s]. The notes' coefficient 2.87 rounds the exact
    /// `2 (15/16)^{2/5} ∫₀¹ (1 − x^{5/2})^{-1/2} dx = 2.8683`, 0.06 % below it — well inside the
    /// 1 % tolerances that use it.
    pub fn contact_time(&self) -> f64 {
        2.87 * (self.m_eff * self.m_eff / (self.r_eff * self.e_star * self.e_star * self.v))
            .powf(0.2)
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a tiny deterministic generator for test inputs.
#[derive(Clone, Debug)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// Formats a TOML array of floats with full round-trip precision.
pub fn toml_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
    format!("[{}]", parts.join(", "))
}

/// Total mechanical energy: kinetic + elastic (contacts) + gravitational potential [J].
pub fn total_energy(sim: &Simulation) -> f64 {
    sim.kinetic_energy() + sim.elastic_energy() + sim.potential_energy()
}

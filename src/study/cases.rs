//! Reference cases with analytic answers, for the accuracy and stability studies.
//!
//! * [`Case::HertzImpact`] — Chung & Ooi (2011) test 2: Al alloy sphere (E 70 GPa, ν 0.30,
//!   ρ 2699 kg/m³, R 0.1 m) onto a rigid plane at 0.2 m/s, elastic. Observables: peak force,
//!   peak overlap and contact time against Hertz (F_max 11.4 kN, t_c 0.732 ms).
//! * [`Case::Restitution`] — Chung & Ooi test 3: Al oxide sphere (380 GPa, 0.23, 4000 kg/m³,
//!   R 2.5 mm) onto a rigid plane at 3.9 m/s with e = 0.5. Observable: the rebound restitution.
//! * [`Case::ObliqueImpact`] — Chung & Ooi test 4: the same sphere at |v| = 3.9 m/s, 60° from the
//!   normal, μ = 0.092, e = 0.98. In this gross-sliding regime (tan θ > 3.5 μ (1+e)) the
//!   rigid-body impulse solution holds: `v_t' = v_t − μ(1+e)v_n`, `ω' = 5μ(1+e)v_n / (2R)`.
//! * [`Case::TwoDiscs`] — the seed's numerical model (Cundall & Strack 1979): two discs between
//!   walls closing at v. With symmetry `u₂ = −u₁` and `m ü₁ = K v t − 3K u₁`, the exact
//!   displacement of the left disc is `u₁(t) = v t/3 − v/(3ω) sin ωt`, ω = √(3K/m); all three
//!   springs stay compressed. Observables: u₁ at t = 1, 2, 3, 4 s.
//!
//! A [`Law::Linear`] variant of a Hertz case uses `K = m* (π / t_c)²`, the stiffness whose
//! undamped half period equals the Hertz contact time at the case's impact speed.

use super::{Law, StudyError, Variant, VariantResult, max_relative_error};
use crate::pipeline::Simulation;
use crate::scene::Scene;
use std::time::Instant;

/// The reference cases.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// elastic Hertz impact on a plane (Chung & Ooi test 2)
    HertzImpact,
    /// restitution of a damped impact (Chung & Ooi test 3, e = 0.5)
    Restitution,
    /// oblique impact in the sliding regime (Chung & Ooi test 4, 60°)
    ObliqueImpact,
    /// the seed's two discs between closing walls
    TwoDiscs,
}

impl Case {
    /// All cases.
    pub const ALL: [Case; 4] = [
        Case::HertzImpact,
        Case::Restitution,
        Case::ObliqueImpact,
        Case::TwoDiscs,
    ];

    /// Command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Case::HertzImpact => "hertz-impact",
            Case::Restitution => "restitution",
            Case::ObliqueImpact => "oblique-impact",
            Case::TwoDiscs => "two-discs",
        }
    }

    /// Looks a case up by its command-line name.
    pub fn from_name(s: &str) -> Option<Case> {
        Case::ALL.into_iter().find(|c| c.name() == s)
    }

    /// Laws the case can run with.
    pub fn laws(self) -> &'static [Law] {
        match self {
            Case::TwoDiscs => &[Law::Linear],
            _ => &[Law::Hertz, Law::Linear],
        }
    }

    /// Scene text of the case for a variant, with `dt` given [s] (`None`: "auto").
    pub fn scene_text(self, v: &Variant, dt: Option<f64>) -> String {
        let (dt_line, allow) = match dt {
            Some(dt) => (format!("dt = {dt:e}"), "allow_unstable_dt = true"),
            None => (
                format!("dt = \"auto\"\ndt_fraction = {}", v.dt_fraction.min(1.0)),
                "",
            ),
        };
        let integ = v.integrator.name();
        match self {
            Case::TwoDiscs => Case::two_discs_text(v, &dt_line, allow, integ),
            _ => self.impact_text(v, &dt_line, allow, integ),
        }
    }

    /// Scene text of [`Case::TwoDiscs`]: two discs between two closing walls, linear law.
    fn two_discs_text(v: &Variant, dt_line: &str, allow: &str, integ: &str) -> String {
        let k = 0.002 * v.softening;
        format!(
            r#"[simulation]
dimension = 2
duration = 4.0
{dt_line}
{allow}
integrator = "{integ}"
gravity = [0.0, 0.0]
[guard]
snapshot_interval = 10
[contact]
normal = "linear"
kn = {k:e}
tangential = "none"
damping = "none"
[[materials]]
name = "disc"
density = 1000.0
[[particles]]
kind = "list"
material = "disc"
entries = [
  {{ position = [0.001, 0.0], radius = 0.001, mass = 1.5e-5 }},
  {{ position = [0.003, 0.0], radius = 0.001, mass = 1.5e-5 }},
]
[[walls]]
kind = "plane"
name = "left"
material = "disc"
point = [0.0, 0.0]
normal = [1.0, 0.0]
velocity = [1.0e-5, 0.0]
[[walls]]
kind = "plane"
name = "right"
material = "disc"
point = [0.004, 0.0]
normal = [-1.0, 0.0]
velocity = [-1.0e-5, 0.0]
"#
        )
    }

    /// Scene text of an impact case: a sphere on a plate, Hertz or the equivalent linear law.
    fn impact_text(self, v: &Variant, dt_line: &str, allow: &str, integ: &str) -> String {
        let p = self.impact();
        let e_mod = p.youngs * v.softening;
        let law = match v.law {
            Law::Hertz => "normal = \"hertz\"".to_string(),
            Law::Linear => {
                let kn = p.linear_stiffness() * v.softening;
                // K_s/K_n as Mindlin's k_t/k_n = 2(1−ν)/(2−ν) for a rigid plane
                let ks = kn * 2.0 * (1.0 - p.poisson) / (2.0 - p.poisson);
                format!("normal = \"linear\"\nkn = {kn:e}\nks = {ks:e}")
            }
        };
        let tang = if self == Case::ObliqueImpact {
            "spring"
        } else {
            "none"
        };
        let (vx, vz) = (p.speed * p.angle.sin(), -p.speed * p.angle.cos());
        let z = p.radius * 1.0001;
        format!(
            r#"[simulation]
duration = 1.0
{dt_line}
{allow}
integrator = "{integ}"
gravity = [0.0, 0.0, 0.0]
[contact]
{law}
tangential = "{tang}"
damping = "restitution"
[[materials]]
name = "sphere"
youngs_modulus = {e_mod:e}
poisson_ratio = {nu}
density = {rho}
restitution = 1.0
friction = {mu}
[[materials]]
name = "plate"
youngs_modulus = 1e30
poisson_ratio = 0.3
density = 7800.0
restitution = 1.0
friction = {mu}
[[pairs]]
materials = ["sphere", "plate"]
restitution = {e}
friction = {mu}
[[particles]]
kind = "list"
material = "sphere"
entries = [ {{ position = [0.0, 0.0, {z:e}], radius = {r:e}, velocity = [{vx:e}, 0.0, {vz:e}] }} ]
[[walls]]
kind = "plane"
name = "plate"
material = "plate"
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
"#,
            nu = p.poisson,
            rho = p.density,
            mu = p.friction,
            e = p.restitution,
            r = p.radius,
        )
    }

    fn impact(self) -> ImpactSpec {
        match self {
            Case::HertzImpact => ImpactSpec {
                youngs: 70e9,
                poisson: 0.30,
                density: 2699.0,
                radius: 0.1,
                speed: 0.2,
                angle: 0.0,
                friction: 0.0,
                restitution: 1.0,
            },
            Case::Restitution => ImpactSpec {
                youngs: 380e9,
                poisson: 0.23,
                density: 4000.0,
                radius: 2.5e-3,
                speed: 3.9,
                angle: 0.0,
                friction: 0.0,
                restitution: 0.5,
            },
            _ => ImpactSpec {
                youngs: 380e9,
                poisson: 0.23,
                density: 4000.0,
                radius: 2.5e-3,
                speed: 3.9,
                angle: 60f64.to_radians(),
                friction: 0.092,
                restitution: 0.98,
            },
        }
    }

    /// The analytic observables: (name, value).
    pub fn reference(self) -> Vec<(String, f64)> {
        match self {
            Case::TwoDiscs => {
                let (k, m, v, t): (f64, f64, f64, f64) = (0.002, 1.5e-5, 1e-5, 4.0);
                let w = (3.0 * k / m).sqrt();
                (1..=4)
                    .map(|i| {
                        let t = i as f64 * t / 4.0;
                        (
                            format!("u1({t} s) [m]"),
                            v * t / 3.0 - v / (3.0 * w) * (w * t).sin(),
                        )
                    })
                    .collect()
            }
            Case::HertzImpact => {
                let p = self.impact();
                let (fmax, dmax, tc) = p.hertz();
                vec![
                    ("F_max [N]".into(), fmax),
                    ("δ_max [m]".into(), dmax),
                    ("t_c [s]".into(), tc),
                ]
            }
            Case::Restitution => vec![("e [-]".into(), self.impact().restitution)],
            Case::ObliqueImpact => {
                let p = self.impact();
                let (vn, vt) = (p.speed * p.angle.cos(), p.speed * p.angle.sin());
                let j = p.friction * (1.0 + p.restitution) * vn;
                vec![
                    ("v_t' [m/s]".into(), vt - j),
                    ("ω' [rad/s]".into(), 2.5 * j / p.radius),
                ]
            }
        }
    }

    /// Builds the case for a variant: first with dt = "auto" to learn the critical step, then at
    /// the variant's fraction of it.
    pub fn build(self, v: &Variant) -> Result<(Simulation, f64), StudyError> {
        let probe = Scene::from_str(&self.scene_text(v, None), self.name())?;
        let (_, info) = probe.build_with_info()?;
        let dt = v.dt_fraction * info.critical.dt;
        let scene = Scene::from_str(&self.scene_text(v, Some(dt)), self.name())?;
        let (sim, _) = scene.build_with_info()?;
        Ok((sim, info.critical.dt))
    }

    /// Runs one variant and compares it with the analytic reference; `repeats` runs are timed
    /// and the fastest is kept (the run is deterministic, only its timing varies).
    pub fn run(self, v: &Variant, repeats: u32) -> Result<VariantResult, StudyError> {
        let mut best: Option<(f64, Vec<f64>, u64, Option<String>)> = None;
        for _ in 0..repeats.max(1) {
            let (mut sim, _) = self.build(v)?;
            let t0 = Instant::now();
            let (values, failure) = match self {
                Case::TwoDiscs => self.run_discs(&mut sim),
                _ => self.run_impact(&mut sim),
            };
            let secs = t0.elapsed().as_secs_f64();
            let steps = sim.steps() * sim.particle_count() as u64;
            if best.as_ref().is_none_or(|b| secs < b.0) {
                best = Some((secs, values, steps, failure));
            }
        }
        let (wall_seconds, values, particle_steps, failure) =
            best.ok_or_else(|| StudyError::Invalid("no run".into()))?;
        let reference = self.reference();
        let observables: Vec<(String, f64, f64)> = reference
            .into_iter()
            .zip(values)
            .map(|((n, r), m)| (n, m, r))
            .collect();
        let error = if failure.is_some() {
            f64::INFINITY
        } else {
            max_relative_error(&observables)
        };
        Ok(VariantResult {
            variant: *v,
            wall_seconds,
            particle_steps,
            particle_steps_per_s: particle_steps as f64 / wall_seconds.max(1e-12),
            observables,
            error,
            failure,
        })
    }

    /// Runs the two discs to t = 4 s and samples u₁ at t = 1, 2, 3, 4 s, interpolated linearly
    /// between the bracketing steps (an O(Δt²) interpolation, no worse than the schemes).
    fn run_discs(self, sim: &mut Simulation) -> (Vec<f64>, Option<String>) {
        let mut out = Vec::new();
        let mut prev = (sim.time(), sim.frame().position[0][0] - 0.001);
        for i in 1..=4 {
            let target = i as f64;
            while sim.time() < target - 1e-12 {
                if let Err(e) = sim.step() {
                    return (vec![f64::NAN; 4], Some(e.to_string()));
                }
                let now = (sim.time(), sim.frame().position[0][0] - 0.001);
                if now.0 >= target - 1e-12 {
                    let a = (target - prev.0) / (now.0 - prev.0);
                    out.push(prev.1 + a * (now.1 - prev.1));
                }
                prev = now;
            }
            if out.len() < i {
                out.push(prev.1);
            }
        }
        (out, None)
    }

    /// Runs an impact to its end. The contact time is taken from the overlap trajectory, with
    /// the start and end interpolated linearly within their steps, so it measures the model's
    /// contact duration to O(Δt²) rather than to a whole step.
    fn run_impact(self, sim: &mut Simulation) -> (Vec<f64>, Option<String>) {
        let p = self.impact();
        let (mut fmax, mut dmax) = (0.0f64, 0.0f64);
        let (mut t_start, mut t_end) = (None, None);
        let mut prev = (sim.time(), p.radius - sim.frame().position[0][2]);
        let limit = 10_000_000u64;
        for _ in 0..limit {
            if let Err(e) = sim.step() {
                return (vec![f64::NAN; 3], Some(e.to_string()));
            }
            let f = sim.frame();
            let wf = sim.wall_forces();
            fmax = fmax.max(wf.first().map_or(0.0, |w| w.1[2].abs()));
            let delta = p.radius - f.position[0][2];
            dmax = dmax.max(delta);
            let t = sim.time();
            let cross = |(t0, d0): (f64, f64)| t0 + (t - t0) * (-d0) / (delta - d0);
            if t_start.is_none() && prev.1 <= 0.0 && delta > 0.0 {
                t_start = Some(cross(prev));
            } else if t_start.is_some() && prev.1 > 0.0 && delta <= 0.0 {
                t_end = Some(cross(prev));
            }
            prev = (t, delta);
            if t_end.is_some() && sim.contact_count().1 == 0 {
                break;
            }
        }
        let f = sim.frame();
        let tc = match (t_start, t_end) {
            (Some(a), Some(b)) => b - a,
            _ => f64::NAN,
        };
        let values = match self {
            Case::HertzImpact => vec![fmax, dmax, tc],
            Case::Restitution => vec![f.velocity[0][2] / (p.speed * p.angle.cos())],
            _ => vec![f.velocity[0][0], f.angular_velocity[0][1]],
        };
        let failure = t_end
            .is_none()
            .then(|| "the impact did not end".to_string());
        (values, failure)
    }
}

/// Parameters of an impact case.
#[derive(Clone, Copy, Debug)]
struct ImpactSpec {
    youngs: f64,
    poisson: f64,
    density: f64,
    radius: f64,
    speed: f64,
    angle: f64,
    friction: f64,
    restitution: f64,
}

impl ImpactSpec {
    fn mass(&self) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.radius.powi(3) * self.density
    }
    fn e_star(&self) -> f64 {
        self.youngs / (1.0 - self.poisson * self.poisson)
    }
    /// Elastic Hertz impact on a rigid plane: (F_max [N], δ_max [m], t_c [s]).
    fn hertz(&self) -> (f64, f64, f64) {
        let (m, r, e, v) = (
            self.mass(),
            self.radius,
            self.e_star(),
            self.speed * self.angle.cos(),
        );
        let dmax = (15.0 * m * v * v / (16.0 * e * r.sqrt())).powf(0.4);
        let fmax = 4.0 / 3.0 * e * r.sqrt() * dmax.powf(1.5);
        let tc = 2.87 * (m * m / (r * e * e * v)).powf(0.2);
        (fmax, dmax, tc)
    }
    /// K = m (π / t_c)² [N/m].
    fn linear_stiffness(&self) -> f64 {
        let (_, _, tc) = self.hertz();
        self.mass() * (std::f64::consts::PI / tc).powi(2)
    }
}

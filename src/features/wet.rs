//! Wet and cohesive material: the seed's parameter sets, their mapping onto the contact model,
//! and the preparation of a world's liquid budget.
//!
//! The force laws are in [`crate::contact::WetCohesive`]; this module holds what the seed's
//! conveyor-chute program calls its parameters, and what each one means here:
//!
//! | seed name | here |
//! |---|---|
//! | particle–particle friction coefficient | material `friction` μ |
//! | particle–boundary friction coefficient | `friction` of the pairs (material, wall material) |
//! | coefficient of restitution | material `restitution` e |
//! | rotational damping (0–10) | constant-torque rolling resistance μ_r = value / 100 (as the dry decline scenes read it) |
//! | use ratchet effect | cohesive contact area from the largest overlap reached (elasto-plastic adhesion, see [`crate::contact::WetCohesive`]) |
//! | particle–particle cohesion factor (0–0.25) | cohesion energy density k = factor × [`COHESION_FACTOR_SCALE`] of `F = k A` |
//! | particle–boundary cohesion factor | k of the pairs (material, wall material) |
//! | use liquid bridge | liquid bridges on (Willett et al. 2000, Lian et al. 1993) |
//! | surface tension (0.05–0.50 J/m²) | γ [N/m] (1 J/m² = 1 N/m) |
//! | water content (%) | surface liquid of each particle = content / 100 × its solid volume |
//! | boundary surface tension multiplier | γ of particle–wall bridges = multiplier × γ |
//! | equivalent sphere size ratio | coarse-graining ratio K: capillary force × K (see [`crate::contact::WetCohesive`]) |
//!
//! What the slide does not give has documented defaults: contact angle 0 (a wetting liquid),
//! no liquid viscosity, a bridge fraction of [`crate::data::DEFAULT_BRIDGE_FRACTION`].

use crate::contact::AdhesionKind;
use crate::math::Space;
use crate::pipeline::World;

/// Cohesion energy density of a cohesion factor of 1 [J/m³]: the seed's factor range 0–0.25
/// then spans 0–0.25 MJ/m³. The seed's program gives the factor no unit; this scale is our
/// choice, made so that the wet set's 0.15 (k = 1.5e5 J/m³) gives mm-sized grains of a
/// softened modulus (E ≈ 5 MPa) a pull-off of the order of ten particle weights, cohesive but
/// still flowing material, rather than a solid.
pub const COHESION_FACTOR_SCALE: f64 = 1.0e6;

/// One of the seed's parameter sets, with the seed's names and units, exactly as its slide
/// lists them (`None` where the slide leaves the field empty).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SeedParameters {
    /// particle–particle friction coefficient (0–1) [-]
    pub particle_friction: f64,
    /// particle–boundary friction coefficient (0–1) [-]
    pub boundary_friction: f64,
    /// coefficient of restitution (0.075–1) [-]
    pub restitution: f64,
    /// rotational damping (0–10) [-]
    pub rotational_damping: f64,
    /// use ratchet effect
    pub ratchet: bool,
    /// particle–particle cohesion factor (0–0.25) [-]
    pub particle_cohesion_factor: Option<f64>,
    /// particle–boundary cohesion factor (0–0.25) [-]
    pub boundary_cohesion_factor: Option<f64>,
    /// use liquid bridge
    pub liquid_bridge: bool,
    /// surface tension (0.05–0.50) [J/m² = N/m]
    pub surface_tension: Option<f64>,
    /// water content [% of the solid volume]
    pub water_content_percent: Option<f64>,
    /// boundary surface tension multiplier (0–10) [-]
    pub boundary_surface_tension_multiplier: Option<f64>,
    /// equivalent sphere size ratio [-]
    pub equivalent_sphere_size_ratio: Option<f64>,
}

/// The seed's "Wet Particles" set.
pub const WET: SeedParameters = SeedParameters {
    particle_friction: 0.85,
    boundary_friction: 0.75,
    restitution: 0.100,
    rotational_damping: 1.00,
    ratchet: true,
    particle_cohesion_factor: Some(0.150),
    boundary_cohesion_factor: Some(0.150),
    liquid_bridge: true,
    surface_tension: Some(0.50),
    water_content_percent: Some(15.0),
    boundary_surface_tension_multiplier: Some(2.00),
    equivalent_sphere_size_ratio: Some(15.00),
};

/// The seed's "Dry Particles" set.
pub const DRY: SeedParameters = SeedParameters {
    particle_friction: 0.30,
    boundary_friction: 0.20,
    restitution: 0.150,
    rotational_damping: 2.00,
    ratchet: false,
    particle_cohesion_factor: None,
    boundary_cohesion_factor: None,
    liquid_bridge: false,
    surface_tension: None,
    water_content_percent: None,
    boundary_surface_tension_multiplier: None,
    equivalent_sphere_size_ratio: None,
};

/// The preset of a name (`"wet"`, `"dry"`).
pub fn preset(name: &str) -> Option<SeedParameters> {
    match name {
        "wet" => Some(WET),
        "dry" => Some(DRY),
        _ => None,
    }
}

/// Rolling friction μ_r [-] of the seed's rotational damping (0–10): value / 100.
pub fn rolling_friction_of_rotational_damping(d: f64) -> f64 {
    d / 100.0
}

/// Cohesion energy density k [J/m³] of a seed cohesion factor [-].
pub fn cohesion_energy_density_of_factor(f: f64) -> f64 {
    f * COHESION_FACTOR_SCALE
}

/// Solid volume of a particle of mass `m` [kg] and density `rho` [kg/m³] [m³].
fn solid_volume(m: f64, rho: f64) -> f64 {
    m / rho
}

/// Prepares a built world for adhesion: keeps the bond columns when the contact model is
/// adhesive, gives every particle of a wet material its surface liquid (water content × solid
/// volume), and sets the neighbour list's reach to the largest rupture distance a bridge can
/// have (the largest particle of the scene or of its pouring sources, the wettest material,
/// both partners at their initial liquid). A dry world is left untouched.
///
/// Returns the reach [m].
pub fn prepare<S: Space>(world: &mut World<S>) -> f64 {
    if world.contact.adhesion == AdhesionKind::None {
        return 0.0;
    }
    let st = &mut world.state;
    let mats: Vec<_> = world
        .materials
        .iter()
        .map(|m| (m.adhesion, m.density))
        .collect();
    if !mats.iter().any(|(a, _)| a.wet()) {
        return 0.0;
    }
    let p = &mut st.particles;
    let liquid: Vec<f64> = (0..p.len())
        .map(|i| {
            let (a, rho) = mats[p.material[i] as usize];
            if a.wet() {
                a.water_content * solid_volume(p.mass[i], rho)
            } else {
                0.0
            }
        })
        .collect();
    // the largest liquid a particle starts with, of those present and those a source pours
    let mut l_max = liquid.iter().copied().fold(0.0, f64::max);
    p.liquid = crate::data::OptionalColumn::on(liquid);
    for spec in &world.flow.inserts {
        let (a, rho) = mats[spec.material as usize];
        if a.wet() {
            let (_, r1) = spec.sizes.bounds();
            let (m, _) = crate::data::mass_and_inertia(S::DIM, r1, rho, spec.thickness);
            l_max = l_max.max(a.water_content * solid_volume(m, rho));
        }
    }
    let (mut phi, mut rf) = (0.0f64, 1.0f64);
    for (a, _) in mats.iter().filter(|(a, _)| a.wet()) {
        phi = phi.max(a.bridge_fraction);
        rf = rf.max(1.0 + 0.5 * a.contact_angle);
    }
    // the adhesion part declares how far it reaches
    struct Reach(f64, f64);
    impl crate::contact::LawVisitor for Reach {
        type Output = f64;
        fn visit<
            N: crate::contact::NormalLaw,
            T: crate::contact::TangentialLaw,
            R: crate::contact::RollingLaw,
            A: crate::contact::AdhesionLaw,
        >(
            self,
            law: crate::contact::Law<N, T, R, A>,
        ) -> f64 {
            law.adhesion.reach(self.0, self.1)
        }
    }
    let reach = world.contact.dispatch(Reach(rf, 2.0 * phi * l_max));
    let st = &mut world.state;
    st.neighbors.reach = reach;
    st.neighbors.valid = false;
    reach
}

/// Liquid budget of a world [m³]: free liquid on the particles and liquid held in bridges
/// (on several ranks, over all ranks: collective; see [`wet_figures`]).
pub fn liquid_budget<S: Space>(world: &World<S>) -> (f64, f64) {
    if world.ranks.is_none() {
        return (
            world.state.particles.free_liquid(),
            world.state.neighbors.bridge_liquid(),
        );
    }
    let [_, _, free, held] = wet_figures(world);
    (free, held)
}

/// Bridges between particles and on walls (counts), free and bridge liquid [m³] of a world.
/// On several ranks each rank counts its own particles' liquid and the bridges of its own
/// particles: a bridge across a cut is held by both ranks (each computes the pair, LAMMPS'
/// `newton off`), so each counts it and its liquid half; walls' bridges are only on owned
/// rows. The figures are then summed over the ranks (collective).
pub fn wet_figures<S: Space>(world: &World<S>) -> [f64; 4] {
    let (p, l) = (&world.state.particles, &world.state.neighbors);
    let Some(r) = &world.ranks else {
        let (pp, pw) = l.bridge_count();
        return [pp as f64, pw as f64, p.free_liquid(), l.bridge_liquid()];
    };
    let owned = p.owned();
    let free: f64 = p.liquid.values().map_or(0.0, |v| v[..owned].iter().sum());
    let (mut count, mut held) = (0.0, 0.0);
    if l.valid && !l.history.bond.is_empty() {
        for i in 0..owned.min(l.offsets.len().saturating_sub(1)) {
            for k in l.offsets[i] as usize..l.offsets[i + 1] as usize {
                let v = l.history.bond[k].liquid;
                if v > 0.0 {
                    let share = if (l.partner[k] as usize) < owned {
                        1.0
                    } else {
                        0.5
                    };
                    count += share;
                    held += share * v;
                }
            }
        }
    }
    let walls = &l.wall_history.bond;
    let wall_count = walls.iter().filter(|b| b.liquid > 0.0).count() as f64;
    let wall_held: f64 = walls.iter().map(|b| b.liquid).sum();
    let [c, wc, f, h] =
        crate::pipeline::ranks::sums_over(&*r.comm, [count, wall_count, free, held + wall_held]);
    [c, wc, f, h]
}

/// The wet columns of `energy.csv` for an adhesive simulation (none for a dry one, so a dry
/// scene's file is unchanged): `liquid_bridges` and `wall_bridges` (counts),
/// `free_liquid_m3` and `bridge_liquid_m3` (the liquid budget [m³]).
pub fn csv_columns(sim: &crate::pipeline::Simulation) -> Vec<(String, f64)> {
    fn get<S: Space>(w: &World<S>) -> Vec<(String, f64)> {
        if w.contact.adhesion == AdhesionKind::None {
            return Vec::new();
        }
        let [pp, pw, free, held] = wet_figures(w);
        vec![
            ("liquid_bridges".into(), pp),
            ("wall_bridges".into(), pw),
            ("free_liquid_m3".into(), free),
            ("bridge_liquid_m3".into(), held),
        ]
    }
    match sim {
        crate::pipeline::Simulation::Planar(w) => get(w),
        crate::pipeline::Simulation::Spatial(w) => get(w),
    }
}

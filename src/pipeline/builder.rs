//! [`WorldBuilder`]: a world assembled from its parts in one place, instead of a bare world
//! patched field by field after construction.
//!
//! The builder takes the model (materials, contact law, configuration), the sets (particles,
//! walls, clumps, the rapier machine) and the optional features' configuration (flow,
//! bruising), computes the material pair table once (or takes the one its caller already built
//! for the same materials, pair values and law), sets the neighbour list's history layout
//! from the law, chooses the default skin when asked to ([`WorldBuilder::default_skin`]) and
//! prepares the wet feature (each wet particle's surface liquid and the bridges' reach, see
//! [`crate::features::prepare`]). Only the time step is set on the built world
//! ([`World::set_time_step`]): its critical-step estimate needs the assembled contacts.

use crate::collision::NeighborList;
use crate::contact::{ContactModel, MaterialPairTable};
use crate::coupling::Machine;
use crate::data::{ClumpBody, MaterialSet, PairOverride, ParticleSet};
use crate::features::{BruiseConfig, FlowConfig, FlowState};
use crate::math::Space;
use crate::pipeline::{DemPipeline, EnergyLedger, SimConfig, World, WorldState};
use crate::walls::WallSet;

/// Builds a [`World`] (see the module docs).
#[derive(Debug)]
pub struct WorldBuilder<S: Space> {
    materials: MaterialSet,
    contact: ContactModel,
    config: SimConfig<S>,
    particles: ParticleSet<S>,
    walls: WallSet,
    skin: f64,
    skin_fraction: Option<f64>,
    overrides: Vec<PairOverride>,
    pairs: Option<MaterialPairTable>,
    flow: FlowConfig<S>,
    bruising: BruiseConfig,
    clumps: Vec<ClumpBody>,
    machine: Option<Machine>,
}

impl<S: Space> WorldBuilder<S> {
    /// A builder of the model and the sets every world has; `skin` is the neighbour list's skin
    /// [m].
    pub fn new(
        materials: MaterialSet,
        contact: ContactModel,
        config: SimConfig<S>,
        particles: ParticleSet<S>,
        walls: WallSet,
        skin: f64,
    ) -> Self {
        Self {
            materials,
            contact,
            config,
            particles,
            walls,
            skin,
            skin_fraction: None,
            overrides: Vec::new(),
            pairs: None,
            flow: FlowConfig::default(),
            bruising: BruiseConfig::default(),
            clumps: Vec::new(),
            machine: None,
        }
    }

    /// The skin as `fraction` [-] of the smallest radius of the particles and of those the
    /// pouring sources pour, instead of the skin given to [`WorldBuilder::new`] (kept when
    /// there is no particle and no source).
    pub fn default_skin(mut self, fraction: f64) -> Self {
        self.skin_fraction = Some(fraction);
        self
    }

    /// Values the scene sets for material pairs instead of the mixing rules.
    pub fn pair_overrides(mut self, overrides: Vec<PairOverride>) -> Self {
        self.overrides = overrides;
        self
    }

    /// The pair table, when the caller has already built it with
    /// [`MaterialPairTable::build`] for these materials, pair values and contact law (so it is
    /// computed once).
    pub fn pair_table(mut self, pairs: MaterialPairTable) -> Self {
        self.pairs = Some(pairs);
        self
    }

    /// Pouring, deleting and measuring (the flow feature).
    pub fn flow(mut self, flow: FlowConfig<S>) -> Self {
        self.flow = flow;
        self
    }

    /// Bruising of fruit materials.
    pub fn bruising(mut self, bruising: BruiseConfig) -> Self {
        self.bruising = bruising;
        self
    }

    /// Rigid multi-sphere bodies whose members are in the particle set.
    pub fn clumps(mut self, clumps: Vec<ClumpBody>) -> Self {
        self.clumps = clumps;
        self
    }

    /// The rapier machine whose bodies are walls of the set.
    pub fn machine(mut self, machine: Option<Machine>) -> Self {
        self.machine = machine;
        self
    }

    /// The world.
    pub fn build(self) -> World<S> {
        let pairs = self.pairs.unwrap_or_else(|| {
            MaterialPairTable::build(&self.materials, &self.overrides, &self.contact)
        });
        let mut skin = self.skin;
        if let Some(fraction) = self.skin_fraction {
            // the smallest particle, poured ones included (a scene that only pours would
            // otherwise get the fallback)
            let poured = self.flow.inserts.iter().map(|s| s.sizes.bounds().0);
            let r = poured.fold(
                self.particles.min_radius().unwrap_or(f64::INFINITY),
                f64::min,
            );
            if r.is_finite() {
                skin = fraction * r;
            }
        }
        let mut neighbors = NeighborList::new(skin);
        neighbors.set_history_layout(self.contact.history_layout());
        let clump_loads = vec![[nalgebra::Vector3::zeros(); 2]; self.clumps.len()];
        let material_names = self.materials.iter().map(|m| m.name.clone()).collect();
        let guard_store = self.config.guard.snapshot_store;
        let mut world = World {
            materials: self.materials,
            pairs,
            contact: self.contact,
            config: self.config,
            state: WorldState {
                particles: self.particles,
                walls: self.walls,
                neighbors,
                time: 0.0,
                step: 0,
                initialised: false,
                last_contacts: (0, 0),
                ledger: EnergyLedger::default(),
                flow: FlowState::default(),
                clumps: self.clumps,
                clump_loads,
                machine: self.machine,
                bruise: crate::features::BruiseState::default(),
                material_names,
            },
            dt_critical: f64::INFINITY,
            pipeline: DemPipeline::default(),
            flow: self.flow,
            bruising: self.bruising,
            snapshot: crate::pipeline::LastGood::new(guard_store),
            ranks: None,
            carry: None,
        };
        crate::features::prepare(&mut world);
        world
    }
}

//! Scene files (TOML): what to simulate, read with serde, checked, and built into a
//! [`Simulation`].
//!
//! Every error names the file, the key and the reason, on one line:
//! `scenes/x.toml:12:1: particles[0].radius: must be > 0 (got -0.001 m)`.
//! See `scenes/*.toml` for documented examples of every section.

use crate::data::{Adhesion, MaterialId, MaterialSet, PairOverride};
use crate::data::{ParticleDesc, ParticleSet, mass_and_inertia};
use crate::math::{Linear, Planar, Space, Spatial};
use crate::pipeline::CriticalStep;
use crate::pipeline::Integrator;
use crate::pipeline::Simulation;
use crate::pipeline::WorldBuilder;
mod bodies;
mod bruising;
pub use bodies::{BodySection, ColliderSection, CouplingSection, JointSection, MotorSection};
mod clumps;
mod coarse;
pub use coarse::{CoarseGrainingSection, CoarseReport, MAX_COARSE_FACTOR};
mod contact;
pub use clumps::ClumpSection;
mod domain;
mod flow;
mod materials;
mod particles;
mod region;
pub use particles::{DEEP_OVERLAP_RATIO, InitialOverlaps, initial_overlaps};
mod simulation;
mod state;
pub use region::{BoxRegion, ConeRegion, CylinderRegion, MeshRegion, RegionSection, SphereRegion};
mod stop;
pub use state::StateParticles;
mod walls;
use crate::pipeline::World;
pub use flow::{DeleteSection, InsertSection, MeasureSection};
use serde::Deserialize;
pub use stop::StopSection;

/// Without `simulation.skin`, the neighbour list's skin is this fraction of the smallest radius
/// of the particles and of those the sources pour [-] (LAMMPS' and LIGGGHTS' `neighbor` skins
/// for granular runs are of this order: a fraction of the smallest diameter).
pub const DEFAULT_SKIN_FRACTION: f64 = 0.4;
use std::path::{Path, PathBuf};
pub use walls::{
    BoxWall, ConeWall, CylinderWall, DiscWall, InclineWall, MeshWall, MotionSection, PlaneWall,
    RectWall, RotationSection, SegmentWall, WallCommon, WallKind, WallSection,
};

/// The scene `demeter run` uses when no file is given: spheres poured into a box.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");

/// Largest number of particles one `[[particles]]` group may create (the neighbour list uses
/// 32-bit slots, and a typo such as an extra zero should not exhaust the memory).
pub const MAX_GROUP_PARTICLES: u64 = 100_000_000;

/// Error loading or building a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// the file could not be read
    #[error("{file}: cannot read the scene: {reason}")]
    Io {
        /// scene file
        file: String,
        /// why
        reason: String,
    },
    /// the TOML does not match the schema (syntax, unknown key, wrong type)
    #[error("{file}:{line}:{col}: {key}: {reason}")]
    Parse {
        /// scene file
        file: String,
        /// 1-based line
        line: usize,
        /// 1-based column
        col: usize,
        /// dotted key path
        key: String,
        /// what is wrong
        reason: String,
    },
    /// a value is not physical or not consistent with the rest of the scene
    #[error("{file}: {key}: {reason}")]
    Invalid {
        /// scene file
        file: String,
        /// dotted key path
        key: String,
        /// what is wrong
        reason: String,
    },
}

/// Time step: a number [s] or "auto".
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DtSpec {
    /// a fraction of the critical step
    Auto,
    /// a given step [s]
    Fixed(f64),
}

impl<'de> Deserialize<'de> for DtSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = DtSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a time step in seconds or \"auto\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<DtSpec, E> {
                Ok(DtSpec::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<DtSpec, E> {
                Ok(DtSpec::Fixed(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<DtSpec, E> {
                if v == "auto" {
                    Ok(DtSpec::Auto)
                } else {
                    Err(E::custom(format!(
                        "expected a time step in seconds or \"auto\", got \"{v}\""
                    )))
                }
            }
        }
        d.deserialize_any(V)
    }
}

fn default_dimension() -> u8 {
    3
}
fn default_true() -> bool {
    true
}
fn default_auto() -> DtSpec {
    DtSpec::Auto
}

/// `[simulation]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulationSection {
    /// 3 (spheres) or 2 (discs in the x–y plane)
    #[serde(default = "default_dimension")]
    pub dimension: u8,
    /// simulated time [s]
    pub duration: f64,
    /// time step [s] or "auto"
    #[serde(default = "default_auto")]
    pub dt: DtSpec,
    /// fraction of the critical step used by dt = "auto" [-]
    pub dt_fraction: Option<f64>,
    /// run even when dt exceeds the critical step (the guard still watches)
    #[serde(default)]
    pub allow_unstable_dt: bool,
    /// run even when initial particles overlap deeply (more than
    /// [`DEEP_OVERLAP_RATIO`] of the smaller radius) or coincide
    #[serde(default)]
    pub allow_overlaps: bool,
    /// integration scheme
    pub integrator: Option<Integrator>,
    /// gravity [m/s²]
    pub gravity: Option<Vec<f64>>,
    /// seed of every random choice in the scene
    #[serde(default)]
    pub seed: u64,
    /// neighbour-list skin [m]; default 0.4 × smallest radius
    pub skin: Option<f64>,
    /// disc thickness for 2-D masses [m]; default 1 m (as in PFC2D)
    pub thickness: Option<f64>,
    /// global damping α [1/s]
    #[serde(default)]
    pub global_damping: f64,
    /// Cundall's local damping [-]
    #[serde(default)]
    pub local_damping: f64,
    /// reorder particles by cell at rebuilds
    #[serde(default = "default_true")]
    pub sort_particles: bool,
    /// threads of the contact loop (default 1); a run is bit-identical for a given count
    pub threads: Option<u32>,
    /// characteristic impact speed of the Hertz time-step estimate: "planes" (particle and
    /// wall speeds, or free fall down to the lowest upward-facing plane wall), "all_walls"
    /// (free fall from the particles and pouring regions to the lowest point of any wall, with
    /// the initial speed added in energy; the default) or a speed [m/s]
    pub impact_speed: Option<toml::Value>,
}

/// `[domain]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainSection {
    /// lower corner [m]
    pub min: Vec<f64>,
    /// upper corner [m]
    pub max: Vec<f64>,
    /// periodic axes, e.g. ["x", "y"]
    #[serde(default)]
    pub periodic: Vec<String>,
}

/// `[contact]`
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// "hertz", "linear" or "walton_braun" (elasto-plastic: loading stiffness `kn`, unloading
    /// `kn / e²` from each pair's restitution)
    pub normal: String,
    /// "spring" (default) or "none"
    pub tangential: Option<String>,
    /// linear normal stiffness [N/m]
    pub kn: Option<f64>,
    /// linear shear stiffness [N/m]
    pub ks: Option<f64>,
    /// "restitution" (default), "stiffness" (C = βK) or "none"
    pub damping: Option<String>,
    /// β of C = βK [s]
    pub beta: Option<f64>,
    /// rolling resistance: "none" (default), "constant_torque" or "elastic_plastic_spring"
    pub rolling: Option<String>,
    /// stiffness rule of the elastic–plastic rolling spring for every pair: "ai2011"
    /// (default, `k_r = 2.25 k_n μ_r² R*²`) or "epsd2" (LIGGGHTS, `k_r = k_t R*²`)
    pub rolling_stiffness: Option<String>,
    /// dashpot ratio η_r of the rolling spring for every pair [-] (default 0.3 with "ai2011",
    /// 0 with "epsd2")
    pub rolling_damping: Option<f64>,
    /// adhesion: "auto" (default: on when a material or pair is cohesive or wet), "none" or
    /// "wet_cohesive" (on even with all-zero values)
    pub adhesion: Option<String>,
}

/// `[[materials]]`
///
/// With `preset = "wet"` or `"dry"` the seed's parameter set fills every key it holds (see
/// [`crate::features`]); keys given beside the preset replace its values.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    /// name
    pub name: String,
    /// the seed's parameter set: "wet" or "dry"
    pub preset: Option<String>,
    /// Young's modulus [Pa]
    pub youngs_modulus: Option<f64>,
    /// Poisson's ratio [-]
    pub poisson_ratio: Option<f64>,
    /// density [kg/m³]
    pub density: f64,
    /// restitution [-]
    pub restitution: Option<f64>,
    /// friction coefficient [-]
    pub friction: Option<f64>,
    /// cohesion [N]
    #[serde(default)]
    pub cohesion: f64,
    /// rolling friction coefficient [-]
    pub rolling_friction: Option<f64>,
    /// the seed's rotational damping (0–10): rolling friction = value / 100
    pub rotational_damping: Option<f64>,
    /// friction coefficient against every wall material [-] (the seed's particle–boundary
    /// friction)
    pub boundary_friction: Option<f64>,
    /// the seed's "use ratchet effect": cohesive area from the largest overlap reached
    pub ratchet: Option<bool>,
    /// the seed's particle–particle cohesion factor [-]: k = factor × 1 MJ/m³
    pub cohesion_factor: Option<f64>,
    /// the seed's particle–boundary cohesion factor [-], against every wall material
    pub boundary_cohesion_factor: Option<f64>,
    /// cohesion energy density k [J/m³] (instead of cohesion_factor)
    pub cohesion_energy_density: Option<f64>,
    /// the seed's "use liquid bridge"
    pub liquid_bridge: Option<bool>,
    /// surface tension of the surface liquid [N/m] (= J/m²)
    pub surface_tension: Option<f64>,
    /// surface liquid in % of the particle's solid volume (the seed's water content)
    pub water_content: Option<f64>,
    /// surface tension of particle–wall bridges as a multiple of surface_tension [-]
    pub boundary_surface_tension_multiplier: Option<f64>,
    /// coarse-graining ratio [-]: one particle stands for ratio³ real grains
    pub equivalent_sphere_size_ratio: Option<f64>,
    /// contact angle of the liquid [°], 0 ≤ θ < 90 (default 0)
    pub contact_angle: Option<f64>,
    /// liquid viscosity for the bridge's viscous force [Pa·s] (default 0: none)
    pub liquid_viscosity: Option<f64>,
    /// fraction of each particle's free liquid a new bridge draws [-] (default 0.05)
    pub bridge_fraction: Option<f64>,
}

/// What a material's preset or keys ask for its pairs with the wall materials.
#[derive(Clone, Copy, Debug, Default)]
struct BoundaryValues {
    friction: Option<f64>,
    cohesion_energy_density: Option<f64>,
    surface_tension: Option<f64>,
}

/// `[[pairs]]`: values for one material pair
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairSection {
    /// the two material names
    pub materials: [String; 2],
    /// restitution [-]
    pub restitution: Option<f64>,
    /// friction [-]
    pub friction: Option<f64>,
    /// cohesion [N]
    pub cohesion: Option<f64>,
    /// rolling friction [-]
    pub rolling_friction: Option<f64>,
    /// cohesion energy density [J/m³]
    pub cohesion_energy_density: Option<f64>,
    /// surface tension of the pair's bridges [N/m]
    pub surface_tension: Option<f64>,
    /// ratchet effect
    pub ratchet: Option<bool>,
    /// stiffness rule of the pair's rolling spring: "ai2011" or "epsd2"
    pub rolling_stiffness: Option<String>,
    /// dashpot ratio of the pair's rolling spring [-]
    pub rolling_damping: Option<f64>,
}

/// One particle of an explicit list.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleEntry {
    /// centre [m]
    pub position: Vec<f64>,
    /// radius [m]
    pub radius: f64,
    /// velocity [m/s]
    pub velocity: Option<Vec<f64>>,
    /// angular velocity [rad/s] (3 components in 3-D, 1 in 2-D)
    pub angular_velocity: Option<Vec<f64>>,
    /// mass [kg], overriding density × volume
    pub mass: Option<f64>,
}

/// `kind = "list"`: explicit list
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ListParticles {
    /// material name
    pub material: String,
    /// the particles
    pub entries: Vec<ParticleEntry>,
}
/// `kind = "csv"`: CSV file with columns x, y, z, radius [, vx, vy, vz [, wx, wy, wz]] (2-D: x, y, radius …)
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CsvParticles {
    /// material name
    pub material: String,
    /// path relative to the scene file
    pub file: String,
}
/// `kind = "lattice"`: regular lattice
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LatticeParticles {
    /// material name
    pub material: String,
    /// radius [m]
    pub radius: f64,
    /// centre of the first particle [m]
    pub origin: Vec<f64>,
    /// particles along each axis
    pub count: Vec<u32>,
    /// centre spacing [m]; default 2 × radius
    pub spacing: Option<f64>,
    /// initial velocity [m/s]
    pub velocity: Option<Vec<f64>>,
    /// random offset of each centre, uniform in ±jitter per axis [m]
    pub jitter: Option<f64>,
}
/// `kind = "random"`: random non-overlapping packing in a region (whole spheres inside)
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomParticles {
    /// material name
    pub material: String,
    /// number of particles
    pub count: u32,
    /// radius [m] (or use radius_range)
    pub radius: Option<f64>,
    /// uniform radius range [min, max] [m]
    pub radius_range: Option<[f64; 2]>,
    /// size distribution (uniform, normal, lognormal, sieve)
    pub distribution: Option<crate::data::DistributionSection>,
    /// lower corner of the box region [m] (or use region)
    pub min: Option<Vec<f64>>,
    /// upper corner of the box region [m]
    pub max: Option<Vec<f64>>,
    /// the region: box, cylinder, cone, sphere or closed mesh (instead of min and max)
    pub region: Option<RegionSection>,
    /// initial velocity [m/s]
    pub velocity: Option<Vec<f64>>,
}

/// `[[particles]]`
#[derive(Clone, Debug)]
pub enum ParticleSection {
    /// explicit list
    List(ListParticles),
    /// CSV file with columns x, y, z, radius [, vx, vy, vz [, wx, wy, wz]] (2-D: x, y, radius …)
    Csv(CsvParticles),
    /// regular lattice
    Lattice(LatticeParticles),
    /// random non-overlapping packing in a box region
    Random(RandomParticles),
    /// the particles, clumps and contact history of a checkpoint of any run
    State(StateParticles),
}

/// Marks a nested key path inside an error message, so [`Scene::from_str`] can report the full
/// key of an error inside a `kind`-tagged table.
const PATH_START: char = '\u{1}';
/// Ends the nested key path started by [`PATH_START`].
const PATH_MARK: char = '\u{2}';

/// Deserializes a table tagged by `kind` into the struct of that kind, keeping the key path of
/// errors inside it (serde's internally tagged enums buffer their content and lose it).
fn tagged<'de, D, T>(
    d: D,
    kinds: &[&str],
    pick: impl Fn(&str, toml::Value) -> Option<Result<T, serde_path_to_error::Error<toml::de::Error>>>,
) -> Result<T, D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::de::Error;
    let mut table = toml::Table::deserialize(d)?;
    let kind = match table.remove("kind") {
        Some(toml::Value::String(k)) => k,
        Some(other) => {
            return Err(D::Error::custom(format!(
                "{PATH_START}kind{PATH_MARK}must be a string, one of {} (got {other})",
                kinds.join(", ")
            )));
        }
        None => {
            return Err(D::Error::custom(format!(
                "{PATH_START}kind{PATH_MARK}missing: one of {}",
                kinds.join(", ")
            )));
        }
    };
    match pick(&kind, toml::Value::Table(table)) {
        Some(Ok(v)) => Ok(v),
        Some(Err(e)) => Err(D::Error::custom(format!(
            "{PATH_START}{}{PATH_MARK}{}",
            e.path(),
            e.inner().message().trim()
        ))),
        None => Err(D::Error::custom(format!(
            "{PATH_START}kind{PATH_MARK}unknown kind \"{kind}\", expected one of {}",
            kinds.join(", ")
        ))),
    }
}

impl<'de> Deserialize<'de> for ParticleSection {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        tagged(d, &["list", "csv", "lattice", "random", "state"], |k, v| {
            Some(match k {
                "list" => serde_path_to_error::deserialize(v).map(ParticleSection::List),
                "csv" => serde_path_to_error::deserialize(v).map(ParticleSection::Csv),
                "lattice" => serde_path_to_error::deserialize(v).map(ParticleSection::Lattice),
                "random" => serde_path_to_error::deserialize(v).map(ParticleSection::Random),
                "state" => serde_path_to_error::deserialize(v).map(ParticleSection::State),
                _ => return None,
            })
        })
    }
}

/// `[output]`
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// output folder; default `out/<scene name>`
    pub directory: Option<String>,
    /// time between VTK frames [s]; none when absent
    pub vtk_interval: Option<f64>,
    /// time between CSV rows [s]; default duration / 100
    pub csv_interval: Option<f64>,
    /// time between checkpoints [s]; only the final one when absent
    pub checkpoint_interval: Option<f64>,
    /// periodic checkpoints kept on disk (the newest; older ones are removed as new ones are
    /// written); all when absent
    pub keep_last: Option<u32>,
}

/// `[guard]`
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardSection {
    /// largest overlap / smaller radius [-]
    pub max_overlap_ratio: Option<f64>,
    /// largest displacement per step / smallest radius [-]
    pub max_step_displacement_ratio: Option<f64>,
    /// steps between snapshots of the last good state and energy checks
    pub snapshot_interval: Option<u64>,
    /// largest energy the numerics may create, in multiples of the run's energy scale [-]
    pub max_energy_growth: Option<f64>,
    /// where the last good state is kept: `"auto"` (memory, a temporary file beyond 64 MiB),
    /// `"memory"` or `"file"`
    pub snapshot_store: Option<crate::pipeline::SnapshotStore>,
}

/// A scene file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// `[simulation]`
    pub simulation: SimulationSection,
    /// `[domain]`
    pub domain: Option<DomainSection>,
    /// `[contact]`
    pub contact: ContactSection,
    /// `[[materials]]`
    pub materials: Vec<MaterialSection>,
    /// `[[pairs]]`
    #[serde(default)]
    pub pairs: Vec<PairSection>,
    /// `[[particles]]`
    #[serde(default)]
    pub particles: Vec<ParticleSection>,
    /// `[[walls]]`
    #[serde(default)]
    pub walls: Vec<WallSection>,
    /// `[output]`
    #[serde(default)]
    pub output: OutputSection,
    /// `[guard]`
    #[serde(default)]
    pub guard: GuardSection,
    /// `[[inserts]]`: pouring sources
    #[serde(default)]
    pub inserts: Vec<InsertSection>,
    /// `[[deletes]]`: deletion regions
    #[serde(default)]
    pub deletes: Vec<DeleteSection>,
    /// `[[measure]]`: measurement planes
    #[serde(default)]
    pub measure: Vec<MeasureSection>,
    /// `[[clumps]]`: rigid multi-sphere bodies
    #[serde(default)]
    pub clumps: Vec<ClumpSection>,
    /// `[coupling]`: the window of the coupling to rigid bodies
    #[serde(default)]
    pub coupling: CouplingSection,
    /// `[[bodies]]`: rigid bodies of the machine (rapier3d)
    #[serde(default)]
    pub bodies: Vec<BodySection>,
    /// `[[joints]]`: joints between rigid bodies
    #[serde(default)]
    pub joints: Vec<JointSection>,
    /// `[bruising]`: which materials are fruit and how they bruise
    pub bruising: Option<BruisingSection>,
    /// `[cosim]`: the co-simulation interface (see [`crate::coupling`])
    pub cosim: Option<CosimSection>,
    /// `[stop]`: conditions that end the run before its duration
    pub stop: Option<StopSection>,
    /// `[coarse_graining]`: fewer, larger particles standing for the real grains (applied when
    /// the scene is loaded; see [`CoarseGrainingSection`])
    pub coarse_graining: Option<CoarseGrainingSection>,
}

/// `[cosim]`: names of the scene's inputs, outputs and parameters (see [`crate::coupling`]).
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CosimSection {
    /// inputs a master writes between steps
    #[serde(default)]
    pub inputs: Vec<String>,
    /// outputs Demeter writes
    #[serde(default)]
    pub outputs: Vec<String>,
    /// parameters fixed before the run
    #[serde(default)]
    pub parameters: Vec<String>,
}

/// `[bruising]`: impacts and bruise volumes of fruit (see [`crate::features`]).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BruisingSection {
    /// fruit materials
    pub materials: Vec<String>,
    /// bruise susceptibility [m³/J] (default 3e-6: pear, Stropek & Gołacki 2020)
    pub susceptibility: Option<f64>,
    /// tissue failure stress [Pa] (default 2.9e5: apple flesh)
    pub failure_stress: Option<f64>,
    /// bruise volume above which a fruit counts as bruised [m³] (default 5e-7 = 500 mm³)
    pub significant_volume: Option<f64>,
}

/// Most steps a run may take (10¹²: at 10⁷ particle-steps/s a single particle would need
/// 28 hours; any real scene far longer).
pub const MAX_STEPS: f64 = 1e12;

/// A parsed scene, ready to build.
#[derive(Clone, Debug)]
pub struct Scene {
    /// the parsed file, with `[coarse_graining]` applied (the radii, counts and rates of the
    /// coarse-grained materials scaled; see [`CoarseGrainingSection`])
    pub file: SceneFile,
    /// what `[coarse_graining]` did (None without it)
    pub coarse: Option<CoarseReport>,
    /// the parsed file before `[coarse_graining]` was applied (the scene as written for the
    /// real grains), from which [`Scene::coarsened`] re-derives other factors exactly
    pub raw: SceneFile,
    /// where it came from (for messages and relative paths)
    pub path: PathBuf,
    /// hash of the parsed scene without its `[output]` section ([`scene_fingerprint`]), to
    /// match checkpoints to scenes
    pub fingerprint: u64,
}

/// What [`Scene::build`] decided about the time step.
#[derive(Clone, Debug)]
pub struct BuildInfo {
    /// the critical step estimate
    pub critical: CriticalStep,
    /// the step in use [s]
    pub dt: f64,
    /// true when dt exceeds the critical step under the explicit override
    pub overridden: bool,
    /// things the user should know that do not stop the run (skipped degenerate triangles)
    pub warnings: Vec<String>,
    /// what a `kind = "state"` group took over from its checkpoint
    pub handover: Option<crate::pipeline::Handover>,
    /// overlapping pairs among the initial particles
    pub overlaps: InitialOverlaps,
}

/// FNV-1a, 64 bit (Fowler, Noll & Vo), continued from `h`.
fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// The fingerprint that matches checkpoints to scenes: a hash of the parsed TOML, keys in
/// sorted order, every value with its type, floats by their bits — so comments, whitespace,
/// key order and the spelling of numbers (`1e-3` or `0.001`) do not change it. The `[output]`
/// section is left out: where and how often a run writes does not change its state, so a
/// resume may change the output folder, the intervals or the checkpoint retention.
pub fn scene_fingerprint(doc: &toml::Table) -> u64 {
    fn value(h: u64, v: &toml::Value) -> u64 {
        use toml::Value as V;
        match v {
            V::String(s) => fnv1a(fnv1a(fnv1a(h, b"s"), &s.len().to_le_bytes()), s.as_bytes()),
            V::Integer(i) => fnv1a(fnv1a(h, b"i"), &i.to_le_bytes()),
            // +0.0 for −0 and one NaN, so equal numbers give equal hashes
            V::Float(x) => {
                let x = if x.is_nan() { f64::NAN } else { x + 0.0 };
                fnv1a(fnv1a(h, b"f"), &x.to_bits().to_le_bytes())
            }
            V::Boolean(b) => fnv1a(fnv1a(h, b"b"), &[*b as u8]),
            V::Datetime(d) => value(fnv1a(h, b"d"), &V::String(d.to_string())),
            V::Array(a) => a
                .iter()
                .fold(fnv1a(fnv1a(h, b"a"), &a.len().to_le_bytes()), value),
            V::Table(t) => table(fnv1a(h, b"t"), t),
        }
    }
    fn table(h: u64, t: &toml::Table) -> u64 {
        let mut keys: Vec<&String> = t.keys().collect();
        keys.sort();
        let h = fnv1a(h, &keys.len().to_le_bytes());
        keys.iter().fold(h, |h, k| {
            let h = value(h, &toml::Value::String((*k).clone()));
            value(h, &t[k.as_str()])
        })
    }
    let mut doc = doc.clone();
    doc.remove("output");
    table(0xcbf29ce484222325, &doc)
}

/// Offset of the first appearance of `name` as a whole key (followed by `=` or `.`) at or after
/// `from` in `text`.
fn find_key(text: &str, from: usize, name: &str) -> Option<usize> {
    if name.is_empty() {
        return None;
    }
    let is_word = |c: char| c.is_alphanumeric() || c == '_' || c == '-';
    let mut pos = from.min(text.len());
    while let Some(rel) = text.get(pos..)?.find(name) {
        let at = pos + rel;
        let before_ok = text[..at].chars().next_back().is_none_or(|c| !is_word(c));
        let after = text[at + name.len()..].trim_start();
        if before_ok && (after.starts_with('=') || after.starts_with('.')) {
            return Some(at);
        }
        pos = at + name.len();
    }
    None
}

fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let before = &src[..offset.min(src.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before.len(), |p| before.len() - p - 1)
        + 1;
    (line, col)
}

impl Scene {
    /// Reads and parses a scene file.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let text =
            crate::io::read_bounded_text(path, crate::io::SCENE_FILE_LIMIT).map_err(|e| {
                SceneError::Io {
                    file: path.display().to_string(),
                    reason: e.to_string(),
                }
            })?;
        let mut s = Self::from_str(&text, &path.display().to_string())?;
        s.path = path.to_path_buf();
        Ok(s)
    }

    /// Parses scene text; `name` is used in messages.
    #[allow(clippy::should_implement_trait)]
    pub fn from_str(text: &str, name: &str) -> Result<Scene, SceneError> {
        let de = toml::Deserializer::parse(text).map_err(|e| {
            let (line, col) = e.span().map_or((1, 1), |s| line_col(text, s.start));
            SceneError::Parse {
                file: name.to_string(),
                line,
                col,
                key: "(syntax)".into(),
                reason: e.message().trim().replace('\n', " "),
            }
        })?;
        let file: SceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let mut key = e.path().to_string();
            let inner = e.into_inner();
            let start = inner.span().map_or(0, |s| s.start);
            let (mut line, mut col) = line_col(text, start);
            let mut reason = inner.message().trim().replace('\n', " ");
            // an error inside a kind-tagged table carries its inner key path; its position is
            // that of the table, so point at the inner key's first appearance after it instead
            if let Some((path, msg)) = reason.clone().split_once(PATH_MARK) {
                let path = path.trim_start_matches(PATH_START);
                if path != "." && !path.is_empty() {
                    key = format!("{key}.{path}");
                    let last = path.rsplit('.').next().unwrap_or(path);
                    let name = last.split('[').next().unwrap_or(last);
                    if let Some(at) = find_key(text, start, name) {
                        (line, col) = line_col(text, at);
                    }
                }
                reason = msg.to_string();
            }
            if key == "." {
                key = "(top level)".into();
            }
            SceneError::Parse {
                file: name.to_string(),
                line,
                col,
                key,
                reason,
            }
        })?;
        // the text parsed above: a failure here cannot happen, and would only weaken the
        // fingerprint to that of an empty scene
        let doc: toml::Table = toml::from_str(text).unwrap_or_default();
        let mut scene = Scene {
            raw: file.clone(),
            file,
            coarse: None,
            path: PathBuf::from(name),
            fingerprint: scene_fingerprint(&doc),
        };
        let (file, coarse) = scene.coarse_grained(&scene.file)?;
        scene.file = file;
        scene.coarse = coarse;
        Ok(scene)
    }

    /// Name of the scene (file stem).
    pub fn name(&self) -> String {
        self.path
            .file_stem()
            .map_or("scene".into(), |s| s.to_string_lossy().into_owned())
    }

    /// Output folder: `[output] directory`, or `out/<name>`.
    pub fn output_dir(&self) -> PathBuf {
        match &self.file.output.directory {
            Some(d) => PathBuf::from(d),
            None => PathBuf::from("out").join(self.name()),
        }
    }

    pub(crate) fn err(&self, key: impl Into<String>, reason: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            file: self.path.display().to_string(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// Builds the simulation: checks every value, computes the critical step and applies the
    /// time-step rule (a dt above the critical step is refused unless
    /// `simulation.allow_unstable_dt = true`).
    pub fn build(&self) -> Result<Simulation, SceneError> {
        self.build_with_info().map(|(s, _)| s)
    }

    /// [`Scene::build`], also returning the time-step decision.
    pub fn build_with_info(&self) -> Result<(Simulation, BuildInfo), SceneError> {
        match self.file.simulation.dimension {
            2 => {
                let (w, i) = self.build_world::<Planar>()?;
                Ok((Simulation::Planar(w), i))
            }
            3 => {
                let (w, i) = self.build_world::<Spatial>()?;
                Ok((Simulation::Spatial(w), i))
            }
            d => Err(self.err("simulation.dimension", format!("must be 2 or 3 (got {d})"))),
        }
    }

    fn vector<S: Space>(&self, key: &str, v: &[f64]) -> Result<S::V, SceneError> {
        if v.len() != S::DIM {
            return Err(self.err(
                key,
                format!(
                    "expected {} components for a {}-D scene (got {})",
                    S::DIM,
                    S::DIM,
                    v.len()
                ),
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(self.err(key, format!("must be finite (got {x})")));
        }
        let mut out = S::V::zero();
        for (k, &x) in v.iter().enumerate() {
            *S::get_mut(&mut out, k) = x;
        }
        Ok(out)
    }

    fn opt_vector<S: Space>(&self, key: &str, v: &Option<Vec<f64>>) -> Result<S::V, SceneError> {
        match v {
            Some(v) => self.vector::<S>(key, v),
            None => Ok(S::V::zero()),
        }
    }

    fn angular<S: Space>(&self, key: &str, v: &Option<Vec<f64>>) -> Result<S::A, SceneError> {
        let Some(v) = v else {
            return Ok(S::A::zero());
        };
        let want = if S::DIM == 2 { 1 } else { 3 };
        if v.len() != want {
            return Err(self.err(
                key,
                format!(
                    "expected {want} components for a {}-D scene (got {})",
                    S::DIM,
                    v.len()
                ),
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(self.err(key, format!("must be finite (got {x})")));
        }
        let v3 = if want == 1 {
            nalgebra::Vector3::new(0.0, 0.0, v[0])
        } else {
            nalgebra::Vector3::new(v[0], v[1], v[2])
        };
        Ok(S::ang_from_3(v3))
    }

    fn positive(&self, key: &str, x: f64, unit: &str) -> Result<f64, SceneError> {
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(key, format!("must be > 0 (got {x} {unit})")))
        }
    }

    fn range(&self, key: &str, x: f64, lo: f64, hi: f64, what: &str) -> Result<f64, SceneError> {
        if x.is_finite() && x >= lo && x <= hi {
            Ok(x)
        } else {
            Err(self.err(key, format!("must be in {what} (got {x})")))
        }
    }

    /// A size distribution from `radius`, `radius_range` or `distribution` (exactly one);
    /// `prefix` ends with a dot (`particles[0].`).
    fn sizes<S: Space>(
        &self,
        prefix: &str,
        radius: Option<f64>,
        radius_range: Option<[f64; 2]>,
        distribution: &Option<crate::data::DistributionSection>,
    ) -> Result<crate::data::SizeDistribution, SceneError> {
        use crate::data::SizeDistribution;
        let k = |x: &str| format!("{prefix}{x}");
        Ok(match (radius, radius_range, distribution) {
            (Some(r), None, None) => SizeDistribution::Mono(self.positive(&k("radius"), r, "m")?),
            (None, Some([a, b]), None) => {
                let a = self.positive(&k("radius_range"), a, "m")?;
                let b = self.positive(&k("radius_range"), b, "m")?;
                if b < a {
                    return Err(self.err(k("radius_range"), "must be [min, max] with min ≤ max"));
                }
                SizeDistribution::Uniform { min: a, max: b }
            }
            (None, None, Some(d)) => d
                .build(S::DIM)
                .map_err(|(key, why)| self.err(k(&format!("distribution.{key}")), why))?,
            _ => {
                return Err(self.err(
                    k("radius"),
                    "give exactly one of radius, radius_range and distribution",
                ));
            }
        })
    }

    /// Reads a CSV file of numbers named in the scene (relative to the scene file) under key
    /// `key`: comma-separated columns, `#` comment lines and blank lines skipped, a first row
    /// without any number taken as a header. Returns the path and each row with its 1-based
    /// line number.
    #[allow(clippy::type_complexity)]
    fn numeric_csv(
        &self,
        key: &str,
        file: &str,
    ) -> Result<(PathBuf, Vec<(usize, Vec<f64>)>), SceneError> {
        let path = self.relative(file);
        let text = crate::io::read_bounded_text(&path, crate::io::DATA_FILE_LIMIT)
            .map_err(|e| self.err(key, format!("{}: {e}", path.display())))?;
        let mut rows = Vec::new();
        let mut seen = 0usize;
        for (index, raw) in text.lines().enumerate() {
            let line = index + 1;
            let raw = raw.trim();
            if raw.is_empty() || raw.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = raw.split(',').map(str::trim).collect();
            let vals: Result<Vec<f64>, _> = fields.iter().map(|s| s.parse::<f64>()).collect();
            let header = seen == 0 && fields.iter().all(|s| s.parse::<f64>().is_err());
            seen += 1;
            match vals {
                Ok(v) => rows.push((line, v)),
                Err(_) if header => continue,
                Err(e) => {
                    return Err(self.err(key, format!("{} line {}: {e}", path.display(), line)));
                }
            }
        }
        Ok((path, rows))
    }

    fn material_id(
        &self,
        set: &MaterialSet,
        key: &str,
        name: &str,
    ) -> Result<MaterialId, SceneError> {
        set.find(name).ok_or_else(|| {
            let names: Vec<_> = set.iter().map(|m| m.name.as_str()).collect();
            self.err(
                key,
                format!(
                    "material \"{name}\" is not defined (defined: {})",
                    names.join(", ")
                ),
            )
        })
    }

    /// The adhesion of material `i` (preset values replaced by the keys given) and its
    /// boundary values, checked.
    fn material_adhesion(
        &self,
        i: usize,
        m: &MaterialSection,
        preset: Option<crate::features::SeedParameters>,
    ) -> Result<(Adhesion, BoundaryValues), SceneError> {
        let mut a = Adhesion::default();
        let mut b = BoundaryValues::default();
        self.material_cohesion(i, m, preset, &mut a, &mut b)?;
        self.liquid_bridge(i, m, preset, &mut a, &mut b)?;
        Ok((a, b))
    }

    /// Pair values of each material with boundary values against every wall material.
    fn boundary_overrides(
        &self,
        mats: &MaterialSet,
        boundary: &[BoundaryValues],
        walls: &crate::walls::WallSet,
    ) -> Result<Vec<PairOverride>, SceneError> {
        let mut wall_mats: Vec<u16> = walls.walls.iter().map(|w| w.material).collect();
        wall_mats.sort_unstable();
        wall_mats.dedup();
        let mut out = Vec::new();
        for (i, b) in boundary.iter().enumerate() {
            if b.friction.is_none()
                && b.cohesion_energy_density.is_none()
                && b.surface_tension.is_none()
            {
                continue;
            }
            for &w in &wall_mats {
                if w as usize == i {
                    let name = mats.get(MaterialId(w)).map_or("", |m| m.name.as_str());
                    return Err(self.err(
                        format!("materials[{i}]"),
                        format!(
                            "material \"{name}\" has boundary values (preset or boundary_* keys) and is also a wall's material; give the walls a material of their own"
                        ),
                    ));
                }
                out.push(PairOverride {
                    a: MaterialId(i as u16),
                    b: MaterialId(w),
                    friction: b.friction,
                    cohesion_energy_density: b.cohesion_energy_density,
                    surface_tension: b.surface_tension,
                    ..PairOverride::default()
                });
            }
        }
        Ok(out)
    }

    fn build_world<S: Space>(&self) -> Result<(World<S>, BuildInfo), SceneError> {
        let f = &self.file;
        let sim = &f.simulation;
        self.positive("simulation.duration", sim.duration, "s")?;
        let (mut model, adhesion_key) = self.contact_model()?;
        let (normal, tangential, damping) = (model.normal, model.tangential, model.damping);
        // materials
        let (mats, boundary_values) = self.build_materials(normal, tangential, damping)?;
        let overrides = self.pair_overrides(&mats)?;
        // particles
        let thickness = self.thickness::<S>()?;
        let start = self.state_start::<S>(&mats)?;
        let (particles, clumps, group_end) = match &start {
            Some((st, _, _)) => (
                st.particles.clone(),
                st.clumps.clone(),
                vec![st.particles.len()],
            ),
            None => self.build_particles::<S>(&mats, thickness)?,
        };
        // walls
        let mut warnings = Vec::new();
        let mut walls = self.build_walls::<S>(&mats, &mut warnings)?;
        let machine = self.build_machine(
            S::DIM,
            &mats,
            S::to_3(self.opt_vector::<S>("simulation.gravity", &sim.gravity)?),
            &mut walls,
        )?;
        self.check_start_inside_walls(&particles, &walls, &group_end)?;
        let overlaps = self.check_initial_overlaps(&particles, &group_end)?;
        let domain = self.build_domain::<S>()?;
        self.check_output_intervals()?;
        let rmin = particles.min_radius().unwrap_or(1.0);
        let rmax = particles.max_radius().unwrap_or(1.0);
        let skin = match sim.skin {
            Some(s) => self.positive("simulation.skin", s, "m")?,
            None => DEFAULT_SKIN_FRACTION * rmin,
        };
        self.check_periodic_cutoff(&domain, rmax, skin)?;
        let config = self.sim_config(domain)?;
        // the boundary values of the materials become pair values against every wall
        // material; they come first, so a [[pairs]] entry of the same pair wins
        let mut all_overrides = self.boundary_overrides(&mats, &boundary_values, &walls)?;
        all_overrides.extend(overrides);
        let table = crate::contact::MaterialPairTable::build(&mats, &all_overrides, &model);
        model.adhesion = self.adhesion_kind(adhesion_key, &table)?;
        let flow = self.build_flow::<S>(&mats, thickness, 0.0, &walls)?;
        let bruising = self.build_bruising(&mats)?;
        // the table above serves the world: it depends on the normal law and the damping,
        // not on the adhesion part
        let mut builder = WorldBuilder::new(mats, model, config, particles, walls, skin)
            .pair_table(table)
            .flow(flow)
            .bruising(bruising)
            .clumps(clumps)
            .machine(machine);
        if sim.skin.is_none() {
            builder = builder.default_skin(DEFAULT_SKIN_FRACTION);
        }
        let mut world = builder.build();
        let mut handover = None;
        if let Some((st, keep, gi)) = start {
            let h = world
                .adopt_state(st, keep)
                .map_err(|e| self.err(format!("particles[{gi}].file"), e.to_string()))?;
            if h.dropped_wall_contacts > 0 {
                warnings.push(format!(
                    "particles[{gi}]: {} contact(s) of the state against walls this scene does not have (by name and shape) were dropped",
                    h.dropped_wall_contacts
                ));
            }
            handover = Some(h);
        }
        let reach = world.state.neighbors.reach;
        self.check_periodic_reach(&world, rmax, skin, reach)?;
        let (crit, dt, overridden) = self.time_step(&mut world)?;
        let steps = sim.duration / dt;
        if steps.is_nan() || steps > MAX_STEPS {
            return Err(self.err(
                "simulation.duration",
                format!(
                    "{} s at dt {dt:.4e} s is {steps:.3e} steps; more than {MAX_STEPS:e} steps (days of computing at the fastest rates) is refused: shorten the run",
                    sim.duration
                ),
            ));
        }
        if let Some(t) = sim.threads {
            if let Ok(Some(w)) = crate::math::check_threads(t as usize) {
                warnings.push(format!("simulation.threads: {w}"));
            }
        }
        Ok((
            world,
            BuildInfo {
                critical: crit,
                dt,
                overridden,
                warnings,
                handover,
                overlaps,
            },
        ))
    }

    #[allow(clippy::too_many_arguments)]
    fn push_particle<S: Space>(
        &self,
        key: &str,
        mats: &MaterialSet,
        mat: MaterialId,
        thickness: f64,
        pos: S::V,
        radius: f64,
        vel: S::V,
        omega: S::A,
        mass: Option<f64>,
        out: &mut ParticleSet<S>,
    ) -> Result<(), SceneError> {
        self.positive(&format!("{key}.radius"), radius, "m")?;
        let rho = mats.get(mat).map_or(1.0, |m| m.density);
        let (m0, i0) = mass_and_inertia(S::DIM, radius, rho, thickness);
        let (m, i) = match mass {
            Some(m) => {
                let m = self.positive(&format!("{key}.mass"), m, "kg")?;
                (m, i0 * m / m0)
            }
            None => (m0, i0),
        };
        out.push(ParticleDesc {
            position: pos,
            velocity: vel,
            angular_velocity: omega,
            radius,
            mass: m,
            inertia: i,
            material: mat,
        });
        Ok(())
    }
}

pub use crate::features::random_packing;

//! The DEM pipeline: the world, its step and stages, the force kernel, integrators, guard and time step.

mod builder;
mod clump_stage;
mod flow_stage;
mod forces;
mod guard;
mod handover;
mod hooks;
mod integrator;
#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod ranks;
mod sim;
mod stages;
mod stop;
mod timestep;
mod world;

pub use builder::*;
pub use forces::*;
pub use guard::*;
pub use handover::*;
pub use hooks::*;
pub use integrator::*;
pub use ranks::{Comm, LocalComm, Ranks, RanksError};
pub use sim::*;
pub use stages::*;
pub use stop::*;
pub use timestep::*;
pub use world::*;

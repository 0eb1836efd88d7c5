//! The DEM pipeline: the world, its step and stages, the force kernel, integrators, guard and time step.

mod forces;
mod integrator;
mod sim;
mod stages;
mod timestep;
mod world;

pub use forces::*;
pub use integrator::*;
pub use sim::*;
pub use stages::*;
pub use timestep::*;
pub use world::*;

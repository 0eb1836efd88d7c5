//! The seam to rapier3d (the machine) and the co-simulation ports of a scene.

mod cosim;
mod machine;

pub use cosim::*;
pub use machine::*;

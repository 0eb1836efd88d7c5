//! Data: particle columns, materials, clumps, size distributions.

mod clump;
mod distribution;
mod material;
mod particles;

pub use clump::*;
pub use distribution::*;
pub use material::*;
pub use particles::*;

//! Outputs: CSV time series, VTK frames (feature `cli`), state digests.

mod digest;
mod export;
mod output;
#[cfg(feature = "cli")]
mod vtk;

pub use digest::*;
pub use export::*;
pub use output::*;
#[cfg(feature = "cli")]
pub use vtk::*;

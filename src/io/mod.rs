//! Outputs: CSV time series, VTK frames (feature `cli`), state digests; bounded reads, atomic
//! writes and the checksummed checkpoint envelope.

mod digest;
mod export;
mod files;
mod output;
#[cfg(feature = "cli")]
mod vtk;

pub use digest::*;
pub use export::*;
pub use files::*;
pub use output::*;
#[cfg(feature = "cli")]
pub use vtk::*;

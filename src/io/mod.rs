//! Outputs: VTK and CSV frames, state digests.

mod digest;
mod output;

pub use digest::*;
pub use output::*;

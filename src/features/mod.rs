//! Optional physics a scene turns on: flow (insert, delete, measure), packings, wet bookkeeping, bruising.

mod bruise;
mod flow;
mod packing;
mod region;
mod wet;

pub use bruise::*;
pub use flow::*;
pub use packing::*;
pub use region::*;
pub use wet::*;

//! Walls: the wall set, its shapes and motions.

mod set;

pub use set::*;

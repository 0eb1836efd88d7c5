//! Neighbour search: the cell grid and the Verlet list with its contact history.

mod neighbor;

pub use neighbor::*;

//! Contact laws, composed from parts (normal, damping, tangential, rolling, adhesion).

mod laws;

pub use laws::*;

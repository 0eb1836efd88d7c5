//! Studies of speed against accuracy and of stability (`demeter study`).

pub mod chart;

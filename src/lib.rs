//! # Demeter — discrete element method for granular material beside machines
//!
//! Demeter simulates granular material with Cundall's discrete element method (Cundall &
//! Strack 1979): explicit time steps, a force–displacement law at each contact (normal and shear
//! springs, Coulomb cap `Fs_max = Fn tanφ + c`, contact damping `C = βK`, global damping
//! `C = αm`), Newton's second law for translation and rotation, and a critical time step.
//!
//! ```
//! use demeter::scene::Scene;
//! let scene = Scene::from_str(demeter::scene::DEFAULT_SCENE, "default.toml").unwrap();
//! let mut sim = scene.build().unwrap();
//! sim.run_steps(10).unwrap();
//! assert!(sim.time() > 0.0);
//! ```
#![warn(missing_docs)]
// Doc comments state units in brackets (`/// normal stiffness [N/m]`), which rustdoc would read as
// intra-doc links; links in this crate are written with backticks and paths.
#![allow(rustdoc::broken_intra_doc_links)]

pub mod bench;
pub mod collision;
pub mod contact;
pub mod coupling;
pub mod data;
pub mod features;
pub mod geometry;
pub mod io;
pub mod math;
pub mod pipeline;
pub mod scene;
pub mod study;
pub mod walls;

pub use math::{Planar, Space, Spatial};
pub use pipeline::{Simulation, World};

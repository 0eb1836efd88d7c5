//! Wall geometry beyond planes: triangle meshes loaded from STL and OBJ files, for mesh walls
//! (sphere–triangle contact builds on [`mesh::TriMesh`]).
//!
//! ```no_run
//! use std::path::Path;
//! // a hopper drawn in millimetres, loaded in metres
//! let (mesh, report) = demeter::geometry::load(Path::new("hopper.stl"), 0.001)?;
//! if report.degenerate_skipped > 0 {
//!     eprintln!("warning: skipped {} degenerate triangles", report.degenerate_skipped);
//! }
//! println!("{} triangles, {} m²", mesh.triangles.len(), mesh.total_area());
//! # Ok::<(), demeter::geometry::MeshError>(())
//! ```

pub mod mesh;

pub use mesh::{Aabb, LoadReport, MeshError, TriMesh, load};

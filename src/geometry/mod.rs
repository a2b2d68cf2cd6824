//! Geometry the field and its tools stand on: centrelines, frames, planar polygons and triangle
//! meshes.

pub mod centerline;
pub mod frames;
pub mod mesh;
pub mod polygon;

pub use centerline::{Centerline, CenterlineError};
pub use frames::{Frame, any_normal, rotation_minimising_frames};
pub use mesh::TriangleMesh;

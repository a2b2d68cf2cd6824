//! Geometry the field and its tools stand on.

pub mod centerline;
pub mod frames;
pub mod polygon;

pub use centerline::{Centerline, CenterlineError};
pub use frames::{Frame, any_normal, rotation_minimising_frames};

//! angioscope: virtual angioscopy of vessels modelled as skeleton-based implicit splines.
//!
//! - [`analysis`]: area curves along branches, lesion detection and plots.
//! - [`field`]: the SIS field F of `docs/sis-math.md` (float64 reference path).
//! - [`geometry`]: centrelines, frames and planar polygons the field and its tools stand on.
//! - [`scene`]: scene files, format 1.

pub mod analysis;
pub mod field;
pub mod files;
pub mod geometry;
pub mod navigation;
pub mod phantom;
pub mod reconstruct;
pub mod render;
pub mod scene;

//! angioscope: virtual angioscopy of vessels modelled as skeleton-based implicit splines.
//!
//! - [`field`]: the SIS field F of `docs/field-math.md` (float64 reference path).
//! - [`geometry`]: centrelines, frames and planar polygons the field and its tools stand on.
//! - [`scene`]: scene files, format 1; [`phantom`]: scenes with known ground truth.
//! - [`analysis`]: area curves along branches, lesion detection and plots.
//! - [`navigation`]: the skeleton tree, routes, autopilot, collision, the navigator.
//! - [`render`]: the field on the GPU, the raymarched inside view and overview.
//! - [`app`]: the explorer: its state, input, panels and window.
//! - [`record`]: fly-through recordings, headless, to video or PNG frames.
//! - [`reconstruct`]: models from segmented images; [`import`]: models from other programs'
//!   vessel models (SimVascular's paths and contours).
//! - [`io`]: file formats, inputs read and outputs written without loss; [`budget`]: the memory
//!   an input may take.

pub mod analysis;
pub mod app;
pub mod budget;
pub mod field;
pub mod fit;
pub mod geometry;
pub mod import;
pub mod io;
pub mod navigation;
pub mod phantom;
pub mod reconstruct;
pub mod record;
pub mod render;
pub mod scene;
pub mod segment;
pub mod volume;

//! angioscope: virtual angioscopy of vessels modelled as skeleton-based implicit splines.
//!
//! The modules, lowest first: each uses only those listed before it (`tests/cpu/layering.rs`
//! reads the uses from the source and checks them).
//!
//! - [`budget`]: the memory an input may take.
//! - [`geometry`]: centrelines, frames, planar polygons and triangle meshes, the geometry the
//!   field and its tools stand on.
//! - [`volume`]: image volumes in the world (LPS), their smoothing and label maps.
//! - [`io`]: file formats (volumes, meshes, SimVascular's files, PNG), inputs read and outputs
//!   written without loss.
//! - [`scene`]: scene files, format 1, angioscope's own.
//! - [`field`]: the SIS field F of `docs/field-math.md` (float64 reference path).
//! - [`fit`]: section polygons fitted so that F = 0 passes through lumen contours.
//! - [`segment`]: vessel segmentation of raw scans by a level set.
//! - [`reconstruct`]: models from segmented images.
//! - [`analysis`]: area curves along branches, lesion detection, plots, meshes of F = 0,
//!   validation.
//! - [`phantom`]: scenes with known ground truth, and their images.
//! - [`import`]: models from other programs' vessel models (SimVascular's paths and contours).
//! - [`render`]: the field on the GPU, the hint mesh, the raymarched inside view and
//!   overview.
//! - [`navigation`]: the skeleton tree, routes, autopilot, collision, the navigator.
//! - [`record`]: fly-through recordings, headless, to video or PNG frames.
//! - [`app`]: the explorer: its state, input, panels and window.
//!
//! The command line (`src/main.rs`, `src/cli/`) is the binary, above them all.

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

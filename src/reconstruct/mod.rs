//! Reconstruction: from segmented images to SIS scenes (thesis chapter 4), in stages that
//! each take the last one's result:
//!
//! 1. [`volume`] reads images into the world (LPS), [`labels`] picks a label map's labels,
//!    [`distance`] makes the signed distance D of a segmentation;
//! 2. [`skeleton`]: the vessel tree, by the probing sphere of [`probe`] (or, given, by
//!    [`centerlines`] from another tool's centrelines);
//! 3. [`centerline`]: each branch's centreline points, smoothed, the free ends mended;
//! 4. [`model`]: knots along each centreline, the lumen's contour in each knot's plane
//!    ([`contour`]), moved onto a fractional segmentation's edge ([`partial_volume`]);
//! 5. [`sections`]: each branch's sections fitted in place through its contours ([`fit`]: the
//!    polygon whose smoothed level curve passes through a contour; phantoms use it for their
//!    designed lumens), and [`model`] puts them into a scene.

pub mod centerline;
pub mod centerlines;
pub mod contour;
pub mod distance;
pub mod fit;
pub mod labels;
pub mod model;
pub mod notes;
pub mod partial_volume;
pub mod probe;
pub mod sections;
pub mod skeleton;
pub mod volume;

pub use distance::{DistanceError, Segmentation, signed_distance, signed_distance_f64};
pub use fit::{FitError, FittedPolygon, SectionFit, fit_polygon, fit_polygon_over, level_offset};
pub use volume::{Volume, VolumeError, read_volume, read_volume_files, read_volume_series};

/// D, the signed distance to the lumen's wall (mm, positive inside), at a world point;
/// `None` outside the image ([`Volume::sample`] trilinear, [`Volume::sample_cubic`] by cubic
/// convolution).
pub type DistanceAt<'a> = dyn Fn(glam::DVec3) -> Option<f64> + 'a;

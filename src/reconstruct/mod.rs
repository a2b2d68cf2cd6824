//! Reconstruction: from segmented images to SIS scenes (thesis chapter 4), in stages that
//! each take the last one's result:
//!
//! 1. [`distance`] makes the signed distance D of a segmentation, a [`Volume`](crate::volume::Volume) read by
//!    [`crate::io::volume`] (its labels picked by [`crate::volume::labels`]);
//! 2. [`skeleton`]: the vessel tree, by the probing sphere of [`probe`] (or, given, by
//!    [`centerlines`] from another tool's centrelines);
//! 3. [`centerline`]: each branch's centreline points, smoothed, the free ends mended;
//! 4. [`model`]: knots along each centreline, the lumen's contour in each knot's plane
//!    ([`contour`]), moved onto a fractional segmentation's edge ([`partial_volume`]);
//! 5. each branch's sections fitted in place through its contours ([`crate::fit`]: the polygon
//!    whose smoothed level curve passes through a contour; phantoms and imports use it too),
//!    and [`model`] puts them into a scene.

pub mod centerline;
pub mod centerlines;
pub mod contour;
pub mod distance;
pub mod model;
pub mod notes;
pub mod partial_volume;
pub mod probe;
pub mod skeleton;

pub use distance::{DistanceError, Segmentation, signed_distance, signed_distance_f64};

/// D, the signed distance to the lumen's wall (mm, positive inside), at a world point;
/// `None` outside the image ([`Volume::sample`](crate::volume::Volume::sample) trilinear,
/// [`Volume::sample_cubic`](crate::volume::Volume::sample_cubic) by cubic
/// convolution).
pub type DistanceAt<'a> = dyn Fn(glam::DVec3) -> Option<f64> + 'a;

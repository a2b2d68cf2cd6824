//! Reconstruction: from segmented images to SIS scenes (thesis chapter 4). [`volume`] reads
//! images into the world (LPS), [`distance`] makes the signed distance of a segmentation,
//! [`probe`] finds the skeleton with a probing sphere, [`contour`] the lumen's boundary in
//! each knot's plane, [`fit`] the polygon whose smoothed level curve passes through a
//! contour, [`partial_volume`] a fractional segmentation's contours moved onto the wall its
//! blurred edge shows, [`labels`] the labels of a label map, [`sections`] a branch's sections fitted in place (phantoms use it for
//! their designed lumens), and [`model`] puts them together into a scene.

pub mod contour;
pub mod distance;
pub mod fit;
pub mod labels;
pub mod model;
pub mod partial_volume;
pub mod probe;
pub mod sections;
pub mod volume;

pub use distance::{DistanceError, Segmentation, signed_distance, signed_distance_f64};
pub use fit::{FitError, FittedPolygon, SectionFit, fit_polygon, fit_polygon_over, level_offset};
pub use volume::{Volume, VolumeError, read_volume, read_volume_files, read_volume_series};

//! Reconstruction: from lumen contours to SIS sections. [`fit`] turns one contour into the
//! polygon whose smoothed level curve passes through it; phantoms use it for their designed
//! lumens, and image-based reconstruction for the contours it finds.

pub mod fit;

pub use fit::{FitError, FittedPolygon, SectionFit, fit_polygon, fit_polygon_over, level_offset};

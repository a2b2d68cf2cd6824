//! Section fitting: the polygon whose smoothed level curve passes through a lumen contour
//! ([`polygon`]), and a branch's format-1 sections fitted in place through its knots'
//! contours, the neighbouring sections blended in ([`sections`]).
//!
//! Reconstruction fits the contours it finds in images ([`crate::reconstruct`]), phantoms
//! their designed lumens ([`crate::phantom`]), and import SimVascular's contours
//! ([`crate::import`]); the fitting itself stands only on the field, geometry and the scene's
//! types.

pub mod polygon;
pub mod sections;

pub use polygon::{
    FitError, FittedPolygon, SectionFit, fit_polygon, fit_polygon_over, level_offset,
};
pub use sections::{Knot, Layout, fit_sections};

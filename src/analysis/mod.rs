//! Measurements on the field: cross-section area along branch skeletons
//! (`docs/field-math.md` section 8), automatic lesion detection on the area curves, plots
//! (area curves as PNG/SVG in [`plot`] and on screen in [`profile_plot`]; curvature maps of
//! surfaces), and what goes out to other programs: meshes of F = 0 ([`mesh`]) and sampled
//! centrelines ([`skeleton_export`]), which [`crate::io`] writes in LPS or RAS
//! ([`crate::io::coordinates`]).

pub mod area;
pub mod curvature_map;
pub mod lesions;
pub mod mesh;
pub mod paths;
pub mod plot;
pub mod profile;
pub mod profile_plot;
pub mod skeleton_export;
pub mod validate;
pub mod wall;

pub use area::{
    AreaCurve, AreaError, AreaSample, CrossSection, SectionPlane, SectionStatus, area_curve,
    branch_centerline, cross_section, sample_positions, section_in_plane,
};
pub use lesions::{Lesion, LesionConfig, LesionKind, Trend, find_lesions, healthy_trend, median};
pub use plot::{BranchCurves, PlotPath, PlotSegment, plot_area};
pub use profile::{BranchProfile, MAX_PROFILE_SAMPLES, PROFILE_STEP};
pub use wall::nearest_wall;

//! Phantom scenes with known ground truth (`angioscope generate`): designed lumens
//! ([`Lumen`], [`catalog`]) turned into SIS scenes by fitting ([`build`]), and imaged as a
//! scanner would see them: as each voxel's fraction inside the lumen ([`voxelise`]), or as a
//! scan's intensities, with a bias field and bright distractors beside the vessels ([`scan`]).

mod build;
pub mod catalog;
mod image;
mod intensity;
mod lumen;

pub use build::{
    BranchDesign, BuildError, Design, PHANTOM_FIELD, Phantom, Sampling, TRUTH_STEP, build,
};
pub use catalog::{PHANTOMS, design};
pub use image::{Imaging, ImagingError, MAX_VOXELS, cube_fraction, voxel_to_fit, voxelise};
pub use intensity::{
    DISTRACTOR_SPACING, Distractor, MAX_DISTRACTORS, MIN_DISTRACTORS, SEMI_AXES, Scan, ScanError,
    ScanImage, scan,
};
pub use lumen::Lumen;

//! Phantom scenes with known ground truth (`angioscope generate`): designed lumens
//! ([`Lumen`], [`catalog`]) turned into SIS scenes by fitting ([`build`]), and imaged as a
//! scanner would see them ([`voxelise`]).

mod build;
pub mod catalog;
mod image;
mod lumen;

pub use build::{
    BranchDesign, BuildError, Design, PHANTOM_FIELD, Phantom, Sampling, TRUTH_STEP, build,
};
pub use catalog::{PHANTOMS, design};
pub use image::{Imaging, ImagingError, MAX_VOXELS, cube_fraction, voxel_to_fit, voxelise};
pub use lumen::Lumen;

//! Phantom scenes with known ground truth (`angioscope generate`): designed lumens
//! ([`Lumen`], [`catalog`]) turned into SIS scenes by fitting ([`build`]).

mod build;
pub mod catalog;
mod lumen;

pub use build::{
    BranchDesign, BuildError, Design, PHANTOM_FIELD, Phantom, Sampling, TRUTH_STEP, build,
};
pub use catalog::{PHANTOMS, design};
pub use lumen::Lumen;

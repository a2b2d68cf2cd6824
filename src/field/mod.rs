//! The SIS field F of `docs/sis-math.md`, float64.
//!
//! One module per building block, in the order of sis-math.md: [`kernel`] (section 1),
//! [`weight`] (2), [`section`] (3), [`placement`] (4), [`vessel`] (5-7, the whole field),
//! [`union`] (6), with [`index`] the support-box grid that keeps evaluations local, and
//! [`probes`] the reproducible point sets that tests and benchmarks evaluate it at.

mod aabb;
mod index;
mod kernel;
mod placement;
pub mod probes;
mod section;
mod union;
mod vessel;
mod weight;

pub use aabb::Aabb;
pub use index::SectionIndex;
pub use kernel::{Kernel, SMOOTHNESS_RANGE};
pub use placement::Placement;
pub use section::{
    SectionWork, section_field, section_field_grad, section_field_lipschitz, section_work,
};
pub use union::{smooth_abs, smooth_max, smooth_max_grad};
pub use vessel::{EvalWork, FieldError, PlacedSection, VesselField};
pub use weight::{psp_weight, psp_weight_grad, psp_weight_lipschitz};

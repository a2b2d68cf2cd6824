//! The SIS field F of `docs/field-math.md`, float64.
//!
//! One module per building block, in the order of field-math.md: the kernel [`Kernel`]
//! (section 1), the PSP weight [`psp_weight`] (2), the section field [`section_field`] (3),
//! the section frame [`Placement`] (4), the smooth maximum [`smooth_max`] (6) and the whole
//! field [`VesselField`] (5-7), with [`SectionIndex`] the support-box grid that keeps
//! evaluations local, [`EvalWork`] what an evaluation does, counted as it runs, and
//! [`probes`] the reproducible point sets that tests and benchmarks evaluate it at.

mod aabb;
mod index;
mod kernel;
mod placement;
pub mod probes;
mod region;
mod section;
mod union;
mod vessel;
mod weight;
mod work;

pub use aabb::Aabb;
pub use index::SectionIndex;
pub use kernel::{Kernel, SMOOTHNESS_RANGE};
pub use placement::Placement;
pub use region::{RegionBound, SectionBound, region_bound, section_bound};
pub use section::{section_field, section_field_grad, section_field_lipschitz};
pub use union::{smooth_abs, smooth_max, smooth_max_grad};
pub use vessel::{FieldError, PlacedSection, VesselField};
pub use weight::{psp_weight, psp_weight_grad, psp_weight_lipschitz};
pub use work::{EvalWork, SectionWork, Tally};

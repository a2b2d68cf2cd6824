//! Plain serde types of a scene file, format 1 (`docs/scene-format.md`).
//!
//! Field names, order and meaning are fixed by the format; the RON struct names
//! (`Scene(`, `Field(`, `Branch(`, `Section(`, `CameraStart(`) are the Rust type names.
//! These types carry no invariants of their own: [`crate::scene::load`] checks them.

use serde::{Deserialize, Serialize};

/// A point or direction in world millimetres.
pub type Vec3 = [f64; 3];
/// A polygon vertex `(u, v)` in a section's local millimetres.
pub type Vec2 = [f64; 2];

/// One vessel model: the SIS field of `field-math.md` plus what navigation needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Always 1 for this format.
    pub format: u32,
    pub name: String,
    pub field: Field,
    pub branches: Vec<Branch>,
    /// Where `view` starts; `None` starts just inside the first section of the first branch.
    #[serde(default)]
    pub camera: Option<CameraStart>,
    /// Free text: provenance, parameters, a phantom's ground truth.
    #[serde(default)]
    pub notes: Option<String>,
}

impl Scene {
    /// Sections over all branches.
    pub fn section_count(&self) -> usize {
        self.branches.iter().map(|b| b.sections.len()).sum()
    }
}

/// Global parameters of the field (field-math.md sections 1, 5, 6).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Field {
    /// m, the smoothness of the kernel, 1..=4.
    pub smoothness: u32,
    /// h, the level of the surface, in (0, 1).
    pub level: f64,
    /// delta_b, the smooth-maximum range, 0 <= blend <= level; 0 is a hard union.
    pub blend: f64,
}

/// One vessel segment: a skeleton curve and the cross-sections along it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Branch {
    pub name: String,
    /// Index of the branch this one leaves from.
    pub parent: Option<usize>,
    /// Skeleton points; the C^2 interpolating spline through them is the branch's centreline.
    pub centerline: Vec<Vec3>,
    pub sections: Vec<Section>,
}

/// One freeform cross-section (field-math.md sections 2-4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Section {
    /// Arc length of the knot along the branch's centreline.
    pub s: f64,
    /// c_i.
    pub center: Vec3,
    /// T_i, unit.
    pub tangent: Vec3,
    /// N_i, unit, orthogonal to T_i; B_i = T_i x N_i.
    pub normal: Vec3,
    /// (u, v) counter-clockwise, at least 3 vertices.
    pub polygon: Vec<Vec2>,
    /// delta_i, the section kernel's width.
    pub smoothing: f64,
    /// (a_i, b_i), the interval along T_i, a_i < b_i.
    pub extent: (f64, f64),
    /// delta_t,i, the PSP weight's falloff.
    pub falloff: f64,
}

/// The start pose of the viewer's camera.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraStart {
    pub position: Vec3,
    pub look_at: Vec3,
}

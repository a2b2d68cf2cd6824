//! Lines drawn over a raymarched view (`shaders/lines.wgsl`): the overview's skeleton, the
//! autopilot's route and the inside camera's arrow.

use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use super::camera::GpuCamera;
use super::{Camera, PackedField};
use crate::scene::Scene;

/// `Segment` of lines.wgsl: a segment in scene-local coordinates and its sRGB colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct Segment {
    pub a: [f32; 3],
    pub pad0: f32,
    pub b: [f32; 3],
    pub pad1: f32,
    pub colour: [f32; 4],
}

/// `LineView` of lines.wgsl: the camera the lines are projected with, and their width in
/// pixels.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuLineView {
    pub camera: GpuCamera,
    pub line_width: f32,
    pub pad: [f32; 3],
}

/// The skeleton's colour (sRGB): dark blue, visible on the walls and the background.
pub const SKELETON: [f32; 4] = [0.10, 0.25, 0.65, 1.0];
/// The autopilot's route (sRGB): orange, apart from the skeleton's blue and the arrow's green.
pub const ROUTE: [f32; 4] = [0.95, 0.55, 0.10, 1.0];
/// The inside camera's arrow (sRGB): a saturated green no wall shading produces.
pub const ARROW: [f32; 4] = [0.05, 0.85, 0.20, 1.0];

fn segment(packed: &PackedField, a: DVec3, b: DVec3, colour: [f32; 4]) -> Segment {
    Segment {
        a: packed.local(a),
        pad0: 0.0,
        b: packed.local(b),
        pad1: 0.0,
        colour,
    }
}

/// Every branch's centreline polyline, as stored in the scene.
pub fn skeleton_segments(scene: &Scene, packed: &PackedField) -> Vec<Segment> {
    scene
        .branches
        .iter()
        .flat_map(|b| b.centerline.windows(2))
        .map(|w| segment(packed, w[0].into(), w[1].into(), SKELETON))
        .collect()
}

/// A polyline through `points`, every `stride`-th point (at least 1), in the route's colour.
pub fn route_segments(points: &[DVec3], stride: usize, packed: &PackedField) -> Vec<Segment> {
    let mut kept: Vec<DVec3> = points.iter().copied().step_by(stride.max(1)).collect();
    if let Some(&last) = points.last()
        && kept.last() != Some(&last)
    {
        kept.push(last);
    }
    kept.windows(2)
        .map(|w| segment(packed, w[0], w[1], ROUTE))
        .collect()
}

/// The segments of [`camera_arrow`].
pub const ARROW_SEGMENTS: usize = 7;

/// An arrow for `camera`: a shaft `length` mm long from its position along its view
/// direction, a head of four barbs, and a small cross at the position; `None` where the
/// camera has no basis.
pub fn camera_arrow(
    camera: &Camera,
    length: f64,
    packed: &PackedField,
) -> Option<[Segment; ARROW_SEGMENTS]> {
    let basis = camera.basis()?;
    let p = camera.position;
    let tip = p + basis.forward * length;
    let barb = 0.3 * length;
    let back = tip - basis.forward * barb;
    let cross = |axis: DVec3| {
        segment(
            packed,
            p - axis * 0.2 * length,
            p + axis * 0.2 * length,
            ARROW,
        )
    };
    Some([
        segment(packed, p, tip, ARROW),
        segment(packed, tip, back + basis.right * 0.5 * barb, ARROW),
        segment(packed, tip, back - basis.right * 0.5 * barb, ARROW),
        segment(packed, tip, back + basis.up * 0.5 * barb, ARROW),
        segment(packed, tip, back - basis.up * 0.5 * barb, ARROW),
        cross(basis.right),
        cross(basis.up),
    ])
}

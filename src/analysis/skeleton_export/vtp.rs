//! Branch centrelines as VTK PolyData, as vmtk's centrelines are: one polyline per branch and
//! point-data arrays `s` (mm along the branch), `BranchId` (Int32, the branch's index),
//! `Area` (mm^2), `CEDiameter` (mm), `MaximumInscribedSphereRadius` (mm, the circle-equivalent
//! radius, see [`super`]), `SectionValid` and `Junction` (UInt8, 0 or 1), written by
//! [`crate::io::mesh::vtp_write`] with the frame in its field data.

use super::BranchSkeleton;
use crate::io::coordinates::CoordinateSystem;
use crate::io::mesh::vtp_write::{OutArray, PolyDataOut, Values, vtp_bytes};

/// The `.vtp` bytes of `branches` (points in the frame `space`).
pub fn skeleton_vtp_bytes(branches: &[BranchSkeleton], space: CoordinateSystem) -> Vec<u8> {
    let samples = || branches.iter().flat_map(|b| b.points.iter());
    let mut lines = Vec::with_capacity(branches.len());
    let mut next = 0u32;
    for b in branches {
        let count = b.points.len() as u32;
        lines.push((next..next + count).collect());
        next += count;
    }
    let float = |name, value: fn(&super::SkeletonPoint) -> f64| OutArray {
        name,
        components: 1,
        values: Values::Float64(samples().map(value).collect()),
    };
    let flag = |name, value: fn(&super::SkeletonPoint) -> bool| OutArray {
        name,
        components: 1,
        values: Values::UInt8(samples().map(|p| u8::from(value(p))).collect()),
    };
    let branch_ids = branches
        .iter()
        .flat_map(|b| std::iter::repeat_n(b.branch as i32, b.points.len()))
        .collect();
    let point_data = vec![
        float("s", |p| p.s),
        OutArray {
            name: "BranchId",
            components: 1,
            values: Values::Int32(branch_ids),
        },
        float("Area", |p| p.area),
        float("CEDiameter", |p| p.ce_diameter),
        float("MaximumInscribedSphereRadius", |p| p.radius),
        flag("SectionValid", |p| p.valid),
        flag("Junction", |p| p.junction),
    ];
    vtp_bytes(&PolyDataOut {
        points: samples().map(|p| space.point_from_lps(p.point)).collect(),
        triangles: Vec::new(),
        lines,
        point_data,
        normals: None,
        space,
    })
}

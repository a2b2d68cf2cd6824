//! A scene's branch centrelines sampled for other programs, with the cross-section measures
//! at every sample: what vmtk's centrelines carry (a polyline per branch with a radius per
//! point) and Slicer's curves hold (control points with per-point measurements), written as
//! VTK PolyData ([`vtp`]) or Slicer markups JSON ([`markups`]). The two writers live here,
//! not in [`crate::io`], beside the samples they lay out (each sample's status is an
//! [`area_curve`]'s); the bytes are [`crate::io::mesh::vtp_write`]'s and serde_json's.
//!
//! Each sample is [`area_curve`]'s at the same s, so the files agree with `angioscope area`:
//! the area of the section, its circle-equivalent diameter 2 sqrt(A / pi), and as the radius
//! (vmtk's `MaximumInscribedSphereRadius`, Slicer's `Radius`) the circle-equivalent radius
//! sqrt(A / pi). That is not vmtk's inscribed sphere, the distance to the nearest wall: it
//! equals it for a circular tube and exceeds it where the section is elongated; this project
//! has no certified nearest-wall distance (`analysis::wall` is the explorer's estimate), and a
//! radius consistent with the exported area is what a tube drawn from the file should have.
//!
//! Every sample gets a point, also where the section is not measured or not the branch's
//! own: where [`area_curve`] finds no valid section (the skeleton point outside the lumen, no
//! closed wall) the area, diameter and radius are 0, as [`area_curve`] reports them, and
//! `valid` is false; where the section is valid but shaped by another branch (a junction),
//! its area is the union's and `junction` is true. Both files carry these flags, so that no
//! NaN is needed (JSON has none).

pub mod markups;
pub mod vtp;

use glam::DVec3;

use super::area::{AreaError, SectionStatus, area_curve, branch_centerline};
use crate::field::VesselField;
use crate::scene::Scene;

/// The default spacing of the samples along each centreline, mm.
pub const DEFAULT_STEP: f64 = 0.5;

/// One sample of a branch centreline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkeletonPoint {
    /// Arc length along the branch, mm.
    pub s: f64,
    /// The centreline point S(s), world mm, LPS.
    pub point: DVec3,
    /// The cross-section area at s, mm^2 ([`area_curve`]'s; 0 unless `valid`).
    pub area: f64,
    /// Circle-equivalent diameter 2 sqrt(A / pi), mm.
    pub ce_diameter: f64,
    /// Circle-equivalent radius sqrt(A / pi), mm: the exported radius (module documentation).
    pub radius: f64,
    /// Whether the section was measured ([`SectionStatus::Valid`]).
    pub valid: bool,
    /// Why not, or [`SectionStatus::Valid`].
    pub status: SectionStatus,
    /// The section is valid but shaped by another branch.
    pub junction: bool,
}

/// One branch's samples, in increasing s.
#[derive(Clone, Debug, PartialEq)]
pub struct BranchSkeleton {
    /// The branch's index in the scene.
    pub branch: usize,
    pub name: String,
    pub points: Vec<SkeletonPoint>,
}

/// Every branch of `scene`, sampled every `step` mm from s = 0 to its end
/// ([`crate::analysis::sample_positions`]), in the scene's order.
pub fn skeleton_samples(
    field: &VesselField,
    scene: &Scene,
    step: f64,
) -> Result<Vec<BranchSkeleton>, AreaError> {
    (0..scene.branches.len())
        .map(|branch| {
            let centerline = branch_centerline(scene, branch)?;
            let curve = area_curve(field, scene, branch, step)?;
            let points = curve
                .samples
                .iter()
                .map(|p| SkeletonPoint {
                    s: p.s,
                    point: centerline.point(p.s),
                    area: p.area,
                    ce_diameter: p.ce_diameter,
                    radius: 0.5 * p.ce_diameter,
                    valid: p.valid,
                    status: p.status,
                    junction: p.junction,
                })
                .collect();
            Ok(BranchSkeleton {
                branch,
                name: curve.name,
                points,
            })
        })
        .collect()
}

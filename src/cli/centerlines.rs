//! `reconstruct --centerlines FILE.vtp [--centerlines-frame lps|ras]`: the skeleton from a
//! VTK PolyData file of centrelines (vmtk's `vmtkcenterlines`, SlicerVMTK's Extract
//! Centerline), laid into a tree by [`skeleton_tree`].
//!
//! Each polyline is a line; its radius at each point is the file's
//! `MaximumInscribedSphereRadius` (vmtk's name; Slicer's `Radius` otherwise), else the
//! distance map there. The points are taken into LPS from the frame given, and checked
//! against the segmentation: a file whose points mostly lie outside the lumen, but inside it
//! mirrored in x and y, is in the other frame, and the message says so. Points outside the
//! lumen (D <= 0) at a line's ends are dropped (an outlet's centre lies on its cap); one
//! inside a line is refused, with its point id.

use std::path::Path;

use angioscope::io::coordinates::CoordinateSystem;
use angioscope::io::mesh::vtp::read_vtp;
use angioscope::reconstruct::centerlines::{GivenLine, SHARED, skeleton_tree};
use angioscope::reconstruct::probe::ProbedBranch;
use angioscope::volume::Volume;
use anyhow::{Result, anyhow, bail};
use glam::DVec3;

/// The radius arrays read, in order of preference.
const RADIUS_ARRAYS: [&str; 2] = ["MaximumInscribedSphereRadius", "Radius"];

/// The most centreline points taken: laying lines onto the tree compares every point with the
/// tree's, so the time grows with the square of the count (vmtk's aorta has 409; a whole
/// body's arterial tree every 0.5 mm a few thousand).
const MAX_POINTS: usize = 20_000;

/// The skeleton of the centrelines in `path`, in `frame`, against the signed distance
/// `distance`, and a sentence for the scene's notes.
pub fn given_skeleton(
    path: &Path,
    frame: CoordinateSystem,
    distance: &Volume,
) -> Result<(Vec<ProbedBranch>, String)> {
    let poly = read_vtp(path)?;
    if poly.lines.is_empty() {
        bail!(
            "{}: no polylines ({} points, {} triangles): a centreline file has one line per \
             vessel path",
            path.display(),
            poly.points.len(),
            poly.triangles.len()
        );
    }
    let used: usize = poly.lines.iter().map(Vec::len).sum();
    if used > MAX_POINTS {
        bail!(
            "{}: the lines have {used} points, more than the {MAX_POINTS} taken: resample them \
             (vmtkcenterlineresampling -length 0.5, or Slicer's Resample Curve)",
            path.display()
        );
    }
    let radius_array = RADIUS_ARRAYS
        .iter()
        .find_map(|name| poly.point_array(name).filter(|a| a.components == 1));
    let depth = |p: DVec3| distance.sample(p).unwrap_or(f64::NEG_INFINITY);
    let inside = |frame: CoordinateSystem| {
        let inside = poly
            .points
            .iter()
            .filter(|&&p| depth(frame.point_to_lps(p)) > 0.0)
            .count();
        inside as f64 / poly.points.len().max(1) as f64
    };
    let other = match frame {
        CoordinateSystem::Lps => CoordinateSystem::Ras,
        CoordinateSystem::Ras => CoordinateSystem::Lps,
    };
    let (here, there) = (inside(frame), inside(other));
    if here < 0.5 {
        let advice = if there >= 0.9 {
            format!(
                "; mirrored in x and y {:.0}% are, so the file is likely in the other frame: give \
                 --centerlines-frame {}",
                100.0 * there,
                other.name().to_ascii_lowercase()
            )
        } else {
            String::new()
        };
        bail!(
            "{}: only {:.0}% of the centrelines' points lie inside the segmentation's lumen, read \
             as {}{advice}",
            path.display(),
            100.0 * here,
            frame.name()
        );
    }
    let voxel = distance.spacing.min_element();
    let mut lines = Vec::new();
    for (l, ids) in poly.lines.iter().enumerate() {
        let points: Vec<DVec3> = ids
            .iter()
            .map(|&id| frame.point_to_lps(poly.points[id as usize]))
            .collect();
        let outside: Vec<bool> = points.iter().map(|&p| depth(p) <= 0.0).collect();
        let (Some(first), Some(last)) = (
            outside.iter().position(|o| !o),
            outside.iter().rposition(|o| !o),
        ) else {
            continue;
        };
        if let Some(k) = (first..=last).find(|&k| outside[k]) {
            let p = points[k];
            bail!(
                "{}: line {l}, point {} ({:.2}, {:.2}, {:.2} LPS) lies outside the \
                 segmentation's lumen (D = {:.2} mm), inside the line: the centrelines are \
                 not of this segmentation",
                path.display(),
                ids[k],
                p.x,
                p.y,
                p.z,
                depth(p)
            );
        }
        let mut radii = Vec::with_capacity(last + 1 - first);
        for k in first..=last {
            let r = match radius_array {
                Some(a) => a.values[ids[k] as usize],
                None => distance.sample_cubic(points[k]).unwrap_or(0.0).max(voxel),
            };
            if !(r > 0.0 && r.is_finite()) {
                bail!(
                    "{}: line {l}, point {}: the radius {r} is not a positive number",
                    path.display(),
                    ids[k]
                );
            }
            radii.push(r);
        }
        lines.push(GivenLine {
            points: points[first..=last].to_vec(),
            radii,
        });
    }
    let tree = skeleton_tree(&lines).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let note = format!(
        "Skeleton from the centrelines in {} ({} polylines, {}; radii from {}), laid into a tree \
         where they part (points within {SHARED} of the radius of another line's shared), \
         {} branches, resampled every {:.2} mm",
        path.display(),
        poly.lines.len(),
        frame.name(),
        radius_array.map_or("the distance map", |a| a.name.as_str()),
        tree.len(),
        voxel.max(0.5)
    );
    Ok((tree, note))
}

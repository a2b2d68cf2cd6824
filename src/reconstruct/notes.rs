//! The notes a reconstructed scene carries: what it was made from and how, stage by stage
//! with each stage's parameters, so that a reader of the scene file can tell what was done
//! and repeat it. Only this module writes them, from the input's description and the
//! stages' results.

use std::path::Path;

use super::Segmentation;
use super::model::{EDGE_BAND, EDGE_WINDOW, Model, ModelOptions};
use crate::volume::Volume;

/// Where the skeleton came from.
#[derive(Clone, Copy, Debug)]
pub enum SkeletonSource<'a> {
    /// The probing sphere's, with [`ModelOptions::probe`] from [`ModelOptions::seed`].
    Probed,
    /// Centrelines given, with the sentence that says whose and how they were laid out
    /// (`reconstruct --centerlines`).
    Given(&'a str),
}

/// What a reconstruction started from.
#[derive(Clone, Copy, Debug)]
pub struct Provenance<'a> {
    /// The images read, as the user named them.
    pub input: &'a Path,
    /// The segmentation's grid (its dimensions and spacing are noted).
    pub volume: &'a Volume,
    pub segmentation: Segmentation,
    /// How angioscope segmented the scan first (`segment`'s own notes), if it did.
    pub segmented: Option<&'a str>,
    pub skeleton: SkeletonSource<'a>,
}

/// The notes of `model`'s scene, made from `from` with `options`.
pub fn scene_notes(from: &Provenance<'_>, options: &ModelOptions, model: &Model) -> String {
    let volume = from.volume;
    let mut notes = String::new();
    if let Some(segmented) = from.segmented {
        notes.push_str(segmented);
        notes.push(' ');
    }
    let skeleton = match from.skeleton {
        SkeletonSource::Given(note) => note.to_string(),
        SkeletonSource::Probed => format!(
            "Skeleton by a probing sphere ({} local radii, divisions seen at {}, a second \
             vessel at least {} as deep), seed {}, smoothed over {} median radius (doubled up \
             to {} times while no point comes {} voxel shallower)",
            options.probe.sphere,
            options.probe.divide_sphere,
            options.probe.branch_ratio,
            options.seed.map_or("the deepest voxel".into(), |p| format!(
                "({:.2}, {:.2}, {:.2})",
                p.x, p.y, p.z
            )),
            options.smoothing.fraction,
            options.smoothing.straightening,
            options.smoothing.depth_loss,
        ),
    };
    notes.push_str(&format!(
        "Reconstructed by `angioscope reconstruct` from {} ({}x{}x{} voxels of {:.3} x {:.3} x \
         {:.3} mm, {}). {skeleton}; knots at most {} of the branch's radius \
         apart and {} rad of bend, at least a voxel's largest side; contours by marching \
         squares on the signed distance by cubic convolution, sampled every voxel/4 over a square of 3 r + 1 voxel, points beyond its \
         inscribed circle dropped; polygons fitted in place, smoothing {} of the local radius, \
         falloff {} of the spacing.",
        from.input.display(),
        volume.dims[0],
        volume.dims[1],
        volume.dims[2],
        volume.spacing.x,
        volume.spacing.y,
        volume.spacing.z,
        from.segmentation,
        options.spacing,
        options.bend,
        options.section_smoothing,
        options.falloff,
    ));
    if let Some(pv) = &model.partial_volume {
        notes.push_str(&format!(
            " Contours refined against the fractions: each moved out by the offset that \
             fits the voxels within {EDGE_BAND} voxels of it to a blurred edge \
             (Phi((d + offset - sigma^2 / 2r) / sigma)), the moved walls' equivalent radii \
             smoothed by the least-squares quadratic over knots within {EDGE_WINDOW} voxels \
             (the median offset where they do not surround it); sigma = {:.4} mm fitted over {} knots; median offset \
             {:.4} mm, largest {:.4} mm.",
            pv.spread, pv.knots, pv.median_offset, pv.largest_offset
        ));
    }
    if !model.left_out.is_empty() {
        let list: Vec<String> = model.left_out.iter().map(ToString::to_string).collect();
        notes.push_str(&format!(
            " Left out as the scene format does not allow them: {}.",
            list.join("; ")
        ));
    }
    notes
}

//! Label maps and 3D Slicer segmentations: the labels a volume holds with their voxel counts,
//! a segmentation's layers and segments ([`SlicerSegmentation`], as
//! [`crate::io::volume::nrrd::read_segmentation`] reads it), and a mask of the labels or
//! segments a user chose, so that several labels are united only when asked and never merged
//! without a word.

use rayon::prelude::*;

use super::Volume;

/// The most distinct labels [`label_counts`] tells apart: past this a volume of whole numbers
/// is an image (a CT in Hounsfield units), not a label map.
pub const MAX_LABELS: usize = 256;

/// The labels of `volume` other than 0, each with its voxel count, in increasing order; `None`
/// where a finite value is not a whole number or there are more than [`MAX_LABELS`] of them
/// (then it is no label map).
pub fn label_counts(volume: &Volume) -> Option<Vec<(i64, usize)>> {
    let merge = |mut a: Vec<(i64, usize)>, b: Vec<(i64, usize)>| {
        for (label, n) in b {
            match a.binary_search_by_key(&label, |&(l, _)| l) {
                Ok(i) => a[i].1 += n,
                Err(i) => a.insert(i, (label, n)),
            }
        }
        a
    };
    volume
        .data
        .par_chunks(1 << 16)
        .map(|chunk| {
            let mut counts: Vec<(i64, usize)> = Vec::new();
            for &v in chunk.iter().filter(|v| v.is_finite() && **v != 0.0) {
                if v.fract() != 0.0 {
                    return None;
                }
                let label = v as i64;
                match counts.binary_search_by_key(&label, |&(l, _)| l) {
                    Ok(i) => counts[i].1 += 1,
                    Err(i) if counts.len() < MAX_LABELS => counts.insert(i, (label, 1)),
                    Err(_) => return None,
                }
            }
            Some(counts)
        })
        .try_reduce(Vec::new, |a, b| {
            let merged = merge(a, b);
            (merged.len() <= MAX_LABELS).then_some(merged)
        })
}

/// The labels as a message lists them: `1 (12,345 voxels), 2 (678 voxels)`.
pub fn describe(counts: &[(i64, usize)]) -> String {
    counts
        .iter()
        .map(|&(label, n)| format!("{label} ({n} voxels)"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A binary mask on `volume`'s grid: 1 where the value is one of `labels`, else 0 (NaN stays
/// NaN, for the distance's own NaN checks).
pub fn select(volume: &Volume, labels: &[i64]) -> Volume {
    let data = volume
        .data
        .par_iter()
        .map(|&v| {
            if v.is_nan() {
                v
            } else {
                f32::from(v.fract() == 0.0 && labels.contains(&(v as i64)))
            }
        })
        .collect();
    Volume {
        data,
        ..volume.clone()
    }
}

/// One segment of a 3D Slicer segmentation: its name, and the value its voxels have in its
/// layer.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub name: String,
    pub label: i64,
    pub layer: usize,
}

/// A 3D Slicer segmentation (`.seg.nrrd`): its layers (one for a 3-D file) and segments.
#[derive(Clone, Debug)]
pub struct SlicerSegmentation {
    pub layers: Vec<Volume>,
    pub segments: Vec<Segment>,
}

/// The mask of the segments of a 3D Slicer segmentation that `chosen` names (each a segment's
/// name, or a label value that one segment has), united; with none chosen, its only segment.
/// Refused, with the segments listed (name, label, layer, voxels): no segment chosen of
/// several, a name or value no segment has, and a value several segments share.
pub fn segments_mask(
    segmentation: &SlicerSegmentation,
    chosen: &[String],
) -> Result<Volume, String> {
    let segments = &segmentation.segments;
    let voxels = |s: &Segment| {
        segmentation.layers[s.layer]
            .data
            .par_iter()
            .filter(|&&v| v == s.label as f32)
            .count()
    };
    let listing = || {
        segments
            .iter()
            .map(|s| {
                format!(
                    "  \"{}\": label {}, layer {}, {} voxels",
                    s.name,
                    s.label,
                    s.layer,
                    voxels(s)
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let picked: Vec<&Segment> = match chosen {
        [] if segments.len() == 1 => vec![&segments[0]],
        [] => {
            return Err(format!(
                "holds {} segments; choose the lumen with --label NAME (or unite several with \
                 --label NAME,NAME):\n{}",
                segments.len(),
                listing()
            ));
        }
        _ => chosen
            .iter()
            .map(|key| {
                if let Some(s) = segments.iter().find(|s| s.name == *key) {
                    return Ok(s);
                }
                let by_label: Vec<&Segment> = key
                    .parse::<i64>()
                    .map(|label| segments.iter().filter(|s| s.label == label).collect())
                    .unwrap_or_default();
                match by_label[..] {
                    [s] => Ok(s),
                    [] => Err(format!(
                        "has no segment \"{key}\"; its segments:\n{}",
                        listing()
                    )),
                    _ => Err(format!(
                        "has several segments of label {key} (in different layers); choose \
                         them by name:\n{}",
                        listing()
                    )),
                }
            })
            .collect::<Result<_, _>>()?,
    };
    let shape = &segmentation.layers[0];
    let data = (0..shape.len())
        .into_par_iter()
        .map(|v| {
            f32::from(
                picked
                    .iter()
                    .any(|s| segmentation.layers[s.layer].data[v] == s.label as f32),
            )
        })
        .collect();
    Ok(Volume {
        data,
        ..shape.clone()
    })
}

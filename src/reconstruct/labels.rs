//! Label maps: the labels a volume holds with their voxel counts, and a mask of the ones a user
//! chose, so that several labels are united only when asked and never merged without a word.

use rayon::prelude::*;

use super::volume::Volume;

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

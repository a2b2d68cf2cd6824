//! The skeleton stage of the reconstruction: the vessel tree as the probing sphere
//! ([`super::probe`]) finds it in the signed distance D, from a seed or the deepest voxel,
//! then the vessels it passed by (each from the deepest point of the lumen its inscribed
//! balls leave out), then its spurs pruned. The next stage, [`super::centerline`], makes
//! each branch's centreline from it.

use glam::DVec3;
use rayon::prelude::*;

use super::probe::{
    Missed, ProbeError, ProbeOptions, ProbedBranch, add_missed, probe_skeleton, prune_spurs,
};
use crate::volume::Volume;

/// Why no skeleton was found.
#[derive(Debug, thiserror::Error)]
pub enum SkeletonError {
    #[error(transparent)]
    Probe(#[from] ProbeError),
    #[error("the distance map has no voxel inside the lumen")]
    Empty,
    #[error(
        "the seed ({:.2}, {:.2}, {:.2}) is outside the image: its voxel centres lie within x \
         {:.2} to {:.2}, y {:.2} to {:.2}, z {:.2} to {:.2} mm (give --seed in world mm, LPS)",
        seed.x, seed.y, seed.z, min.x, max.x, min.y, max.y, min.z, max.z
    )]
    SeedOutsideImage { seed: DVec3, min: DVec3, max: DVec3 },
    #[error(
        "the lumen is at most {depth:.3} mm deep (at {:.2}, {:.2}, {:.2}), no deeper than the \
         probe's smallest radius of {min_radius:.3} mm (a voxel): no vessel to follow",
        at.x, at.y, at.z
    )]
    TooThin {
        depth: f64,
        at: DVec3,
        min_radius: f64,
    },
}

/// The probing sphere's skeleton of `distance` from `seed` (or, without one, the deepest
/// voxel): the probe's tree, the vessels it passed by added, its spurs pruned. Every child
/// starts at its parent's end or at the root's start.
pub fn probed_tree(
    distance: &Volume,
    seed: Option<DVec3>,
    options: &ProbeOptions,
) -> Result<Vec<ProbedBranch>, SkeletonError> {
    let d = |p: DVec3| distance.sample(p);
    let seed = match seed {
        Some(seed) if distance.sample(seed).is_none() => {
            let (min, max) = distance.centre_box();
            return Err(SkeletonError::SeedOutsideImage { seed, min, max });
        }
        Some(seed) => seed,
        None => {
            let seed = deepest(distance).ok_or(SkeletonError::Empty)?;
            let depth = distance.sample(seed).unwrap_or(f64::NEG_INFINITY);
            if depth <= options.min_radius {
                return Err(SkeletonError::TooThin {
                    depth,
                    at: seed,
                    min_radius: options.min_radius,
                });
            }
            seed
        }
    };
    let mut probed = probe_skeleton(&d, seed, options)?;
    // Vessels the probe passed by (a daughter leaving a division backwards), each from the
    // deepest point of the lumen that no branch's inscribed balls reach, until there is
    // none. A vessel that meets no branch (one of its own: another vessel of the
    // segmentation, or a blob of noise) is left out, and so is its lumen from the search.
    let mut apart: Vec<(DVec3, f64)> = Vec::new();
    for _ in 0..2 * options.max_branches {
        if probed.len() + 2 > options.max_branches {
            break;
        }
        let balls: Vec<(DVec3, f64)> = probed
            .iter()
            .flat_map(|b| b.points.iter().copied().zip(b.radii.iter().copied()))
            .chain(apart.iter().copied())
            .collect();
        let Some(seed) = missed_vessel(distance, &balls, 2.0 * options.min_radius) else {
            break;
        };
        if let Missed::Apart(traced) = add_missed(&d, &mut probed, seed, options) {
            apart.extend(traced);
        }
    }
    prune_spurs(&mut probed, options.divide_sphere);
    Ok(probed)
}

/// The world position of the deepest voxel, at least `depth` mm deep, whose inscribed ball
/// (radius D there), grown to twice its radius, meets none of `balls` (centres and radii:
/// the branches' points and their D): the middle of a lumen the probe did not trace. A lumen the
/// branches run through has its balls near theirs (an ellipse's long axis: at 3 mm along
/// the 4 mm semi-axis D is about 1 mm, 3 mm from the axis's ball of 2 mm); one that leaves a
/// division is clear of them a few radii on.
fn missed_vessel(distance: &Volume, balls: &[(DVec3, f64)], depth: f64) -> Option<DVec3> {
    use std::collections::HashMap;
    let largest = balls.iter().map(|b| b.1).fold(0.0, f64::max);
    let deepest = distance
        .data
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f32::MIN, f32::max);
    // Cells as wide as the longest reach between a voxel and a branch point (2 D + D',
    // both at most the largest radius), so that only the 27 cells around a voxel matter.
    let cell = 3.0 * largest.max(f64::from(deepest)).max(1e-3);
    let key = |p: DVec3| (p / cell).floor().as_ivec3();
    let mut grid: HashMap<glam::IVec3, Vec<(DVec3, f64)>> = HashMap::new();
    for &(p, r) in balls {
        grid.entry(key(p)).or_default().push((p, r));
    }
    let clear = |p: DVec3, r: f64| {
        let k = key(p);
        (-1..=1).all(|x| {
            (-1..=1).all(|y| {
                (-1..=1).all(|z| {
                    grid.get(&(k + glam::IVec3::new(x, y, z)))
                        .is_none_or(|cell| cell.iter().all(|&(q, s)| p.distance(q) > 2.0 * r + s))
                })
            })
        })
    };
    distance
        .data
        .par_iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite() && f64::from(**v) >= depth)
        .map(|(o, &v)| (voxel_centre(distance, o), f64::from(v)))
        .filter(|&(p, r)| clear(p, r))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(p, _)| p)
}

/// The world position of the voxel deepest inside.
fn deepest(distance: &Volume) -> Option<DVec3> {
    let (k, _) = distance
        .data
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    Some(voxel_centre(distance, k))
}

/// The world position of the centre of the voxel at memory offset `o`.
fn voxel_centre(distance: &Volume, o: usize) -> DVec3 {
    let [nx, ny, _] = distance.dims;
    let index = DVec3::new(
        (o % nx) as f64,
        ((o / nx) % ny) as f64,
        (o / (nx * ny)) as f64,
    );
    distance.world(index)
}

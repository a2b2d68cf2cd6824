//! The skeleton stage of the reconstruction: the vessel tree as the probing sphere
//! ([`super::probe`]) finds it in the signed distance D, from a seed or the deepest voxel,
//! then the vessels it passed by (each from the deepest point of the lumen its inscribed
//! balls leave out), then its spurs pruned. The next stage, [`super::centerline`], makes
//! each branch's centreline from it.

use glam::DVec3;
use rayon::prelude::*;

use super::probe::{
    Ball, Missed, ProbeError, ProbeOptions, ProbedBranch, add_missed, probe_skeleton,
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
    let mut apart: Vec<Ball> = Vec::new();
    for _ in 0..2 * options.max_branches {
        if probed.len() + 2 > options.max_branches {
            break;
        }
        let balls: Vec<Ball> = probed
            .iter()
            .flat_map(ProbedBranch::balls)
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
/// (radius D there), grown to twice its radius, meets none of `balls` (the branches'
/// points and their D): the middle of a lumen the probe did not trace. A lumen the
/// branches run through has its balls near theirs (an ellipse's long axis: at 3 mm along
/// the 4 mm semi-axis D is about 1 mm, 3 mm from the axis's ball of 2 mm); one that leaves a
/// division is clear of them a few radii on.
fn missed_vessel(distance: &Volume, balls: &[Ball], depth: f64) -> Option<DVec3> {
    use std::collections::HashMap;
    let largest = balls.iter().map(|b| b.radius).fold(0.0, f64::max);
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
    let mut grid: HashMap<glam::IVec3, Vec<Ball>> = HashMap::new();
    for &ball in balls {
        grid.entry(key(ball.centre)).or_default().push(ball);
    }
    let clear = |p: DVec3, r: f64| {
        let k = key(p);
        (-1..=1).all(|x| {
            (-1..=1).all(|y| {
                (-1..=1).all(|z| {
                    grid.get(&(k + glam::IVec3::new(x, y, z)))
                        .is_none_or(|cell| {
                            cell.iter()
                                .all(|b| p.distance(b.centre) > 2.0 * r + b.radius)
                        })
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

/// `branches` without their spurs: a child that ends free before it reaches the sphere that
/// saw it leave, `divide_sphere` times the radius where it starts, is a shallow remnant of
/// its parent's lumen, not a vessel (noise on a crescent's flat ridge of D can show the
/// probe's wide sphere two maxima where there is one vessel; figures:
/// docs/reconstruction.md, "Free ends"). Each spur is removed;
/// where one child is left at its division, that child is joined to its parent (at the
/// parent's end, or reversed before the root's start), and where none is, the parent ends
/// free there. Parents are renumbered; every child still starts at its parent's end or at
/// the root's start.
pub fn prune_spurs(branches: &mut Vec<ProbedBranch>, divide_sphere: f64) {
    let length = |b: &ProbedBranch| {
        b.points
            .windows(2)
            .map(|w| w[0].distance(w[1]))
            .sum::<f64>()
    };
    let leaf = |branches: &[ProbedBranch], i: usize| branches.iter().all(|c| c.parent != Some(i));
    while let Some(spur) = (0..branches.len()).find(|&i| {
        let b = &branches[i];
        b.parent.is_some()
            && b.free_ends[1]
            && leaf(branches, i)
            && b.radii
                .first()
                .is_some_and(|&r| length(b) < divide_sphere * r)
    }) {
        let Some(parent) = branches[spur].parent else {
            return;
        };
        let at_end = hangs_at_end(&branches[parent], &branches[spur]);
        remove_branch(branches, spur);
        let parent = if parent > spur { parent - 1 } else { parent };
        let siblings: Vec<usize> = (0..branches.len())
            .filter(|&c| {
                branches[c].parent == Some(parent)
                    && hangs_at_end(&branches[parent], &branches[c]) == at_end
            })
            .collect();
        let end = usize::from(at_end);
        match siblings[..] {
            [] => branches[parent].free_ends[end] = true,
            [only] => join_child(branches, parent, only, at_end),
            _ => {}
        }
    }
}

/// Whether `child` starts at `parent`'s end rather than at its start (the root's way back).
fn hangs_at_end(parent: &ProbedBranch, child: &ProbedBranch) -> bool {
    match (
        child.points.first(),
        parent.points.first(),
        parent.points.last(),
    ) {
        (Some(&c), Some(&first), Some(&last)) => c.distance(last) <= c.distance(first),
        _ => true,
    }
}

/// Removes branch `index`, its children's parents and the later branches' indices moved.
fn remove_branch(branches: &mut Vec<ProbedBranch>, index: usize) {
    branches.remove(index);
    for b in branches.iter_mut() {
        b.parent = match b.parent {
            Some(p) if p == index => None,
            Some(p) if p > index => Some(p - 1),
            other => other,
        };
    }
}

/// Joins `child`, the only one left at its division, to `parent`: its points after the
/// junction follow the parent's end, or, at the root's start, precede it reversed; its
/// children become the parent's.
fn join_child(branches: &mut Vec<ProbedBranch>, parent: usize, child: usize, at_end: bool) {
    let c = branches[child].clone();
    let p = &mut branches[parent];
    if at_end {
        p.points.extend(c.points.iter().skip(1));
        p.radii.extend(c.radii.iter().skip(1));
        p.free_ends[1] = c.free_ends[1];
    } else {
        let mut points: Vec<DVec3> = c.points.iter().rev().copied().collect();
        let mut radii: Vec<f64> = c.radii.iter().rev().copied().collect();
        points.extend(p.points.iter().skip(1));
        radii.extend(p.radii.iter().skip(1));
        (p.points, p.radii) = (points, radii);
        p.free_ends[0] = c.free_ends[1];
    }
    for b in branches.iter_mut().filter(|b| b.parent == Some(child)) {
        b.parent = Some(parent);
    }
    remove_branch(branches, child);
}

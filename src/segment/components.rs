//! The region the level set starts from, and the connected components it keeps.
//!
//! The start is conservative (docs/segmentation.md, "initial contour"): a flood from each
//! seed, brightest voxels first, through face neighbours brighter than [`START_LEVEL`] of the
//! way from the background to a reference level that each voxel inherits from the one it was
//! reached from, moved towards its own intensity by [`START_DRIFT`]. The reference follows a
//! vessel's brightness as it drifts along it (coil inhomogeneity, contrast wash-out), while
//! the partial-volume voxels at the wall, darker than the threshold, stop the flood: it keeps
//! to the lumen's core, and the level set finds the wall.

use glam::DVec3;

use super::band::{Frozen, Grid, LevelSet};
use super::normalise::{BACKGROUND, Normalisation, SEED_RADIUS, voxels_near};
use crate::volume::Volume;

/// The start region's threshold, as a fraction of the way from the background to the
/// reference level.
pub const START_LEVEL: f32 = 0.6;
/// How much of a voxel's own intensity its reference level takes from it.
pub const START_DRIFT: f32 = 0.05;

/// What `keep_seeded` kept and discarded.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Components {
    /// Components holding a seed.
    pub kept: usize,
    /// Components holding none, removed.
    pub discarded: usize,
    /// Their voxels.
    pub discarded_voxels: usize,
    /// Seeds (numbered from 1) whose voxel ended outside: the level set left them.
    pub seeds_lost: Vec<usize>,
}

/// The voxel nearest world point `p`, if within half a voxel of the grid.
pub fn seed_voxel(image: &Volume, p: DVec3) -> Option<usize> {
    let q = image.index_of(p).round();
    let d = image.dims;
    let ok = (0..3).all(|a| q[a] >= 0.0 && q[a] <= d[a] as f64 - 1.0);
    ok.then(|| q.x as usize + d[0] * (q.y as usize + d[1] * q.z as usize))
}

/// The start region (module notes), true inside.
pub fn start_region(
    image: &Volume,
    intensity: &[f32],
    seeds: &[DVec3],
    normalisation: &Normalisation,
    frozen: Option<&Frozen>,
) -> Vec<bool> {
    let grid = Grid::of(image);
    let mut region = vec![false; grid.len()];
    let mut queue = std::collections::BinaryHeap::new();
    for (&seed, &level) in seeds.iter().zip(&normalisation.seeds) {
        let near = voxels_near(image, seed, SEED_RADIUS.max(image.spacing.max_element()))
            .unwrap_or_default();
        if let Some(&first) = near
            .iter()
            .max_by(|&&a, &&b| intensity[a].total_cmp(&intensity[b]))
        {
            queue.push(Reached {
                intensity: intensity[first],
                voxel: first,
                reference: normalisation.map(level as f32),
            });
        }
    }
    while let Some(Reached {
        voxel, reference, ..
    }) = queue.pop()
    {
        if region[voxel] || frozen.is_some_and(|f| f.contains(voxel)) {
            continue;
        }
        region[voxel] = true;
        let reference = reference + START_DRIFT * (intensity[voxel] - reference);
        let threshold = BACKGROUND + START_LEVEL * (reference - BACKGROUND);
        for (u, _) in grid.neighbours(voxel) {
            if !region[u] && intensity[u] >= threshold {
                queue.push(Reached {
                    intensity: intensity[u],
                    voxel: u,
                    reference,
                });
            }
        }
    }
    region
}

/// A voxel the start's flood has reached, ordered by its intensity.
#[derive(Clone, Copy, Debug)]
struct Reached {
    intensity: f32,
    voxel: usize,
    reference: f32,
}

impl PartialEq for Reached {
    fn eq(&self, other: &Reached) -> bool {
        self.cmp(other) == std::cmp::Ordering::Equal
    }
}

impl Eq for Reached {}

impl PartialOrd for Reached {
    fn partial_cmp(&self, other: &Reached) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Reached {
    fn cmp(&self, other: &Reached) -> std::cmp::Ordering {
        self.intensity
            .total_cmp(&other.intensity)
            .then(other.voxel.cmp(&self.voxel))
    }
}

/// Keeps the face-connected components of the inside that hold a seed and removes the rest.
pub fn keep_seeded(level: &mut LevelSet, image: &Volume, seeds: &[DVec3]) -> Components {
    let grid = level.grid;
    let mut label = vec![0u32; grid.len()];
    let mut components = Components::default();
    let mut next = 1u32;
    for (n, &seed) in seeds.iter().enumerate() {
        let Some(v) = seed_voxel(image, seed).filter(|&v| level.phi[v] > 0.0) else {
            components.seeds_lost.push(n + 1);
            continue;
        };
        if label[v] == 0 {
            flood(&grid, &level.phi, &mut label, v, next);
            next += 1;
            components.kept += 1;
        }
    }
    for v in 0..grid.len() {
        if level.phi[v] > 0.0 && label[v] == 0 {
            components.discarded += 1;
            flood(&grid, &level.phi, &mut label, v, u32::MAX);
        }
    }
    let removed: Vec<usize> = (0..grid.len()).filter(|&v| label[v] == u32::MAX).collect();
    components.discarded_voxels = removed.len();
    level.remove(&removed);
    components
}

/// Labels the face-connected inside voxels reached from `start` with `mark`.
fn flood(grid: &Grid, phi: &[f32], label: &mut [u32], start: usize, mark: u32) {
    let mut stack = vec![start];
    while let Some(v) = stack.pop() {
        if label[v] != 0 || phi[v] <= 0.0 {
            continue;
        }
        label[v] = mark;
        stack.extend(grid.neighbours(v).map(|(u, _)| u));
    }
}

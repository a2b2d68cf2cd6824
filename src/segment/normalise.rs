//! Intensity normalisation and the seeds' checks.
//!
//! The model's weights (alpha = 0.001 against beta = 0.5) balance only at a fixed intensity
//! scale, the thesis's 8-bit one, so the image is mapped linearly onto it: the background to
//! 50, the median of the seeds' levels to 200. The background is the median of the voxels
//! within [`SURROUNDINGS`] of the seeds (a vessel fills a small part of that ball, and it leaves
//! out what is far away, such as the air around a body in CT, whose median would put a
//! threshold in the soft tissue); the whole image's where no seed is in it. A seed's level is the median of the voxels whose centres lie within
//! [`SEED_RADIUS`] (at least the largest spacing) of it. Vessels must be brighter than their
//! surroundings (CT and MR angiograms with contrast or bright blood); a seed no brighter than
//! the background's spread above its median is refused, as one that is not in a vessel.

use glam::DVec3;

use crate::volume::Volume;

/// Where a seed's level is measured, mm (or the largest spacing, if larger).
pub const SEED_RADIUS: f64 = 1.0;
/// The normalised background and vessel levels.
pub const BACKGROUND: f32 = 50.0;
pub const VESSEL: f32 = 200.0;
/// A seed is bright when its level exceeds the background's median by this many of the
/// background's standard deviations (estimated robustly, 1.4826 median absolute deviations).
pub const BRIGHT: f64 = 2.0;
/// The most voxels the median and its spread are taken over (evenly strided).
const SAMPLES: usize = 1 << 20;
/// The background is measured within this distance of the seeds, mm.
pub const SURROUNDINGS: f64 = 30.0;

/// Why an image or a seed cannot be segmented.
#[derive(Debug, thiserror::Error)]
pub enum IntensityError {
    #[error("every voxel is NaN or infinite")]
    NoFinite,
    #[error("the image is constant ({0}): there is no vessel to segment")]
    Constant(f32),
    #[error(
        "seed {n} at ({:.2}, {:.2}, {:.2}) mm lies outside the image, whose voxel centres span \
         ({:.2}, {:.2}, {:.2}) to ({:.2}, {:.2}, {:.2}) mm (world, the image's frame)",
        at[0], at[1], at[2], min[0], min[1], min[2], max[0], max[1], max[2]
    )]
    SeedOutside {
        n: usize,
        at: [f64; 3],
        min: [f64; 3],
        max: [f64; 3],
    },
    #[error(
        "seed {n} at ({:.2}, {:.2}, {:.2}) mm is not in a vessel: its intensity {level:.4} is not \
         above the image's background ({background:.4}, spread {spread:.4}); vessels must be \
         brighter than their surroundings",
        at[0], at[1], at[2]
    )]
    SeedNotBright {
        n: usize,
        at: [f64; 3],
        level: f64,
        background: f64,
        spread: f64,
    },
}

/// The linear map of the image's intensities onto the model's scale.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalisation {
    /// The background's level around the seeds, in the image's units (maps to [`BACKGROUND`]).
    pub background: f64,
    /// Its robust standard deviation.
    pub spread: f64,
    /// The median of the seeds' levels (maps to [`VESSEL`]).
    pub vessel: f64,
    /// Each seed's level.
    pub seeds: Vec<f64>,
    /// NaN or infinite voxels, taken as background.
    pub non_finite: usize,
}

impl Normalisation {
    /// Measures `image` and checks every seed (numbered from 1 in messages).
    pub fn measure(image: &Volume, seeds: &[DVec3]) -> Result<Normalisation, IntensityError> {
        let non_finite = image.data.iter().filter(|v| !v.is_finite()).count();
        let stride = (image.len() / SAMPLES).max(1);
        let mut sample: Vec<f32> = image
            .data
            .iter()
            .step_by(stride)
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        if sample.is_empty() {
            return Err(IntensityError::NoFinite);
        }
        let (lo, hi) = image.finite_range();
        if lo == hi {
            return Err(IntensityError::Constant(lo));
        }
        let around = surroundings(image, seeds);
        if !around.is_empty() {
            sample = around;
        }
        let background = median(&mut sample);
        let mut deviations: Vec<f32> = sample
            .iter()
            .map(|&v| (f64::from(v) - background).abs() as f32)
            .collect();
        let spread = 1.4826 * median(&mut deviations);
        let mut levels = Vec::with_capacity(seeds.len());
        for (n, &seed) in seeds.iter().enumerate() {
            let level = seed_level(image, seed).ok_or_else(|| {
                let (min, max) = image.centre_box();
                IntensityError::SeedOutside {
                    n: n + 1,
                    at: seed.to_array(),
                    min: min.to_array(),
                    max: max.to_array(),
                }
            })?;
            let bright = level > background + BRIGHT * spread && level > background;
            if !bright {
                return Err(IntensityError::SeedNotBright {
                    n: n + 1,
                    at: seed.to_array(),
                    level,
                    background,
                    spread,
                });
            }
            levels.push(level);
        }
        let mut sorted: Vec<f32> = levels.iter().map(|&l| l as f32).collect();
        let vessel = median(&mut sorted);
        Ok(Normalisation {
            background,
            spread,
            vessel,
            seeds: levels,
            non_finite,
        })
    }

    /// The normalised value of intensity `v` (non-finite values: the background).
    pub fn map(&self, v: f32) -> f32 {
        if !v.is_finite() {
            return BACKGROUND;
        }
        let t = (f64::from(v) - self.background) / (self.vessel - self.background);
        BACKGROUND + (VESSEL - BACKGROUND) * t as f32
    }

    /// The normalised image.
    pub fn apply(&self, image: &Volume) -> Vec<f32> {
        use rayon::prelude::*;
        image.data.par_iter().map(|&v| self.map(v)).collect()
    }
}

/// The finite values of the voxels within [`SURROUNDINGS`] of any seed inside the image, at
/// most about [`SAMPLES`] of them, evenly strided.
fn surroundings(image: &Volume, seeds: &[DVec3]) -> Vec<f32> {
    let share = (SAMPLES / seeds.len().max(1)).max(1);
    seeds
        .iter()
        .filter_map(|&seed| voxels_near(image, seed, SURROUNDINGS))
        .flat_map(|near| {
            let stride = (near.len() / share).max(1);
            near.into_iter()
                .step_by(stride)
                .map(|v| image.data[v])
                .collect::<Vec<f32>>()
        })
        .filter(|v| v.is_finite())
        .collect()
}

/// The median of `values` (reordered), the mean of the middle two for an even count.
fn median(values: &mut [f32]) -> f64 {
    let n = values.len();
    let (_, &mut upper, _) = values.select_nth_unstable_by(n / 2, f32::total_cmp);
    if n % 2 == 1 {
        return f64::from(upper);
    }
    let lower = values[..n / 2]
        .iter()
        .copied()
        .fold(f32::NEG_INFINITY, f32::max);
    0.5 * (f64::from(lower) + f64::from(upper))
}

/// The voxels whose centres lie within `radius` mm of world point `p` (the nearest voxel at
/// least), or `None` when `p` is farther than half a voxel outside the grid.
pub fn voxels_near(image: &Volume, p: DVec3, radius: f64) -> Option<Vec<usize>> {
    let q = image.index_of(p);
    let dims = image.dims;
    let last = |a: usize| dims[a] as f64 - 1.0;
    if !(0..3).all(|a| q[a] >= -0.5 && q[a] <= last(a) + 0.5) {
        return None;
    }
    let reach = (DVec3::splat(radius) / image.spacing).ceil();
    let nearest = q
        .round()
        .clamp(DVec3::ZERO, DVec3::new(last(0), last(1), last(2)));
    let range = |a: usize| {
        let lo = (nearest[a] - reach[a]).max(0.0) as usize;
        let hi = (nearest[a] + reach[a]).min(last(a)) as usize;
        lo..=hi
    };
    let offset = |i: usize, j: usize, k: usize| i + dims[0] * (j + dims[1] * k);
    let mut near = Vec::new();
    for k in range(2) {
        for j in range(1) {
            for i in range(0) {
                let world = image.world(DVec3::new(i as f64, j as f64, k as f64));
                if world.distance(p) <= radius {
                    near.push(offset(i, j, k));
                }
            }
        }
    }
    if near.is_empty() {
        near.push(offset(
            nearest.x as usize,
            nearest.y as usize,
            nearest.z as usize,
        ));
    }
    Some(near)
}

/// A seed's level: the median of the finite voxels near it (module notes), `None` outside
/// the image. A seed among NaNs only has a NaN level, which no check passes.
fn seed_level(image: &Volume, seed: DVec3) -> Option<f64> {
    let radius = SEED_RADIUS.max(image.spacing.max_element());
    let near = voxels_near(image, seed, radius)?;
    let mut values: Vec<f32> = near
        .iter()
        .map(|&v| image.data[v])
        .filter(|v| v.is_finite())
        .collect();
    if values.is_empty() {
        return Some(f64::NAN);
    }
    Some(median(&mut values))
}

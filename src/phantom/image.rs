//! Phantoms as images: a field voxelised as a scanner would see it, so that reconstruction
//! can be tested and benchmarked against known truth.
//!
//! Each voxel holds the fraction of it inside the lumen (F > 0), from 0 outside to 1 inside:
//! a fractional segmentation, which `reconstruct` reads with `Segmentation::Fraction`
//! (`--fraction`), the lumen's indicator integrated over the voxel as a scanner's detector
//! integrates it. The integral is taken over 3 x 3 x 3 subcells, each cut exactly by F's
//! tangent plane at its centre ([`cube_fraction`]): within a subcell a sixth of a 0.5 mm
//! voxel wide, a wall of 1 mm radius departs from its plane by a thousandth of a millimetre.
//! The voxel is not imaged by counting sample points inside it: a count's fractions come in
//! steps that follow the grid, which the reconstruction's edge fit reads as wall. (Figures,
//! and the check against a fine count in tests/cpu/phantom_image.rs: docs/reconstruction.md,
//! "Phantom images".)
//!
//! Only the voxels near the wall are integrated: the grid is visited in bricks of 8 x 8 x 8
//! voxels, halved until [`region_bound`] proves that F keeps one sign over every point of a
//! brick (the same proof as the renderer's acceleration grid), down to the single voxels it
//! cannot decide. Bricks no section reaches cost one look-up in the field's index. Then,
//! optionally, a Gaussian blur (separable, a scanner's point-spread) and additive Gaussian
//! noise.

use std::sync::atomic::{AtomicUsize, Ordering};

use glam::{DMat3, DVec3};
use rayon::prelude::*;

use crate::field::{Aabb, VesselField, region_bound};
use crate::volume::Volume;
use crate::volume::smooth::gaussian;

/// How a phantom is imaged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Imaging {
    /// Edge of the (cubic) voxels, mm.
    pub voxel: f64,
    /// The grid's size in voxels along x, y, z, centred on the field's bounds (voxel centres
    /// at `centre + (index - (dims - 1) / 2) voxel`), for CT-sized volumes; `None` for the
    /// field's bounds and a margin of three voxels on every side, voxel (0, 0, 0) centred
    /// three voxels below the bounds' minimum corner.
    pub dims: Option<[usize; 3]>,
    /// Standard deviation of the additive Gaussian noise, in units of the contrast between
    /// lumen and background (which is 1: the values run from 0 outside to 1 inside).
    pub noise: f64,
    /// Standard deviation of the Gaussian blur, mm (the scanner's point-spread); 0 for none.
    pub blur: f64,
    /// Seed of the noise: the same seed gives the same noise on every machine and run.
    pub seed: u64,
}

impl Default for Imaging {
    /// 0.5 mm voxels over the field's bounds, no blur, no noise.
    fn default() -> Imaging {
        Imaging {
            voxel: 0.5,
            dims: None,
            noise: 0.0,
            blur: 0.0,
            seed: 0,
        }
    }
}

/// The most voxels [`voxelise`] makes (2^30, 4 GiB of `f32`).
pub const MAX_VOXELS: usize = 1 << 30;

/// Why a field could not be imaged.
#[derive(Debug, thiserror::Error)]
pub enum ImagingError {
    #[error(
        "the voxel size is {0} mm; it must be a positive finite number that leaves the grid's \
         coordinates finite"
    )]
    Voxel(f64),
    #[error("the grid {}x{}x{} has an empty axis", .dims[0], .dims[1], .dims[2])]
    EmptyAxis { dims: [usize; 3] },
    #[error("the grid would have {voxels:.3e} voxels, more than 2^30")]
    TooLarge { voxels: f64 },
    #[error("the noise is {0}; it must be a finite number at least 0")]
    Noise(f64),
    #[error("the blur is {0} mm; it must be a finite number at least 0")]
    Blur(f64),
    #[error("the field has no sections: there is nothing to image")]
    EmptyField,
}

/// The voxel size that fits `field`'s bounds into a grid of `dims`: the largest of each
/// axis's extent over its voxel count. NaN, which [`voxelise`] refuses, for an empty field or
/// an empty axis.
pub fn voxel_to_fit(field: &VesselField, dims: [usize; 3]) -> f64 {
    let bounds = field.bounds();
    if bounds.is_empty() || dims.contains(&0) {
        return f64::NAN;
    }
    let size = bounds.size();
    (0..3).map(|k| size[k] / dims[k] as f64).fold(0.0, f64::max)
}

/// `field` imaged as `imaging` says: the volume's value at each voxel is the fraction of it
/// where F > 0 (see the module's notes), then blurred, then noised. The
/// grid is axis-aligned (identity direction) with isotropic spacing `imaging.voxel`.
///
/// `progress(done, total)` is called from the worker threads as the work advances, in voxel
/// passes: one for the voxelisation, one per blurred axis and one for the noise; `done`
/// reaches `total` at the end.
pub fn voxelise(
    field: &VesselField,
    imaging: &Imaging,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Volume, ImagingError> {
    check_imaging(imaging)?;
    let voxel = imaging.voxel;
    let bounds = field.bounds();
    if bounds.is_empty() || !bounds.size().is_finite() {
        return Err(ImagingError::EmptyField);
    }
    let (dims, origin) = grid(&bounds, voxel, imaging.dims)?;
    let len = dims[0] * dims[1] * dims[2];
    let passes = 1 + if imaging.blur > 0.0 { 3 } else { 0 } + usize::from(imaging.noise > 0.0);
    let meter = Meter::new(0, len * passes, progress);
    let mut data = sample(field, dims, origin, voxel, &meter);
    if imaging.blur > 0.0 {
        blur(&mut data, dims, imaging.blur / voxel, &meter);
    }
    if imaging.noise > 0.0 {
        add_noise(&mut data, imaging.noise, imaging.seed, &meter);
    }
    Ok(Volume {
        dims,
        spacing: DVec3::splat(voxel),
        origin,
        direction: DMat3::IDENTITY,
        data,
    })
}

/// `imaging`'s voxel size, noise and blur, refused unless each is a finite number in its range.
pub(super) fn check_imaging(imaging: &Imaging) -> Result<(), ImagingError> {
    let voxel = imaging.voxel;
    if !(voxel > 0.0 && voxel.is_finite()) {
        return Err(ImagingError::Voxel(voxel));
    }
    if !(imaging.noise >= 0.0 && imaging.noise.is_finite()) {
        return Err(ImagingError::Noise(imaging.noise));
    }
    if !(imaging.blur >= 0.0 && imaging.blur.is_finite()) {
        return Err(ImagingError::Blur(imaging.blur));
    }
    Ok(())
}

/// The grid's dims and the centre of voxel (0, 0, 0), as [`Imaging::dims`] describes.
fn grid(
    bounds: &Aabb,
    voxel: f64,
    dims: Option<[usize; 3]>,
) -> Result<([usize; 3], DVec3), ImagingError> {
    let (dims, origin) = match dims {
        Some(dims) => {
            let steps = DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) - DVec3::ONE;
            (dims, bounds.center() - steps * (0.5 * voxel))
        }
        None => {
            let origin = bounds.min - DVec3::splat(3.0 * voxel);
            let size = bounds.max - bounds.min + DVec3::splat(6.0 * voxel);
            let counts = (size / voxel).ceil() + DVec3::ONE;
            let voxels = counts.element_product();
            if voxels.is_nan() || voxels > MAX_VOXELS as f64 {
                return Err(ImagingError::TooLarge { voxels });
            }
            ([0, 1, 2].map(|k| counts[k] as usize), origin)
        }
    };
    if dims.contains(&0) {
        return Err(ImagingError::EmptyAxis { dims });
    }
    let voxels = dims.iter().map(|&d| d as f64).product::<f64>();
    if voxels > MAX_VOXELS as f64 {
        return Err(ImagingError::TooLarge { voxels });
    }
    let far = origin + DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) * voxel;
    if !(origin.is_finite() && far.is_finite()) {
        return Err(ImagingError::Voxel(voxel));
    }
    Ok((dims, origin))
}

/// Progress shared by the worker threads.
pub(super) struct Meter<'a> {
    done: AtomicUsize,
    total: usize,
    progress: &'a (dyn Fn(usize, usize) + Sync),
}

impl<'a> Meter<'a> {
    /// A meter of `total` voxel steps, `done` of them behind it.
    pub(super) fn new(
        done: usize,
        total: usize,
        progress: &'a (dyn Fn(usize, usize) + Sync),
    ) -> Meter<'a> {
        Meter {
            done: AtomicUsize::new(done),
            total,
            progress,
        }
    }

    pub(super) fn advance(&self, voxels: usize) {
        let done = self.done.fetch_add(voxels, Ordering::Relaxed) + voxels;
        (self.progress)(done.min(self.total), self.total);
    }
}

/// Edge of the bricks the grid is visited in, voxels.
const BRICK: usize = 8;
/// Slack of the sign proofs, in F: a region is one-signed only when its bound clears zero by
/// this much, far above F's rounding.
const SLACK: f64 = 1e-9;

/// The fraction of a cube of edge `side` on which the linear function `value + gradient .
/// x` is positive, x from the cube's centre: P(g . X < value) for X uniform on the cube,
/// which is the distribution function of a sum of three uniforms of widths |g_i| side, by
/// inclusion-exclusion over the cube's corners. Exact for a planar wall; 1 or 0 by
/// `value`'s sign where the gradient vanishes, 0 where anything is not finite.
pub fn cube_fraction(value: f64, gradient: DVec3, side: f64) -> f64 {
    let widths = (gradient * side).abs();
    if !(value.is_finite() && widths.is_finite()) {
        return 0.0;
    }
    uniform_sum_cdf(widths.to_array(), value + 0.5 * widths.element_sum())
}

/// Relative width below which a uniform of [`uniform_sum_cdf`] is taken as its mean: the
/// closed forms divide by the widths' product, and one so narrow moves the distribution by
/// at most a fraction of it (1.25e-5 at this width).
const NARROW: f64 = 1e-4;

/// P(a_0 U_0 + a_1 U_1 + a_2 U_2 <= t) for independent U_i uniform on [0, 1] and widths
/// a_i >= 0, by inclusion-exclusion over the cube's corners:
/// (t^3 - sum (t - a_i)+^3 + sum (t - a_i - a_j)+^3 - (t - a_0 - a_1 - a_2)+^3) / 6 a_0 a_1 a_2,
/// and its two- and one-uniform forms where the narrowest widths are below [`NARROW`] of
/// the widest (each then replaced by its mean). Hand-written: it is the cube
/// and half-space volume of the volume-of-fluid methods (Scardovelli & Zaleski, J. Comput.
/// Phys. 164, 2000), a dozen lines that no maintained crate offers.
fn uniform_sum_cdf(mut a: [f64; 3], t: f64) -> f64 {
    a.sort_by(|x, y| y.total_cmp(x));
    let total = a[0] + a[1] + a[2];
    if t <= 0.0 {
        return 0.0;
    }
    if t >= total {
        return 1.0;
    }
    let plus = |x: f64, k: i32| x.max(0.0).powi(k);
    let value = if a[1] <= NARROW * a[0] {
        (t - 0.5 * (a[1] + a[2])) / a[0]
    } else if a[2] <= NARROW * a[0] {
        let t = t - 0.5 * a[2];
        (plus(t, 2) - plus(t - a[0], 2) - plus(t - a[1], 2) + plus(t - a[0] - a[1], 2))
            / (2.0 * a[0] * a[1])
    } else {
        (plus(t, 3) - plus(t - a[0], 3) - plus(t - a[1], 3) - plus(t - a[2], 3)
            + plus(t - a[0] - a[1], 3)
            + plus(t - a[0] - a[2], 3)
            + plus(t - a[1] - a[2], 3)
            - plus(t - total, 3))
            / (6.0 * a[0] * a[1] * a[2])
    };
    value.clamp(0.0, 1.0)
}

/// What every brick of the sampling needs.
struct Sampler<'a> {
    field: &'a VesselField,
    origin: DVec3,
    voxel: f64,
    /// Reach of a voxel's subcells from its centre along each axis (voxel/2), padded for the
    /// rounding of world coordinates.
    reach: f64,
    /// The value of F where no section reaches: -h.
    background: f64,
    /// J: the most one branch switching on can make F jump (A0 delta_b / 2).
    jump: f64,
}

/// Scratch of one worker.
#[derive(Default)]
struct Scratch {
    candidates: Vec<u32>,
    per_branch: Vec<f64>,
}

/// The values of one brick, voxels `lo..lo + size`, x fastest.
struct Brick {
    lo: [usize; 3],
    size: [usize; 3],
    values: Vec<f32>,
}

impl Brick {
    fn set(&mut self, [i, j, k]: [usize; 3], value: f32) {
        let [i, j, k] = [i - self.lo[0], j - self.lo[1], k - self.lo[2]];
        self.values[i + self.size[0] * (j + self.size[1] * k)] = value;
    }

    fn fill(&mut self, lo: [usize; 3], hi: [usize; 3], value: f32) {
        for k in lo[2]..hi[2] {
            for j in lo[1]..hi[1] {
                for i in lo[0]..hi[0] {
                    self.set([i, j, k], value);
                }
            }
        }
    }
}

/// The fraction of every voxel of the grid inside the lumen, in parallel over slabs of [`BRICK`]
/// slices and the bricks within them.
fn sample(
    field: &VesselField,
    dims: [usize; 3],
    origin: DVec3,
    voxel: f64,
    meter: &Meter,
) -> Vec<f32> {
    let far = origin.abs() + DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) * voxel;
    let sampler = Sampler {
        field,
        origin,
        voxel,
        reach: 0.5 * voxel + 1e-9 * (1.0 + far.max_element()),
        background: -field.level(),
        jump: field.kernel().smooth_abs_floor() * field.blend() / 2.0,
    };
    let [nx, ny, nz] = dims;
    let (bx, by) = (nx.div_ceil(BRICK), ny.div_ceil(BRICK));
    let mut data = vec![0.0f32; nx * ny * nz];
    data.par_chunks_mut(nx * ny * BRICK)
        .enumerate()
        .for_each(|(slab, chunk)| {
            let bricks: Vec<Brick> = (0..bx * by)
                .into_par_iter()
                .map_init(Scratch::default, |scratch, b| {
                    let lo = [BRICK * (b % bx), BRICK * (b / bx), BRICK * slab];
                    let hi = [0, 1, 2].map(|a| (lo[a] + BRICK).min(dims[a]));
                    let size = [0, 1, 2].map(|a| hi[a] - lo[a]);
                    let mut brick = Brick {
                        lo,
                        size,
                        values: vec![0.0; size.iter().product()],
                    };
                    sampler.visit(lo, hi, scratch, &mut brick);
                    meter.advance(brick.values.len());
                    brick
                })
                .collect();
            for brick in bricks {
                let [sx, sy, sz] = brick.size;
                for k in 0..sz {
                    for j in 0..sy {
                        let from = sx * (j + sy * k);
                        let to = brick.lo[0] + nx * (brick.lo[1] + j + ny * k);
                        chunk[to..to + sx].copy_from_slice(&brick.values[from..from + sx]);
                    }
                }
            }
        });
    data
}

impl Sampler<'_> {
    fn centre(&self, [i, j, k]: [usize; 3]) -> DVec3 {
        self.origin + DVec3::new(i as f64, j as f64, k as f64) * self.voxel
    }

    /// The fraction of the voxel centred at `p` inside the lumen: the mean of its 27
    /// subcells' [`cube_fraction`]s under F's tangent plane at each subcell's centre.
    fn share(&self, p: DVec3) -> f32 {
        let side = self.voxel / 3.0;
        let mut sum = 0.0;
        for q in 0..27 {
            let o = DVec3::new((q % 3) as f64, ((q / 3) % 3) as f64, (q / 9) as f64);
            let (value, gradient) = self.field.value_grad(p + (o - DVec3::ONE) * side);
            sum += cube_fraction(value, gradient, side);
        }
        (sum / 27.0) as f32
    }

    /// Fills the voxels `lo..hi` (exclusive): one value where the bound of F over the box of
    /// all of them proves F one-signed there, else the halves along every axis in turn, down
    /// to single voxels, which are integrated ([`Sampler::share`]).
    ///
    /// With c the box's centre and r its half-diagonal, F >= F(c) - L r on the box, or, where
    /// the region's Hessian bound M2 exists, F(c) - r |grad F(c)| - M2 r^2 / 2 (the renderer's
    /// acceleration grid's proof, `render::accel`). Inside when that is above 0 (F's jumps
    /// happen only where F < 0); outside when F(c) < -(L r + J n), J the largest jump one of
    /// the n branches reaching the box can add.
    fn visit(&self, lo: [usize; 3], hi: [usize; 3], scratch: &mut Scratch, out: &mut Brick) {
        let region = Aabb {
            min: self.centre(lo) - DVec3::splat(self.reach),
            max: self.centre(hi.map(|n| n - 1)) + DVec3::splat(self.reach),
        };
        let field = self.field;
        let candidates = &mut scratch.candidates;
        field.index().meeting_into(&region, candidates);
        candidates.retain(|&id| field.sections()[id as usize].world_box.intersects(&region));
        if candidates.is_empty() {
            out.fill(lo, hi, if self.background > 0.0 { 1.0 } else { 0.0 });
            return;
        }
        let bound = region_bound(field, &region, candidates, &mut scratch.per_branch);
        let c = region.center();
        let r = 0.5 * region.size().length() * (1.0 + 1e-9);
        let (f, grad) = field.value_grad(c);
        let (low, lipschitz) = match bound.hessian {
            Some(m2) => (
                (f - bound.lipschitz * r).max(f - r * grad.length() - 0.5 * m2 * r * r),
                bound.lipschitz.min(grad.length() + m2 * r),
            ),
            None => (f - bound.lipschitz * r, bound.lipschitz),
        };
        let jumps = self.jump * bound.branches as f64;
        if low > SLACK {
            out.fill(lo, hi, 1.0);
            return;
        }
        if f < -(lipschitz * r + jumps + SLACK) {
            out.fill(lo, hi, 0.0);
            return;
        }
        let sizes = [0, 1, 2].map(|a| hi[a] - lo[a]);
        if sizes == [1, 1, 1] {
            out.set(lo, self.share(self.centre(lo)));
            return;
        }
        let mid = [0, 1, 2].map(|a| lo[a] + sizes[a].div_ceil(2));
        for corner in 0..8 {
            let pick = |a: usize| (corner >> a) & 1 == 1;
            let child_lo = [0, 1, 2].map(|a| if pick(a) { mid[a] } else { lo[a] });
            let child_hi = [0, 1, 2].map(|a| if pick(a) { hi[a] } else { mid[a] });
            if (0..3).all(|a| child_lo[a] < child_hi[a]) {
                self.visit(child_lo, child_hi, scratch, out);
            }
        }
    }
}

/// Blurs `data` (a grid of `dims`, x fastest) by a Gaussian of standard deviation `sigma`
/// voxels along every axis, each kernel truncated at 4 sigma ([`gaussian`]): a constant stays
/// constant and the sum is kept where the values near the border are constant.
pub(super) fn blur(data: &mut Vec<f32>, dims: [usize; 3], sigma: f64, meter: &Meter) {
    gaussian(data, dims, [sigma; 3], 4.0, &|voxels| meter.advance(voxels));
}

/// SplitMix64's output for state `x` (Steele, Lea, Flood 2014).
pub(super) fn splitmix64(x: u64) -> u64 {
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The n-th number of SplitMix64's stream from `seed` (the stream of
/// [`crate::field::probes::Probe`]), uniform in [0, 1).
pub(super) fn uniform(seed: u64, n: u64) -> f64 {
    let state = seed.wrapping_add(n.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    (splitmix64(state) >> 11) as f64 / (1u64 << 53) as f64
}

/// Voxels per parallel chunk of the noise (even, so that pairs never straddle chunks).
const NOISE_CHUNK: usize = 1 << 16;

/// Adds Gaussian noise of standard deviation `sd` to every value: voxels 2m and 2m + 1 take
/// the two normals Box and Muller make of the stream's numbers 2m and 2m + 1, so the noise
/// depends on the seed and the voxel's index only.
pub(super) fn add_noise(data: &mut [f32], sd: f64, seed: u64, meter: &Meter) {
    data.par_chunks_mut(NOISE_CHUNK)
        .enumerate()
        .for_each(|(chunk, values)| {
            let first = (chunk * NOISE_CHUNK) as u64;
            for (pair, two) in values.chunks_mut(2).enumerate() {
                let m = first + 2 * pair as u64;
                let radius = (-2.0 * (1.0 - uniform(seed, m)).ln()).sqrt();
                let angle = std::f64::consts::TAU * uniform(seed, m + 1);
                let normals = [radius * angle.cos(), radius * angle.sin()];
                for (v, z) in two.iter_mut().zip(normals) {
                    *v = (f64::from(*v) + sd * z) as f32;
                }
            }
            meter.advance(values.len());
        });
}

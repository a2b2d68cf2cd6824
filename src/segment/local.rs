//! The local fitting functions of the LBF energy (Li et al. 2007; docs/segmentation.md):
//! f1 = K * (H(phi) I) / K * H(phi), f2 the same with 1 - H(phi), and the convolutions
//! K * f1, K * f1^2, K * f2, K * f2^2 that the fitting energies e1, e2 are made of.
//!
//! K is a Gaussian of sigma = 2 mm, so these functions vary over millimetres, not voxels:
//! they are computed on a grid coarser than the image by a whole factor along each axis, as
//! coarse as keeps sigma at least [`COARSE_SIGMA`] coarse voxels, each coarse value the mean of
//! its fine voxels (a box filter, whose variance (f^2 - 1) h^2 / 12 is taken off the Gaussian's
//! so that the two together are K), and read back at the band's voxels by trilinear
//! interpolation. On a 0.5 mm grid that is 8 times fewer values to convolve, with kernels half
//! as long; the image's H(phi) I and H(phi) are reduced once per iteration.

use rayon::prelude::*;

use super::KERNEL_TRUNCATION;
use super::band::{Grid, LevelSet};
use super::normalise::{BACKGROUND, VESSEL};
use crate::volume::smooth::gaussian;

/// The least width of K in coarse voxels.
pub const COARSE_SIGMA: f64 = 1.0;
/// Weight of the prior levels in f1 and f2 where K * H (or K * (1 - H)) vanishes: f1 falls to
/// the vessel's normalised level and f2 to the background's far from any inside (outside).
const PRIOR: f32 = 1e-4;

/// The coarse grid and the image's part of the fitting functions, fixed for a run.
#[derive(Clone, Debug)]
pub struct LocalFit {
    fine: Grid,
    factor: [usize; 3],
    coarse: [usize; 3],
    /// K's width along each axis, coarse voxels.
    sigma: [f64; 3],
    /// K * I on the coarse grid.
    smoothed_image: Vec<f32>,
    /// The coarse means of H(phi) I and H(phi) as of the last [`LocalFit::fits`], kept so
    /// that the next one recomputes only the cells whose voxels' phi was written since.
    means: Option<[Vec<f32>; 2]>,
}

/// `N` fields on the coarse grid, read at fine voxels by [`Coarse::at`].
#[derive(Clone, Debug)]
pub struct Coarse<const N: usize> {
    factor: [usize; 3],
    coarse: [usize; 3],
    values: [Vec<f32>; N],
}

/// K * f1, K * f1^2, K * f2, K * f2^2.
pub type Fits = Coarse<4>;

impl LocalFit {
    pub fn new(fine: Grid, intensity: &[f32], sigma: f64) -> LocalFit {
        let mut factor = [1; 3];
        let mut coarse = [0; 3];
        let mut widths = [0.0; 3];
        for a in 0..3 {
            let h = f64::from(fine.spacing[a]);
            factor[a] = ((sigma / (COARSE_SIGMA * h)).floor() as usize).clamp(1, fine.dims[a]);
            coarse[a] = fine.dims[a].div_ceil(factor[a]);
            let f = factor[a] as f64;
            let variance = sigma * sigma - (f * f - 1.0) * h * h / 12.0;
            widths[a] = variance.max(0.0).sqrt() / (f * h);
        }
        let mut fit = LocalFit {
            fine,
            factor,
            coarse,
            sigma: widths,
            smoothed_image: Vec::new(),
            means: None,
        };
        let mut image = fit.reduce(|v| intensity[v]);
        gaussian(&mut image, coarse, widths, KERNEL_TRUNCATION, &|_| {});
        fit.smoothed_image = image;
        fit
    }

    /// The coarse grid's mean of `value` over each cell's fine voxels.
    fn reduce(&self, value: impl Fn(usize) -> f32 + Sync) -> Vec<f32> {
        let [cx, cy, _] = self.coarse;
        let [fx, fy, fz] = self.factor;
        let [nx, ny, nz] = self.fine.dims;
        let mut out = vec![0.0f32; self.coarse.iter().product()];
        out.par_chunks_mut(cx * cy)
            .enumerate()
            .for_each(|(ck, plane)| {
                let mut sums = vec![0.0f64; cx * cy];
                let mut counts = vec![0u32; cx * cy];
                for k in ck * fz..((ck + 1) * fz).min(nz) {
                    for j in 0..ny {
                        let row = cx * (j / fy);
                        let base = nx * (j + ny * k);
                        for i in 0..nx {
                            sums[row + i / fx] += f64::from(value(base + i));
                            counts[row + i / fx] += 1;
                        }
                    }
                }
                for ((o, s), c) in plane.iter_mut().zip(&sums).zip(&counts) {
                    *o = (*s / f64::from((*c).max(1))) as f32;
                }
            });
        out
    }

    /// The coarse cell of fine voxel `v`.
    fn cell_of(&self, v: usize) -> usize {
        let [i, j, k] = self.fine.ijk(v);
        let [cx, cy, _] = self.coarse;
        let [fx, fy, fz] = self.factor;
        i / fx + cx * (j / fy + cy * (k / fz))
    }

    /// The mean of `value` over coarse cell `c`'s fine voxels.
    fn cell_mean(&self, c: usize, value: &impl Fn(usize) -> f32) -> f32 {
        let [cx, cy, _] = self.coarse;
        let [nx, ny, nz] = self.fine.dims;
        let cell = [c % cx, (c / cx) % cy, c / (cx * cy)];
        let range = |a: usize, n: usize| {
            let f = self.factor[a];
            cell[a] * f..((cell[a] + 1) * f).min(n)
        };
        let (mut sum, mut count) = (0.0f64, 0u32);
        for k in range(2, nz) {
            for j in range(1, ny) {
                for i in range(0, nx) {
                    sum += f64::from(value(i + nx * (j + ny * k)));
                    count += 1;
                }
            }
        }
        (sum / f64::from(count.max(1))) as f32
    }

    /// The fitting functions of `level`'s phi, with Heaviside width `eps` mm. The coarse
    /// means are recomputed where `level` wrote phi since the last call (the whole grid the
    /// first time): elsewhere phi, so H(phi), is as it was.
    pub fn fits(&mut self, level: &mut LevelSet, intensity: &[f32], eps: f32) -> Fits {
        let touched = level.take_touched();
        let width = level.width;
        let (inside, outside) = (heaviside(width, eps), heaviside(-width, eps));
        let h = |v: usize| {
            let p = level.phi[v];
            if p >= width {
                inside
            } else if p <= -width {
                outside
            } else {
                heaviside(p, eps)
            }
        };
        let weighted_value = |v: usize| h(v) * intensity[v];
        let [mut weighted, mut weight] = match self.means.take() {
            None => [self.reduce(weighted_value), self.reduce(h)],
            Some([mut weighted, mut weight]) => {
                let mut cells: Vec<usize> = touched.iter().map(|&v| self.cell_of(v)).collect();
                cells.sort_unstable();
                cells.dedup();
                let fresh: Vec<(f32, f32)> = cells
                    .par_iter()
                    .map(|&c| (self.cell_mean(c, &weighted_value), self.cell_mean(c, &h)))
                    .collect();
                for (&c, &(a, b)) in cells.iter().zip(&fresh) {
                    weighted[c] = a;
                    weight[c] = b;
                }
                [weighted, weight]
            }
        };
        self.means = Some([weighted.clone(), weight.clone()]);
        gaussian(
            &mut weighted,
            self.coarse,
            self.sigma,
            KERNEL_TRUNCATION,
            &|_| {},
        );
        gaussian(
            &mut weight,
            self.coarse,
            self.sigma,
            KERNEL_TRUNCATION,
            &|_| {},
        );
        let n = weight.len();
        let mut values: [Vec<f32>; 4] = std::array::from_fn(|_| vec![0.0; n]);
        for c in 0..n {
            let f1 = (weighted[c] + PRIOR * VESSEL) / (weight[c] + PRIOR);
            let f2 = (self.smoothed_image[c] - weighted[c] + PRIOR * BACKGROUND)
                / ((1.0 - weight[c]).max(0.0) + PRIOR);
            values[0][c] = f1;
            values[1][c] = f1 * f1;
            values[2][c] = f2;
            values[3][c] = f2 * f2;
        }
        for field in values.iter_mut() {
            gaussian(field, self.coarse, self.sigma, KERNEL_TRUNCATION, &|_| {});
        }
        Fits {
            factor: self.factor,
            coarse: self.coarse,
            values,
        }
    }
}

impl LocalFit {
    /// The lumen's and the background's local levels at the end of a run: K-weighted means
    /// of the image over the voxels more than `depth` mm inside the zero level, and over
    /// those more than `depth` outside it that are darker than the lumen's level in their
    /// coarse cell (a brighter neighbour is neither). Unlike f1 and f2, no voxel of the wall's blurred edge
    /// is in either mean.
    pub fn wall_levels(&self, level: &LevelSet, intensity: &[f32], depth: f32) -> Coarse<2> {
        let phi = &level.phi;
        let smoothed_mean = |value: &(dyn Fn(usize) -> f32 + Sync),
                             weight: &(dyn Fn(usize) -> f32 + Sync),
                             prior: f32| {
            let mut sum = self.reduce(value);
            let mut count = self.reduce(weight);
            gaussian(
                &mut sum,
                self.coarse,
                self.sigma,
                KERNEL_TRUNCATION,
                &|_| {},
            );
            gaussian(
                &mut count,
                self.coarse,
                self.sigma,
                KERNEL_TRUNCATION,
                &|_| {},
            );
            sum.iter()
                .zip(&count)
                .map(|(s, c)| (s + PRIOR * prior) / (c + PRIOR))
                .collect::<Vec<f32>>()
        };
        let inside = |v: usize| f32::from(phi[v] > depth);
        let lumen = smoothed_mean(&|v| inside(v) * intensity[v], &inside, VESSEL);
        let outside: Vec<f32> = (0..phi.len())
            .into_par_iter()
            .map(|v| f32::from(phi[v] < -depth && intensity[v] < lumen[self.cell_of(v)]))
            .collect();
        let background = smoothed_mean(&|v| outside[v] * intensity[v], &|v| outside[v], BACKGROUND);
        Coarse {
            factor: self.factor,
            coarse: self.coarse,
            values: [lumen, background],
        }
    }
}

impl<const N: usize> Coarse<N> {
    /// The fields at fine voxel (i, j, k), trilinear between the coarse cells' centres
    /// (clamped at the grid's faces).
    pub fn at(&self, ijk: [usize; 3]) -> [f32; N] {
        let mut base = [0usize; 3];
        let mut t = [0.0f32; 3];
        for a in 0..3 {
            let f = self.factor[a] as f32;
            let x = ((ijk[a] as f32 + 0.5) / f - 0.5).clamp(0.0, (self.coarse[a] - 1) as f32);
            base[a] = (x.floor() as usize).min(self.coarse[a].saturating_sub(2));
            t[a] = x - base[a] as f32;
        }
        let [cx, cy, _] = self.coarse;
        let mut out = [0.0f32; N];
        for corner in 0..8 {
            let mut weight = 1.0;
            let mut index = [0usize; 3];
            for a in 0..3 {
                let up = (corner >> a) & 1 == 1;
                index[a] = (base[a] + usize::from(up)).min(self.coarse[a] - 1);
                weight *= if up { t[a] } else { 1.0 - t[a] };
            }
            if weight == 0.0 {
                continue;
            }
            let c = index[0] + cx * (index[1] + cy * index[2]);
            for (o, field) in out.iter_mut().zip(&self.values) {
                *o += weight * field[c];
            }
        }
        out
    }
}

/// The regularised Heaviside of Chan and Vese, (1 + (2/pi) atan(s/eps)) / 2.
pub fn heaviside(s: f32, eps: f32) -> f32 {
    0.5 * (1.0 + std::f32::consts::FRAC_2_PI * (s / eps).atan())
}

//! The two forces of the evolution: the region force of the chosen model (docs/segmentation.md)
//! and the edge indicator g of the geodesic term.

use rayon::prelude::*;

use super::KERNEL_TRUNCATION;
use super::band::{Grid, LevelSet};
use super::local::{Coarse, LocalFit, heaviside};
use super::normalise::{BACKGROUND, Normalisation, VESSEL};
use super::{Method, Parameters};
use crate::volume::smooth::gaussian;

/// g = 1 / (1 + |grad (G * I)|^2 / edge^2) at every voxel, G a Gaussian of `edge_smoothing`
/// voxels of the smallest spacing and the gradient by central differences (one-sided at the
/// grid's faces).
pub fn edge_indicator(intensity: &[f32], grid: &Grid, p: &Parameters) -> Vec<f32> {
    let mut smoothed = intensity.to_vec();
    let smallest = f64::from(grid.spacing.min_element());
    let sigma = [0, 1, 2].map(|a| p.edge_smoothing * smallest / f64::from(grid.spacing[a]));
    gaussian(&mut smoothed, grid.dims, sigma, KERNEL_TRUNCATION, &|_| {});
    let inverse_square = (1.0 / (p.edge * p.edge)) as f32;
    (0..grid.len())
        .into_par_iter()
        .map(|v| {
            let mut g2 = 0.0;
            for axis in 0..3 {
                let up = grid.step(v, axis, true);
                let down = grid.step(v, axis, false);
                let h = grid.spacing[axis];
                let d = match (down, up) {
                    (Some(a), Some(b)) => (smoothed[b] - smoothed[a]) / (2.0 * h),
                    (None, Some(b)) => (smoothed[b] - smoothed[v]) / h,
                    (Some(a), None) => (smoothed[v] - smoothed[a]) / h,
                    (None, None) => 0.0,
                };
                g2 += d * d;
            }
            1.0 / (1.0 + g2 * inverse_square)
        })
        .collect()
}

/// The region force of a [`Method`] (-lambda1 e1 + lambda2 e2 for the fitting models), with
/// what it keeps between iterations.
#[derive(Clone, Debug)]
pub struct RegionForce {
    model: Model,
    lambda: [f32; 2],
    eps: f32,
}

#[derive(Clone, Debug)]
enum Model {
    Local(LocalFit),
    /// The localized model's last stage: the threshold halfway between the lumen's and the
    /// background's local levels, with the fit they were measured by.
    HalfMaximum(LocalFit, Coarse<2>),
    Global,
    /// The hybrid model's threshold, normalised.
    Threshold(f32),
}

impl RegionForce {
    pub fn new(
        method: Method,
        normalisation: &Normalisation,
        intensity: &[f32],
        grid: &Grid,
        p: &Parameters,
    ) -> RegionForce {
        let model = match method {
            Method::LocalizedHybrid => Model::Local(LocalFit::new(*grid, intensity, p.sigma)),
            Method::ChanVese => Model::Global,
            Method::Hybrid { threshold } => Model::Threshold(normalisation.map(threshold as f32)),
        };
        RegionForce {
            model,
            lambda: [p.lambda1 as f32, p.lambda2 as f32],
            eps: p.eps as f32,
        }
    }

    /// The force at each of `level`'s band voxels, in the band's order.
    pub fn at_band(&mut self, level: &mut LevelSet, intensity: &[f32]) -> Vec<f32> {
        let [l1, l2] = self.lambda;
        let eps = self.eps;
        match &mut self.model {
            Model::Local(fit) => {
                let fits = fit.fits(level, intensity, eps);
                let band = level.band.par_iter();
                band.map(|&v| {
                    let i = intensity[v];
                    let [kf1, kf1sq, kf2, kf2sq] = fits.at(level.grid.ijk(v));
                    let e1 = i * i - 2.0 * i * kf1 + kf1sq;
                    let e2 = i * i - 2.0 * i * kf2 + kf2sq;
                    -l1 * e1 + l2 * e2
                })
                .collect()
            }
            Model::Global => {
                let [c1, c2] = global_means(level, intensity, eps);
                level
                    .band
                    .par_iter()
                    .map(|&v| {
                        let i = intensity[v];
                        -l1 * (i - c1) * (i - c1) + l2 * (i - c2) * (i - c2)
                    })
                    .collect()
            }
            Model::HalfMaximum(_, levels) => level
                .band
                .par_iter()
                .map(|&v| {
                    let [lumen, background] = levels.at(level.grid.ijk(v));
                    let contrast = (lumen - background).max(0.0);
                    2.0 * contrast * (intensity[v] - 0.5 * (lumen + background))
                })
                .collect(),
            &mut Model::Threshold(threshold) => level
                .band
                .par_iter()
                .map(|&v| 2.0 * (VESSEL - BACKGROUND) * (intensity[v] - threshold))
                .collect(),
        }
    }
}

impl RegionForce {
    /// Turns the localized model's fitting force into its last stage's, the half-maximum
    /// threshold of [`LocalFit::wall_levels`] as of `level`; false (and nothing changed) for
    /// the other models. The fitting energy's equilibrium lies where the intensity is as far
    /// from the inside's local mean as from the outside's, and those means hold the wall's
    /// blurred edge; the half-maximum of the levels on either side of the edge is the wall
    /// as a blurred step puts it, and as a wall is measured (full width at half maximum).
    pub fn settle_on_half_maximum(&mut self, level: &LevelSet, intensity: &[f32]) -> bool {
        let model = std::mem::replace(&mut self.model, Model::Global);
        let Model::Local(fit) = model else {
            self.model = model;
            return false;
        };
        let levels = fit.wall_levels(level, intensity, level.grid.spacing.max_element());
        self.model = Model::HalfMaximum(fit, levels);
        true
    }

    /// The image as the fractions of the lumen its voxels hold, at the end of a run of the
    /// localized model: (I - b) / (l - b) clamped to 0..1 within the band, with l and b the
    /// lumen's and the background's local levels away from the wall
    /// ([`LocalFit::wall_levels`], a voxel deep); 1 deeper inside, 0 farther out, and 0 for
    /// an outside voxel with no inside voxel among its 26 neighbours (a bright neighbour a
    /// voxel away, which the segmentation left out, reads as background). A scan's intensity
    /// near the wall is the lumen's fraction blurred, scaled by the local contrast: these are
    /// the fractions the reconstruction fits its contours' edges to. `None` for the global
    /// models.
    pub fn edge_fractions(&self, level: &LevelSet, intensity: &[f32]) -> Option<Vec<f32>> {
        let (Model::Local(fit) | Model::HalfMaximum(fit, _)) = &self.model else {
            return None;
        };
        let grid = level.grid;
        let levels = fit.wall_levels(level, intensity, grid.spacing.max_element());
        let (width, phi) = (level.width, &level.phi);
        let near_inside = |v: usize| {
            let [i, j, k] = grid.ijk(v);
            let range = |n: usize, d: usize| n.saturating_sub(1)..=(n + 1).min(d - 1);
            range(k, grid.dims[2]).any(|kk| {
                range(j, grid.dims[1]).any(|jj| {
                    range(i, grid.dims[0])
                        .any(|ii| phi[ii + grid.dims[0] * (jj + grid.dims[1] * kk)] > 0.0)
                })
            })
        };
        let fraction = |v: usize| {
            let p = phi[v];
            if p >= width {
                return 1.0;
            }
            if p <= -width || (p <= 0.0 && !near_inside(v)) {
                return 0.0;
            }
            let [lumen, background] = levels.at(grid.ijk(v));
            if lumen > background {
                ((intensity[v] - background) / (lumen - background)).clamp(0.0, 1.0)
            } else {
                f32::from(p > 0.0)
            }
        };
        Some((0..grid.len()).into_par_iter().map(fraction).collect())
    }
}

/// Chan and Vese's c1, c2: the means of the image weighted by H(phi) and 1 - H(phi).
fn global_means(level: &LevelSet, intensity: &[f32], eps: f32) -> [f32; 2] {
    let (inside, total, weight) = level
        .phi
        .par_iter()
        .zip(intensity)
        .with_min_len(1 << 14)
        .map(|(&p, &i)| {
            let h = f64::from(heaviside(p, eps));
            (h * f64::from(i), f64::from(i), h)
        })
        .reduce(|| (0.0, 0.0, 0.0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2));
    let n = level.phi.len() as f64;
    let c1 = if weight > 0.0 {
        inside / weight
    } else {
        f64::from(VESSEL)
    };
    let c2 = if n - weight > 0.0 {
        (total - inside) / (n - weight)
    } else {
        f64::from(BACKGROUND)
    };
    [c1 as f32, c2 as f32]
}

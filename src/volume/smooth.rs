//! Separable Gaussian smoothing of a grid of values, x fastest: a scanner's point-spread on
//! the phantoms' images, the local fitting kernel and the edge indicator's smoothing of the
//! segmentation.

use rayon::prelude::*;

/// `data` (a grid of `dims`) convolved with a Gaussian of standard deviation `sigma[a]`
/// voxels along each axis a, one axis after another. Each kernel is truncated at `truncate`
/// sigma (and at the grid's size) and normalised, and indices beyond the grid take the edge's value, so a
/// constant stays constant. An axis with sigma 0 is left. `done(voxels)` is called from the
/// worker threads as slices finish, once per axis smoothed.
pub fn gaussian(
    data: &mut Vec<f32>,
    dims: [usize; 3],
    sigma: [f64; 3],
    truncate: f64,
    done: &(dyn Fn(usize) + Sync),
) {
    let mut other = vec![0.0f32; data.len()];
    for axis in 0..3 {
        if sigma[axis] <= 0.0 || dims[axis] < 2 {
            continue;
        }
        let weights = kernel(sigma[axis], truncate, dims[axis] - 1);
        convolve_axis(data, &mut other, dims, axis, &weights, done);
        std::mem::swap(data, &mut other);
    }
}

/// The normalised Gaussian of `sigma` taps, truncated at `truncate` sigma and at `most` taps
/// each side.
fn kernel(sigma: f64, truncate: f64, most: usize) -> Vec<f64> {
    let radius = ((truncate * sigma).ceil() as usize).min(most);
    let weights: Vec<f64> = (0..=2 * radius)
        .map(|t| {
            let x = t as f64 - radius as f64;
            (-0.5 * x * x / (sigma * sigma)).exp()
        })
        .collect();
    let total: f64 = weights.iter().sum();
    weights.iter().map(|w| w / total).collect()
}

/// `dst` = `src` convolved along `axis` with `weights` (odd length, centred), edge values
/// extended; in parallel over z slices.
fn convolve_axis(
    src: &[f32],
    dst: &mut [f32],
    dims: [usize; 3],
    axis: usize,
    weights: &[f64],
    done: &(dyn Fn(usize) + Sync),
) {
    let [nx, ny, nz] = dims;
    let radius = weights.len() / 2;
    let slice = nx * ny;
    // The source index of tap t around n along an axis of n_max voxels.
    let tap = |n: usize, t: usize, n_max: usize| (n + t).saturating_sub(radius).min(n_max - 1);
    dst.par_chunks_mut(slice).enumerate().for_each(|(k, out)| {
        let mut acc = vec![0.0f64; nx];
        for j in 0..ny {
            acc.fill(0.0);
            for (t, &w) in weights.iter().enumerate() {
                match axis {
                    0 => {
                        let row = &src[slice * k + nx * j..][..nx];
                        for (i, a) in acc.iter_mut().enumerate() {
                            *a += w * f64::from(row[tap(i, t, nx)]);
                        }
                    }
                    _ => {
                        let (jj, kk) = if axis == 1 {
                            (tap(j, t, ny), k)
                        } else {
                            (j, tap(k, t, nz))
                        };
                        let row = &src[slice * kk + nx * jj..][..nx];
                        for (a, &v) in acc.iter_mut().zip(row) {
                            *a += w * f64::from(v);
                        }
                    }
                }
            }
            for (o, &a) in out[nx * j..nx * (j + 1)].iter_mut().zip(&acc) {
                *o = a as f32;
            }
        }
        done(slice);
    });
}

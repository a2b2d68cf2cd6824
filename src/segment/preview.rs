//! `segment --preview`: the slice of the image through a seed, in grey, with the
//! segmentation's contour over it, so a user sees at a glance what was segmented.

use glam::DVec3;

use crate::volume::Volume;

/// The long side of the picture, pixels.
pub const PREVIEW_SIZE: usize = 768;
const CONTOUR: [u8; 3] = [255, 214, 0];
const SEED: [u8; 3] = [0, 200, 255];

/// A picture: `width` x `height` RGBA pixels, rows top to bottom.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
    /// The slice shown: the index along the image's third axis.
    pub slice: usize,
}

/// The image's slice k through `seed` (its nearest), i to the right and j down, square
/// millimetres; grey from the slice's 1st to 99th percentile; the zero level of
/// `level_set` (positive inside, same grid) in yellow, by its bilinear interpolation at every
/// pixel; `seeds` on the slice as cyan crosses.
pub fn preview(image: &Volume, level_set: &Volume, seeds: &[DVec3]) -> Picture {
    let [nx, ny, nz] = image.dims;
    let first = seeds.first().copied().unwrap_or_default();
    let slice = (image.index_of(first).z.round().max(0.0) as usize).min(nz - 1);
    let (hx, hy) = (image.spacing.x, image.spacing.y);
    let extent = ((nx as f64 - 1.0) * hx)
        .max((ny as f64 - 1.0) * hy)
        .max(1e-9);
    let pixel = extent / (PREVIEW_SIZE as f64 - 1.0);
    let width = (((nx as f64 - 1.0) * hx / pixel).round() as usize + 1).max(1);
    let height = (((ny as f64 - 1.0) * hy / pixel).round() as usize + 1).max(1);
    let plane = |data: &[f32], x: f64, y: f64| {
        let (i, j) = (x.floor() as usize, y.floor() as usize);
        let (i, j) = (i.min(nx.saturating_sub(2)), j.min(ny.saturating_sub(2)));
        let (tx, ty) = (
            (x - i as f64).clamp(0.0, 1.0),
            (y - j as f64).clamp(0.0, 1.0),
        );
        let at =
            |a: usize, b: usize| f64::from(data[a.min(nx - 1) + nx * (b.min(ny - 1) + ny * slice)]);
        let bottom = at(i, j) * (1.0 - tx) + at(i + 1, j) * tx;
        let top = at(i, j + 1) * (1.0 - tx) + at(i + 1, j + 1) * tx;
        bottom * (1.0 - ty) + top * ty
    };
    let mut values: Vec<f32> = image.data[nx * ny * slice..nx * ny * (slice + 1)]
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    values.sort_by(f32::total_cmp);
    let (lo, hi) = match values.len() {
        0 => (0.0, 1.0),
        n => (
            f64::from(values[n / 100]),
            f64::from(values[(n * 99) / 100]),
        ),
    };
    let scale = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    let index = |u: usize, v: usize| (u as f64 * pixel / hx, v as f64 * pixel / hy);
    let inside: Vec<bool> = (0..width * height)
        .map(|n| {
            let (x, y) = index(n % width, n / width);
            plane(&level_set.data, x, y) > 0.0
        })
        .collect();
    let mut rgba = vec![255u8; width * height * 4];
    for v in 0..height {
        for u in 0..width {
            let n = u + width * v;
            let (x, y) = index(u, v);
            let grey = ((plane(&image.data, x, y) - lo) * scale).clamp(0.0, 255.0) as u8;
            let edge = (u + 1 < width && inside[n] != inside[n + 1])
                || (v + 1 < height && inside[n] != inside[n + width]);
            let colour = if edge { CONTOUR } else { [grey; 3] };
            rgba[4 * n..4 * n + 3].copy_from_slice(&colour);
        }
    }
    for &seed in seeds {
        let q = image.index_of(seed);
        if (q.z - slice as f64).abs() > 0.5 {
            continue;
        }
        let (cu, cv) = (q.x * hx / pixel, q.y * hy / pixel);
        for d in -6i64..=6 {
            for (u, v) in [(cu + d as f64, cv), (cu, cv + d as f64)] {
                if u >= 0.0 && v >= 0.0 && (u as usize) < width && (v as usize) < height {
                    let n = u as usize + width * v as usize;
                    rgba[4 * n..4 * n + 3].copy_from_slice(&SEED);
                }
            }
        }
    }
    Picture {
        width: width as u32,
        height: height as u32,
        rgba,
        slice,
    }
}

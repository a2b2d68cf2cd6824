//! Image volumes: a regular grid of scalar values and its place in the world, as ITK reads
//! it (LPS). world = origin + direction (index * spacing), with index = (i, j, k) the voxel's
//! integer position along the grid's axes (i fastest in memory) and `direction`'s columns the
//! world directions of those axes. Voxel values are the voxels' centres' values.
//!
//! A [`Volume`] is what every image becomes, whichever file it came from
//! ([`crate::io::volume`] reads and writes them) or whatever made it (a phantom's image, a
//! segmentation); [`smooth`] blurs its grid, and [`labels`] reads a label map's labels and
//! a 3D Slicer segmentation's segments.

pub mod labels;
pub mod smooth;

use glam::{DMat3, DVec3};

/// A scalar volume in world millimetres (LPS).
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    /// Voxels along i, j, k.
    pub dims: [usize; 3],
    /// mm between voxel centres along i, j, k.
    pub spacing: DVec3,
    /// World position of voxel (0, 0, 0), mm.
    pub origin: DVec3,
    /// Columns: the unit world directions of the i, j and k axes.
    pub direction: DMat3,
    /// Values, index `i + dims[0] (j + dims[1] k)`.
    pub data: Vec<f32>,
}

impl Volume {
    /// The voxel count, `dims[0] dims[1] dims[2]`.
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The least and greatest finite values, (inf, -inf) when none is finite.
    pub fn finite_range(&self) -> (f32, f32) {
        self.data
            .iter()
            .filter(|v| v.is_finite())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// The memory index of voxel (i, j, k).
    pub fn offset(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The value of voxel (i, j, k); `None` outside the grid.
    pub fn get(&self, i: usize, j: usize, k: usize) -> Option<f32> {
        (i < self.dims[0] && j < self.dims[1] && k < self.dims[2])
            .then(|| self.data[self.offset(i, j, k)])
    }

    /// World position of the continuous index `index` (voxel centres at integers).
    pub fn world(&self, index: DVec3) -> DVec3 {
        self.origin + self.direction * (index * self.spacing)
    }

    /// The world box around the voxel centres (the hull [`Volume::sample`] answers within,
    /// axis-aligned), as (min, max) corners, mm.
    pub fn centre_box(&self) -> (DVec3, DVec3) {
        let last = DVec3::new(
            self.dims[0] as f64 - 1.0,
            self.dims[1] as f64 - 1.0,
            self.dims[2] as f64 - 1.0,
        );
        (0..8)
            .map(|c| {
                let corner = DVec3::new(
                    f64::from(c & 1),
                    f64::from((c >> 1) & 1),
                    f64::from((c >> 2) & 1),
                );
                self.world(corner * last)
            })
            .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p), hi.max(p))
            })
    }

    /// The continuous index of world point `p` (the inverse of [`Volume::world`]).
    pub fn index_of(&self, p: DVec3) -> DVec3 {
        (self.direction.inverse() * (p - self.origin)) / self.spacing
    }

    /// The cell of world point `p` for interpolation: its lowest corner's index and `p`'s
    /// offset from it in voxels (0 to 1), or `None` outside the grid's hull of centres
    /// (allowing the rounding of [`Volume::index_of`] at its faces, 1e-9 voxel).
    fn cell(&self, p: DVec3) -> Option<(DVec3, DVec3)> {
        const ROUNDING: f64 = 1e-9;
        let q = self.index_of(p);
        let max = DVec3::new(
            self.dims[0] as f64 - 1.0,
            self.dims[1] as f64 - 1.0,
            self.dims[2] as f64 - 1.0,
        );
        if !(q.cmpge(DVec3::splat(-ROUNDING)).all() && q.cmple(max + ROUNDING).all()) {
            return None;
        }
        let q = q.clamp(DVec3::ZERO, max);
        let base = q.floor().min(max - DVec3::ONE).max(DVec3::ZERO);
        Some((base, q - base))
    }

    /// The value at world point `p`, trilinear between voxel centres; `None` outside the
    /// grid's hull of centres.
    pub fn sample(&self, p: DVec3) -> Option<f64> {
        let (base, t) = self.cell(p)?;
        let (i, j, k) = (base.x as usize, base.y as usize, base.z as usize);
        let v = |di: usize, dj: usize, dk: usize| {
            let at = |n: usize, d: usize, dim: usize| (n + d).min(dim - 1);
            f64::from(
                self.data[self.offset(
                    at(i, di, self.dims[0]),
                    at(j, dj, self.dims[1]),
                    at(k, dk, self.dims[2]),
                )],
            )
        };
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        let x00 = lerp(v(0, 0, 0), v(1, 0, 0), t.x);
        let x10 = lerp(v(0, 1, 0), v(1, 1, 0), t.x);
        let x01 = lerp(v(0, 0, 1), v(1, 0, 1), t.x);
        let x11 = lerp(v(0, 1, 1), v(1, 1, 1), t.x);
        Some(lerp(lerp(x00, x10, t.y), lerp(x01, x11, t.y), t.z))
    }

    /// The value at world point `p` by Keys' cubic convolution (a = -1/2; Keys 1981, *Cubic
    /// convolution interpolation for digital image processing*) between voxel centres, the
    /// grid's edge values repeated beyond it; `None` outside the grid's hull of centres.
    /// It interpolates the centres' values and reproduces quadratics, so unlike trilinear
    /// interpolation it does not shrink a convex level set by about h^2 / 8R per curved
    /// direction.
    pub fn sample_cubic(&self, p: DVec3) -> Option<f64> {
        let (base, t) = self.cell(p)?;
        let weights = |t: f64| {
            let (t2, t3) = (t * t, t * t * t);
            [
                0.5 * (-t3 + 2.0 * t2 - t),
                0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
                0.5 * (-3.0 * t3 + 4.0 * t2 + t),
                0.5 * (t3 - t2),
            ]
        };
        let (wx, wy, wz) = (weights(t.x), weights(t.y), weights(t.z));
        let at = |n: f64, d: usize, dim: usize| {
            (n as isize + d as isize - 1).clamp(0, dim as isize - 1) as usize
        };
        let mut sum = 0.0;
        for (dk, wk) in wz.iter().enumerate() {
            let k = at(base.z, dk, self.dims[2]);
            for (dj, wj) in wy.iter().enumerate() {
                let j = at(base.y, dj, self.dims[1]);
                for (di, wi) in wx.iter().enumerate() {
                    let i = at(base.x, di, self.dims[0]);
                    sum += wi * wj * wk * f64::from(self.data[self.offset(i, j, k)]);
                }
            }
        }
        Some(sum)
    }
}

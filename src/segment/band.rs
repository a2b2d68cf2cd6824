//! The level set phi and its narrow band: the voxels within `width` mm of the zero level,
//! the only ones an iteration evolves (docs/segmentation.md, "narrow band"). Beyond the band
//! phi is exactly +-width.
//!
//! Reinitialisation makes phi the signed distance to its zero level again, in time
//! proportional to the band's size: the voxels next to a sign change take the distance to
//! the zero level of phi's linear model there (|phi| / |grad phi|, never more than the distance to
//! the crossing on an edge), with its foot point; the rest of the band takes, layer by layer
//! outward, the distance to the nearest foot point among its neighbours' (a closest-point
//! transform, exact for a plane and within a small fraction of a voxel elsewhere). The signs
//! are kept, so reinitialising moves no voxel across the zero level. The project's exact
//! transform ([`crate::reconstruct::signed_distance`]) costs the whole grid, which a band
//! exists to avoid.

use glam::{DVec3, Vec3};
use rayon::prelude::*;

use super::{Parameters, Roi, SegmentError};
use crate::volume::Volume;

/// The image's grid: voxel counts and spacing (mm), index `i + nx (j + ny k)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub dims: [usize; 3],
    pub spacing: Vec3,
}

impl Grid {
    pub fn of(volume: &Volume) -> Grid {
        Grid {
            dims: volume.dims,
            spacing: volume.spacing.as_vec3(),
        }
    }

    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The (i, j, k) of voxel `v`.
    pub fn ijk(&self, v: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [v % nx, (v / nx) % ny, v / (nx * ny)]
    }

    /// The position of voxel `v` in the grid's own mm (index times spacing).
    pub fn position(&self, v: usize) -> Vec3 {
        let [i, j, k] = self.ijk(v);
        Vec3::new(i as f32, j as f32, k as f32) * self.spacing
    }

    /// The neighbour of `v` one step along `axis` (`up` or down), if in the grid.
    pub fn step(&self, v: usize, axis: usize, up: bool) -> Option<usize> {
        let ijk = self.ijk(v);
        let stride = match axis {
            0 => 1,
            1 => self.dims[0],
            _ => self.dims[0] * self.dims[1],
        };
        if up {
            (ijk[axis] + 1 < self.dims[axis]).then(|| v + stride)
        } else {
            (ijk[axis] > 0).then(|| v - stride)
        }
    }

    /// The six face neighbours of `v` that are in the grid, with their axes.
    pub fn neighbours(&self, v: usize) -> impl Iterator<Item = (usize, usize)> + use<> {
        let ijk = self.ijk(v);
        let dims = self.dims;
        let strides = [1, dims[0], dims[0] * dims[1]];
        (0..6).filter_map(move |n| {
            let axis = n / 2;
            if n % 2 == 1 {
                (ijk[axis] + 1 < dims[axis]).then(|| (v + strides[axis], axis))
            } else {
                (ijk[axis] > 0).then(|| (v - strides[axis], axis))
            }
        })
    }
}

/// Voxels that must stay outside: those whose centre lies outside the region of interest.
#[derive(Clone, Debug)]
pub struct Frozen {
    outside: Vec<bool>,
}

impl Frozen {
    pub fn outside_roi(volume: &Volume, roi: Roi) -> Result<Frozen, SegmentError> {
        if !(roi.min.is_finite() && roi.max.is_finite() && roi.min.cmple(roi.max).all()) {
            return Err(SegmentError::Parameters(format!(
                "the region of interest ({:.2}, {:.2}, {:.2}) to ({:.2}, {:.2}, {:.2}) mm is not a \
                 box (each minimum at most its maximum)",
                roi.min.x, roi.min.y, roi.min.z, roi.max.x, roi.max.y, roi.max.z
            )));
        }
        let grid = Grid::of(volume);
        let outside = (0..volume.len())
            .map(|v| {
                let [i, j, k] = grid.ijk(v);
                let p = volume.world(DVec3::new(i as f64, j as f64, k as f64));
                !(p.cmpge(roi.min).all() && p.cmple(roi.max).all())
            })
            .collect();
        Ok(Frozen { outside })
    }

    pub fn contains(&self, v: usize) -> bool {
        self.outside[v]
    }

    pub fn all_frozen(&self) -> bool {
        self.outside.iter().all(|&o| o)
    }
}

/// No voxel's slot.
const NO_SLOT: u32 = u32::MAX;

/// A band voxel's distance to the zero level and the foot point it was measured to.
#[derive(Clone, Copy, Debug)]
struct Foot {
    voxel: usize,
    distance: f32,
    at: Vec3,
    layer: u32,
}

/// phi, positive inside, with its narrow band.
#[derive(Clone, Debug)]
pub struct LevelSet {
    pub grid: Grid,
    pub phi: Vec<f32>,
    /// The band's voxels; phi is +-width everywhere else.
    pub band: Vec<usize>,
    pub width: f32,
    /// Voxels with phi > 0.
    pub inside: usize,
    frozen: Option<Frozen>,
    /// Each voxel's index in the reinitialisation's foot list, or NO_SLOT.
    slot: Vec<u32>,
    /// The voxels whose phi was written since [`LevelSet::take_touched`], each once.
    touched: Vec<usize>,
    marked: Vec<bool>,
}

/// The regularised delta function of Chan and Vese, (1/pi) eps / (eps^2 + s^2).
pub fn delta(s: f32, eps: f32) -> f32 {
    std::f32::consts::FRAC_1_PI * eps / (eps * eps + s * s)
}

impl LevelSet {
    /// phi for `region` (true inside; frozen voxels are taken as outside), reinitialised.
    pub fn from_region(grid: Grid, region: &[bool], width: f32, frozen: Option<Frozen>) -> Self {
        let is_in = |v: usize| region[v] && !frozen.as_ref().is_some_and(|f| f.contains(v));
        let phi: Vec<f32> = (0..grid.len())
            .map(|v| if is_in(v) { width } else { -width })
            .collect();
        let band = (0..grid.len())
            .filter(|&v| {
                grid.neighbours(v)
                    .any(|(u, _)| (phi[u] > 0.0) != (phi[v] > 0.0))
            })
            .collect();
        let inside = phi.iter().filter(|&&p| p > 0.0).count();
        let mut level = LevelSet {
            grid,
            phi,
            band,
            width,
            inside,
            frozen,
            slot: vec![NO_SLOT; grid.len()],
            touched: Vec::new(),
            marked: vec![false; grid.len()],
        };
        level.reinitialise();
        level
    }

    fn is_frozen(&self, v: usize) -> bool {
        self.frozen.as_ref().is_some_and(|f| f.contains(v))
    }

    /// Makes phi the signed distance to its zero level within the band, and the band the
    /// voxels within `width` of it (the module's notes).
    pub fn reinitialise(&mut self) {
        let grid = self.grid;
        let old = std::mem::take(&mut self.band);
        let mut feet: Vec<Foot> = Vec::with_capacity(old.len());
        // The voxels on either side of a sign change: the crossings on their edges.
        for &v in &old {
            let inside_v = self.phi[v] > 0.0;
            for (u, axis) in grid.neighbours(v) {
                if (self.phi[u] > 0.0) == inside_v {
                    continue;
                }
                let (pv, pu) = (self.phi[v], self.phi[u]);
                let t = (pv / (pv - pu)).clamp(0.0, 1.0);
                let at = grid.position(v).lerp(grid.position(u), t);
                let h = grid.spacing[axis];
                for (w, d) in [(v, t * h), (u, (1.0 - t) * h)] {
                    self.offer(&mut feet, w, d, at, 0);
                }
            }
        }
        // The linear model's foot where it is nearer than the edges' crossings.
        for foot in feet.iter_mut() {
            let v = foot.voxel;
            let g = self.gradient(v);
            let length = g.length();
            if length > 0.25 {
                let d = self.phi[v].abs() / length;
                if d < foot.distance {
                    let inward = if self.phi[v] > 0.0 { 1.0 } else { -1.0 };
                    foot.distance = d;
                    foot.at = grid.position(v) - g / length * (d * inward);
                }
            }
        }
        // Outward, layer by layer, each voxel the nearest of its neighbours' feet.
        let mut layer: Vec<usize> = (0..feet.len()).collect();
        let mut depth = 0;
        while !layer.is_empty() {
            depth += 1;
            let mut next = Vec::new();
            for &n in &layer {
                let (v, at) = (feet[n].voxel, feet[n].at);
                for (u, _) in grid.neighbours(v) {
                    let d = grid.position(u).distance(at);
                    if d >= self.width {
                        continue;
                    }
                    let before = feet.len();
                    if self.offer(&mut feet, u, d, at, depth) && feet.len() > before {
                        next.push(feet.len() - 1);
                    }
                }
            }
            layer = next;
        }
        for &v in &old {
            if self.slot[v] == NO_SLOT {
                self.touch(v);
                self.phi[v] = if self.phi[v] > 0.0 {
                    self.width
                } else {
                    -self.width
                };
            }
        }
        self.band = Vec::with_capacity(feet.len());
        for foot in &feet {
            let v = foot.voxel;
            let inside = self.phi[v] > 0.0;
            let d = foot.distance.min(self.width);
            self.touch(v);
            self.phi[v] = if inside { d.max(f32::MIN_POSITIVE) } else { -d };
            self.slot[v] = NO_SLOT;
            if d < self.width {
                self.band.push(v);
            }
        }
    }

    /// Gives voxel `v` the foot `at` at distance `d` if it has none or a farther one of the
    /// same layer (earlier layers are final); true if it took it.
    fn offer(&mut self, feet: &mut Vec<Foot>, v: usize, d: f32, at: Vec3, layer: u32) -> bool {
        match self.slot[v] {
            NO_SLOT => {
                self.slot[v] = feet.len() as u32;
                feet.push(Foot {
                    voxel: v,
                    distance: d,
                    at,
                    layer,
                });
                true
            }
            n => {
                let foot = &mut feet[n as usize];
                if foot.layer == layer && d < foot.distance {
                    foot.distance = d;
                    foot.at = at;
                    true
                } else {
                    false
                }
            }
        }
    }

    /// grad phi at voxel `v` by central differences (one-sided at the grid's faces), per mm.
    fn gradient(&self, v: usize) -> Vec3 {
        let mut g = Vec3::ZERO;
        for axis in 0..3 {
            let up = self.grid.step(v, axis, true);
            let down = self.grid.step(v, axis, false);
            let h = self.grid.spacing[axis];
            g[axis] = match (down, up) {
                (Some(a), Some(b)) => (self.phi[b] - self.phi[a]) / (2.0 * h),
                (None, Some(b)) => (self.phi[b] - self.phi[v]) / h,
                (Some(a), None) => (self.phi[v] - self.phi[a]) / h,
                (None, None) => 0.0,
            };
        }
        g
    }

    /// Notes that voxel `v`'s phi is being written.
    fn touch(&mut self, v: usize) {
        if !self.marked[v] {
            self.marked[v] = true;
            self.touched.push(v);
        }
    }

    /// The voxels whose phi was written since the last call (all of them, the first time: the
    /// start's), each once.
    pub fn take_touched(&mut self) -> Vec<usize> {
        for &v in &self.touched {
            self.marked[v] = false;
        }
        std::mem::take(&mut self.touched)
    }

    /// Sets voxel `v`'s phi, keeping the inside count.
    fn set(&mut self, v: usize, value: f32) {
        self.touch(v);
        let was = self.phi[v] > 0.0;
        self.phi[v] = value;
        match (was, value > 0.0) {
            (false, true) => self.inside += 1,
            (true, false) => self.inside -= 1,
            _ => {}
        }
    }

    /// Sets the band's voxels to `values` (one a band voxel, in the band's order), but for
    /// the frozen ones, and but for a voxel that would join the inside with no face neighbour
    /// inside before the step: the inside grows from the seeds' components and never starts
    /// another. (The fitting energy alone claims any structure brighter than both local means,
    /// a bright neighbour within the band's reach among them, and the geodesic term then
    /// bridges the gap to it.)
    fn apply(&mut self, values: &[f32]) {
        let band = std::mem::take(&mut self.band);
        let phi = &self.phi;
        let grid = self.grid;
        let allowed: Vec<bool> = band
            .par_iter()
            .zip(values)
            .map(|(&v, &x)| {
                x <= 0.0 || phi[v] > 0.0 || grid.neighbours(v).any(|(u, _)| phi[u] > 0.0)
            })
            .collect();
        for ((&v, &x), &ok) in band.iter().zip(values).zip(&allowed) {
            if ok && !self.is_frozen(v) {
                self.set(v, x);
            }
        }
        self.band = band;
    }

    /// Step 3: phi += dt alpha delta_eps(phi) force, `force` one value per band voxel.
    pub fn region_step(&mut self, force: &[f32], p: &Parameters) {
        let scale = (p.dt * p.alpha) as f32;
        let eps = p.eps as f32;
        let phi = &self.phi;
        let values: Vec<f32> = self
            .band
            .par_iter()
            .zip(force)
            .map(|(&v, &f)| phi[v] + scale * delta(phi[v], eps) * f)
            .collect();
        self.apply(&values);
    }

    /// Step 5: phi += dt beta delta_eps(phi) div(g grad phi), explicit, in as many equal
    /// substeps as its stability needs (the thesis's single step of dt = 4 would be unstable on
    /// sub-millimetre voxels); `edge` is g at every voxel. Fluxes through the grid's faces are
    /// zero.
    pub fn edge_step(&mut self, edge: &[f32], p: &Parameters) {
        let eps = p.eps as f32;
        let inverse_h2 = Vec3::ONE / (self.grid.spacing * self.grid.spacing);
        let rate = (p.beta as f32) * delta(0.0, eps) * 2.0 * inverse_h2.element_sum();
        let substeps = ((p.dt as f32) * rate / 0.5).ceil().max(1.0) as usize;
        let dt = (p.dt * p.beta) as f32 / substeps as f32;
        let grid = self.grid;
        let stencils: Vec<[(usize, f32); 6]> = self
            .band
            .par_iter()
            .map(|&v| {
                let mut stencil = [(v, 0.0); 6];
                for (slot, (u, axis)) in stencil.iter_mut().zip(grid.neighbours(v)) {
                    *slot = (u, 0.5 * (edge[v] + edge[u]) * inverse_h2[axis]);
                }
                stencil
            })
            .collect();
        for _ in 0..substeps {
            let phi = &self.phi;
            let width = self.width;
            let values: Vec<f32> = self
                .band
                .par_iter()
                .zip(&stencils)
                .map(|(&v, stencil)| {
                    let divergence: f32 = stencil.iter().map(|&(u, w)| w * (phi[u] - phi[v])).sum();
                    (phi[v] + dt * delta(phi[v], eps) * divergence).clamp(-width, width)
                })
                .collect();
            self.apply(&values);
        }
    }

    /// Sets every voxel of `outside` outside (phi = -width). Their neighbours keep their
    /// (negative) distances.
    pub fn remove(&mut self, outside: &[usize]) {
        for &v in outside {
            self.set(v, -self.width);
        }
    }
}

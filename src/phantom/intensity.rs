//! Phantoms imaged as a scanner's intensities, for testing a segmentation that starts from the
//! raw image rather than from a segmentation.
//!
//! A fraction image ([`voxelise`]) is already segmented: 0 outside, 1 inside. A scan is not.
//! Its lumen is bright but not uniformly so: the coil's or the beam's sensitivity drifts across
//! the volume, so the same blood is three times as bright at one end as at the other (by
//! default), and no global threshold separates lumen from background everywhere. And it has bright neighbours: bone,
//! a contrast-filled kidney, a calcified plaque, brighter than the lumen and sometimes a
//! voxel or two from the wall, where a region-growing or level-set front that is not held by
//! the vessel's edge leaks out. [`scan`] images a phantom with exactly these two troubles, in
//! a known amount, so that a localised level set can be tested on following the vessels while
//! their brightness drifts, and on not leaking into bright neighbours:
//!
//! intensity = bias(x) (background + (lumen - background) f(x) + (distractor - background)
//! g(x)), then blurred by a Gaussian of `imaging.blur` mm and noised by a Gaussian of standard
//! deviation `imaging.noise` (lumen - background),
//!
//! with f the lumen's fraction of each voxel ([`voxelise`], unblurred and noise-free: the
//! truth, returned beside the image) and g the distractors' ([`ScanImage::distractor`]). The
//! bias is a linear ramp along a random direction (favouring the grid's long axes) plus a
//! sinusoid of about one period across the grid, rescaled so that its least and greatest values over the grid's voxel centres are
//! exactly [`Scan::bias`]. The distractors are ellipsoids of random orientation and semi-axes
//! of 1.5 to 4 mm ([`SEMI_AXES`]), each placed beside a vessel so that one voxel of background
//! separates it from the lumen: none of its voxels (share > 0) is among the 26 neighbours of
//! a lumen voxel (fraction > 0), and one of them is 2 voxels from one (Chebyshev distance on
//! the grid: the gap is exactly one voxel wide). Nor do distractors touch one another (the
//! same rule), nor reach past the grid. Everything random comes from `imaging.seed`: the
//! noise is the stream [`voxelise`] uses (the same seed gives a fraction image and an
//! intensity image the same noise, scaled by the contrast); the bias field and the
//! distractors draw from streams of their own.

use glam::{DMat3, DQuat, DVec3};
use rayon::prelude::*;

use super::image::{
    Imaging, ImagingError, Meter, add_noise, blur, check_imaging, splitmix64, uniform, voxelise,
};
use crate::analysis::area::{AreaError, branch_centerline};
use crate::field::VesselField;
use crate::geometry::Centerline;
use crate::scene::Scene;
use crate::volume::Volume;

/// How a phantom is made to look like a scan: the levels of what it shows, the bias field's
/// range and the distractors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scan {
    /// The lumen's level (contrast-filled blood) before the bias field.
    pub lumen: f64,
    /// The background's level (the tissue around the vessels), below the lumen's.
    pub background: f64,
    /// The least and greatest factor of the multiplicative bias field over the grid,
    /// 0 < lo <= hi; [1, 1] for none.
    pub bias: [f64; 2],
    /// How many distractors to place; `None` for one per [`DISTRACTOR_SPACING`] mm of the
    /// tree's centrelines, at least [`MIN_DISTRACTORS`] (and at most [`MAX_DISTRACTORS`]).
    /// Fewer are placed where the grid has no room for them ([`ScanImage::requested`]).
    pub distractors: Option<usize>,
    /// The distractors' level before the bias field.
    pub distractor: f64,
}

impl Default for Scan {
    /// Lumen 1, background 0.2, a bias from 0.5 to 1.5 (the lumen's brightness triples from
    /// one end of the grid to the other), distractors at 1.3 (brighter than the lumen, like
    /// bone or a contrast-filled kidney), as many as the tree's length calls for.
    fn default() -> Scan {
        Scan {
            lumen: 1.0,
            background: 0.2,
            bias: [0.5, 1.5],
            distractors: None,
            distractor: 1.3,
        }
    }
}

/// Millimetres of centreline per distractor, when their count is not given.
pub const DISTRACTOR_SPACING: f64 = 15.0;
/// The fewest distractors placed when their count is not given.
pub const MIN_DISTRACTORS: usize = 4;
/// The most distractors a scan asks for.
pub const MAX_DISTRACTORS: usize = 1000;
/// The range of the distractors' semi-axes, mm (each drawn uniformly from it).
pub const SEMI_AXES: [f64; 2] = [1.5, 4.0];

/// Placement tries per distractor asked for, before the scan settles for fewer.
const TRIES: usize = 20;
/// The Chebyshev distance, in voxels, from a distractor's nearest voxel to the lumen's.
const GAP: u8 = 2;
/// The sinusoid's amplitude in the bias field, against a ramp of 1 across the grid's diagonal.
const WAVE: f64 = 0.3;
/// Normals from Box and Muller stay within 8.6 standard deviations (2^-53 is the stream's
/// smallest number): intensities stay below the levels' and the noise's peak by this bound.
const NOISE_TAIL: f64 = 10.0;
/// Tags of the bias field's and the distractors' streams, drawn from `imaging.seed`.
const BIAS_STREAM: u64 = 0xB1A5_F1E1_D000_0001;
const DISTRACTOR_STREAM: u64 = 0xD157_AC70_0000_0002;

/// A bright blob beside a vessel: the ellipsoid of `semi_axes` (mm) along the columns of
/// `rotation`'s matrix, centred at `centre` (world mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Distractor {
    pub centre: DVec3,
    pub rotation: DQuat,
    pub semi_axes: DVec3,
}

impl Distractor {
    /// Whether `p` (world mm) is inside it.
    pub fn contains(&self, p: DVec3) -> bool {
        (self.rotation.inverse() * (p - self.centre) / self.semi_axes).length_squared() <= 1.0
    }

    /// The map from world offsets from the centre to the unit ball's coordinates.
    fn ball_map(&self) -> DMat3 {
        DMat3::from_diagonal(self.semi_axes.recip()) * DMat3::from_quat(self.rotation.inverse())
    }

    /// Half the edges of the axis-aligned box around it.
    fn half_extent(&self) -> DVec3 {
        let m = DMat3::from_quat(self.rotation) * DMat3::from_diagonal(self.semi_axes);
        DVec3::new(m.row(0).length(), m.row(1).length(), m.row(2).length())
    }

    /// How far it reaches from its centre along the unit vector `direction`.
    fn reach(&self, direction: DVec3) -> f64 {
        (self.rotation.inverse() * direction * self.semi_axes).length()
    }
}

/// A phantom imaged as a scan, with its truth, all on one grid (the grid [`voxelise`] makes
/// for the same [`Imaging`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ScanImage {
    /// The scan: see the module's notes.
    pub intensity: Volume,
    /// Each voxel's fraction inside the lumen, unblurred and noise-free: [`voxelise`]'s image
    /// with no blur and no noise, the truth a segmentation is measured against.
    pub fraction: Volume,
    /// Each voxel's share inside a distractor (a count on 3 x 3 x 3 points), 0 to 1.
    pub distractor: Volume,
    /// The distractors placed.
    pub distractors: Vec<Distractor>,
    /// How many were asked for; more than were placed when the grid had no room for them.
    pub requested: usize,
}

/// Why a phantom could not be imaged as a scan.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    #[error(transparent)]
    Imaging(#[from] ImagingError),
    #[error(
        "the lumen's level is {lumen} and the background's {background}; both must be finite \
         numbers, the background below the lumen"
    )]
    Levels { lumen: f64, background: f64 },
    #[error("the distractors' level is {0}; it must be a finite number")]
    DistractorLevel(f64),
    #[error("the bias runs from {lo} to {hi}; it must be finite, with 0 < lo <= hi")]
    Bias { lo: f64, hi: f64 },
    #[error("{0} distractors are too many; at most {MAX_DISTRACTORS}")]
    TooManyDistractors(usize),
    #[error(
        "the intensities would reach {0:e} (the levels times the bias, and the noise); a \
         32-bit image holds at most 3.4e38"
    )]
    Range(f64),
    #[error("the scene's centrelines: {0}")]
    Centerline(AreaError),
}

/// `field` (the field of `scene`, whose centrelines the distractors are placed along) imaged
/// as `scan` says on the grid `imaging` describes: see the module's notes.
///
/// `progress(done, total)` is called from the worker threads as the work advances, in voxel
/// passes: one for the lumen's fractions, one for the distractors, one for the levels and the
/// bias, one per blurred axis and one for the noise; `done` reaches `total` at the end.
pub fn scan(
    field: &VesselField,
    scene: &Scene,
    imaging: &Imaging,
    scan: &Scan,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ScanImage, ScanError> {
    check_imaging(imaging)?;
    check_scan(scan, imaging.noise)?;
    let skeleton = Skeleton::new(scene)?;
    let requested = scan
        .distractors
        .unwrap_or_else(|| skeleton.distractor_count());
    let passes = 3 + if imaging.blur > 0.0 { 3 } else { 0 } + usize::from(imaging.noise > 0.0);
    let truth = Imaging {
        noise: 0.0,
        blur: 0.0,
        ..*imaging
    };
    let fraction = voxelise(field, &truth, &|done, len| progress(done, len * passes))?;
    let len = fraction.len();
    let meter = Meter::new(len, len * passes, progress);
    let stream = Stream::new(imaging.seed, DISTRACTOR_STREAM);
    let mut placer = Placer::new(field, &fraction, stream);
    let distractors = placer.place(&skeleton, requested, &meter);
    let distractor = on_grid(&fraction, placer.cover);
    let bias = Bias::draw(Stream::new(imaging.seed, BIAS_STREAM), &fraction);
    let mut data = levels(scan, &bias, &fraction, &distractor, &meter);
    if imaging.blur > 0.0 {
        blur(
            &mut data,
            fraction.dims,
            imaging.blur / imaging.voxel,
            &meter,
        );
    }
    if imaging.noise > 0.0 {
        let sd = imaging.noise * (scan.lumen - scan.background);
        add_noise(&mut data, sd, imaging.seed, &meter);
    }
    Ok(ScanImage {
        intensity: on_grid(&fraction, data),
        fraction,
        distractor,
        distractors,
        requested,
    })
}

/// `data` on the grid of `grid`.
fn on_grid(grid: &Volume, data: Vec<f32>) -> Volume {
    Volume {
        dims: grid.dims,
        spacing: grid.spacing,
        origin: grid.origin,
        direction: grid.direction,
        data,
    }
}

/// `scan`'s levels, bias range and count, refused unless each is in its range and the image
/// (with noise of `noise` times the contrast) stays within `f32`.
fn check_scan(scan: &Scan, noise: f64) -> Result<(), ScanError> {
    let Scan {
        lumen,
        background,
        bias: [lo, hi],
        distractors,
        distractor,
    } = *scan;
    if !(lumen.is_finite() && background.is_finite() && background < lumen) {
        return Err(ScanError::Levels { lumen, background });
    }
    if !distractor.is_finite() {
        return Err(ScanError::DistractorLevel(distractor));
    }
    if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
        return Err(ScanError::Bias { lo, hi });
    }
    if let Some(n) = distractors.filter(|&n| n > MAX_DISTRACTORS) {
        return Err(ScanError::TooManyDistractors(n));
    }
    let level = lumen.abs().max(background.abs()).max(distractor.abs());
    let peak = hi * level + NOISE_TAIL * noise * (lumen - background);
    if !(peak.is_finite() && peak <= f64::from(f32::MAX)) {
        return Err(ScanError::Range(peak));
    }
    Ok(())
}

/// A sequence of numbers uniform in [0, 1), the `n`-th of them the `n`-th of the SplitMix64
/// stream of a seed drawn from the imaging's seed and a tag.
struct Stream {
    seed: u64,
    n: u64,
}

impl Stream {
    fn new(seed: u64, tag: u64) -> Stream {
        Stream {
            seed: splitmix64(seed ^ tag),
            n: 0,
        }
    }

    fn next(&mut self) -> f64 {
        self.n += 1;
        uniform(self.seed, self.n - 1)
    }

    /// A direction uniform on the unit sphere.
    fn direction(&mut self) -> DVec3 {
        let z = 2.0 * self.next() - 1.0;
        let angle = std::f64::consts::TAU * self.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        DVec3::new(r * angle.cos(), r * angle.sin(), z)
    }

    /// A rotation uniform over all rotations (Shoemake, Graphics Gems III, 1992).
    fn rotation(&mut self) -> DQuat {
        let (u, a, b) = (self.next(), self.next(), self.next());
        let (p, q) = ((1.0 - u).sqrt(), u.sqrt());
        let (a, b) = (std::f64::consts::TAU * a, std::f64::consts::TAU * b);
        DQuat::from_xyzw(p * a.sin(), p * a.cos(), q * b.sin(), q * b.cos()).normalize()
    }
}

/// The tree's centrelines, along which the distractors are placed.
struct Skeleton {
    centrelines: Vec<Centerline>,
    length: f64,
}

impl Skeleton {
    fn new(scene: &Scene) -> Result<Skeleton, ScanError> {
        let centrelines = (0..scene.branches.len())
            .map(|b| branch_centerline(scene, b))
            .collect::<Result<Vec<_>, _>>()
            .map_err(ScanError::Centerline)?;
        let length = centrelines.iter().map(Centerline::length).sum();
        Ok(Skeleton {
            centrelines,
            length,
        })
    }

    /// One distractor per [`DISTRACTOR_SPACING`] mm of centreline, within [`MIN_DISTRACTORS`]
    /// and [`MAX_DISTRACTORS`].
    fn distractor_count(&self) -> usize {
        ((self.length / DISTRACTOR_SPACING).round() as usize)
            .clamp(MIN_DISTRACTORS, MAX_DISTRACTORS)
    }

    /// A point uniform along the centrelines and a direction uniform among those
    /// perpendicular to the centreline there; `None` where the tangent vanishes.
    fn site(&self, stream: &mut Stream) -> Option<(DVec3, DVec3)> {
        let mut s = stream.next() * self.length;
        let angle = std::f64::consts::TAU * stream.next();
        for centreline in &self.centrelines {
            if s <= centreline.length() {
                let tangent = centreline.tangent(s).normalize_or_zero();
                if tangent == DVec3::ZERO {
                    return None;
                }
                let (u, v) = tangent.any_orthonormal_pair();
                return Some((centreline.point(s), u * angle.cos() + v * angle.sin()));
            }
            s -= centreline.length();
        }
        None
    }
}

/// The distractors placed so far on the grid of a fraction image, and what placing more
/// needs.
struct Placer<'a> {
    field: &'a VesselField,
    fraction: &'a Volume,
    /// Each voxel's Chebyshev distance to the nearest lumen voxel, at most [`GAP`] + 1.
    near: Vec<u8>,
    /// Each voxel's share inside the distractors placed so far.
    cover: Vec<f32>,
    stream: Stream,
}

impl<'a> Placer<'a> {
    fn new(field: &'a VesselField, fraction: &'a Volume, stream: Stream) -> Placer<'a> {
        Placer {
            field,
            fraction,
            near: lumen_distance(fraction),
            cover: vec![0.0; fraction.len()],
            stream,
        }
    }

    /// Up to `requested` distractors, in at most [`TRIES`] tries for each asked for, the
    /// meter advanced by a pass of the grid.
    fn place(&mut self, skeleton: &Skeleton, requested: usize, meter: &Meter) -> Vec<Distractor> {
        let len = self.fraction.len();
        let tries = TRIES * requested;
        let mut placed = Vec::with_capacity(requested);
        let mut reported = 0;
        for attempt in 0..tries {
            if placed.len() == requested {
                break;
            }
            placed.extend(self.attempt(skeleton));
            let due = len * (attempt + 1) / tries;
            meter.advance(due - reported);
            reported = due;
        }
        meter.advance(len - reported);
        placed
    }

    /// One try: a site on the centrelines, a wall along a direction across them, and a
    /// distractor of random shape moved out from the wall a quarter voxel at a time, from a
    /// voxel away, until it clears the lumen by one voxel; placed where it then comes within
    /// [`GAP`] voxels of the lumen, stays in the grid and touches no other distractor.
    fn attempt(&mut self, skeleton: &Skeleton) -> Option<Distractor> {
        let site = skeleton.site(&mut self.stream);
        let rotation = self.stream.rotation();
        let [least, most] = SEMI_AXES;
        let semi_axes = DVec3::new(self.stream.next(), self.stream.next(), self.stream.next())
            * (most - least)
            + least;
        let (point, direction) = site?;
        let voxel = self.fraction.spacing.x;
        let wall = self.wall(point, direction)?;
        let mut distractor = Distractor {
            centre: point,
            rotation,
            semi_axes,
        };
        let reach = distractor.reach(direction);
        for step in 4..=16 {
            let gap = 0.25 * step as f64 * voxel;
            distractor.centre = point + direction * (wall + gap + reach);
            let voxels = footprint(&distractor, self.fraction)?;
            let nearest = voxels.iter().map(|&(n, _)| self.near[n]).min()?;
            if nearest < GAP {
                continue;
            }
            if nearest > GAP || !self.clear(&voxels) {
                return None;
            }
            for (n, share) in voxels {
                self.cover[n] = share;
            }
            return Some(distractor);
        }
        None
    }

    /// How far from `point` along `direction` F first falls below 0, in quarter voxels, within
    /// the grid's diagonal; `None` where F is not positive at `point`.
    fn wall(&self, point: DVec3, direction: DVec3) -> Option<f64> {
        let step = 0.25 * self.fraction.spacing.x;
        let (lo, hi) = self.fraction.centre_box();
        let steps = ((hi - lo).length() / step).ceil() as usize + 1;
        let inside = self.field.value(point) > 0.0;
        if !inside {
            return None;
        }
        (1..=steps)
            .map(|n| n as f64 * step)
            .find(|&r| self.field.value(point + direction * r) < 0.0)
    }

    /// Whether no voxel among `voxels` or their 26 neighbours is inside a distractor already.
    fn clear(&self, voxels: &[(usize, f32)]) -> bool {
        let [nx, ny, nz] = self.fraction.dims;
        voxels.iter().all(|&(n, _)| {
            let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
            let span = |c: usize, size: usize| c.saturating_sub(1)..(c + 2).min(size);
            span(k, nz).all(|k| {
                span(j, ny).all(|j| span(i, nx).all(|i| self.cover[i + nx * (j + ny * k)] == 0.0))
            })
        })
    }
}

/// The voxels of `grid` (identity direction, cubic voxels) inside `distractor`, each with its
/// share (the fraction of 3 x 3 x 3 points inside); `None` where part of the distractor lies
/// beyond the grid's voxels.
fn footprint(distractor: &Distractor, grid: &Volume) -> Option<Vec<(usize, f32)>> {
    let voxel = grid.spacing.x;
    let size = DVec3::new(
        grid.dims[0] as f64,
        grid.dims[1] as f64,
        grid.dims[2] as f64,
    );
    let extent = distractor.half_extent();
    let lo = (distractor.centre - extent - grid.origin) / voxel;
    let hi = (distractor.centre + extent - grid.origin) / voxel;
    let inside_grid = lo.cmpge(DVec3::splat(-0.5)).all() && hi.cmple(size - 0.5).all();
    if !inside_grid {
        return None;
    }
    // Points a third of a voxel from the centre reach the voxels within a third of its edge.
    let first = (lo - 1.0 / 3.0).ceil().max(DVec3::ZERO).as_uvec3();
    let last = (hi + 1.0 / 3.0).floor().min(size - 1.0).as_uvec3();
    let to_unit = distractor.ball_map();
    let points: Vec<DVec3> = (0..27)
        .map(|q| {
            let o = DVec3::new((q % 3) as f64, ((q / 3) % 3) as f64, (q / 9) as f64);
            to_unit * ((o - DVec3::ONE) * (voxel / 3.0))
        })
        .collect();
    let mut voxels = Vec::new();
    for k in first.z..=last.z {
        for j in first.y..=last.y {
            for i in first.x..=last.x {
                let index = DVec3::new(f64::from(i), f64::from(j), f64::from(k));
                let centre = to_unit * (grid.origin + index * voxel - distractor.centre);
                let inside = points
                    .iter()
                    .filter(|&&p| (centre + p).length_squared() <= 1.0)
                    .count();
                if inside > 0 {
                    let [i, j, k] = [i, j, k].map(|n| n as usize);
                    voxels.push((grid.offset(i, j, k), inside as f32 / 27.0));
                }
            }
        }
    }
    Some(voxels)
}

/// Each voxel's Chebyshev distance (in voxels) to the nearest voxel of `fraction` with a
/// fraction above 0, capped at [`GAP`] + 1: a distance that is the largest of its axes', so
/// one pass along each axis makes it.
fn lumen_distance(fraction: &Volume) -> Vec<u8> {
    let far = GAP + 1;
    let mut distance: Vec<u8> = fraction
        .data
        .par_iter()
        .map(|&f| if f > 0.0 { 0 } else { far })
        .collect();
    for axis in 0..3 {
        distance = chebyshev_pass(&distance, fraction.dims, axis, far);
    }
    distance
}

/// One axis's pass of [`lumen_distance`]: each voxel's least of max(|t|, d(n + t)) over the
/// offsets t along `axis` of at most `far`. In blocks of the voxels that share their
/// coordinates above `axis`: within one, the voxel t steps along `axis` from m is m + t
/// stride, and it is in the grid exactly when it is in the block.
fn chebyshev_pass(distance: &[u8], dims: [usize; 3], axis: usize, far: u8) -> Vec<u8> {
    let stride = [1, dims[0], dims[0] * dims[1]][axis];
    let block = stride * dims[axis];
    let mut out = distance.to_vec();
    out.par_chunks_mut(block)
        .zip(distance.par_chunks(block))
        .for_each(|(out, source)| {
            for t in 1..=far {
                let shift = usize::from(t) * stride;
                if shift >= block {
                    break;
                }
                let near = |o: &mut u8, &d: &u8| *o = (*o).min(d.max(t));
                out[shift..]
                    .iter_mut()
                    .zip(&source[..block - shift])
                    .for_each(|(o, d)| near(o, d));
                out[..block - shift]
                    .iter_mut()
                    .zip(&source[shift..])
                    .for_each(|(o, d)| near(o, d));
            }
        });
    out
}

/// The multiplicative bias field before its rescaling, ramp . u + [`WAVE`] sin(phase + 2 pi
/// wave . u) at positions u scaled to the grid's diagonal from its centre. The directions
/// are uniform ones stretched by the grid's extent, so that the field drifts mostly along the
/// grid's long axes, which the vessels run along, and gently across its short ones.
struct Bias {
    ramp: DVec3,
    wave: DVec3,
    phase: f64,
    /// The grid's voxel (0, 0, 0) and its step, in positions as [`Bias::raw`] takes them.
    origin: DVec3,
    step: f64,
    dims: [usize; 3],
    /// cos and sin of the sinusoid's advance over i voxels along x, for each i of a row.
    turns: Vec<(f64, f64)>,
}

impl Bias {
    /// A field of random directions and phase over `grid` (identity direction, cubic voxels).
    fn draw(mut stream: Stream, grid: &Volume) -> Bias {
        let (lo, hi) = grid.centre_box();
        let extent = (hi - lo).max(DVec3::splat(grid.spacing.x));
        let mut stretched = || (stream.direction() * extent).normalize();
        let (ramp, wave) = (stretched(), stretched());
        let scale = (hi - lo).length().max(grid.spacing.x);
        let step = grid.spacing.x / scale;
        let advance = std::f64::consts::TAU * wave.x * step;
        Bias {
            ramp,
            wave,
            phase: std::f64::consts::TAU * stream.next(),
            origin: (grid.origin - 0.5 * (lo + hi)) / scale,
            step,
            dims: grid.dims,
            turns: (0..grid.dims[0])
                .map(|i| (advance * i as f64).sin_cos())
                .map(|(sin, cos)| (cos, sin))
                .collect(),
        }
    }

    /// The field along row `row` (y + ny z) of the grid, into `out`: the sinusoid by the angle
    /// sum from the row's start and [`Bias::turns`].
    fn row(&self, row: usize, out: &mut [f32]) {
        let index = DVec3::new(
            0.0,
            (row % self.dims[1]) as f64,
            (row / self.dims[1]) as f64,
        );
        let start = self.origin + index * self.step;
        let (sin, cos) = (std::f64::consts::TAU * self.wave.dot(start) + self.phase).sin_cos();
        let ramp = self.ramp.dot(start);
        for (i, (value, &(turn_cos, turn_sin))) in out.iter_mut().zip(&self.turns).enumerate() {
            let wave = sin * turn_cos + cos * turn_sin;
            *value = (ramp + self.ramp.x * self.step * i as f64 + WAVE * wave) as f32;
        }
    }
}

/// Each voxel's intensity before the blur and the noise: its levels (lumen and distractor
/// shares over the background) times the bias, rescaled from the field's range over the voxel
/// centres to `scan.bias` (a grid of one voxel takes the least). In parallel over z slices.
fn levels(
    scan: &Scan,
    bias: &Bias,
    fraction: &Volume,
    distractor: &Volume,
    meter: &Meter,
) -> Vec<f32> {
    let [nx, ny, _] = fraction.dims;
    let slice = nx * ny;
    let mut data = vec![0.0f32; fraction.len()];
    data.par_chunks_mut(slice)
        .enumerate()
        .for_each(|(k, values)| {
            for (j, row) in values.chunks_mut(nx).enumerate() {
                bias.row(j + ny * k, row);
            }
        });
    let (least, most) = data
        .par_iter()
        .fold(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |(lo, hi), &r| (lo.min(r), hi.max(r)),
        )
        .reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        );
    let (least, span) = (f64::from(least), f64::from(most) - f64::from(least));
    let [lo, hi] = scan.bias;
    data.par_chunks_mut(slice)
        .enumerate()
        .for_each(|(k, values)| {
            let first = k * slice;
            for (offset, value) in values.iter_mut().enumerate() {
                let n = first + offset;
                let t = if span > 0.0 {
                    (f64::from(*value) - least) / span
                } else {
                    0.0
                };
                let factor = lo * (1.0 - t) + hi * t;
                let level = scan.background
                    + (scan.lumen - scan.background) * f64::from(fraction.data[n])
                    + (scan.distractor - scan.background) * f64::from(distractor.data[n]);
                *value = (factor * level) as f32;
            }
            meter.advance(values.len());
        });
    data
}

//! Vessel segmentation from the raw scan: the localized hybrid level set of Hull's thesis,
//! chapter 3 (docs/segmentation.md), with the two global models it is measured against.
//!
//! A level set phi on the image's own grid, positive inside the vessel, is grown from the
//! user's seeds. Each iteration is the thesis's five steps (eq. 3.18): reinitialise phi to a
//! signed distance; the region force alpha delta_eps(phi) (-lambda1 e1 + lambda2 e2);
//! reinitialise; the geodesic term beta delta_eps(phi) div(g grad phi). Once the volume
//! settles, the run goes on with the wall's half maximum as the region force
//! ([`forces::RegionForce::settle_on_half_maximum`]) until it settles again. Only a narrow
//! band around the zero level is evolved ([`band`]), so that an iteration's cost follows the
//! vessel's surface; the local fitting functions, which are Gaussian convolutions of width
//! sigma = 2 mm, are computed on a grid coarser than the image where sigma spans several of
//! its voxels ([`local`]).
//!
//! Units: phi and every length are in mm; intensities are normalised ([`normalise`]) so that
//! the image's median maps to 50 and the seeds' median to 200, which is the 8-bit-like scale at
//! which the thesis's alpha = 0.001 balances the region force against the geodesic one.

pub mod band;
mod components;
pub mod forces;
pub mod local;
pub mod normalise;
pub mod preview;
pub mod seeds;

use glam::DVec3;

use crate::volume::Volume;

pub use components::{Components, seed_voxel};

/// Where the model's Gaussian kernels are truncated, standard deviations
/// (docs/segmentation.md: at least 3).
pub const KERNEL_TRUNCATION: f64 = 3.0;
pub use normalise::Normalisation;

/// The region term of the evolution (docs/segmentation.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// The local binary fitting energy of Li et al. 2007 (the thesis's model): inside and
    /// outside means local to each point, within a Gaussian of width `Parameters::sigma`.
    LocalizedHybrid,
    /// Zhang et al. 2008: the region force `2 D (I - threshold)` (D the normalised contrast,
    /// 150, so that its scale is the fitting models'), with one global threshold in the
    /// image's own units.
    Hybrid { threshold: f64 },
    /// Chan and Vese 2001: global inside and outside means, updated every iteration.
    ChanVese,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::LocalizedHybrid => write!(f, "localized hybrid (local binary fitting)"),
            Method::Hybrid { threshold } => write!(f, "hybrid, threshold {threshold}"),
            Method::ChanVese => write!(f, "Chan-Vese (global means)"),
        }
    }
}

/// The model's parameters: the thesis's values (its section 3.4), in mm where it used voxels
/// of about 1 mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parameters {
    /// Time step of both updates.
    pub dt: f64,
    /// Weight of the region force.
    pub alpha: f64,
    /// Weight of the geodesic (edge and smoothing) term.
    pub beta: f64,
    /// Width (standard deviation) of the local fitting kernel K, mm.
    pub sigma: f64,
    /// Width of the regularised Heaviside and delta functions, mm.
    pub eps: f64,
    /// Weights of the inside and outside fitting energies.
    pub lambda1: f64,
    pub lambda2: f64,
    /// Width of the Gaussian that smooths the image for the edge indicator g, in voxels of
    /// the smallest spacing. Under a voxel, so that a gap of one voxel between the lumen and a
    /// bright neighbour stays two edges with a ridge of g between them, not one smeared edge
    /// that the geodesic term pulls the contour across (figures: docs/segmentation.md, "The
    /// model").
    pub edge_smoothing: f64,
    /// The gradient magnitude of the normalised image, per mm, at which g = 1/2:
    /// g = 1 / (1 + |grad (G * I)|^2 / edge^2), so c = 1 / edge^2.
    pub edge: f64,
    /// Half-width of the narrow band, in voxels of the largest spacing.
    pub band: f64,
    /// The most iterations.
    pub max_iterations: usize,
    /// Converged when the inside volume changes by less than this fraction over `window`
    /// iterations.
    pub tolerance: f64,
    pub window: usize,
}

impl Default for Parameters {
    fn default() -> Parameters {
        Parameters {
            dt: 4.0,
            alpha: 0.001,
            beta: 0.5,
            sigma: 2.0,
            eps: 1.0,
            lambda1: 1.0,
            lambda2: 1.0,
            edge_smoothing: 0.5,
            edge: 50.0,
            band: 3.0,
            max_iterations: 400,
            tolerance: 0.002,
            window: 5,
        }
    }
}

/// A box in world mm that bounds the segmentation: voxels whose centre lies outside it stay
/// outside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roi {
    pub min: DVec3,
    pub max: DVec3,
}

/// One iteration's state, for progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    pub iteration: usize,
    pub max_iterations: usize,
    /// Inside volume, mm^3.
    pub volume: f64,
    /// Its relative change over the convergence window.
    pub change: f64,
    /// Voxels in the narrow band.
    pub band: usize,
}

/// The result of [`segment`].
#[derive(Clone, Debug)]
pub struct Segmented {
    /// phi on the input's grid and frame: the signed distance to the vessel's wall, mm,
    /// positive inside, clamped to +-`band_width` beyond the narrow band.
    pub level_set: Volume,
    pub band_width: f64,
    pub iterations: usize,
    /// Whether the volume settled (else the run stopped at `max_iterations`).
    pub converged: bool,
    /// Inside volume kept, mm^3.
    pub volume: f64,
    pub components: Components,
    pub normalisation: Normalisation,
    /// Voxels of the band evolved, summed over iterations (the work done).
    pub band_voxels: usize,
    /// Seconds before the first iteration: normalisation, the start region, the edge
    /// indicator and the coarse grid.
    pub setup_seconds: f64,
    /// Each iteration's band and time.
    pub costs: Vec<IterationCost>,
    /// The wall as lumen fractions, for the reconstruction's edge fit (the localized model
    /// only): see [`forces::RegionForce::edge_fractions`].
    pub fractions: Option<Volume>,
}

/// What one iteration cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationCost {
    /// Voxels in the band it evolved.
    pub band: usize,
    pub seconds: f64,
}

/// Why a segmentation could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SegmentError {
    #[error("no seed: give at least one point inside a vessel")]
    NoSeed,
    #[error(transparent)]
    Intensity(#[from] normalise::IntensityError),
    #[error("the image has an empty axis ({}x{}x{})", .0[0], .0[1], .0[2])]
    Empty([usize; 3]),
    #[error(
        "the region of interest ({:.2}, {:.2}, {:.2}) to ({:.2}, {:.2}, {:.2}) mm holds no \
         voxel of the image",
        min[0], min[1], min[2], max[0], max[1], max[2]
    )]
    EmptyRoi { min: [f64; 3], max: [f64; 3] },
    #[error("seed {n} at ({x:.2}, {y:.2}, {z:.2}) mm lies outside the region of interest")]
    SeedOutsideRoi { n: usize, x: f64, y: f64, z: f64 },
    #[error("{0}")]
    Parameters(String),
    #[error(transparent)]
    Memory(#[from] crate::budget::OverBudget),
    #[error(
        "no voxel around the seeds is brighter than halfway from the background to the seeds: \
         there is no vessel to start from"
    )]
    NoStart,
}

impl Parameters {
    /// Checks that every value is finite and in range.
    pub fn check(&self) -> Result<(), SegmentError> {
        let positive = [
            ("dt", self.dt),
            ("alpha", self.alpha),
            ("sigma", self.sigma),
            ("eps", self.eps),
            ("edge_smoothing", self.edge_smoothing),
            ("edge", self.edge),
            ("tolerance", self.tolerance),
        ];
        for (name, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SegmentError::Parameters(format!(
                    "{name} is {v}; it must be a positive finite number"
                )));
            }
        }
        for (name, v) in [
            ("beta", self.beta),
            ("lambda1", self.lambda1),
            ("lambda2", self.lambda2),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(SegmentError::Parameters(format!(
                    "{name} is {v}; it must be a finite number at least 0"
                )));
            }
        }
        if !(self.band >= 2.0 && self.band <= 20.0) {
            return Err(SegmentError::Parameters(format!(
                "the band is {} voxels; it must be 2 to 20",
                self.band
            )));
        }
        if self.max_iterations == 0 || self.window == 0 {
            return Err(SegmentError::Parameters(
                "the iteration limit and the convergence window must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// Bytes of working memory a segmentation of `voxels` voxels needs: the normalised image,
/// phi, the edge indicator and the band's slot of each voxel (4 bytes each), plus the
/// coarse grids (at most the same again).
pub fn memory_needed(voxels: usize) -> u64 {
    voxels as u64 * 20
}

/// Segments `image` from `seeds` (world mm, the image's frame) by `method`: see the module's
/// notes. `progress` is called after every iteration.
pub fn segment(
    image: &Volume,
    seeds: &[DVec3],
    roi: Option<Roi>,
    method: Method,
    parameters: &Parameters,
    progress: &mut dyn FnMut(Progress),
) -> Result<Segmented, SegmentError> {
    parameters.check()?;
    let started = std::time::Instant::now();
    if image.dims.contains(&0) {
        return Err(SegmentError::Empty(image.dims));
    }
    if seeds.is_empty() {
        return Err(SegmentError::NoSeed);
    }
    let [nx, ny, nz] = image.dims;
    crate::budget::ensure(
        format!("segmenting a {nx}x{ny}x{nz} image"),
        memory_needed(image.len()),
    )?;
    let normalisation = Normalisation::measure(image, seeds)?;
    let frozen = roi
        .map(|r| band::Frozen::outside_roi(image, r))
        .transpose()?;
    if let (Some(f), Some(r)) = (&frozen, roi) {
        for (n, &s) in seeds.iter().enumerate() {
            if !(s.cmpge(r.min).all() && s.cmple(r.max).all()) {
                return Err(SegmentError::SeedOutsideRoi {
                    n: n + 1,
                    x: s.x,
                    y: s.y,
                    z: s.z,
                });
            }
        }
        if f.all_frozen() {
            return Err(SegmentError::EmptyRoi {
                min: r.min.to_array(),
                max: r.max.to_array(),
            });
        }
    }
    let intensity = normalisation.apply(image);
    let start = components::start_region(image, &intensity, seeds, &normalisation, frozen.as_ref());
    if !start.iter().any(|&b| b) {
        return Err(SegmentError::NoStart);
    }
    let grid = band::Grid::of(image);
    let width = (parameters.band * image.spacing.max_element()) as f32;
    let mut level = band::LevelSet::from_region(grid, &start, width, frozen);
    drop(start);
    let edge = forces::edge_indicator(&intensity, &grid, parameters);
    let mut region =
        forces::RegionForce::new(method, &normalisation, &intensity, &grid, parameters);
    let voxel_volume = image.spacing.element_product();
    let setup_seconds = started.elapsed().as_secs_f64();
    let mut run = Run {
        voxel_volume,
        ..Run::default()
    };
    // The fitting model, then (the localized model's last stage) the half maximum.
    loop {
        evolve(
            &mut level,
            &mut region,
            &intensity,
            &edge,
            parameters,
            &mut run,
            progress,
        );
        if !region.settle_on_half_maximum(&level, &intensity) {
            break;
        }
    }
    level.reinitialise();
    let components = components::keep_seeded(&mut level, image, seeds);
    let volume = level.inside as f64 * voxel_volume;
    let fractions = region
        .edge_fractions(&level, &intensity)
        .map(|data| Volume {
            dims: image.dims,
            spacing: image.spacing,
            origin: image.origin,
            direction: image.direction,
            data,
        });
    Ok(Segmented {
        level_set: Volume {
            dims: image.dims,
            spacing: image.spacing,
            origin: image.origin,
            direction: image.direction,
            data: level.phi,
        },
        band_width: f64::from(width),
        iterations: run.iterations,
        converged: run.converged,
        volume,
        components,
        normalisation,
        band_voxels: run.band_voxels,
        setup_seconds,
        costs: run.costs,
        fractions,
    })
}

/// What the evolution has done so far, over its stages.
#[derive(Default)]
struct Run {
    /// mm^3.
    voxel_volume: f64,
    iterations: usize,
    /// Whether the last stage settled.
    converged: bool,
    band_voxels: usize,
    costs: Vec<IterationCost>,
}

/// Evolves `level` by the thesis's five steps (eq. 3.18) until the inside volume settles
/// (`parameters.tolerance` over `parameters.window` iterations) or the run has done
/// `parameters.max_iterations` in all.
fn evolve(
    level: &mut band::LevelSet,
    region: &mut forces::RegionForce,
    intensity: &[f32],
    edge: &[f32],
    parameters: &Parameters,
    run: &mut Run,
    progress: &mut dyn FnMut(Progress),
) {
    let voxel_volume = run.voxel_volume;
    let mut volumes = vec![level.inside as f64 * voxel_volume];
    run.converged = false;
    while run.iterations < parameters.max_iterations {
        let iteration = std::time::Instant::now();
        let band = level.band.len();
        run.iterations += 1;
        run.band_voxels += band;
        level.reinitialise();
        let force = region.at_band(level, intensity);
        level.region_step(&force, parameters);
        level.reinitialise();
        level.edge_step(edge, parameters);
        run.costs.push(IterationCost {
            band,
            seconds: iteration.elapsed().as_secs_f64(),
        });
        let volume = level.inside as f64 * voxel_volume;
        volumes.push(volume);
        let change = volumes
            .len()
            .checked_sub(parameters.window + 1)
            .map_or(f64::INFINITY, |back| {
                (volume - volumes[back]).abs() / volume.max(voxel_volume)
            });
        progress(Progress {
            iteration: run.iterations,
            max_iterations: parameters.max_iterations,
            volume,
            change,
            band: level.band.len(),
        });
        if change < parameters.tolerance {
            run.converged = true;
            return;
        }
        if level.inside == 0 {
            return;
        }
    }
}

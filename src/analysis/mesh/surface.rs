//! The surface F = 0 of a [`VesselField`] as a closed triangle mesh with normals: the mesh
//! `angioscope export-mesh` writes and `angioscope validate` measures the AUMC on (README,
//! "Reconstruction": mesh export, validation).
//!
//! The steps, timed separately as Hull (*Accurate geometry reconstruction of vascular
//! structures using implicit splines*, section 5, table 5.1) splits the cost of a model into
//! field evaluation and polygonisation ([`SurfaceReport`]):
//!
//! 1. **The grid** ([`choose_grid`]): cubic voxels of the [`Voxel`] asked for (by default
//!    [`default_voxel`]), coarsened to [`SurfaceOptions::max_samples`] or refused
//!    ([`SurfaceError::TooFine`]), covering the field's bounds plus [`MARGIN_VOXELS`] on every
//!    side, so that the grid's border is outside (F = -h there) and the surface closed.
//! 2. **Field evaluation** on it: [`evaluate_cpu`] in float64 with rayon, or
//!    [`crate::render::evaluate_grid`] with the compute shader built from the inside view's
//!    WGSL field
//!    (float32; values within [`RECHECK`] of 0 evaluated again in float64, so that every
//!    sample has the float64 sign and both give the same triangles).
//! 3. **Polygonisation** by marching tetrahedra ([`polygonise()`]): watertight and oriented by
//!    construction, vertices linearly interpolated on grid edges. After a GPU evaluation the
//!    samples at the ends of the edges the surface crosses (a few percent of the grid) are
//!    evaluated in float64 and the vertices placed again from them: an edge that grazes the
//!    wall has ends of nearly equal value, where float32's 1e-5 would move the vertex along
//!    the wall by many times that, and refinement would keep it (figures:
//!    docs/reconstruction.md, "Surface mesh"). With it, the GPU evaluation gives the CPU
//!    evaluation's mesh exactly.
//! 4. **Refinement**: every vertex is moved onto F = 0 in float64 by Newton steps along
//!    grad F, x <- x - F grad F / |grad F|^2 (each at most a voxel long, kept only while |F|
//!    falls), to |F| <= [`REFINE_TOLERANCE`]; a vertex where that fails is placed by regula
//!    falsi on its grid edge, whose ends bracket F = 0 in float64. The normal is
//!    -grad F / |grad F| there (outwards: F > 0 is the lumen).
//!
//! [`refined_surface`] does steps 3 and 4 on the values of step 2, whichever evaluation gave
//! them. Nothing here prints; callers see progress through `progress(done, total)`
//! callbacks, which may be called from several threads at once.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::{GridError, Isosurface, SampleGrid, edge_point, polygonise};
use crate::field::{Aabb, VesselField};
use crate::geometry::TriangleMesh;

/// The most grid samples `export-mesh` takes: 256^3 (128 MiB of float64 values).
pub const MAX_GRID_SAMPLES: usize = 256 * 256 * 256;
/// The default voxel's ceiling, mm.
pub const MAX_DEFAULT_VOXEL: f64 = 0.2;
/// Voxels of outside margin around the field's bounds.
pub const MARGIN_VOXELS: usize = 2;
/// GPU values with |F| below this are evaluated again in float64: it is seven times the
/// largest difference between the float32 and the float64 field at the parity test's points
/// (docs/rendering.md, "The field on the GPU"), so a float32 value of magnitude 1e-4 or more
/// has the float64 sign. F jumps at support-box faces only where F < -h + delta_b, far below
/// this.
pub const RECHECK: f64 = 1e-4;
/// Refinement stops when |F| is this small (about 1e-10 mm from the wall at |grad F| ~ 1).
pub const REFINE_TOLERANCE: f64 = 1e-10;
/// Newton steps at most, per vertex; from a linearly interpolated vertex two or three reach
/// the tolerance.
pub const NEWTON_STEPS: usize = 4;

/// The grid spacing asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Voxel {
    /// [`default_voxel`], coarsened to fit.
    Default,
    /// This spacing, mm, coarsened to fit.
    OrCoarser(f64),
    /// This spacing, mm; a grid of more than the samples allowed is
    /// [`SurfaceError::TooFine`].
    Exactly(f64),
}

/// How the grid of a surface is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceOptions {
    pub voxel: Voxel,
    /// The most samples of the grid.
    pub max_samples: usize,
}

/// Why no surface was made.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SurfaceError {
    #[error("the scene has no sections, so no surface")]
    NoSections,
    #[error("a voxel of {0} mm is not a positive number")]
    Voxel(f64),
    #[error(
        "a voxel of {voxel} mm needs a {} x {} x {} grid ({samples} samples), more than the \
         {max_samples} allowed; {fitting:.4} mm or coarser fits",
        .dims[0], .dims[1], .dims[2]
    )]
    TooFine {
        voxel: f64,
        dims: [usize; 3],
        samples: usize,
        max_samples: usize,
        /// The finest voxel that fits, as [`Voxel::OrCoarser`] would coarsen it.
        fitting: f64,
    },
    #[error("no grid around the field has at most {0} samples")]
    TooFewSamples(usize),
    /// Not a `source`: the message already includes it, and would say it twice.
    #[error("the surface F = 0: {0}")]
    Grid(GridError),
}

impl From<GridError> for SurfaceError {
    fn from(e: GridError) -> SurfaceError {
        SurfaceError::Grid(e)
    }
}

/// The grid chosen, and what was asked for when it had to be coarsened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChosenGrid {
    pub grid: SampleGrid,
    pub coarsened: Option<Coarsened>,
}

/// A voxel too fine for the samples allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coarsened {
    /// The voxel asked for, mm.
    pub voxel: f64,
    /// The samples its grid would have had.
    pub samples: usize,
}

/// A fifth of the smallest section radius 2A/P (the radius of a circle, and within a factor 2
/// of the inscribed radius of any convex section), at most [`MAX_DEFAULT_VOXEL`].
pub fn default_voxel(field: &VesselField) -> f64 {
    let smallest = (0..field.sections().len())
        .map(|id| {
            let polygon = field.polygon(id);
            let area = crate::geometry::polygon::signed_area(polygon).abs();
            2.0 * area / crate::geometry::polygon::perimeter(polygon)
        })
        .filter(|r| r.is_finite() && *r > 0.0)
        .fold(f64::INFINITY, f64::min);
    (smallest / 5.0).min(MAX_DEFAULT_VOXEL)
}

/// The cubic grid of spacing `h` over `bounds` plus [`MARGIN_VOXELS`] on every side.
fn grid_for(bounds: Aabb, h: f64) -> SampleGrid {
    let dims = (bounds.size() / h)
        .ceil()
        .to_array()
        .map(|n| (n as usize).saturating_add(1 + 2 * MARGIN_VOXELS));
    SampleGrid {
        dims,
        origin: bounds.min - DVec3::splat(MARGIN_VOXELS as f64 * h),
        spacing: DVec3::splat(h),
    }
}

/// The finest voxel from `h` up whose grid has at most `max_samples` samples: `h` scaled by
/// the cube root of the excess, then by 1.01 until it fits. `None` when even the coarsest
/// grid has more.
fn fitting_voxel(bounds: Aabb, h: f64, max_samples: usize) -> Option<f64> {
    if grid_for(bounds, f64::MAX).len() > max_samples {
        return None;
    }
    let mut h = h
        * (grid_for(bounds, h).len() as f64 / max_samples as f64)
            .cbrt()
            .max(1.0);
    while grid_for(bounds, h).len() > max_samples {
        h *= 1.01;
    }
    Some(h)
}

/// The sample grid of the surface (module documentation, step 1).
pub fn choose_grid(
    field: &VesselField,
    options: &SurfaceOptions,
) -> Result<ChosenGrid, SurfaceError> {
    let bounds = field.bounds();
    if bounds.is_empty() {
        return Err(SurfaceError::NoSections);
    }
    let (h, coarsen) = match options.voxel {
        Voxel::Default => (default_voxel(field), true),
        Voxel::OrCoarser(h) => (h, true),
        Voxel::Exactly(h) => (h, false),
    };
    if !(h > 0.0 && h.is_finite()) {
        return Err(SurfaceError::Voxel(h));
    }
    let grid = grid_for(bounds, h);
    if grid.len() <= options.max_samples {
        return Ok(ChosenGrid {
            grid,
            coarsened: None,
        });
    }
    let fitting = fitting_voxel(bounds, h, options.max_samples)
        .ok_or(SurfaceError::TooFewSamples(options.max_samples))?;
    if !coarsen {
        return Err(SurfaceError::TooFine {
            voxel: h,
            dims: grid.dims,
            samples: grid.len(),
            max_samples: options.max_samples,
            fitting,
        });
    }
    Ok(ChosenGrid {
        grid: grid_for(bounds, fitting),
        coarsened: Some(Coarsened {
            voxel: h,
            samples: grid.len(),
        }),
    })
}

/// F at every sample of a grid, as [`refined_surface`] takes it.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// F at each sample, in the grid's order.
    pub values: Vec<f64>,
    pub report: EvaluationReport,
}

/// Where and how fast F was evaluated.
#[derive(Clone, Debug, PartialEq)]
pub struct EvaluationReport {
    /// "CPU, float64, N threads" or "GPU, float32: adapter".
    pub device: String,
    /// The evaluation, s (on the GPU without set-up and re-check).
    pub seconds: f64,
    /// GPU only: adapter and pipeline creation, s.
    pub setup: Option<f64>,
    /// GPU only: the float64 re-check of the values within [`RECHECK`] of 0. `Some` exactly
    /// when the other values are float32, so that [`refined_surface`] evaluates the samples
    /// at the surface's edges in float64.
    pub recheck: Option<Recheck>,
}

/// A float64 pass over some samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recheck {
    pub seconds: f64,
    pub samples: usize,
}

/// F at every sample of `grid` on the CPU, float64, in parallel over z-slices;
/// `progress(slices done, slices)`.
pub fn evaluate_cpu(
    field: &VesselField,
    grid: &SampleGrid,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Evaluation {
    let t = Instant::now();
    let [nx, ny, nz] = grid.dims;
    let slice = nx * ny;
    let mut values = vec![0.0; grid.len()];
    let done = AtomicUsize::new(0);
    progress(0, nz);
    if slice > 0 {
        values
            .par_chunks_mut(slice)
            .enumerate()
            .for_each(|(k, values)| {
                for (n, v) in values.iter_mut().enumerate() {
                    *v = field.value(grid.point_at(k * slice + n));
                }
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, nz);
            });
    }
    Evaluation {
        values,
        report: EvaluationReport {
            device: format!("CPU, float64, {} threads", rayon::current_num_threads()),
            seconds: t.elapsed().as_secs_f64(),
            setup: None,
            recheck: None,
        },
    }
}

/// The surface F = 0: a closed, outward-oriented mesh with a unit normal per vertex, and how
/// it was made.
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    pub mesh: TriangleMesh,
    pub report: SurfaceReport,
}

/// The time split of Hull's table 5.1 and what refinement did.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceReport {
    pub evaluation: EvaluationReport,
    /// Marching tetrahedra, s.
    pub polygonisation: f64,
    /// GPU evaluation only: the float64 samples at the ends of the surface's edges.
    pub edges_float64: Option<Recheck>,
    /// Refinement and normals, s.
    pub refinement: f64,
    /// Vertices placed by regula falsi on their edge after Newton failed.
    pub fallbacks: usize,
    /// Largest |F| at a final vertex.
    pub residual: f64,
}

/// Polygonises `evaluation` of F on `grid` and refines the mesh onto F = 0 (module
/// documentation, steps 3 and 4); `progress(vertices done, vertices)` during refinement.
/// Deterministic: the same values give the same mesh, whatever the thread count. An error
/// when the values do not match the grid or the grid is too large to polygonise.
pub fn refined_surface(
    field: &VesselField,
    grid: &SampleGrid,
    evaluation: Evaluation,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Surface, SurfaceError> {
    let Evaluation {
        mut values,
        report: evaluation,
    } = evaluation;
    let t = Instant::now();
    let mut surface = polygonise(&values, grid, 0.0)?;
    let polygonisation = t.elapsed().as_secs_f64();
    let edges_float64 = evaluation.recheck.is_some().then(|| {
        let t = Instant::now();
        let samples = float64_at_surface(field, grid, &mut surface, &mut values);
        Recheck {
            seconds: t.elapsed().as_secs_f64(),
            samples,
        }
    });
    drop(values);

    let t = Instant::now();
    let refined = refine(field, grid, surface, progress);
    Ok(Surface {
        mesh: refined.mesh,
        report: SurfaceReport {
            evaluation,
            polygonisation,
            edges_float64,
            refinement: t.elapsed().as_secs_f64(),
            fallbacks: refined.fallbacks,
            residual: refined.residual,
        },
    })
}

/// The samples at both ends of every edge the surface crosses, in float64 (as the CPU
/// evaluation has them), and the vertices placed again from them; the samples' count.
fn float64_at_surface(
    field: &VesselField,
    grid: &SampleGrid,
    surface: &mut Isosurface,
    values: &mut [f64],
) -> usize {
    let mut samples: Vec<usize> = surface.vertex_edges.iter().flatten().copied().collect();
    samples.sort_unstable();
    samples.dedup();
    let exact: Vec<f64> = samples
        .par_iter()
        .map(|&n| field.value(grid.point_at(n)))
        .collect();
    for (&n, &v) in samples.iter().zip(&exact) {
        values[n] = v;
    }
    surface
        .mesh
        .vertices
        .par_iter_mut()
        .zip(surface.vertex_edges.par_iter())
        .for_each(|(p, &edge)| *p = edge_point(grid, edge, edge.map(|n| values[n]), 0.0));
    samples.len()
}

/// The refined mesh with what refinement did.
struct Refined {
    mesh: TriangleMesh,
    fallbacks: usize,
    residual: f64,
}

/// Moves every vertex onto F = 0 (module documentation, step 4) and sets its normal.
fn refine(
    field: &VesselField,
    grid: &SampleGrid,
    surface: Isosurface,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Refined {
    let h = grid.spacing.min_element();
    let total = surface.mesh.vertices.len();
    let done = AtomicUsize::new(0);
    progress(0, total);
    let moved: Vec<(DVec3, DVec3, f64, bool)> = surface
        .mesh
        .vertices
        .par_iter()
        .zip(surface.vertex_edges.par_iter())
        .with_min_len(1024)
        .map(|(&p, &[inside, outside])| {
            let ((q, f, g), fell_back) = match newton(field, p, h) {
                Some(found) => (found, false),
                None => {
                    let q = on_edge(field, grid.point_at(inside), grid.point_at(outside));
                    let (f, g) = field.value_grad(q);
                    ((q, f, g), true)
                }
            };
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
            (q, -g.normalize_or_zero(), f.abs(), fell_back)
        })
        .collect();
    let mut mesh = surface.mesh;
    mesh.vertices = moved.iter().map(|m| m.0).collect();
    mesh.normals = moved.iter().map(|m| m.1).collect();
    Refined {
        mesh,
        fallbacks: moved.iter().filter(|m| m.3).count(),
        residual: moved.iter().map(|m| m.2).fold(0.0, f64::max),
    }
}

/// Newton's method along grad F from `p`: steps of at most `h`, each kept only when |F|
/// falls. The point with F and grad F there, or `None` unless |F| reaches
/// [`REFINE_TOLERANCE`] within [`NEWTON_STEPS`] steps and `h` of `p`.
pub(super) fn newton(field: &VesselField, p: DVec3, h: f64) -> Option<(DVec3, f64, DVec3)> {
    let mut q = p;
    let (mut f, mut g) = field.value_grad(q);
    for _ in 0..NEWTON_STEPS {
        if f.abs() <= REFINE_TOLERANCE {
            break;
        }
        let g2 = g.length_squared();
        let usable = g2 > 0.0 && f.is_finite();
        if !usable {
            return None;
        }
        let next = q - (g * (f / g2)).clamp_length_max(h);
        let (f_next, g_next) = field.value_grad(next);
        if f_next.is_nan() || f_next.abs() >= f.abs() {
            return None;
        }
        (q, f, g) = (next, f_next, g_next);
    }
    (f.abs() <= REFINE_TOLERANCE && q.distance(p) <= h).then_some((q, f, g))
}

/// The root of F on the segment from `a` (F > 0) to `b` (F <= 0), by regula falsi (Illinois).
pub(super) fn on_edge(field: &VesselField, a: DVec3, b: DVec3) -> DVec3 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let (mut f_lo, mut f_hi) = (field.value(a), field.value(b));
    let mut side = 0;
    let mut t = 0.5;
    for _ in 0..100 {
        t = if f_lo > f_hi {
            lo + (hi - lo) * f_lo / (f_lo - f_hi)
        } else {
            0.5 * (lo + hi)
        };
        let f = field.value(a.lerp(b, t));
        if f.abs() <= REFINE_TOLERANCE || hi - lo < 1e-15 {
            break;
        }
        if f > 0.0 {
            (lo, f_lo) = (t, f);
            if side == 1 {
                f_hi *= 0.5;
            }
            side = 1;
        } else {
            (hi, f_hi) = (t, f);
            if side == -1 {
                f_lo *= 0.5;
            }
            side = -1;
        }
    }
    a.lerp(b, t)
}

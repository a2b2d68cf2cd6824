//! `angioscope export-mesh FILE -o OUT.stl|.ply|.obj [--voxel MM] [--cpu]`: the surface F = 0
//! as a closed triangle mesh, for CFD and for comparison with other tools' surfaces.
//!
//! The steps, timed separately as Hull (*Accurate geometry reconstruction of vascular
//! structures using implicit splines*, section 5, table 5.1) splits the cost of a model into
//! field evaluation and polygonisation:
//!
//! 1. **Field evaluation** on a grid of `--voxel` mm covering the field's bounds plus 2 voxels
//!    on every side, so that the grid's border is outside (F = -h there) and the surface
//!    closed. On the GPU (`render::FieldEvaluator`, the WGSL field of the inside view, float32)
//!    when an adapter exists, else (or with `--cpu`) on the CPU in float64 with rayon.
//!    GPU values within [`RECHECK`] of 0 are evaluated again on the CPU in float64, so that
//!    every sample has the float64 sign and both paths give the same triangles.
//! 2. **Polygonisation** by marching tetrahedra ([`angioscope::analysis::mesh::polygonise`]):
//!    watertight and oriented by construction, vertices linearly interpolated on grid edges.
//!    After a GPU evaluation the samples at the ends of the edges the surface crosses (a few
//!    percent of the grid) are evaluated in float64 and the vertices placed again from them:
//!    an edge that grazes the wall has ends of nearly equal value, where float32's 1e-5 would
//!    move the vertex along the wall by up to 3e-4 mm (seen on `carotid`), and refinement
//!    would keep that. With it, the GPU path gives the CPU path's mesh exactly.
//! 3. **Refinement**: every vertex is moved onto F = 0 in float64 by Newton steps along grad F,
//!    x <- x - F grad F / |grad F|^2 (each at most a voxel long, kept only while |F| falls),
//!    to |F| <= [`REFINE_TOLERANCE`]; a vertex where that fails is placed by regula falsi on
//!    its grid edge, whose ends bracket F = 0 in float64. The normal is -grad F / |grad F|
//!    there (outwards: F > 0 is the lumen).
//! 4. **Writing**, atomically: binary STL (facet normals), binary PLY (float64 vertices and
//!    normals) or OBJ (with `vn`), by the output's extension.
//!
//! The default voxel is a fifth of the smallest section's radius (2A/P of its polygon, the
//! radius of a circle and within a factor 2 of the inscribed radius of any convex section),
//! and never more than 0.2 mm; a grid of more than [`MAX_GRID_SAMPLES`] samples is coarsened
//! to fit (with a message) for the default, refused for an explicit `--voxel`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use angioscope::analysis::mesh::{
    Isosurface, SampleGrid, TriangleMesh, components, edge_point, edge_report,
    euler_characteristic, obj::obj_text, ply::ply_bytes, polygonise, signed_volume, stl::stl_bytes,
};
use angioscope::field::VesselField;
use angioscope::files::write_atomically;
use angioscope::render::{FieldEvaluator, Gpu, GpuError, PackedField};
use anyhow::{Context, Result, bail};
use glam::DVec3;
use rayon::prelude::*;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// Output mesh: .stl (binary), .ply (binary, float64 vertices, normals) or .obj (normals).
    #[arg(short, long)]
    output: PathBuf,
    /// Grid spacing, mm. Default: a fifth of the smallest section's radius, at most 0.2 mm.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    voxel: Option<f64>,
    /// Evaluate F on the CPU in float64 even when a GPU adapter exists.
    #[arg(long)]
    cpu: bool,
}

/// The most grid samples: 256^3 (128 MiB of float64 values).
const MAX_GRID_SAMPLES: usize = 256 * 256 * 256;
/// The default voxel's ceiling, mm.
const MAX_DEFAULT_VOXEL: f64 = 0.2;
/// Voxels of outside margin around the field's bounds.
const MARGIN_VOXELS: usize = 2;
/// GPU values with |F| below this are evaluated again in float64. The float32 field differs
/// from the float64 one by at most 1.4e-5 on `carotid` and 1.1e-5 on `tree` (README, "The
/// field on the GPU": 100,000 points each, a third of them within 0.5 mm of the wall), so a
/// float32 value of magnitude 1e-4 or more, seven times that, has the float64 sign. F jumps at
/// support-box faces only where F < -h + delta_b, far below this.
const RECHECK: f64 = 1e-4;
/// Refinement stops when |F| is this small (about 1e-10 mm from the wall at |grad F| ~ 1).
const REFINE_TOLERANCE: f64 = 1e-10;
/// Newton steps at most, per vertex; from a linearly interpolated vertex two or three reach
/// the tolerance.
const NEWTON_STEPS: usize = 4;
/// Samples per GPU dispatch batch (whole z-slices of them).
const GPU_BATCH: usize = 1 << 20;

/// The output format, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Stl,
    Ply,
    Obj,
}

fn format_of(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("stl") => Ok(Format::Stl),
        Some("ply") => Ok(Format::Ply),
        Some("obj") => Ok(Format::Obj),
        _ => bail!(
            "{}: unknown mesh format; name the output .stl, .ply or .obj",
            path.display()
        ),
    }
}

pub fn run(args: Args) -> Result<()> {
    let format = format_of(&args.output)?;
    if let Some(v) = args.voxel
        && !(v > 0.0 && v.is_finite())
    {
        bail!("--voxel {v} must be a positive number of mm");
    }
    let started = Instant::now();
    let (_, field) = super::open(Some(&args.file))?;
    let name = super::scene_name(Some(&args.file));
    let bounds = field.bounds();
    if bounds.is_empty() {
        bail!("{name}: the scene has no sections, so no surface");
    }
    let grid = choose_grid(&field, args.voxel)?;
    let [nx, ny, nz] = grid.dims;
    eprintln!(
        "{name}: voxel {:.4} mm, grid {nx} x {ny} x {nz} = {} samples",
        grid.spacing.x,
        grid.len()
    );

    let mut evaluated = evaluate(&field, &grid, args.cpu)?;
    let t = Instant::now();
    let mut surface = polygonise(&evaluated.values, &grid, 0.0)?;
    let polygonisation = t.elapsed().as_secs_f64();
    let at_surface = evaluated.recheck.is_some().then(|| {
        let t = Instant::now();
        let samples = float64_at_surface(&field, &grid, &mut surface, &mut evaluated.values);
        (t.elapsed().as_secs_f64(), samples)
    });
    drop(evaluated.values);

    let t = Instant::now();
    let refined = refine(&field, &grid, surface);
    let refinement = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let bytes = match format {
        Format::Stl => stl_bytes(&refined.mesh),
        Format::Ply => ply_bytes(&refined.mesh),
        Format::Obj => obj_text(&refined.mesh).into_bytes(),
    };
    write_atomically(&args.output, &bytes)
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    let writing = t.elapsed().as_secs_f64();

    let rate = grid.len() as f64 / evaluated.seconds / 1e6;
    eprintln!("time (split as in Hull's table 5.1):");
    if let Some(setup) = evaluated.setup {
        eprintln!("  GPU set-up            {setup:8.3} s  (adapter, shader)");
    }
    eprintln!(
        "  field evaluation      {:8.3} s  ({}; {rate:.2} M samples/s)",
        evaluated.seconds, evaluated.device
    );
    if let Some((seconds, count)) = evaluated.recheck {
        eprintln!(
            "    float64 re-check    {seconds:8.3} s  ({count} samples with |F| < {RECHECK:e})"
        );
    }
    eprintln!("  polygonisation        {polygonisation:8.3} s  (marching tetrahedra)");
    if let Some((seconds, count)) = at_surface {
        eprintln!(
            "    float64 at the edges {seconds:7.3} s  ({count} samples at the ends of the \
             surface's edges)"
        );
    }
    eprintln!(
        "  refinement, normals   {refinement:8.3} s  (Newton onto F = 0; {} by regula falsi on \
         the edge)",
        refined.fallbacks
    );
    eprintln!("  writing               {writing:8.3} s");
    eprintln!(
        "  total                 {:8.3} s  (with loading the scene)",
        started.elapsed().as_secs_f64()
    );
    report(&refined);
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

/// The grid: spacing, and the bounds plus [`MARGIN_VOXELS`] on every side.
fn choose_grid(field: &VesselField, voxel: Option<f64>) -> Result<SampleGrid> {
    let bounds = field.bounds();
    let grid_for = |h: f64| {
        let dims = (bounds.size() / h)
            .ceil()
            .to_array()
            .map(|n| n as usize + 1 + 2 * MARGIN_VOXELS);
        SampleGrid {
            dims,
            origin: bounds.min - DVec3::splat(MARGIN_VOXELS as f64 * h),
            spacing: DVec3::splat(h),
        }
    };
    let fitting = |h: f64| {
        let mut h = h
            * (grid_for(h).len() as f64 / MAX_GRID_SAMPLES as f64)
                .cbrt()
                .max(1.0);
        while grid_for(h).len() > MAX_GRID_SAMPLES {
            h *= 1.01;
        }
        h
    };
    let grid = match voxel {
        Some(h) => {
            let grid = grid_for(h);
            if grid.len() > MAX_GRID_SAMPLES {
                let [nx, ny, nz] = grid.dims;
                bail!(
                    "--voxel {h} mm needs a {nx} x {ny} x {nz} grid ({} samples), more than the \
                     {MAX_GRID_SAMPLES} (256^3) this command samples; use --voxel {:.4} or coarser",
                    grid.len(),
                    fitting(h)
                );
            }
            grid
        }
        None => {
            let h = default_voxel(field);
            let grid = grid_for(h);
            if grid.len() > MAX_GRID_SAMPLES {
                let coarse = fitting(h);
                eprintln!(
                    "the default voxel {h:.4} mm would need {} samples; using {coarse:.4} mm \
                     (at most 256^3 samples; --voxel sets it)",
                    grid.len()
                );
                grid_for(coarse)
            } else {
                grid
            }
        }
    };
    Ok(grid)
}

/// A fifth of the smallest section radius 2A/P, at most [`MAX_DEFAULT_VOXEL`].
fn default_voxel(field: &VesselField) -> f64 {
    let smallest = (0..field.sections().len())
        .map(|id| {
            let polygon = field.polygon(id);
            let area = angioscope::geometry::polygon::signed_area(polygon).abs();
            let perimeter: f64 = (0..polygon.len())
                .map(|i| polygon[i].distance(polygon[(i + 1) % polygon.len()]))
                .sum();
            2.0 * area / perimeter
        })
        .filter(|r| r.is_finite() && *r > 0.0)
        .fold(f64::INFINITY, f64::min);
    (smallest / 5.0).min(MAX_DEFAULT_VOXEL)
}

/// The sampled field and how it was obtained.
struct Evaluated {
    values: Vec<f64>,
    /// "GPU (adapter)" or "CPU, float64, N threads".
    device: String,
    seconds: f64,
    /// GPU only: adapter and pipeline creation, s.
    setup: Option<f64>,
    /// GPU only: time of the float64 re-check and the samples re-evaluated.
    recheck: Option<(f64, usize)>,
}

/// F at every sample: on the GPU unless `cpu` or none is usable, else on the CPU.
fn evaluate(field: &VesselField, grid: &SampleGrid, cpu: bool) -> Result<Evaluated> {
    if !cpu {
        match evaluate_gpu(field, grid) {
            Ok(e) => return Ok(e),
            Err(e) => eprintln!("{e}\nevaluating F on the CPU instead"),
        }
    }
    let t = Instant::now();
    let values = evaluate_cpu(field, grid);
    Ok(Evaluated {
        values,
        device: format!("CPU, float64, {} threads", rayon::current_num_threads()),
        seconds: t.elapsed().as_secs_f64(),
        setup: None,
        recheck: None,
    })
}

fn evaluate_cpu(field: &VesselField, grid: &SampleGrid) -> Vec<f64> {
    let [nx, ny, nz] = grid.dims;
    let slice = nx * ny;
    let mut values = vec![0.0; grid.len()];
    let progress = super::progress_bar(nz, "field (CPU)");
    values
        .par_chunks_mut(slice)
        .enumerate()
        .for_each(|(k, values)| {
            for (n, v) in values.iter_mut().enumerate() {
                *v = field.value(grid.point_at(k * slice + n));
            }
            progress.inc(1);
        });
    progress.finish_and_clear();
    values
}

fn evaluate_gpu(field: &VesselField, grid: &SampleGrid) -> Result<Evaluated, GpuError> {
    let t = Instant::now();
    let gpu = Gpu::headless()?;
    let evaluator = gpu.checked("build the field's compute pipeline", || {
        FieldEvaluator::new(&gpu, PackedField::new(field))
    })?;
    let setup = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let [nx, ny, nz] = grid.dims;
    let slice = nx * ny;
    let slices_per_batch = (GPU_BATCH / slice).max(1);
    let mut values = Vec::with_capacity(grid.len());
    let progress = super::progress_bar(nz, "field (GPU)");
    for first in (0..nz).step_by(slices_per_batch) {
        let last = (first + slices_per_batch).min(nz);
        let points: Vec<DVec3> = (first * slice..last * slice)
            .map(|n| grid.point_at(n))
            .collect();
        let batch = gpu.checked("evaluate the field", || evaluator.evaluate(&gpu, &points))??;
        if batch.len() != points.len() {
            return Err(GpuError::Lost(format!(
                "{} values for {} points",
                batch.len(),
                points.len()
            )));
        }
        values.extend(batch.iter().map(|&v| v as f64));
        progress.inc((last - first) as u64);
    }
    progress.finish_and_clear();
    let seconds = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let rechecked: usize = values
        .par_iter_mut()
        .enumerate()
        .map(|(n, v)| {
            if v.abs() < RECHECK {
                *v = field.value(grid.point_at(n));
                1
            } else {
                0
            }
        })
        .sum();
    Ok(Evaluated {
        values,
        device: format!("GPU, float32: {}", gpu.name()),
        seconds,
        setup: Some(setup),
        recheck: Some((t.elapsed().as_secs_f64(), rechecked)),
    })
}

/// GPU path: the samples at both ends of every edge the surface crosses, in float64 (as the
/// CPU path has them), and the vertices placed again from them; the samples' count.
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
    /// Vertices placed by regula falsi on their edge after Newton failed.
    fallbacks: usize,
    /// Largest |F| at a final vertex.
    residual: f64,
}

/// Moves every vertex onto F = 0 (module documentation, step 3) and sets its normal.
fn refine(field: &VesselField, grid: &SampleGrid, surface: Isosurface) -> Refined {
    let h = grid.spacing.min_element();
    let progress = super::progress_bar(surface.mesh.vertices.len(), "refinement");
    let moved: Vec<(DVec3, DVec3, f64, bool)> = surface
        .mesh
        .vertices
        .par_iter()
        .zip(surface.vertex_edges.par_iter())
        .with_min_len(1024)
        .map(|(&p, &[inside, outside])| {
            progress.inc(1);
            let ((q, f, g), fell_back) = match newton(field, p, h) {
                Some(found) => (found, false),
                None => {
                    let q = on_edge(field, grid.point_at(inside), grid.point_at(outside));
                    let (f, g) = field.value_grad(q);
                    ((q, f, g), true)
                }
            };
            (q, -g.normalize_or_zero(), f.abs(), fell_back)
        })
        .collect();
    progress.finish_and_clear();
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
fn newton(field: &VesselField, p: DVec3, h: f64) -> Option<(DVec3, f64, DVec3)> {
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
fn on_edge(field: &VesselField, a: DVec3, b: DVec3) -> DVec3 {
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

/// Counts, closedness, area and volume, to stderr.
fn report(refined: &Refined) {
    let mesh = &refined.mesh;
    let edges = edge_report(mesh);
    let closed = if edges.is_watertight() {
        "watertight and consistently oriented".to_string()
    } else {
        format!(
            "NOT watertight: {} boundary, {} non-manifold, {} misoriented edges",
            edges.boundary, edges.non_manifold, edges.misoriented
        )
    };
    eprintln!(
        "{} vertices, {} triangles, {} components, Euler characteristic {}: {closed}",
        mesh.vertices.len(),
        mesh.triangles.len(),
        components(mesh).len(),
        euler_characteristic(mesh)
    );
    eprintln!(
        "area {:.2} mm^2, volume {:.2} mm^3, largest |F| at a vertex {:.1e}",
        angioscope::analysis::mesh::area(mesh),
        signed_volume(mesh),
        refined.residual
    );
}

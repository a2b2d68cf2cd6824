//! `angioscope export-mesh FILE -o OUT.stl|.ply|.obj|.vtp [--frame lps|ras]
//! [--max-distance MM | --voxel MM] [--cpu]`: the surface F = 0 as a closed triangle mesh, for
//! CFD and for comparison with other tools' surfaces.
//!
//! The mesh is [`angioscope::analysis::mesh::surface`]'s on a grid, F evaluated on the GPU
//! when an adapter exists, else (or with `--cpu`) on the CPU, marching tetrahedra and
//! refinement onto F = 0: by default on the coarse grid of
//! [`angioscope::analysis::mesh::adapt`], its triangles then split until each is within
//! `--max-distance` of F = 0; with `--voxel`, on a uniform grid of that spacing (a grid of more
//! than [`MAX_GRID_SAMPLES`] samples is refused; the coarse grid is coarsened to fit, with a
//! message). It is written atomically as binary STL (facet normals), binary PLY (float64
//! vertices and normals), OBJ (with `vn`) or VTK PolyData (float64 points, a `Normals` point
//! array), by the output's extension, in LPS (the scene's frame) or, with `--frame ras`, RAS (x
//! and y of vertices and normals negated, the triangles' orientation kept), the frame written
//! into the file (`SPACE=...`, [`angioscope::io::coordinates`]). The time split as Hull's
//! table 5.1 splits it is printed with the mesh's counts, closedness, area and volume.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use angioscope::analysis::mesh::adapt::{
    Adapted, MAX_DISTANCE, TARGET_FRACTION, adapt, coarse_voxel, folded_triangles,
};
use angioscope::analysis::mesh::surface::{
    ChosenGrid, Coarsened, Evaluation, MAX_GRID_SAMPLES, RECHECK, Surface, SurfaceError,
    SurfaceOptions, Voxel, choose_grid, evaluate_cpu, refined_surface,
};
use angioscope::analysis::mesh::{
    SampleGrid, components, edge_report, euler_characteristic, signed_volume,
};
use angioscope::field::VesselField;
use angioscope::io::files::{Output, check_outputs, write_atomically};
use angioscope::io::mesh::{
    obj::obj_text, ply::ply_bytes, stl::stl_bytes, vtp_write::mesh_vtp_bytes,
};
use angioscope::render::evaluate_grid;
use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// Output mesh: .stl (binary), .ply (binary, float64 vertices, normals), .obj (normals) or
    /// .vtp (VTK PolyData, float64 points, normals).
    #[arg(short, long)]
    output: PathBuf,
    /// The frame of the written coordinates (RAS: x and y negated, as VTK-based tools use).
    #[arg(long, value_enum, default_value = "lps")]
    frame: super::validate::FrameArg,
    /// A uniform mesh on a grid of this spacing, mm (a fifth of the smallest section's
    /// radius, at most 0.2 mm, is fine for validation). Without it: the adaptive mesh, coarse
    /// where the wall is flat and within --max-distance of F = 0 everywhere.
    #[arg(long, value_name = "MM", allow_hyphen_values = true)]
    voxel: Option<f64>,
    /// The adaptive mesh's largest distance from F = 0 over its triangles, mm.
    #[arg(long, value_name = "MM", default_value_t = MAX_DISTANCE, conflicts_with = "voxel", allow_hyphen_values = true)]
    max_distance: f64,
    /// Evaluate F on the CPU in float64 even when a GPU adapter exists.
    #[arg(long)]
    cpu: bool,
}

/// The output format, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Stl,
    Ply,
    Obj,
    Vtp,
}

fn format_of(path: &Path) -> Result<Format> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("stl") => Ok(Format::Stl),
        Some("ply") => Ok(Format::Ply),
        Some("obj") => Ok(Format::Obj),
        Some("vtp") => Ok(Format::Vtp),
        _ => bail!(
            "{}: unknown mesh format; name the output .stl, .ply, .obj or .vtp",
            path.display()
        ),
    }
}

pub fn run(args: Args) -> Result<()> {
    check_outputs(
        &[&args.file],
        &[Output {
            flag: "-o",
            path: &args.output,
            extensions: &["stl", "ply", "obj", "vtp"],
        }],
    )?;
    let format = format_of(&args.output)?;
    if let Some(v) = args.voxel
        && !(v > 0.0 && v.is_finite())
    {
        bail!("--voxel {v} must be a positive number of mm");
    }
    if !(args.max_distance > 0.0 && args.max_distance.is_finite()) {
        bail!(
            "--max-distance {} must be a positive number of mm",
            args.max_distance
        );
    }
    let started = Instant::now();
    let (_, field) = super::open(Some(&args.file))?;
    let name = super::scene_name(Some(&args.file));
    let grid = grid(&field, &name, args.voxel)?;
    let [nx, ny, nz] = grid.dims;
    eprintln!(
        "{name}: voxel {:.4} mm, grid {nx} x {ny} x {nz} = {} samples",
        grid.spacing.x,
        grid.len()
    );

    let evaluation = evaluate(&field, &grid, args.cpu);
    let bar = Bar::new("refinement");
    let mut surface = refined_surface(&field, &grid, evaluation, &|done, total| {
        bar.report(done, total)
    })?;
    bar.finish();
    let adapted = args.voxel.is_none().then(|| {
        let t = Instant::now();
        let bar = Bar::new("splitting to the bound");
        let target = TARGET_FRACTION * args.max_distance;
        let adapted = adapt(&field, &mut surface.mesh, target, &|done, total| {
            bar.report(done, total)
        });
        bar.finish();
        (adapted, t.elapsed().as_secs_f64())
    });

    let t = Instant::now();
    let space = super::coordinate_system(args.frame);
    let bytes = match format {
        Format::Stl => stl_bytes(&surface.mesh, space),
        Format::Ply => ply_bytes(&surface.mesh, space),
        Format::Obj => obj_text(&surface.mesh, space).into_bytes(),
        Format::Vtp => mesh_vtp_bytes(&surface.mesh, space),
    };
    write_atomically(&args.output, &bytes)
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    let writing = t.elapsed().as_secs_f64();

    report_times(&surface, &grid, adapted.map(|a| a.1), writing, started);
    report_mesh(&surface, adapted.map(|a| a.0), args.max_distance);
    eprintln!("wrote {} ({})", args.output.display(), space.name());
    Ok(())
}

/// The grid of `--voxel` (refused when too fine) or the adaptive mesh's coarse grid
/// (coarsened, with a message), at most [`MAX_GRID_SAMPLES`] samples.
fn grid(field: &VesselField, name: &str, voxel: Option<f64>) -> Result<SampleGrid> {
    let options = SurfaceOptions {
        voxel: voxel.map_or(Voxel::OrCoarser(coarse_voxel(field)), Voxel::Exactly),
        max_samples: MAX_GRID_SAMPLES,
    };
    match choose_grid(field, &options) {
        Ok(ChosenGrid {
            grid,
            coarsened: None,
        }) => Ok(grid),
        Ok(ChosenGrid {
            grid,
            coarsened: Some(Coarsened { voxel, samples }),
        }) => {
            eprintln!(
                "the default voxel {voxel:.4} mm would need {samples} samples; using {:.4} mm \
                 (at most 256^3 samples; --voxel sets it)",
                grid.spacing.x
            );
            Ok(grid)
        }
        Err(SurfaceError::TooFine {
            voxel,
            dims: [nx, ny, nz],
            samples,
            fitting,
            ..
        }) => bail!(
            "--voxel {voxel} mm needs a {nx} x {ny} x {nz} grid ({samples} samples), more than \
             the {MAX_GRID_SAMPLES} (256^3) this command samples; use --voxel {fitting:.4} or \
             coarser"
        ),
        Err(e) => bail!("{name}: {e}"),
    }
}

/// F at every sample: on the GPU unless `cpu` or none is usable, else on the CPU.
fn evaluate(field: &VesselField, grid: &SampleGrid, cpu: bool) -> Evaluation {
    if !cpu {
        let bar = Bar::new("field (GPU)");
        let gpu = evaluate_grid(field, grid, &|done, total| bar.report(done, total));
        bar.finish();
        match gpu {
            Ok(evaluation) => return evaluation,
            Err(e) => eprintln!("{e}\nevaluating F on the CPU instead"),
        }
    }
    let bar = Bar::new("field (CPU)");
    let evaluation = evaluate_cpu(field, grid, &|done, total| bar.report(done, total));
    bar.finish();
    evaluation
}

/// A progress bar for a library's `progress(done, total)`, made at its first report.
struct Bar {
    what: &'static str,
    bar: OnceLock<ProgressBar>,
}

impl Bar {
    fn new(what: &'static str) -> Bar {
        Bar {
            what,
            bar: OnceLock::new(),
        }
    }

    fn report(&self, done: usize, total: usize) {
        let bar = self
            .bar
            .get_or_init(|| super::progress_bar(total, self.what));
        bar.set_position(bar.position().max(done as u64));
    }

    fn finish(&self) {
        if let Some(bar) = self.bar.get() {
            bar.finish_and_clear();
        }
    }
}

/// The time split of Hull's table 5.1, to stderr.
fn report_times(
    surface: &Surface,
    grid: &SampleGrid,
    splitting: Option<f64>,
    writing: f64,
    started: Instant,
) {
    let times = &surface.report;
    let evaluation = &times.evaluation;
    let rate = grid.len() as f64 / evaluation.seconds / 1e6;
    eprintln!("time (split as in Hull's table 5.1):");
    if let Some(setup) = evaluation.setup {
        eprintln!("  GPU set-up            {setup:8.3} s  (adapter, shader)");
    }
    eprintln!(
        "  field evaluation      {:8.3} s  ({}; {rate:.2} M samples/s)",
        evaluation.seconds, evaluation.device
    );
    if let Some(recheck) = evaluation.recheck {
        eprintln!(
            "    float64 re-check    {:8.3} s  ({} samples with |F| < {RECHECK:e})",
            recheck.seconds, recheck.samples
        );
    }
    eprintln!(
        "  polygonisation        {:8.3} s  (marching tetrahedra)",
        times.polygonisation
    );
    if let Some(edges) = times.edges_float64 {
        eprintln!(
            "    float64 at the edges {:7.3} s  ({} samples at the ends of the surface's edges)",
            edges.seconds, edges.samples
        );
    }
    eprintln!(
        "  refinement, normals   {:8.3} s  (Newton onto F = 0; {} by regula falsi on the edge)",
        times.refinement, times.fallbacks
    );
    if let Some(seconds) = splitting {
        eprintln!("  splitting to the bound {seconds:7.3} s  (triangles over the target bisected)");
    }
    eprintln!("  writing               {writing:8.3} s");
    eprintln!(
        "  total                 {:8.3} s  (with loading the scene)",
        started.elapsed().as_secs_f64()
    );
}

/// Counts, closedness, area and volume, to stderr.
fn report_mesh(surface: &Surface, adapted: Option<Adapted>, bound: f64) {
    let mesh = &surface.mesh;
    if let Some(a) = adapted {
        eprintln!(
            "{} triangles on the coarse grid, {} after {} rounds of splitting; largest distance \
             from F = 0 at the triangles' samples {:.4} mm (bound {bound} mm, target {:.4})",
            a.triangles_before,
            mesh.triangles.len(),
            a.rounds,
            a.largest_distance,
            TARGET_FRACTION * bound
        );
        if a.largest_distance > TARGET_FRACTION * bound {
            eprintln!(
                "warning: {} rounds left triangles over the target; --voxel gives a uniform \
                 mesh instead",
                a.rounds
            );
        }
    }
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
        adapted.map_or(surface.report.residual, |a| a.residual)
    );
    let folded = folded_triangles(mesh);
    if folded > 0 {
        eprintln!(
            "{folded} triangles face against the wall's normal at their corners (slivers whose \
             corners refinement moved past each other)"
        );
    }
}

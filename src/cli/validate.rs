//! `angioscope validate SCENE.ron --against REF... [--reference-frame lps|ras]
//! [--label N | --inside negative|positive] [--voxel MM] [--json] [--curvature-map OUT.png]`:
//! the scene's F = 0 against a reference, the figures of Hull's table 4.1 (section
//! 4.3.5.2), by the reference's kind:
//!
//! - a surface (`.stl`, or `.vtp` with polygons): the distance from each reference vertex to
//!   F = 0 (mean, median, 95th percentile, max, mm; unprojected vertices counted), and the
//!   AUMC of both surfaces (ours from F's derivatives on a mesh of F = 0, the reference's by
//!   Meyer et al.'s cotangent Laplacian);
//! - a segmentation volume (`.mha`, `.mhd`, `.nii`, `.nii.gz`, `.nrrd`, `.nhdr`, DICOM: a file,
//!   a directory or several files of one series, `--series` choosing one; `--label` or
//!   `--inside` as for `reconstruct`, else a binary mask): the Dice coefficient over its
//!   voxels, and the AUMC of our surface;
//! - a centreline (`.vtp` with lines and no polygons): the distance between skeletons, from
//!   each reference point to the scene's branch centrelines and back; "mean" and "max" are
//!   the symmetric figures.
//!
//! With a surface, `--curvature-map OUT.png` also draws both surfaces coloured by |H|
//! ([`angioscope::analysis::curvature_map`]).
//!
//! `--reference-frame ras` converts a surface or centreline from RAS to LPS (x and y negated);
//! volumes are LPS as read. The methods are [`angioscope::analysis::validate`]'s. `--json`
//! prints one object: mean, median, p95, max (mm), aumc, aumc_reference (1/mm), dice, where
//! they apply, and extra counts under their own names.

use std::path::{Path, PathBuf};
use std::time::Instant;

use angioscope::analysis::curvature_map::{CurvaturePanel, plot_curvature_map};
use angioscope::analysis::validate::{
    SKELETON_STEP, VALIDATION_VOXEL, dice, discrete_aumc_of, discrete_mean_curvature,
    implicit_aumc_of, implicit_curvatures, scene_skeleton, skeleton_distance, summarise,
    surface_distances, surface_mesh,
};
use angioscope::field::VesselField;
use angioscope::geometry::TriangleMesh;
use angioscope::io::coordinates::CoordinateSystem;
use angioscope::io::files::{Output, check_outputs};
use angioscope::io::mesh::{read_vtp, stl::read_stl};
use angioscope::io::volume::name_inputs;
use anyhow::{Context, Result, anyhow, bail};
use glam::DVec3;
use indicatif::ProgressBar;

use super::reconstruct::SegmentationArgs;

/// The reference's frame, as given on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameArg {
    /// Left-posterior-superior: the scene's (and ITK's) frame.
    Lps,
    /// Right-anterior-superior: x and y negated (VTK-based tools).
    Ras,
}

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    scene: PathBuf,
    /// The reference: a surface (.stl, .vtp), a centreline (.vtp with lines) or a segmentation
    /// volume (.mha, .mhd, .nii, .nii.gz, .nrrd, .nhdr, or DICOM: a file, a directory, or
    /// several files of one series, as `--against slices/*.dcm` gives them).
    #[arg(long, value_name = "REF", required = true, num_args = 1..)]
    against: Vec<PathBuf>,
    #[command(flatten)]
    series: super::parse::SeriesArg,
    /// The frame of a surface or centreline reference.
    #[arg(long, value_enum, default_value = "lps")]
    reference_frame: FrameArg,
    /// How a volume reference segments the lumen (without these, a binary mask).
    #[command(flatten)]
    segmentation: SegmentationArgs,
    /// Voxel of the mesh of F = 0 on which our AUMC is evaluated, mm.
    #[arg(long, value_name = "MM", default_value_t = VALIDATION_VOXEL)]
    voxel: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
    /// With a surface reference: also write both surfaces coloured by |H|, side by side in
    /// one view and on one colour scale (PNG), to see where either is rough.
    #[arg(long, value_name = "OUT.png")]
    curvature_map: Option<PathBuf>,
}

/// What the reference is, read and in LPS.
enum Reference {
    Surface(TriangleMesh),
    Centerline(Vec<Vec<DVec3>>),
    /// The volume's paths (several: a DICOM series' files).
    Volume(Vec<PathBuf>),
}

/// One figure of the report: JSON key, table label, value, unit.
struct Figure {
    key: &'static str,
    label: &'static str,
    value: Amount,
    unit: &'static str,
}

/// A measured value, or a count (written as an integer, in JSON too).
#[derive(Clone, Copy)]
enum Amount {
    Measure(f64),
    Count(usize),
}

impl std::fmt::Display for Amount {
    /// The number, in the format asked for (`{:.4}` of a measure).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Amount::Measure(v) => std::fmt::Display::fmt(v, f),
            Amount::Count(n) => std::fmt::Display::fmt(n, f),
        }
    }
}

fn figure(key: &'static str, label: &'static str, value: f64, unit: &'static str) -> Figure {
    Figure {
        key,
        label,
        value: Amount::Measure(value),
        unit,
    }
}

fn count(key: &'static str, label: &'static str, n: usize) -> Figure {
    Figure {
        key,
        label,
        value: Amount::Count(n),
        unit: "",
    }
}

pub fn run(args: Args) -> Result<()> {
    if !(args.voxel > 0.0 && args.voxel.is_finite()) {
        bail!("--voxel {} must be a positive number of mm", args.voxel);
    }
    let frame = super::coordinate_system(args.reference_frame);
    let outputs: Vec<Output<'_>> = args
        .curvature_map
        .iter()
        .map(|path| Output {
            flag: "--curvature-map",
            path,
            extensions: &["png"],
        })
        .collect();
    let mut inputs = vec![args.scene.as_path()];
    inputs.extend(args.against.iter().map(PathBuf::as_path));
    check_outputs(&inputs, &outputs)?;
    let against = name_inputs(&args.against);
    let reference = match &args.against[..] {
        [one] => read_reference(one, frame)?,
        several => Reference::Volume(several.to_vec()),
    };
    if args.curvature_map.is_some() && !matches!(reference, Reference::Surface(_)) {
        bail!(
            "--curvature-map needs a surface reference (.stl, or .vtp with polygons); {} is not one",
            against.display()
        );
    }
    let (scene, field) = super::open(Some(&args.scene))?;
    let name = super::scene_name(Some(&args.scene));
    if field.bounds().is_empty() {
        bail!("{name}: the scene has no sections, so no surface");
    }
    let points: Vec<DVec3> = match &reference {
        Reference::Surface(mesh) => mesh.vertices.clone(),
        Reference::Centerline(lines) => lines.iter().flatten().copied().collect(),
        Reference::Volume(_) => Vec::new(),
    };
    check_frame(&field, &points, args.reference_frame, &against)?;
    let figures = match reference {
        Reference::Surface(mesh) => {
            surface_figures(&field, &mesh, args.voxel, args.curvature_map.as_deref())?
        }
        Reference::Centerline(lines) => {
            let t = Instant::now();
            let ours = scene_skeleton(&scene, SKELETON_STEP).context(name.clone())?;
            let d = skeleton_distance(&lines, &ours)
                .ok_or_else(|| anyhow!("{name}: no skeleton points to compare"))?;
            eprintln!("skeleton distance: {:.2} s", t.elapsed().as_secs_f64());
            vec![
                figure("mean", "skeleton distance, mean (symmetric)", d.mean, "mm"),
                figure("max", "skeleton distance, max (symmetric)", d.max, "mm"),
                figure(
                    "reference_to_scene_mean",
                    "  reference -> scene, mean",
                    d.reference_to_scene.mean,
                    "mm",
                ),
                figure(
                    "reference_to_scene_max",
                    "  reference -> scene, max",
                    d.reference_to_scene.max,
                    "mm",
                ),
                figure(
                    "scene_to_reference_mean",
                    "  scene -> reference, mean",
                    d.scene_to_reference.mean,
                    "mm",
                ),
                figure(
                    "scene_to_reference_max",
                    "  scene -> reference, max",
                    d.scene_to_reference.max,
                    "mm",
                ),
                count(
                    "reference_points",
                    "reference points",
                    d.reference_to_scene.points,
                ),
            ]
        }
        Reference::Volume(paths) => {
            let (volume, segmentation) = args
                .segmentation
                .read(&paths, args.series.series.as_deref())?;
            let path = name_inputs(&paths);
            angioscope::reconstruct::distance::plausible(&volume, &segmentation)
                .map_err(|e| anyhow!("{}: {e}", path.display()))?;
            let t = Instant::now();
            let spinner = ProgressBar::new_spinner().with_message("Dice over the voxels");
            spinner.enable_steady_tick(std::time::Duration::from_millis(120));
            let overlap = dice(&field, &volume, &segmentation)
                .map_err(|e| anyhow!("{}: {e}", path.display()))?;
            spinner.finish_and_clear();
            eprintln!("Dice: {:.2} s", t.elapsed().as_secs_f64());
            let dice = overlap.dice.ok_or_else(|| {
                anyhow!(
                    "{}: no voxel is inside the segmentation or the scene",
                    path.display()
                )
            })?;
            let mut figures = vec![
                figure("dice", "Dice coefficient", dice, ""),
                count(
                    "voxels_reference",
                    "voxels inside the reference",
                    overlap.reference,
                ),
                count("voxels_ours", "voxels with F > 0", overlap.ours),
                count("voxels_both", "voxels in both", overlap.both),
            ];
            figures.extend(our_aumc(&field, args.voxel)?.0);
            figures
        }
    };
    if args.json {
        let object: serde_json::Map<String, serde_json::Value> = figures
            .iter()
            .map(|f| {
                let value = match f.value {
                    Amount::Measure(v) => serde_json::Value::from(v),
                    Amount::Count(n) => serde_json::Value::from(n),
                };
                (f.key.to_string(), value)
            })
            .collect();
        println!("{}", serde_json::Value::Object(object));
    } else {
        println!("{name} against {}", against.display());
        let width = figures.iter().map(|f| f.label.len()).max().unwrap_or(0);
        for f in &figures {
            let value = match f.value {
                Amount::Count(n) => format!("{n:>12}"),
                Amount::Measure(v) => format!("{v:>12.4}"),
            };
            println!("  {:<width$}  {value} {}", f.label, f.unit);
        }
    }
    Ok(())
}

/// Reads the reference by its extension, in LPS.
fn read_reference(path: &Path, frame: CoordinateSystem) -> Result<Reference> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if angioscope::io::volume::is_volume(path) {
        return Ok(Reference::Volume(vec![path.to_path_buf()]));
    }
    let to_lps = |points: &mut Vec<DVec3>| {
        for p in points.iter_mut() {
            *p = frame.point_to_lps(*p);
        }
    };
    if name.ends_with(".stl") {
        let mut mesh = read_stl(path)?;
        to_lps(&mut mesh.vertices);
        return check_surface(path, mesh);
    }
    if name.ends_with(".vtp") {
        let data = read_vtp(path)?;
        if !data.triangles.is_empty() {
            let mut mesh = data.surface();
            to_lps(&mut mesh.vertices);
            return check_surface(path, mesh);
        }
        let mut lines: Vec<Vec<DVec3>> = data
            .lines
            .iter()
            .map(|line| {
                line.iter()
                    .filter_map(|&i| data.points.get(i as usize).copied())
                    .collect()
            })
            .filter(|line: &Vec<DVec3>| !line.is_empty())
            .collect();
        if lines.is_empty() {
            bail!("{}: neither polygons nor lines to compare", path.display());
        }
        lines.iter_mut().for_each(to_lps);
        return Ok(Reference::Centerline(lines));
    }
    bail!(
        "{}: unknown reference format; use a surface (.stl, .vtp), a centreline (.vtp) or a \
         volume (.mha, .mhd, .nii, .nii.gz, .nrrd, .nhdr)",
        path.display()
    )
}

/// Refuses a surface or centreline reference whose `points` (already in LPS) lie wholly
/// apart from the scene: no figure against it would mean anything. Where they would meet the
/// scene mirrored in x and y, the reference is in the other frame, and the message says so.
fn check_frame(field: &VesselField, points: &[DVec3], frame: FrameArg, path: &Path) -> Result<()> {
    if points.is_empty() {
        return Ok(());
    }
    let (lo, hi) = points.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let scene = field.bounds().padded(5.0);
    let meets = |lo: DVec3, hi: DVec3| lo.cmple(scene.max).all() && hi.cmpge(scene.min).all();
    if meets(lo, hi) {
        return Ok(());
    }
    let mirror = DVec3::new(-1.0, -1.0, 1.0);
    let (mirrored_lo, mirrored_hi) = (
        (lo * mirror).min(hi * mirror),
        (lo * mirror).max(hi * mirror),
    );
    let shown = |lo: DVec3, hi: DVec3| {
        format!(
            "x {:.1} to {:.1}, y {:.1} to {:.1}, z {:.1} to {:.1} mm",
            lo.x, hi.x, lo.y, hi.y, lo.z, hi.z
        )
    };
    let (this, other) = match frame {
        FrameArg::Lps => ("LPS", "ras"),
        FrameArg::Ras => ("RAS", "lps"),
    };
    let advice = if meets(mirrored_lo, mirrored_hi) {
        format!(
            "; mirrored in x and y it meets the scene, so the reference is likely in the other \
             frame: give --reference-frame {other}"
        )
    } else {
        String::new()
    };
    bail!(
        "{}: read as {this}, the reference spans {}, apart from the scene's {}{advice}",
        path.display(),
        shown(lo, hi),
        shown(scene.min, scene.max)
    )
}

fn check_surface(path: &Path, mesh: TriangleMesh) -> Result<Reference> {
    if mesh.vertices.is_empty() || mesh.triangles.is_empty() {
        bail!("{}: the surface has no triangles", path.display());
    }
    Ok(Reference::Surface(mesh))
}

/// Distances from the reference's vertices and both AUMCs, and the curvature map when
/// `map` names its file.
fn surface_figures(
    field: &VesselField,
    mesh: &TriangleMesh,
    voxel: f64,
    map: Option<&Path>,
) -> Result<Vec<Figure>> {
    let t = Instant::now();
    let progress = super::progress_bar(mesh.vertices.len(), "distances");
    let distances = surface_distances(field, &mesh.vertices, || progress.inc(1));
    progress.finish_and_clear();
    let summary = summarise(&distances)
        .ok_or_else(|| anyhow!("no reference vertex is within reach of the surface F = 0"))?;
    eprintln!(
        "distances: {:.2} s ({} vertices)",
        t.elapsed().as_secs_f64(),
        mesh.vertices.len()
    );
    let t = Instant::now();
    let reference_curvature = discrete_mean_curvature(mesh);
    let reference_aumc = discrete_aumc_of(&reference_curvature)
        .ok_or_else(|| anyhow!("the reference surface has no interior vertex with area"))?;
    eprintln!(
        "reference AUMC (cotangent Laplacian): {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let mut figures = vec![
        figure("mean", "distance to F = 0, mean", summary.mean, "mm"),
        figure("median", "distance to F = 0, median", summary.median, "mm"),
        figure(
            "p95",
            "distance to F = 0, 95th percentile",
            summary.p95,
            "mm",
        ),
        figure("max", "distance to F = 0, max", summary.max, "mm"),
        count("vertices", "reference vertices measured", summary.measured),
        count(
            "unprojected",
            "reference vertices without a zero in 10 mm",
            summary.unprojected,
        ),
    ];
    let (ours, our_mesh, our_curvature) = our_aumc(field, voxel)?;
    if let Some(path) = map {
        let t = Instant::now();
        let reference_curvature: Vec<f64> = reference_curvature
            .iter()
            .map(|k| k.map_or(f64::NAN, |(k, _)| k))
            .collect();
        let panels = [
            CurvaturePanel {
                title: format!("ours, F = 0: AUMC {:.4} 1/mm", ours[0].value),
                mesh: &our_mesh,
                curvature: &our_curvature,
            },
            CurvaturePanel {
                title: format!("reference: AUMC {reference_aumc:.4} 1/mm"),
                mesh,
                curvature: &reference_curvature,
            },
        ];
        plot_curvature_map(&panels, path)?;
        eprintln!(
            "curvature map: {:.2} s, {}",
            t.elapsed().as_secs_f64(),
            path.display()
        );
    }
    figures.extend(ours);
    figures.push(figure(
        "aumc_reference",
        "AUMC, reference (cotangent Laplacian)",
        reference_aumc,
        "1/mm",
    ));
    Ok(figures)
}

/// Our AUMC, on a mesh of F = 0 at `voxel`, with that mesh and the curvature at its
/// vertices.
fn our_aumc(field: &VesselField, voxel: f64) -> Result<(Vec<Figure>, TriangleMesh, Vec<f64>)> {
    let t = Instant::now();
    let spinner = ProgressBar::new_spinner().with_message("mesh of F = 0 and its curvature");
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let (mesh, used) = surface_mesh(field, voxel)?;
    let curvature = implicit_curvatures(|p| field.value_grad(p).1, &mesh);
    let aumc = implicit_aumc_of(&mesh, &curvature);
    spinner.finish_and_clear();
    eprintln!(
        "our AUMC: {:.2} s (mesh voxel {used:.3} mm, {} vertices)",
        t.elapsed().as_secs_f64(),
        mesh.vertices.len()
    );
    let aumc = aumc.ok_or_else(|| anyhow!("the surface F = 0 has no area"))?;
    let figures = vec![figure(
        "aumc",
        "AUMC, ours (implicit, Goldman 2005)",
        aumc,
        "1/mm",
    )];
    Ok((figures, mesh, curvature))
}

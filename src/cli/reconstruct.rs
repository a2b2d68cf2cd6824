//! `angioscope reconstruct IN... -o OUT.ron [--label N | --inside negative|positive | --fraction]
//! [--seed X,Y,Z | --centerlines FILE.vtp]`: a SIS scene from a segmented volume.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use angioscope::analysis::validate::polyline_distance;
use angioscope::field::VesselField;
use angioscope::io::files::{Output, check_outputs};
use angioscope::io::volume::name_inputs;
use angioscope::io::volume::nrrd::read_segmentation;
use angioscope::io::volume::read_volume_files;
use angioscope::reconstruct::distance::plausible;
use angioscope::reconstruct::model::{ModelOptions, model, model_on_centerlines};
use angioscope::reconstruct::notes::{Provenance, SkeletonSource, scene_notes};
use angioscope::reconstruct::{Segmentation, signed_distance};
use angioscope::scene::Scene;
use angioscope::scene::save_scene;
use angioscope::segment::seeds::read_labelled_points;
use angioscope::volume::Volume;
use angioscope::volume::labels::{segments_mask, select};
use anyhow::{Context, Result, anyhow, bail};
use glam::DVec3;
use indicatif::ProgressBar;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Inside {
    /// Inside where the level set is negative (vmtk's convention).
    Negative,
    /// Inside where it is positive.
    Positive,
}

/// How a volume's values segment the lumen; shared by `reconstruct` and `validate`.
#[derive(clap::Args)]
pub struct SegmentationArgs {
    /// A label map: the lumen is label N, or labels N,M,... united; of a 3D Slicer
    /// segmentation (.seg.nrrd), segments by name (or label value), united.
    #[arg(long, value_name = "N|NAME[,...]", value_delimiter = ',', conflicts_with_all = ["inside", "fraction"])]
    label: Vec<String>,
    /// A level set: which sign is inside.
    #[arg(long, value_enum, conflicts_with = "fraction")]
    inside: Option<Inside>,
    /// A fractional segmentation: each voxel the fraction of it inside the lumen, 0 to 1
    /// (3D Slicer's fractional labelmap scaled to 1, `generate --volume`'s phantoms): the
    /// level set of the fraction less 0.5; `reconstruct` then moves each contour onto the
    /// wall the fractions' blurred edge shows.
    #[arg(long)]
    fraction: bool,
}

impl SegmentationArgs {
    /// The volume at `paths` (one file or directory, or a DICOM series' files; `series`
    /// choosing a DICOM series) as the segmentation these describe: a label map, a level set,
    /// a fractional segmentation, else a binary mask; several labels become the binary mask of
    /// their union, and a 3D Slicer segmentation (`.seg.nrrd`) the mask of its chosen segments.
    pub fn read(&self, paths: &[PathBuf], series: Option<&str>) -> Result<(Volume, Segmentation)> {
        if let [path] = paths
            && path
                .to_string_lossy()
                .to_ascii_lowercase()
                .ends_with(".seg.nrrd")
        {
            if self.inside.is_some() || self.fraction {
                bail!(
                    "{}: a Slicer segmentation is read by its segments (--label NAME), not \
                     --inside or --fraction",
                    path.display()
                );
            }
            let segmentation = read_segmentation(path)?;
            let mask = segments_mask(&segmentation, &self.label)
                .map_err(|m| anyhow!("{}: {m}", path.display()))?;
            return Ok((mask, Segmentation::Mask));
        }
        let volume = read_volume_files(paths, series)?;
        let labels = self
            .label
            .iter()
            .map(|l| l.parse::<i64>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|_| {
                anyhow!(
                    "--label {}: segment names need a 3D Slicer segmentation (.seg.nrrd); \
                     a label map's labels are whole numbers",
                    self.label.join(",")
                )
            })?;
        Ok(match labels[..] {
            [] => (volume, self.segmentation()),
            [label] => (volume, Segmentation::Label(label)),
            _ => (select(&volume, &labels), Segmentation::Mask),
        })
    }

    /// The reading of a volume without labels: a level set, fractions or a binary mask.
    fn segmentation(&self) -> Segmentation {
        match self.inside {
            Some(Inside::Negative) => Segmentation::LevelSet {
                inside_negative: true,
            },
            Some(Inside::Positive) => Segmentation::LevelSet {
                inside_negative: false,
            },
            None if self.fraction => Segmentation::Fraction,
            None => Segmentation::Mask,
        }
    }
}

#[derive(clap::Args)]
pub struct Args {
    /// The segmentation: MetaImage (.mha, .mhd), NIfTI-1 (.nii, .nii.gz), NRRD (.nrrd,
    /// .nhdr) or DICOM (a file, a directory of a series' files, or the files themselves,
    /// several paths). Without --label, --inside or --fraction, a binary mask (inside above
    /// 0.5).
    #[arg(required = true, value_name = "INPUT")]
    input: Vec<PathBuf>,
    #[command(flatten)]
    series: super::parse::SeriesArg,
    #[command(flatten)]
    segmentation: SegmentationArgs,
    /// Segment the input, a raw CT/MR image, first (as `angioscope segment` does, from
    /// --seed or --seeds); the probing sphere then starts at the first seed.
    #[arg(long, conflicts_with_all = ["label", "inside", "fraction"])]
    segment: bool,
    #[command(flatten)]
    segmenting: super::segment::SegmentArgs,
    /// Name the branches from labelled points: a Slicer markups file (.mrk.json, each control
    /// point's label) or a CSV table (`x,y,z,label`, LPS mm); each point names the branch
    /// whose centreline passes nearest it, and must lie in the lumen.
    #[arg(long, value_name = "POINTS.mrk.json|.csv")]
    names: Option<PathBuf>,
    /// Fit the sections along these centrelines instead of the probing sphere's skeleton:
    /// VTK PolyData (.vtp) polylines, one per path as vmtk's `vmtkcenterlines` and
    /// SlicerVMTK's Extract Centerline write them (shared up to each division), or one per
    /// branch; radii from `MaximumInscribedSphereRadius` where given.
    #[arg(long, value_name = "FILE.vtp")]
    centerlines: Option<PathBuf>,
    /// The frame of the --centerlines file's points (vmtk's files are RAS).
    #[arg(long, value_enum, default_value = "lps", requires = "centerlines")]
    centerlines_frame: super::validate::FrameArg,
    /// The scene to write (.ron).
    #[arg(short, long)]
    output: PathBuf,
}

/// Names `scene`'s branches from `points` (labelled, LPS mm): each names the branch whose
/// centreline passes nearest it. Refused: an unlabelled point, one outside every lumen, and
/// two points on one branch.
fn name_branches(scene: &mut Scene, points: &[(DVec3, String)], file: &Path) -> Result<()> {
    let field = VesselField::new(scene)?;
    let lines: Vec<Vec<DVec3>> = scene
        .branches
        .iter()
        .map(|b| b.centerline.iter().map(|&p| DVec3::from(p)).collect())
        .collect();
    let mut named: Vec<Option<&str>> = vec![None; scene.branches.len()];
    for (n, (p, label)) in points.iter().enumerate() {
        let point = format!(
            "{}: point {} ({:.2}, {:.2}, {:.2})",
            file.display(),
            n + 1,
            p.x,
            p.y,
            p.z
        );
        if label.is_empty() {
            bail!("{point} has no label to name a branch by");
        }
        if field.value(*p) <= 0.0 {
            bail!("{point} \"{label}\" lies outside every vessel of the reconstruction");
        }
        let nearest = (0..lines.len())
            .min_by(|&a, &b| {
                polyline_distance(*p, &lines[a..=a])
                    .total_cmp(&polyline_distance(*p, &lines[b..=b]))
            })
            .expect("a reconstruction has a branch");
        if let Some(other) = named.iter().flatten().find(|&&other| other == label) {
            bail!("{point}: two points are labelled \"{other}\"; branch names must differ");
        }
        if let Some(other) = named[nearest] {
            bail!("{point} \"{label}\" and \"{other}\" both name branch {nearest}");
        }
        named[nearest] = Some(label);
    }
    for (branch, name) in scene.branches.iter_mut().zip(named) {
        if let Some(name) = name {
            branch.name = name.to_string();
        }
    }
    Ok(())
}

/// A spinner for one stage, cleared when it ends.
fn stage(what: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner().with_message(what.to_string());
    bar.enable_steady_tick(Duration::from_millis(100));
    bar
}

/// Says on stderr how many of `volume`'s voxels are NaN or infinite, and where the first is,
/// once the signed distance has accepted them (it refuses those that would place the
/// boundary: see [`angioscope::reconstruct::distance`]).
fn warn_non_finite(input: &Path, volume: &Volume) {
    let [nx, ny, _] = volume.dims;
    for nan in [true, false] {
        let is = |v: &f32| if nan { v.is_nan() } else { v.is_infinite() };
        let (what, taken) = if nan {
            ("NaN", "none next to the lumen's boundary: taken as outside")
        } else {
            ("infinite", "each on the side its sign puts it")
        };
        let count = volume.data.iter().filter(|v| is(v)).count();
        let Some(first) = volume.data.iter().position(is) else {
            continue;
        };
        eprintln!(
            "warning: {}: {count} {what} voxel{}, the first at voxel {:?} ({}): {taken}",
            input.display(),
            if count == 1 { "" } else { "s" },
            [first % nx, (first / nx) % ny, first / (nx * ny)],
            volume.data[first],
        );
    }
}

pub fn run(args: Args) -> Result<()> {
    let mut inputs: Vec<&Path> = args.input.iter().map(PathBuf::as_path).collect();
    inputs.extend(args.names.as_deref());
    inputs.extend(args.centerlines.as_deref());
    let input = name_inputs(&args.input);
    check_outputs(
        &inputs,
        &[Output {
            flag: "-o",
            path: &args.output,
            extensions: &["ron"],
        }],
    )?;
    let started = Instant::now();
    let (volume, segmentation, seed, segmented, edge) = if args.segment {
        let seeds = args.segmenting.all_seeds()?;
        let image = read_volume_files(&args.input, args.series.series.as_deref())?;
        let (method, s) = args.segmenting.segment(&image, &seeds, &input)?;
        let notes = super::segment::notes(method, &seeds, &s);
        let positive = Segmentation::LevelSet {
            inside_negative: false,
        };
        (
            s.level_set,
            positive,
            Some(seeds[0]),
            Some(notes),
            s.fractions,
        )
    } else {
        if args.segmenting.any_option() {
            bail!(
                "--seeds, --roi, --method, --threshold, --iterations and --allow-unconverged need --segment"
            );
        }
        if args.centerlines.is_some() && !args.segmenting.seed.is_empty() {
            bail!(
                "--seed starts the probing sphere, which --centerlines replaces (with --segment, \
                 the seeds are the segmentation's)"
            );
        }
        if args.segmenting.seed.len() > 1 {
            bail!("one --seed only (where the probing sphere starts), unless --segment");
        }
        let bar = stage("reading the volume");
        let (volume, segmentation) = args
            .segmentation
            .read(&args.input, args.series.series.as_deref())?;
        bar.finish_and_clear();
        let seed = args.segmenting.seed.first().copied();
        (volume, segmentation, seed, None, None)
    };
    let bar = stage("checking the segmentation");
    plausible(&volume, &segmentation).map_err(|e| anyhow!("{}: {e}", input.display()))?;
    bar.set_message("signed distance");
    let distance =
        signed_distance(&volume, &segmentation).map_err(|e| anyhow!("{}: {e}", input.display()))?;
    bar.finish_and_clear();
    warn_non_finite(&input, &volume);
    let mut options = ModelOptions::for_voxel(volume.spacing.min_element());
    options.seed = seed;
    // Several files: the series' folder names it.
    let name = match &args.input[..] {
        [one] => one.file_stem(),
        several => several[0].parent().and_then(Path::file_name),
    }
    .map_or("reconstruction".into(), |s| {
        s.to_string_lossy().into_owned()
    });
    let given = match &args.centerlines {
        Some(file) => {
            let frame = super::coordinate_system(args.centerlines_frame);
            Some(super::centerlines::given_skeleton(file, frame, &distance)?)
        }
        None => None,
    };
    let bar = ProgressBar::new(1).with_message("skeleton and sections");
    // With --segment, the scan's intensities read as fractions near the wall, for the edge
    // fit (`segment::forces::RegionForce::edge_fractions`).
    let fractions = match &edge {
        Some(edge) => Some(edge),
        None => (segmentation == Segmentation::Fraction).then_some(&volume),
    };
    let mut progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let built = match &given {
        Some((tree, _)) => {
            model_on_centerlines(&distance, fractions, tree, &name, &options, &mut progress)
        }
        None => model(&distance, fractions, &name, &options, &mut progress),
    }
    .map_err(|e| anyhow!("{}: {e}", input.display()))?;
    let provenance = Provenance {
        input: &input,
        volume: &volume,
        segmentation,
        segmented: segmented.as_deref(),
        skeleton: match &given {
            Some((_, note)) => SkeletonSource::Given(note),
            None => SkeletonSource::Probed,
        },
    };
    let notes = scene_notes(&provenance, &options, &built);
    let (mut scene, reports, left_out) = (built.scene, built.branches, built.left_out);
    scene.notes = Some(notes);
    bar.finish_and_clear();
    if let Some(file) = &args.names {
        let points = read_labelled_points(file)?;
        name_branches(&mut scene, &points, file)?;
    }
    save_scene(&scene, &args.output)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    eprintln!(
        "{}: {} branches, {} sections, in {:.1} s",
        args.output.display(),
        scene.branches.len(),
        scene.section_count(),
        started.elapsed().as_secs_f64()
    );
    for left in &left_out {
        eprintln!("warning: left out {left}");
    }
    if let Some(pv) = built.partial_volume {
        eprintln!(
            "  edge fit: spread {:.3} mm over {} knots; contours moved out by {:.3} mm (median), \
             at most {:.3} mm",
            pv.spread, pv.knots, pv.median_offset, pv.largest_offset
        );
    }
    for (b, (branch, r)) in scene.branches.iter().zip(&reports).enumerate() {
        let parent = match branch.parent {
            Some(p) => format!("child of {p} \"{}\"", scene.branches[p].name),
            None => "a root".into(),
        };
        eprintln!(
            "  {b} {}: {parent}, {:.1} mm, radius {:.2}-{:.2} mm, {} knots{}",
            branch.name,
            r.length,
            r.radius.0,
            r.radius.1,
            r.knots,
            if r.without_contour > 0 {
                format!(", {} without a contour (circles)", r.without_contour)
            } else {
                String::new()
            }
        );
    }
    Ok(())
}

//! Subcommands. Exit codes: 0 success, 1 invalid input (message on stderr), 2 usage (clap).

mod area;
mod bench;
mod centerlines;
mod check;
mod export_mesh;
mod export_skeleton;
mod field;
mod generate;
mod import_simvascular;
mod info;
mod parse;
mod reconstruct;
mod record;
mod rename;
mod render;
mod segment;
mod validate;
mod view;

use std::path::Path;

use angioscope::field::VesselField;
use angioscope::io::coordinates::CoordinateSystem;
use angioscope::scene::{Scene, load_scene, parse_scene};
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

/// The default scene, embedded: a carotid bifurcation with a 65% ICA stenosis.
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/carotid.ron");
const DEFAULT_NAME: &str = "<embedded carotid.ron>";

#[derive(Parser)]
#[command(
    name = "angioscope",
    version,
    about = "Virtual angioscopy of vessels modelled as skeleton-based implicit splines",
    long_about = "Virtual angioscopy of vessels modelled as skeleton-based implicit splines.\n\
                  Without a subcommand, opens the explorer on the embedded default scene (a \
                  carotid bifurcation with a 65% ICA stenosis)."
)]
pub struct Args {
    #[command(subcommand)]
    command: Option<Command>,
    /// The memory an input may take, e.g. 4G or 512M [default: half the machine's memory]:
    /// a file that needs more is refused before it is read.
    #[arg(long, global = true, value_name = "SIZE", value_parser = angioscope::budget::parse_size)]
    max_memory: Option<u64>,
}

#[derive(Subcommand)]
enum Command {
    /// The explorer: fly through a scene (default: the embedded carotid bifurcation).
    #[command(allow_negative_numbers = true)]
    View(view::Args),
    /// Validate scene files; exit 1 if any is invalid.
    Check(check::Args),
    /// Branches, sections, lengths, bounding box and area range of a scene.
    Info(info::Args),
    /// F and grad F at a point, in float64.
    #[command(allow_negative_numbers = true)]
    Field(field::Args),
    /// Generate a phantom scene with known ground truth.
    #[command(allow_negative_numbers = true)]
    Generate(generate::Args),
    /// Cross-section area along the branches, with the lesions found.
    #[command(allow_negative_numbers = true)]
    Area(area::Args),
    /// Render one frame of the inside view or the overview, headless, to PNG.
    #[command(allow_negative_numbers = true)]
    Render(render::Args),
    /// A scene from a segmented CT/MR volume (mask, label map or level set).
    #[command(allow_negative_numbers = true)]
    Reconstruct(reconstruct::Args),
    /// A scene from a SimVascular project's paths (.pth) and contour groups (.ctgr).
    #[command(name = "import-simvascular")]
    ImportSimvascular(import_simvascular::Args),
    /// Segment the vessels of a raw CT/MR angiogram from seed points (a level set).
    #[command(allow_negative_numbers = true)]
    Segment(segment::Args),
    /// Record a fly-through, headless, to MP4, WebM or PNG frames, with its camera path.
    #[command(allow_negative_numbers = true)]
    Record(record::Args),
    /// GPU frame times of the inside view, with the acceleration grid and without.
    #[command(allow_negative_numbers = true)]
    Bench(bench::Args),
    /// The surface F = 0 as a closed triangle mesh (STL, PLY, OBJ or VTP), timed step by step.
    #[command(allow_negative_numbers = true)]
    ExportMesh(export_mesh::Args),
    /// Branch centrelines with area and radius per point, as VTK PolyData or Slicer markups.
    #[command(allow_negative_numbers = true)]
    ExportSkeleton(export_skeleton::Args),
    /// The scene against a reference surface, centreline or segmentation (Hull, table 4.1).
    #[command(allow_negative_numbers = true)]
    Validate(validate::Args),
    /// Rename branches (`0=aorta 1=left-iliac`), every other byte of the file kept.
    Rename(rename::Args),
}

pub fn run(args: Args) -> Result<()> {
    if let Some(bytes) = args.max_memory {
        angioscope::budget::set_budget(bytes);
    }
    match args.command {
        Some(Command::View(a)) => view::run_view(a),
        Some(Command::Check(a)) => check::run(a),
        Some(Command::Info(a)) => info::run(a),
        Some(Command::Field(a)) => field::run(a),
        Some(Command::Generate(a)) => generate::run(a),
        Some(Command::Area(a)) => area::run(a),
        Some(Command::Render(a)) => render::run(a),
        Some(Command::Segment(a)) => segment::run(a),
        Some(Command::ImportSimvascular(a)) => import_simvascular::run(a),
        Some(Command::Record(a)) => record::run(a),
        Some(Command::Reconstruct(a)) => reconstruct::run(a),
        Some(Command::Bench(a)) => bench::run(a),
        Some(Command::ExportMesh(a)) => export_mesh::run(a),
        Some(Command::ExportSkeleton(a)) => export_skeleton::run(a),
        Some(Command::Validate(a)) => validate::run(a),
        Some(Command::Rename(a)) => rename::run(a),
        None => view::run_view(view::Args::default()),
    }
}

/// A scene read from `path` (or the embedded default when `path` is `None`), its
/// warnings printed to stderr, with its field.
pub fn open(path: Option<&Path>) -> Result<(Scene, VesselField)> {
    let loaded = match path {
        Some(p) => load_scene(p)?,
        None => parse_scene(DEFAULT_SCENE, DEFAULT_NAME)?,
    };
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let name = scene_name(path);
    let field = VesselField::new(&loaded.scene).context(name)?;
    Ok((loaded.scene, field))
}

/// The frame of `--frame` (and `--reference-frame`).
pub fn coordinate_system(frame: validate::FrameArg) -> CoordinateSystem {
    match frame {
        validate::FrameArg::Lps => CoordinateSystem::Lps,
        validate::FrameArg::Ras => CoordinateSystem::Ras,
    }
}

/// A progress bar of `len` steps labelled `what`, with the time left.
pub fn progress_bar(len: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64).with_style(
        indicatif::ProgressStyle::with_template("{msg:>18} [{bar:30}] {percent:>3}% ({eta} left)")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(what.to_string());
    bar
}

/// The display name of an optional scene path.
pub fn scene_name(path: Option<&Path>) -> String {
    path.map_or(DEFAULT_NAME.into(), |p| p.display().to_string())
}

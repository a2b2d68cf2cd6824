//! `angioscope export-skeleton FILE -o OUT.vtp|OUT.mrk.json [--frame lps|ras] [--step MM]`:
//! every branch's centreline sampled every `--step` mm with the cross-section measures at each
//! sample, for vmtk, ParaView and Slicer ([`angioscope::analysis::skeleton_export`]): VTK
//! PolyData (one polyline per branch, point arrays `s`, `BranchId`, `Area`, `CEDiameter`,
//! `MaximumInscribedSphereRadius`, `SectionValid`, `Junction`) or Slicer markups JSON (one
//! curve per branch, measurements `Area`, `CEDiameter`, `Radius` per control point), by the
//! output's name, in LPS (the scene's frame) or RAS, the frame written in the file. Written
//! atomically; a summary per branch goes to stderr.

use std::path::PathBuf;

use angioscope::analysis::skeleton_export::{
    DEFAULT_STEP, markups::skeleton_markups_text, skeleton_samples, vtp::skeleton_vtp_bytes,
};
use angioscope::io::files::{Output, check_outputs, write_atomically};
use anyhow::{Context, Result, bail};

use super::validate::FrameArg;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// Output: .vtp (VTK PolyData, a polyline per branch) or .mrk.json (Slicer markups, a
    /// curve per branch).
    #[arg(short, long)]
    output: PathBuf,
    /// The frame of the written coordinates (RAS: x and y negated, as VTK-based tools use).
    #[arg(long, value_enum, default_value = "lps")]
    frame: FrameArg,
    /// Sample spacing along each centreline, mm.
    #[arg(long, value_name = "MM", default_value_t = DEFAULT_STEP, allow_hyphen_values = true)]
    step: f64,
}

pub fn run(args: Args) -> Result<()> {
    check_outputs(
        &[&args.file],
        &[Output {
            flag: "-o",
            path: &args.output,
            extensions: &["vtp", "mrk.json"],
        }],
    )?;
    if !(args.step > 0.0 && args.step.is_finite()) {
        bail!("--step {} must be a positive number of mm", args.step);
    }
    let markups = args
        .output
        .to_string_lossy()
        .to_ascii_lowercase()
        .ends_with(".mrk.json");
    let space = super::coordinate_system(args.frame);
    let (scene, field) = super::open(Some(&args.file))?;
    let name = super::scene_name(Some(&args.file));
    let branches = skeleton_samples(&field, &scene, args.step).context(name.clone())?;
    let bytes = if markups {
        skeleton_markups_text(&branches, space).into_bytes()
    } else {
        skeleton_vtp_bytes(&branches, space)
    };
    write_atomically(&args.output, &bytes)
        .with_context(|| format!("{}: cannot write", args.output.display()))?;
    let points: usize = branches.iter().map(|b| b.points.len()).sum();
    eprintln!(
        "{name}: {} branches, {points} points every {} mm, {}",
        branches.len(),
        args.step,
        space.name()
    );
    for b in &branches {
        let valid = b.points.iter().filter(|p| p.valid).count();
        let junctions = b.points.iter().filter(|p| p.junction).count();
        eprintln!(
            "  {} {}: {} points, {valid} sections measured ({junctions} at junctions)",
            b.branch,
            b.name,
            b.points.len()
        );
    }
    eprintln!("wrote {}", args.output.display());
    Ok(())
}

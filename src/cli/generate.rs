//! `angioscope generate NAME -o FILE`: a phantom scene, and its truth table beside it.

use std::path::{Path, PathBuf};

use angioscope::files::write_atomically;
use angioscope::phantom::{PHANTOMS, Sampling, build, design};
use angioscope::scene::{parse_scene, save_scene, write_scene};
use anyhow::{Context, Result, anyhow};

#[derive(clap::Args)]
pub struct Args {
    /// Phantom: tube, bend, stenosis, aneurysm, ellipse, crescent, carotid, tree.
    name: String,
    /// Output scene file (.ron); the true area goes to NAME.truth.csv beside it.
    #[arg(short, long)]
    output: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let design = design(&args.name).ok_or_else(|| {
        anyhow!(
            "unknown phantom {:?}; known: {}",
            args.name,
            PHANTOMS.join(", ")
        )
    })?;
    let phantom = build(&design, &Sampling::default())?;
    let text = write_scene(&phantom.scene);
    parse_scene(&text, &args.output.display().to_string())
        .context("the generated scene fails its own checks")?;
    save_scene(&phantom.scene, &args.output)?;
    let truth = truth_path(&args.output);
    let mut csv = String::from("branch,s,area\n");
    for (b, s, a) in &phantom.truth {
        csv.push_str(&format!("{b},{s},{a}\n"));
    }
    write_atomically(&truth, csv.as_bytes())
        .with_context(|| format!("{}: cannot write", truth.display()))?;
    let sections = phantom.scene.section_count();
    println!(
        "wrote {} ({} branches, {sections} sections) and {}",
        args.output.display(),
        phantom.scene.branches.len(),
        truth.display()
    );
    Ok(())
}

/// `dir/NAME.truth.csv` for the scene `dir/NAME.ron`.
pub fn truth_path(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy());
    scene.with_file_name(format!("{stem}.truth.csv"))
}

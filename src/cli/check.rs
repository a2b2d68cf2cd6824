//! `angioscope check FILE...`

use std::path::PathBuf;

use angioscope::scene::load_scene;
use anyhow::{Result, bail};

#[derive(clap::Args)]
pub struct Args {
    /// Scene files (.ron).
    #[arg(required = true)]
    files: Vec<PathBuf>,
}

pub fn run(args: Args) -> Result<()> {
    let mut failed = 0;
    for file in &args.files {
        match load_scene(file) {
            Ok(loaded) => {
                for w in &loaded.warnings {
                    eprintln!("warning: {w}");
                }
                let sections = loaded.scene.section_count();
                println!(
                    "ok: {} ({} branches, {} sections)",
                    file.display(),
                    loaded.scene.branches.len(),
                    sections
                );
            }
            Err(e) => {
                eprintln!("error: {e}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        bail!("{failed} of {} files invalid", args.files.len());
    }
    Ok(())
}

//! `angioscope view`: the explorer window.

use std::path::PathBuf;
use std::time::Duration;

use angioscope::app::{Explorer, Script, ViewOptions, run};
use anyhow::{Result, anyhow};

use super::render::parse_size;

#[derive(clap::Args, Default)]
pub struct Args {
    /// Scene file (default: the embedded carotid bifurcation).
    file: Option<PathBuf>,
    /// Replay timed input events from this file (one a line: `SECONDS EVENT ARGS`); the
    /// clock is then simulated, 1/30 s a frame.
    #[arg(long, value_name = "FILE")]
    script: Option<PathBuf>,
    /// Quit after this many frames, printing the final camera state as JSON.
    #[arg(long, value_name = "N")]
    exit_after: Option<u64>,
    /// Where to save the screenshot: at exit with --exit-after, and on F12.
    #[arg(long, value_name = "OUT.png")]
    screenshot: Option<PathBuf>,
    /// The window's inner size, pixels [default: 1280x720].
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    size: Option<(u32, u32)>,
}

pub fn run_view(args: Args) -> Result<()> {
    let script = args.script.as_deref().map(Script::load).transpose()?;
    let (scene, field) = super::open(args.file.as_deref())?;
    let progress = indicatif::ProgressBar::new_spinner().with_message(format!(
        "area curves of {} branches for the plot",
        scene.branches.len()
    ));
    progress.enable_steady_tick(Duration::from_millis(100));
    let explorer = Explorer::new(&super::scene_name(args.file.as_deref()), scene, field);
    progress.finish_and_clear();
    let explorer = explorer.map_err(|e| anyhow!(e))?;
    for m in &explorer.messages {
        eprintln!("{m}");
    }
    let ending = run(
        explorer,
        ViewOptions {
            script,
            exit_after: args.exit_after,
            screenshot: args.screenshot,
            size: args.size.unwrap_or((1280, 720)),
        },
    )?;
    if let Some(ending) = ending {
        println!("{}", serde_json::to_string(&ending)?);
    }
    Ok(())
}

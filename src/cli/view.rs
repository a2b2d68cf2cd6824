//! `angioscope view`: the explorer window.

use std::path::{Path, PathBuf};
use std::time::Duration;

use angioscope::app::{Explorer, RecordSettings, RenderScale, Script, ViewOptions, run};
use angioscope::io::files::{Output, check_outputs};
use angioscope::record::OutputKind;
use anyhow::{Result, anyhow, bail};

use super::parse::parse_size;
use super::render::ColourArg;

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
    /// The inside view's resolution at the start, a fraction of the window's (0.05 to 1);
    /// auto render scale adjusts it from there, a slow adapter's first frames come sooner
    /// [default: 1].
    #[arg(long, value_name = "S")]
    render_scale: Option<f64>,
    /// Recordings (F9, F8) go into this folder [default: the current directory].
    #[arg(long, value_name = "DIR")]
    record_to: Option<PathBuf>,
    /// Recordings as MP4 or WebM video (by ffmpeg) or PNG frames [default: mp4].
    #[arg(long, value_enum)]
    record_format: Option<Format>,
    /// Recordings' frame size [default: 1280x720].
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    record_size: Option<(u32, u32)>,
    /// Recordings' frames per second [default: 30].
    #[arg(long, value_name = "N")]
    record_fps: Option<f64>,
    /// Recordings without the overlay (branch, s, area, stenosis, plot).
    #[arg(long)]
    record_no_overlay: bool,
    /// The wall's colour at the start, as `render --colour` (`K` toggles it).
    #[arg(long, value_enum, default_value = "plain")]
    colour: ColourArg,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    Mp4,
    Webm,
    Png,
}

impl Args {
    fn record_settings(&self) -> Result<RecordSettings> {
        let default = RecordSettings::default();
        let fps = self.record_fps.unwrap_or(default.fps);
        if !(fps.is_finite() && (1.0..=240.0).contains(&fps)) {
            bail!("--record-fps must be 1 to 240, not {fps}");
        }
        let folder = self.record_to.clone().unwrap_or(default.folder);
        if !folder.is_dir() {
            bail!("--record-to {}: not a directory", folder.display());
        }
        Ok(RecordSettings {
            kind: match self.record_format {
                Some(Format::Mp4) | None => OutputKind::Mp4,
                Some(Format::Webm) => OutputKind::Webm,
                Some(Format::Png) => OutputKind::Frames,
            },
            size: self.record_size.unwrap_or(default.size),
            fps,
            overlay: !self.record_no_overlay,
            colour_by_area: default.colour_by_area,
            folder,
        })
    }
}

pub fn run_view(args: Args) -> Result<()> {
    let inputs: Vec<&Path> = args
        .file
        .iter()
        .chain(&args.script)
        .map(PathBuf::as_path)
        .collect();
    let outputs: Vec<Output<'_>> = args
        .screenshot
        .iter()
        .map(|path| Output {
            flag: "--screenshot",
            path,
            extensions: &["png"],
        })
        .collect();
    check_outputs(&inputs, &outputs)?;
    let script = args.script.as_deref().map(Script::load).transpose()?;
    let record = args.record_settings()?;
    if let Some(scale) = args.render_scale
        && !(RenderScale::MIN..=1.0).contains(&scale)
    {
        bail!(
            "--render-scale must be {} to 1, not {scale}",
            RenderScale::MIN
        );
    }
    let (scene, field) = super::open(args.file.as_deref())?;
    let progress = indicatif::ProgressBar::new_spinner().with_message(format!(
        "area curves of {} branches for the plot",
        scene.branches.len()
    ));
    progress.enable_steady_tick(Duration::from_millis(100));
    let explorer = Explorer::new(&super::scene_name(args.file.as_deref()), scene, field);
    progress.finish_and_clear();
    let mut explorer = explorer.map_err(|e| anyhow!(e))?;
    if let Some(scale) = args.render_scale {
        explorer.scale.scale = scale;
    }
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
            record,
            colour_by_area: args.colour == ColourArg::Area,
        },
    )?;
    if let Some(ending) = ending {
        println!("{}", serde_json::to_string(&ending)?);
    }
    Ok(())
}

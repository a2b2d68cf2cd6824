//! `angioscope record FILE [--route tour|branch:N|from:A,to:B] [--speed MM_S] [--fps N]
//! [--size WxH] [--duration S] [--overlay] [--colour plain|area] [--march hinted|exact]
//! [--path-in PATH.csv] -o OUT`

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use angioscope::io::files::{Output, check_outputs};
use angioscope::navigation::Skeleton;
use angioscope::record::{
    FlightOptions, OutputKind, PathSample, RecordOptions, RecordScene, RouteSpec, flight,
    path_csv_location, read_path, record, resample,
};
use angioscope::render::Gpu;
use anyhow::{Result, anyhow};

use super::parse::parse_size;
use super::render::{ColourArg, MarchArg};

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// The route the autopilot flies: `tour` (every branch, out and back), `branch:N` (one
    /// branch, start to end) or `from:A,to:B` (A, B branch names or indices, optionally
    /// `BRANCH@S` with s in mm).
    #[arg(long, default_value = "tour", conflicts_with = "path_in")]
    route: RouteSpec,
    /// The autopilot's speed, mm/s.
    #[arg(
        long,
        value_name = "MM_S",
        default_value_t = 10.0,
        conflicts_with = "path_in"
    )]
    speed: f64,
    /// Frames per second.
    #[arg(long, value_name = "N", default_value_t = 30.0)]
    fps: f64,
    /// Frame size, pixels.
    #[arg(long, value_name = "WxH", value_parser = parse_size, default_value = "1280x720")]
    size: (u32, u32),
    /// Record only the first S seconds of the flight.
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Draw the branch, s, area, local % stenosis and the branch's area plot into the frames.
    #[arg(long)]
    overlay: bool,
    /// The wall's colour, as `render --colour`.
    #[arg(long, value_enum, default_value = "plain")]
    colour: ColourArg,
    /// How rays are marched, as `render --march`.
    #[arg(long, value_enum, default_value = "hinted")]
    march: MarchArg,
    /// Replay a camera path (CSV, as recordings and the viewer write) instead of flying a
    /// route; it is resampled at --fps.
    #[arg(long, value_name = "PATH.csv")]
    path_in: Option<PathBuf>,
    /// OUT.mp4 or OUT.webm (encoded by ffmpeg), or a directory for numbered PNG frames. The
    /// camera path goes to OUT.csv beside a video, OUT/path.csv in a directory.
    #[arg(short, long, value_name = "OUT")]
    output: PathBuf,
}

pub fn run(args: Args) -> Result<()> {
    let kind = OutputKind::of(&args.output)?;
    let path_csv = path_csv_location(&args.output, kind);
    let mut inputs: Vec<&Path> = vec![&args.file];
    inputs.extend(args.path_in.as_deref());
    // A frames directory that does not exist yet is made, with its folders, and holds no input.
    let mut outputs = Vec::new();
    if kind.is_video() {
        outputs.push(Output {
            flag: "-o",
            path: &args.output,
            extensions: &["mp4", "webm"],
        });
    }
    if kind.is_video() || args.output.is_dir() {
        outputs.push(Output {
            flag: "the camera path",
            path: &path_csv,
            extensions: &["csv"],
        });
    }
    check_outputs(&inputs, &outputs)?;
    let (scene, field) = super::open(Some(&args.file))?;
    let skeleton = Skeleton::new(&scene);
    let samples = match &args.path_in {
        Some(path) => replayed(path, &skeleton, args.fps, args.duration)?,
        None => {
            let route = args
                .route
                .route(&skeleton)
                .map_err(|e| anyhow!("{}: {e}", args.file.display()))?;
            let options = FlightOptions {
                speed: args.speed,
                fps: args.fps,
                duration: args.duration,
            };
            flight(&field, &skeleton, route, &options)
                .map_err(|e| anyhow!("{}: {e}", args.file.display()))?
        }
    };
    let outside = samples
        .iter()
        .filter(|s| field.value(s.pose.position) <= 0.0)
        .count();
    if outside > 0 {
        eprintln!(
            "warning: {outside} of {} frames have the camera outside the lumen (F <= 0)",
            samples.len()
        );
    }
    let gpu = Gpu::headless()?;
    let bar = indicatif::ProgressBar::new(samples.len() as u64).with_style(
        indicatif::ProgressStyle::with_template(
            "{msg} {wide_bar} {pos}/{len} frames, {per_sec}, {eta} left",
        )?,
    );
    bar.set_message(format!("recording on {}", gpu.name()));
    bar.enable_steady_tick(Duration::from_millis(250));
    // Ctrl-C stops the recording between frames, so that what it staged is removed and the
    // previous output stays as it was.
    let interrupted = Arc::new(AtomicBool::new(false));
    let flag = interrupted.clone();
    if let Err(e) = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed)) {
        eprintln!("warning: Ctrl-C will not clean up ({e})");
    }
    let started = Instant::now();
    let options = RecordOptions {
        width: args.size.0,
        height: args.size.1,
        fps: args.fps,
        overlay: args.overlay,
        wall_colour: args.colour.wall_colour(),
        hinted: args.march.hinted(),
    };
    let recorded = record(
        &gpu,
        &RecordScene {
            scene: &scene,
            field: &field,
            skeleton: &skeleton,
        },
        &samples,
        &options,
        &args.output,
        &mut |done, _| {
            bar.set_position(done);
            !interrupted.load(Ordering::Relaxed)
        },
    );
    bar.finish_and_clear();
    let recorded = recorded?;
    let seconds = started.elapsed().as_secs_f64();
    eprintln!(
        "{}: {} frames ({:.1} s of video at {} fps, {}x{}) in {:.1} s, {:.2} frames/s on {}; \
         camera path in {}",
        recorded.output.display(),
        recorded.frames,
        recorded.seconds,
        args.fps,
        args.size.0,
        args.size.1,
        seconds,
        recorded.frames as f64 / seconds,
        gpu.name(),
        recorded.path_csv.display()
    );
    Ok(())
}

/// The camera path in `path`, resampled at `fps` and cut at `duration`.
fn replayed(
    path: &Path,
    skeleton: &Skeleton,
    fps: f64,
    duration: Option<f64>,
) -> Result<Vec<PathSample>> {
    if !(fps.is_finite() && (1.0..=240.0).contains(&fps)) {
        return Err(anyhow!("the frame rate must be 1 to 240 fps, not {fps}"));
    }
    let mut samples = resample(&read_path(path, skeleton)?, fps);
    if let Some(d) = duration {
        samples.truncate(((d * fps).round() as usize).max(1));
    }
    Ok(samples)
}

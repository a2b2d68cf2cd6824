//! Recordings: fly-throughs rendered headless, frame by frame at fixed simulated time steps,
//! to a video or PNG frames, with the camera path beside them.
//!
//! - [`mod@flight`]: the route ([`RouteSpec`]) and the autopilot flying it into a camera path.
//! - [`path`]: the camera path ([`PathSample`]), its CSV form, its resampling at a fixed rate
//!   (a path recorded in the viewer, at the viewer's uneven frame times, replays that way).
//! - [`overlay`]: the branch, s, area, % stenosis and area plot drawn into the frames.
//! - [`output`]: ffmpeg for MP4 and WebM, numbered PNGs for a directory.
//!
//! [`record`] renders a camera path. The same scene, path, options and adapter give
//! byte-identical frames: the flight is simulated at 1 / fps steps, the inside view and the
//! overlay are pure functions of the pose and the frame's facts.

pub mod flight;
pub mod output;
pub mod overlay;
pub mod path;

pub use flight::{FlightOptions, MAX_FRAMES, RouteSpec, flight};
pub use output::{Output, OutputKind, frame_name, path_csv_location};
pub use overlay::{Overlay, OverlayFacts};
pub use path::{PathError, PathSample, parse_path, path_csv, read_path, resample};

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use rayon::prelude::*;

use crate::analysis::BranchProfile;
use crate::field::VesselField;
use crate::navigation::Skeleton;
use crate::render::{Gpu, Marching, Renderer, Shot, Targets, WallColour, area_tint, read_texture};
use crate::scene::Scene;

/// How frames are rendered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordOptions {
    pub width: u32,
    pub height: u32,
    /// Frames per second of the video (the path is already sampled at this rate).
    pub fps: f64,
    pub overlay: bool,
    /// The wall's colour; by area, every branch's profile is computed first.
    pub wall_colour: WallColour,
    /// Start each ray at its hint ([`Marching::hinted`]); off, the exact march.
    pub hinted: bool,
}

/// What a finished recording wrote.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Recorded {
    pub frames: u64,
    pub output: PathBuf,
    pub path_csv: PathBuf,
    /// The video's length, s.
    pub seconds: f64,
}

/// A scene as a recording needs it.
pub struct RecordScene<'a> {
    pub scene: &'a Scene,
    pub field: &'a VesselField,
    pub skeleton: &'a Skeleton,
}

/// Renders `samples` (one a frame) to `output` ([`OutputKind::of`] its extension) and writes
/// the camera path as CSV ([`path_csv_location`]). `progress(done, total)` is called after
/// every frame; returning false cancels the recording, which then leaves nothing written.
pub fn record(
    gpu: &Gpu,
    scene: &RecordScene<'_>,
    samples: &[PathSample],
    options: &RecordOptions,
    output: &Path,
    progress: &mut dyn FnMut(u64, u64) -> bool,
) -> Result<Recorded> {
    if samples.is_empty() {
        bail!("the camera path has no frames");
    }
    let (width, height) = (options.width, options.height);
    let mut out = Output::open(output, width, height, options.fps)?;
    let csv_location = path_csv_location(output, out.kind());
    let mut renderer = Renderer::new(gpu, scene.field, scene.scene)?;
    let targets = gpu.checked("allocate the frame", || Targets::new(gpu, width, height))?;
    let mut overlay = options.overlay.then(|| Overlay::new(gpu));
    let branches = scene.scene.branches.len();
    let mut wanted: Vec<usize> = match options.wall_colour {
        WallColour::Area => (0..branches).collect(),
        WallColour::Plain if options.overlay => samples
            .iter()
            .filter_map(|s| s.place.map(|p| p.branch))
            .collect(),
        WallColour::Plain => Vec::new(),
    };
    wanted.sort_unstable();
    wanted.dedup();
    let profiles = profiles_of(scene, wanted);
    if options.wall_colour == WallColour::Area {
        let all: Vec<Option<BranchProfile>> =
            (0..branches).map(|b| profiles.get(&b).cloned()).collect();
        renderer.set_tint(gpu, &area_tint(scene.scene, scene.field, &all));
    }
    let total = samples.len() as u64;
    for (done, sample) in samples.iter().enumerate() {
        let marching = Marching {
            hinted: options.hinted,
            wall_colour: options.wall_colour,
            ..Marching::default()
        };
        let shot = Shot::inside(sample.pose.camera(), width, height, marching);
        renderer.draw(gpu, &shot, &targets)?;
        if let Some(overlay) = &mut overlay {
            let place = sample.place;
            let profile = place.and_then(|p| profiles.get(&p.branch));
            let s = place.map_or(f64::NAN, |p| p.s);
            let facts = OverlayFacts {
                branch: place
                    .and_then(|p| scene.skeleton.branch(p.branch))
                    .map_or("off the skeleton", |b| b.name.as_str()),
                s,
                area: profile.and_then(|p| p.area_at(s)),
                stenosis: profile.and_then(|p| p.local_stenosis(s)),
                profile,
            };
            overlay.draw(gpu, targets.colour(), &facts)?;
        }
        out.push(read_texture(gpu, targets.colour())?)?;
        if !progress(done as u64 + 1, total) {
            bail!("the recording was cancelled");
        }
    }
    let frames = out.finish()?;
    crate::io::files::write_atomically(&csv_location, path_csv(samples, scene.skeleton).as_bytes())
        .with_context(|| format!("cannot write {}", csv_location.display()))?;
    Ok(Recorded {
        frames,
        output: output.to_path_buf(),
        path_csv: csv_location,
        seconds: frames as f64 / options.fps,
    })
}

/// The profiles of `branches`, computed in parallel.
fn profiles_of(scene: &RecordScene<'_>, branches: Vec<usize>) -> BTreeMap<usize, BranchProfile> {
    branches
        .into_par_iter()
        .filter_map(|b| Some((b, BranchProfile::new(scene.field, scene.scene, b)?)))
        .collect()
}

//! Recording from the explorer: the record button (F9) captures the camera path of the
//! flight the user is watching, and "record this route" (F8) the autopilot's route flown
//! from its start; either way the frames are rendered headless, at full quality and a fixed
//! frame rate, by [`crate::record::record`] on a worker thread with its own GPU device, while
//! the explorer goes on. The outputs are those of `angioscope record`: a video or PNG
//! frames, and the camera path as CSV (which `record --path-in` replays to the same frames).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Sender, channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use crate::field::VesselField;
use crate::navigation::{Route, Skeleton};
use crate::record::{
    FlightOptions, OutputKind, PathSample, RecordOptions, RecordScene, Recorded, flight, record,
    resample,
};
use crate::render::{Gpu, WallColour};
use crate::scene::Scene;

/// How the explorer's recordings are made; the panel edits it.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordSettings {
    pub kind: OutputKind,
    pub size: (u32, u32),
    pub fps: f64,
    pub overlay: bool,
    /// Walls coloured by lumen area ([`WallColour::Area`]).
    pub colour_by_area: bool,
    /// Recordings are written here as `SCENE-recording-N.mp4` (or `.webm`, or a directory).
    pub folder: PathBuf,
}

impl Default for RecordSettings {
    fn default() -> RecordSettings {
        RecordSettings {
            kind: OutputKind::Mp4,
            size: (1280, 720),
            fps: 30.0,
            overlay: true,
            colour_by_area: false,
            folder: PathBuf::from("."),
        }
    }
}

/// A recording queued or running on the worker, as the panel shows it.
#[derive(Clone, Debug)]
pub struct Job {
    pub label: String,
    pub output: PathBuf,
    pub progress: Arc<JobProgress>,
}

/// A job's frames done and total (0 until its flight is planned), and how it ended.
#[derive(Debug, Default)]
pub struct JobProgress {
    pub done: AtomicU64,
    pub total: AtomicU64,
    pub cancel: AtomicBool,
    pub result: Mutex<Option<Result<Recorded, String>>>,
}

impl JobProgress {
    pub fn finished(&self) -> bool {
        self.result.lock().is_ok_and(|r| r.is_some())
    }
}

/// What a job records: a camera path already flown, or a route to fly.
enum Source {
    Path(Vec<PathSample>),
    Route { route: Route, speed: f64 },
}

struct Task {
    scene: Scene,
    field: VesselField,
    skeleton: Skeleton,
    source: Source,
    settings: RecordSettings,
    output: PathBuf,
    progress: Arc<JobProgress>,
}

/// The camera path being captured: samples at the explorer's frame times.
#[derive(Clone, Debug, Default)]
pub struct LivePath {
    pub started: f64,
    pub samples: Vec<PathSample>,
}

/// The explorer's recordings: the live capture and the jobs.
pub struct Recorder {
    pub settings: RecordSettings,
    pub live: Option<LivePath>,
    pub jobs: Vec<Job>,
    queue: Option<Sender<Task>>,
    worker: Option<JoinHandle<()>>,
    /// Recordings started in this session, for naming.
    count: u32,
}

impl Recorder {
    pub fn new(settings: RecordSettings) -> Recorder {
        Recorder {
            settings,
            live: None,
            jobs: Vec::new(),
            queue: None,
            worker: None,
            count: 0,
        }
    }

    /// Starts capturing the camera path at `clock` (the explorer's seconds).
    pub fn start(&mut self, clock: f64) {
        self.live = Some(LivePath {
            started: clock,
            samples: Vec::new(),
        });
    }

    /// Adds this frame's camera to the capture, if one is running.
    pub fn capture(&mut self, clock: f64, sample: PathSample) {
        if let Some(live) = &mut self.live {
            let time = clock - live.started;
            if live.samples.last().is_none_or(|s| time > s.time) {
                live.samples.push(PathSample {
                    frame: live.samples.len() as u64,
                    time,
                    ..sample
                });
            }
        }
    }

    /// Ends the capture and queues its recording (resampled at the settings' frame rate).
    /// Returns what to tell the user.
    pub fn stop(&mut self, scene: &Scene, field: &VesselField, skeleton: &Skeleton) -> String {
        let Some(live) = self.live.take() else {
            return "not recording".into();
        };
        let samples = resample(&live.samples, self.settings.fps);
        if samples.len() < 2 {
            return "the recording was too short: nothing to render".into();
        }
        let seconds = live.samples.last().map_or(0.0, |s| s.time);
        self.queue(
            scene,
            field,
            skeleton,
            Source::Path(samples),
            format!("{seconds:.1} s flight"),
        )
    }

    /// Queues a recording of `route` flown from its start at `speed`. Returns what to tell
    /// the user.
    pub fn record_route(
        &mut self,
        scene: &Scene,
        field: &VesselField,
        skeleton: &Skeleton,
        route: Route,
        speed: f64,
    ) -> String {
        let label = format!("route of {:.0} mm", route.length());
        self.queue(
            scene,
            field,
            skeleton,
            Source::Route { route, speed },
            label,
        )
    }

    fn queue(
        &mut self,
        scene: &Scene,
        field: &VesselField,
        skeleton: &Skeleton,
        source: Source,
        label: String,
    ) -> String {
        let output = self.next_output(&scene.name);
        let progress = Arc::new(JobProgress::default());
        let task = Task {
            scene: scene.clone(),
            field: field.clone(),
            skeleton: skeleton.clone(),
            source,
            settings: self.settings.clone(),
            output: output.clone(),
            progress: progress.clone(),
        };
        let sender = self.queue.get_or_insert_with(|| {
            let (sender, receiver) = channel::<Task>();
            self.worker = Some(std::thread::spawn(move || {
                let mut gpu = None;
                for task in receiver {
                    run(task, &mut gpu);
                }
            }));
            sender
        });
        let message = format!(
            "queued the recording of the {label} to {}",
            output.display()
        );
        if sender.send(task).is_err() {
            return "the recording worker has stopped: cannot record".into();
        }
        self.jobs.push(Job {
            label,
            output,
            progress,
        });
        message
    }

    /// `FOLDER/SCENE-recording-N.EXT` for the first N not yet used.
    fn next_output(&mut self, scene: &str) -> PathBuf {
        let stem: String = scene
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let extension = match self.settings.kind {
            OutputKind::Mp4 => ".mp4",
            OutputKind::Webm => ".webm",
            OutputKind::Frames => "",
        };
        loop {
            self.count += 1;
            let path = self
                .settings
                .folder
                .join(format!("{stem}-recording-{}{extension}", self.count));
            let taken = path.exists() || self.jobs.iter().any(|j| j.output == path);
            if !taken {
                return path;
            }
        }
    }

    /// Jobs not finished yet.
    pub fn pending(&self) -> usize {
        self.jobs.iter().filter(|j| !j.progress.finished()).count()
    }

    /// Waits for every queued job, calling `progress(done, total)` of the unfinished ones
    /// about every 100 ms; returns each job's output or error.
    pub fn finish(
        mut self,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Vec<(PathBuf, Result<Recorded, String>)> {
        self.queue = None;
        if let Some(worker) = self.worker.take() {
            while !worker.is_finished() {
                let (done, total) = self.jobs.iter().fold((0, 0), |(d, t), j| {
                    (
                        d + j.progress.done.load(Ordering::Relaxed),
                        t + j.progress.total.load(Ordering::Relaxed),
                    )
                });
                progress(done, total);
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            // The worker's panics are caught per job: joining it cannot fail but for a bug.
            let _ = worker.join();
        }
        self.jobs
            .iter()
            .map(|j| {
                let result = j
                    .progress
                    .result
                    .lock()
                    .ok()
                    .and_then(|mut r| r.take())
                    .unwrap_or_else(|| Err("the recording did not run".into()));
                (j.output.clone(), result)
            })
            .collect()
    }
}

/// Runs one task on the worker, its GPU made on the first task and kept.
fn run(task: Task, gpu: &mut Option<Gpu>) {
    let progress = task.progress.clone();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| render(task, gpu)))
        .unwrap_or_else(|_| Err("the recording failed (a bug: it panicked)".into()));
    if let Ok(mut slot) = progress.result.lock() {
        *slot = Some(result);
    }
}

fn render(task: Task, gpu: &mut Option<Gpu>) -> Result<Recorded, String> {
    let Task {
        scene,
        field,
        skeleton,
        source,
        settings,
        output,
        progress,
    } = task;
    let samples = match source {
        Source::Path(samples) => samples,
        Source::Route { route, speed } => {
            let options = FlightOptions {
                speed,
                fps: settings.fps,
                duration: None,
            };
            flight(&field, &skeleton, route, &options)?
        }
    };
    progress
        .total
        .store(samples.len() as u64, Ordering::Relaxed);
    if gpu.is_none() {
        *gpu = Some(Gpu::headless().map_err(|e| e.to_string())?);
    }
    let Some(gpu) = gpu.as_ref() else {
        return Err("no GPU adapter for the recording".into());
    };
    let options = RecordOptions {
        width: settings.size.0,
        height: settings.size.1,
        fps: settings.fps,
        overlay: settings.overlay,
        wall_colour: if settings.colour_by_area {
            WallColour::Area
        } else {
            WallColour::Plain
        },
        hinted: true,
    };
    let scene = RecordScene {
        scene: &scene,
        field: &field,
        skeleton: &skeleton,
    };
    record(gpu, &scene, &samples, &options, &output, &mut |done, _| {
        progress.done.store(done, Ordering::Relaxed);
        !progress.cancel.load(Ordering::Relaxed)
    })
    .map_err(|e| format!("{e:#}"))
}

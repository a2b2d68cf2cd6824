//! Where a recording's frames go: a video (`.mp4`, H.264; `.webm`, VP9), piped as raw RGBA to
//! the `ffmpeg` program, or a directory of numbered PNG frames. Encoding and writing run on a
//! worker thread while the GPU renders the next frame.
//!
//! Nothing is half-written: a video is encoded into a hidden temporary file beside the
//! output and renamed over it when ffmpeg has finished; PNG frames go into a hidden
//! directory inside the output directory and are moved into place only when all are
//! written. A failed or interrupted recording leaves the previous output as it was.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use anyhow::{Context, Result, anyhow, bail};

use crate::io::png::encode_png;

/// What kind of output a path names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutputKind {
    /// A directory of `frame-00000.png`, ...
    Frames,
    Mp4,
    Webm,
}

impl OutputKind {
    /// By the path's extension: `.mp4`, `.webm`, none (or an existing directory) for frames.
    pub fn of(path: &Path) -> Result<OutputKind> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match extension.as_deref() {
            Some("mp4") => Ok(OutputKind::Mp4),
            Some("webm") => Ok(OutputKind::Webm),
            _ if path.is_dir() => Ok(OutputKind::Frames),
            None => Ok(OutputKind::Frames),
            Some(other) => bail!(
                "{}: cannot record to .{other}: give a .mp4 or .webm file, or a directory for \
                 PNG frames",
                path.display()
            ),
        }
    }

    pub fn is_video(self) -> bool {
        self != OutputKind::Frames
    }
}

/// The file name of frame `index` in a frames directory.
pub fn frame_name(index: u64) -> String {
    format!("frame-{index:05}.png")
}

/// Where the camera path of a recording to `output` goes: beside a video, with the extension
/// `.csv`; inside a frames directory, as `path.csv`.
pub fn path_csv_location(output: &Path, kind: OutputKind) -> PathBuf {
    match kind {
        OutputKind::Frames => output.join("path.csv"),
        OutputKind::Mp4 | OutputKind::Webm => output.with_extension("csv"),
    }
}

/// A recording's frames on their way out.
pub struct Output {
    kind: OutputKind,
    target: PathBuf,
    /// The hidden file or directory written into until [`Output::finish`].
    staging: PathBuf,
    frames: u64,
    sender: Option<SyncSender<Vec<u8>>>,
    worker: Option<JoinHandle<Result<()>>>,
    ffmpeg: Option<Child>,
    stderr: Option<JoinHandle<String>>,
}

impl Output {
    /// Opens `target` for frames of `width` x `height` at `fps`. A video needs ffmpeg on the
    /// PATH and an even width and height (H.264 and VP9 in 4:2:0); a frames directory may be
    /// new, empty, or hold an earlier recording's frames (which the new ones replace).
    pub fn open(target: &Path, width: u32, height: u32, fps: f64) -> Result<Output> {
        let kind = OutputKind::of(target)?;
        let staging = if kind.is_video() {
            crate::io::files::temporary_path(target)
        } else {
            target.join(format!(".recording-{}", std::process::id()))
        };
        let mut output = Output {
            kind,
            target: target.to_path_buf(),
            staging: staging.clone(),
            frames: 0,
            sender: None,
            worker: None,
            ffmpeg: None,
            stderr: None,
        };
        let (sender, receiver) = sync_channel::<Vec<u8>>(2);
        let worker = if kind.is_video() {
            if !width.is_multiple_of(2) || !height.is_multiple_of(2) {
                bail!(
                    "{}: {width}x{height}: MP4 and WebM video need an even width and height",
                    target.display()
                );
            }
            let mut child = spawn_ffmpeg(kind, &staging, width, height, fps)?;
            let stdin = child.stdin.take().context("ffmpeg has no input pipe")?;
            let mut stderr = child.stderr.take().context("ffmpeg has no error pipe")?;
            output.stderr = Some(std::thread::spawn(move || {
                let mut text = String::new();
                // What ffmpeg said is only read to report its failure; losing it loses no data.
                let _ = std::io::Read::read_to_string(&mut stderr, &mut text);
                text
            }));
            output.ffmpeg = Some(child);
            std::thread::spawn(move || pipe_frames(receiver, stdin))
        } else {
            prepare_frames_directory(target)?;
            std::fs::create_dir(&staging)
                .with_context(|| format!("cannot create {}", staging.display()))?;
            let (w, h) = (width, height);
            std::thread::spawn(move || write_frames(receiver, &staging, w, h))
        };
        output.sender = Some(sender);
        output.worker = Some(worker);
        Ok(output)
    }

    pub fn kind(&self) -> OutputKind {
        self.kind
    }

    /// Queues one frame (RGBA8, rows top to bottom).
    pub fn push(&mut self, rgba: Vec<u8>) -> Result<()> {
        let sent = self.sender.as_ref().map(|s| s.send(rgba));
        if sent.is_none_or(|r| r.is_err()) {
            // The worker stopped early: its error says why.
            return Err(self.stop_worker().err().unwrap_or_else(|| {
                anyhow!("the frame writer for {} stopped", self.target.display())
            }));
        }
        self.frames += 1;
        Ok(())
    }

    /// Writes out the frames queued, then moves the output into place. Returns the frame
    /// count.
    pub fn finish(mut self) -> Result<u64> {
        self.stop_worker()?;
        if let Some(mut child) = self.ffmpeg.take() {
            let status = child.wait().context("ffmpeg did not finish")?;
            let said = self
                .stderr
                .take()
                .and_then(|h| h.join().ok())
                .unwrap_or_default();
            if !status.success() {
                bail!(
                    "ffmpeg failed ({status}) writing {}: {}",
                    self.target.display(),
                    said.trim()
                );
            }
            crate::io::files::commit(&self.staging, &self.target)
                .with_context(|| format!("cannot move the video to {}", self.target.display()))?;
        } else {
            move_frames(&self.staging, &self.target, self.frames)?;
        }
        Ok(self.frames)
    }

    fn stop_worker(&mut self) -> Result<()> {
        self.sender = None;
        match self.worker.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(anyhow!("the frame writer panicked")),
            None => Ok(()),
        }
    }
}

impl Drop for Output {
    /// An output dropped before [`Output::finish`] (an error, an interrupted recording)
    /// removes what it staged.
    fn drop(&mut self) {
        self.sender = None;
        if let Some(mut child) = self.ffmpeg.take() {
            // It may have exited already; either way it is gone afterwards.
            let _ = child.kill();
            let _ = child.wait();
        }
        if let Some(worker) = self.worker.take() {
            let _ = worker.join();
        }
        // Cleaning up a staging area that may not exist: nothing to report if it does not.
        let _ = std::fs::remove_file(&self.staging);
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}

fn spawn_ffmpeg(kind: OutputKind, to: &Path, width: u32, height: u32, fps: f64) -> Result<Child> {
    let size = format!("{width}x{height}");
    let rate = format!("{fps}");
    let mut command = Command::new("ffmpeg");
    command
        .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
        .args(["-f", "rawvideo", "-pix_fmt", "rgba", "-video_size", &size])
        .args(["-framerate", &rate, "-i", "pipe:0", "-an"]);
    match kind {
        OutputKind::Mp4 => command
            .args(["-c:v", "libx264", "-preset", "medium", "-crf", "18"])
            .args([
                "-pix_fmt",
                "yuv420p",
                "-movflags",
                "+faststart",
                "-f",
                "mp4",
            ]),
        _ => command
            .args([
                "-c:v",
                "libvpx-vp9",
                "-crf",
                "30",
                "-b:v",
                "0",
                "-row-mt",
                "1",
            ])
            .args(["-pix_fmt", "yuv420p", "-f", "webm"]),
    };
    // Its own process group: Ctrl-C at the terminal reaches angioscope, which stops the
    // recording and ends ffmpeg itself, rather than ffmpeg dying under a frame being written.
    #[cfg(unix)]
    std::os::unix::process::CommandExt::process_group(&mut command, 0);
    command
        .arg(to)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    command.spawn().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            anyhow!(
                "ffmpeg is not on the PATH: MP4 and WebM recordings are encoded by it. Install \
                 it (apt-get install ffmpeg; the README's setup.sh does), or record PNG frames \
                 into a directory (-o frames/)"
            )
        } else {
            anyhow!("cannot start ffmpeg: {e}")
        }
    })
}

fn pipe_frames(frames: Receiver<Vec<u8>>, mut stdin: ChildStdin) -> Result<()> {
    for rgba in frames {
        stdin
            .write_all(&rgba)
            .context("ffmpeg stopped reading frames")?;
    }
    Ok(())
}

fn write_frames(frames: Receiver<Vec<u8>>, dir: &Path, width: u32, height: u32) -> Result<()> {
    for (index, rgba) in frames.into_iter().enumerate() {
        let png = encode_png(width, height, &rgba)?;
        let path = dir.join(frame_name(index as u64));
        std::fs::write(&path, png).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Whether `name` is a file a recording writes into a frames directory.
fn is_recording_file(name: &str) -> bool {
    name == "path.csv"
        || (name.starts_with("frame-")
            && name.ends_with(".png")
            && name[6..name.len() - 4].bytes().all(|b| b.is_ascii_digit()))
}

/// Creates `dir` if needed; refuses a directory holding anything but a recording's files,
/// so that a recording never mixes its frames with other files.
fn prepare_frames_directory(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!("{} exists and is not a directory", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let entries =
        std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))?;
    for entry in entries {
        let name = entry?.file_name().to_string_lossy().into_owned();
        if !is_recording_file(&name) && !name.starts_with('.') {
            bail!(
                "{} holds '{name}', which is not a frame of a recording: record into a new or \
                 empty directory",
                dir.display()
            );
        }
    }
    Ok(())
}

/// Moves the `count` staged frames into `dir`, removes frames of an earlier, longer
/// recording beyond them, and removes the staging directory.
fn move_frames(staging: &Path, dir: &Path, count: u64) -> Result<()> {
    for index in 0..count {
        let name = frame_name(index);
        std::fs::rename(staging.join(&name), dir.join(&name))
            .with_context(|| format!("cannot move {name} into {}", dir.display()))?;
    }
    for entry in std::fs::read_dir(dir)? {
        let name = entry?.file_name().to_string_lossy().into_owned();
        let stale = name
            .strip_prefix("frame-")
            .and_then(|n| n.strip_suffix(".png"))
            .and_then(|n| n.parse::<u64>().ok())
            .is_some_and(|i| i >= count);
        if stale {
            std::fs::remove_file(dir.join(&name))?;
        }
    }
    std::fs::remove_dir(staging).with_context(|| format!("cannot remove {}", staging.display()))
}

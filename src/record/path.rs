//! The camera path of a recording: one [`PathSample`] per frame (or per viewer frame, at
//! uneven times), its CSV form, and its resampling at a fixed frame rate.
//!
//! CSV columns, one header row then one row a sample:
//! `frame,time,branch,s,x,y,z,forward_x,forward_y,forward_z,up_x,up_y,up_z`: the frame number
//! from 0, seconds from the first sample, the skeleton place (branch name and arc length s in
//! mm; both empty where the camera had none), the camera's position (world mm) and its
//! orientation as two unit vectors, the viewing direction and the image's up (right is
//! forward x up). Numbers are written in Rust's shortest round-trip form, so a path read back
//! is bit-for-bit the path written.

use std::path::Path;

use glam::{DQuat, DVec3};

use crate::navigation::{Place, Pose, Skeleton};

/// The camera at one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathSample {
    pub frame: u64,
    /// Seconds from the first sample.
    pub time: f64,
    pub place: Option<Place>,
    pub pose: Pose,
}

/// A malformed path file: where and what.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}:{column}: {message}")]
pub struct PathError {
    pub file: String,
    pub line: u64,
    pub column: u64,
    pub message: String,
}

const HEADER: [&str; 13] = [
    "frame",
    "time",
    "branch",
    "s",
    "x",
    "y",
    "z",
    "forward_x",
    "forward_y",
    "forward_z",
    "up_x",
    "up_y",
    "up_z",
];

/// The CSV text of `samples` (see the module documentation); branches named from `skeleton`.
pub fn path_csv(samples: &[PathSample], skeleton: &Skeleton) -> String {
    let mut writer = csv::Writer::from_writer(Vec::new());
    // Writing into a Vec cannot fail: the csv writer's only errors are its sink's.
    let _ = writer.write_record(HEADER);
    for sample in samples {
        let (branch, s) = match sample.place {
            Some(place) => (
                skeleton
                    .branch(place.branch)
                    .map_or_else(|| place.branch.to_string(), |b| b.name.clone()),
                place.s.to_string(),
            ),
            None => (String::new(), String::new()),
        };
        let p = sample.pose;
        let mut row = vec![sample.frame.to_string(), sample.time.to_string(), branch, s];
        for v in [p.position, p.forward, p.up] {
            row.extend([v.x, v.y, v.z].map(|c| c.to_string()));
        }
        let _ = writer.write_record(&row);
    }
    writer
        .into_inner()
        .map(|bytes| String::from_utf8_lossy(&bytes).into_owned())
        .unwrap_or_default()
}

/// Parses a path file's `text` (`file` names it in errors). Branches are named as in
/// `skeleton` (a number is taken as a branch index). Times must be finite and increasing;
/// forward must be non-zero, and up is made orthogonal to it.
pub fn parse_path(
    text: &str,
    file: &str,
    skeleton: &Skeleton,
) -> Result<Vec<PathSample>, PathError> {
    let error = |line: u64, column: u64, message: String| PathError {
        file: file.into(),
        line,
        column,
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| error(1, 1, e.to_string()))?
        .clone();
    let column_of = |name: &str| -> Result<usize, PathError> {
        header.iter().position(|h| h == name).ok_or_else(|| {
            error(
                1,
                1,
                format!(
                    "no '{name}' column; a path has the columns {}",
                    HEADER.join(",")
                ),
            )
        })
    };
    let columns: Vec<usize> = HEADER
        .iter()
        .map(|h| column_of(h))
        .collect::<Result<_, _>>()?;
    let mut samples: Vec<PathSample> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            error(line, 1, e.to_string())
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |k: usize| -> (&str, u64) {
            let i = columns[k];
            (record.get(i).unwrap_or(""), column_number(&record, i))
        };
        let number = |k: usize| -> Result<f64, PathError> {
            let (text, column) = field(k);
            match text.parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                Ok(_) => Err(error(
                    line,
                    column,
                    format!("{} '{text}' is not finite", HEADER[k]),
                )),
                Err(_) => Err(error(
                    line,
                    column,
                    format!("{} '{text}' is not a number", HEADER[k]),
                )),
            }
        };
        let vector = |k: usize| -> Result<DVec3, PathError> {
            Ok(DVec3::new(number(k)?, number(k + 1)?, number(k + 2)?))
        };
        let (frame_text, frame_column) = field(0);
        let frame = frame_text.parse::<u64>().map_err(|_| {
            error(
                line,
                frame_column,
                format!("frame '{frame_text}' is not a whole number"),
            )
        })?;
        let time = number(1)?;
        if let Some(last) = samples.last()
            && time <= last.time
        {
            let (_, column) = field(1);
            return Err(error(
                line,
                column,
                format!(
                    "time {time} does not follow the previous row's {}: times must increase",
                    last.time
                ),
            ));
        }
        let place = match field(2) {
            ("", _) => None,
            (name, column) => {
                let branch = branch_index(skeleton, name).ok_or_else(|| {
                    error(line, column, format!("the scene has no branch '{name}'"))
                })?;
                Some(Place {
                    branch,
                    s: number(3)?,
                })
            }
        };
        let (position, forward, up) = (vector(4)?, vector(7)?, vector(10)?);
        let pose = as_written(position, forward, up)
            .or_else(|| Pose::new(position, forward, up))
            .ok_or_else(|| {
                error(
                    line,
                    field(7).1,
                    "the forward vector is zero: no viewing direction".into(),
                )
            })?;
        samples.push(PathSample {
            frame,
            time,
            place,
            pose,
        });
    }
    if samples.is_empty() {
        return Err(error(1, 1, "the path has no samples".into()));
    }
    Ok(samples)
}

/// The pose exactly as written when its frame is orthonormal to 1e-9 (as the project
/// writes them), so that a path read back renders the same frames bit for bit.
fn as_written(position: DVec3, forward: DVec3, up: DVec3) -> Option<Pose> {
    let unit = |v: DVec3| (v.length() - 1.0).abs() < 1e-9;
    (unit(forward) && unit(up) && forward.dot(up).abs() < 1e-9).then_some(Pose {
        position,
        forward,
        up,
    })
}

/// Reads and parses the path file at `path`.
pub fn read_path(path: &Path, skeleton: &Skeleton) -> Result<Vec<PathSample>, PathError> {
    let file = path.display().to_string();
    let text = crate::io::files::read_text(path, 8).map_err(|e| PathError {
        file: file.clone(),
        line: 0,
        column: 0,
        message: format!("cannot read: {e}"),
    })?;
    parse_path(&text, &file, skeleton)
}

/// The branch named `name`, or numbered `name` when no branch has that name.
fn branch_index(skeleton: &Skeleton, name: &str) -> Option<usize> {
    skeleton
        .branches
        .iter()
        .position(|b| b.as_ref().is_some_and(|b| b.name == name))
        .or_else(|| {
            name.parse::<usize>()
                .ok()
                .filter(|&i| skeleton.branch(i).is_some())
        })
}

/// The 1-based column of field `i` of `record` on its line (fields are unquoted in paths the
/// project writes; a quoted field counts its quotes too).
fn column_number(record: &csv::StringRecord, i: usize) -> u64 {
    let before: usize = (0..i).map(|k| record.get(k).map_or(0, str::len) + 1).sum();
    before as u64 + 1
}

/// `samples` (at any increasing times) resampled at `fps` frames a second: frame k at time
/// t_0 + k / fps for every such time up to the last sample's. Positions interpolate
/// linearly, orientations by spherical interpolation, s linearly within one branch (the
/// earlier sample's place across a change of branch).
pub fn resample(samples: &[PathSample], fps: f64) -> Vec<PathSample> {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Vec::new();
    };
    if !(fps.is_finite() && fps > 0.0) {
        return Vec::new();
    }
    let span = last.time - first.time;
    let count = (span * fps + 1e-9).floor() as u64 + 1;
    let mut j = 0;
    (0..count)
        .map(|k| {
            let time = k as f64 / fps;
            let t = first.time + time;
            while j + 1 < samples.len() - 1 && samples[j + 1].time <= t {
                j += 1;
            }
            let (a, b) = (samples[j], samples[(j + 1).min(samples.len() - 1)]);
            let u = if b.time > a.time {
                ((t - a.time) / (b.time - a.time)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let place = match (a.place, b.place) {
                (Some(pa), Some(pb)) if pa.branch == pb.branch => Some(Place {
                    branch: pa.branch,
                    s: pa.s + (pb.s - pa.s) * u,
                }),
                _ => a.place,
            };
            PathSample {
                frame: k,
                time,
                place,
                pose: interpolate(&a.pose, &b.pose, u),
            }
        })
        .collect()
}

/// The pose a fraction `u` of the way from `a` to `b`: `a` itself at 0 and `b` at 1, so a
/// path resampled at its own rate is the path.
fn interpolate(a: &Pose, b: &Pose, u: f64) -> Pose {
    if u <= 0.0 {
        return *a;
    }
    if u >= 1.0 {
        return *b;
    }
    let position = a.position.lerp(b.position, u);
    let rotation = orientation(a).slerp(orientation(b), u);
    Pose::new(position, rotation * DVec3::NEG_Z, rotation * DVec3::Y).unwrap_or(*a)
}

/// The rotation taking the camera's canonical frame (looking along -z, y up) to `pose`'s.
fn orientation(pose: &Pose) -> DQuat {
    let back = -pose.forward;
    DQuat::from_mat3(&glam::DMat3::from_cols(pose.right(), pose.up, back))
}

//! The flight a recording shows: the route it takes ([`RouteSpec`]) and the autopilot flying
//! it frame by frame at a fixed simulated time step ([`flight`]), exactly as the explorer's
//! autopilot flies (the same [`Navigator`], collision included), so that the same scene and
//! arguments give the same camera path on every machine.

use crate::field::VesselField;
use crate::navigation::{MARGIN, Navigator, Phase, Place, Pose, Route, RouteKind, Skeleton};

use super::path::PathSample;

/// The most frames one recording may have (over an hour at 240 fps).
pub const MAX_FRAMES: u64 = 1_000_000;
/// A flight whose autopilot makes no progress along its route for this long (simulated
/// seconds) is stuck, and is an error rather than a recording of a still camera.
const STUCK_SECONDS: f64 = 10.0;

/// Which route to fly, as `--route` spells it.
#[derive(Clone, Debug, PartialEq)]
pub enum RouteSpec {
    /// `tour`: every branch, depth first, out and back ([`Route::tour`]).
    Tour,
    /// `branch:N`: branch N (a name or an index) from its start to its end.
    Branch(String),
    /// `from:A,to:B`: from place A to place B through the tree, each `BRANCH` (A's start,
    /// B's end) or `BRANCH@S` (s mm along it).
    Between(String, String),
}

impl std::str::FromStr for RouteSpec {
    type Err = String;

    fn from_str(text: &str) -> Result<RouteSpec, String> {
        let text = text.trim();
        if text == "tour" {
            return Ok(RouteSpec::Tour);
        }
        if let Some(branch) = text.strip_prefix("branch:") {
            return Ok(RouteSpec::Branch(branch.trim().into()));
        }
        if let Some(rest) = text.strip_prefix("from:")
            && let Some((from, to)) = rest.split_once(",to:")
        {
            return Ok(RouteSpec::Between(from.trim().into(), to.trim().into()));
        }
        Err(format!(
            "'{text}' is not a route: expected tour, branch:N or from:A,to:B (N, A, B branch \
             names or indices; A and B may be BRANCH@S with s in mm)"
        ))
    }
}

impl RouteSpec {
    /// The route on `skeleton`, or what is wrong (a branch that does not exist, places in
    /// different trees).
    pub fn route(&self, skeleton: &Skeleton) -> Result<Route, String> {
        let route = match self {
            RouteSpec::Tour => Route::tour(skeleton).ok_or("the scene has no branches to tour")?,
            RouteSpec::Branch(name) => {
                let branch = find_branch(skeleton, name)?;
                let length = skeleton
                    .branch(branch)
                    .map_or(0.0, |b| b.centerline.length());
                Route::between(
                    skeleton,
                    Place { branch, s: 0.0 },
                    Place { branch, s: length },
                )
                .ok_or_else(|| format!("branch '{name}' has no route"))?
            }
            RouteSpec::Between(from, to) => {
                let a = parse_place(skeleton, from, false)?;
                let b = parse_place(skeleton, to, true)?;
                Route::between(skeleton, a, b).ok_or_else(|| {
                    format!("no route from '{from}' to '{to}': they are in different trees")
                })?
            }
        };
        if route.is_empty() {
            return Err("the route is empty".into());
        }
        Ok(route)
    }
}

/// The branch named `name`, else numbered `name`; the error lists the names.
pub fn find_branch(skeleton: &Skeleton, name: &str) -> Result<usize, String> {
    let named = skeleton
        .branches
        .iter()
        .position(|b| b.as_ref().is_some_and(|b| b.name == name));
    named
        .or_else(|| {
            name.parse::<usize>()
                .ok()
                .filter(|&i| skeleton.branch(i).is_some())
        })
        .ok_or_else(|| {
            let names: Vec<String> = skeleton
                .branches
                .iter()
                .enumerate()
                .filter_map(|(i, b)| b.as_ref().map(|b| format!("{i} {}", b.name)))
                .collect();
            format!(
                "the scene has no branch '{name}'; its branches are: {}",
                names.join(", ")
            )
        })
}

/// `BRANCH` (its start, or its end when `end`) or `BRANCH@S`.
fn parse_place(skeleton: &Skeleton, text: &str, end: bool) -> Result<Place, String> {
    let (name, s) = match text.rsplit_once('@') {
        Some((name, s)) => {
            let s: f64 = s
                .trim()
                .parse()
                .map_err(|_| format!("'{s}' in '{text}' is not an arc length in mm"))?;
            if !s.is_finite() {
                return Err(format!("'{text}': the arc length is not finite"));
            }
            (name.trim(), Some(s))
        }
        None => (text, None),
    };
    let branch = find_branch(skeleton, name)?;
    let length = skeleton
        .branch(branch)
        .map_or(0.0, |b| b.centerline.length());
    let s = s.unwrap_or(if end { length } else { 0.0 });
    if !(0.0..=length).contains(&s) {
        return Err(format!(
            "'{text}': s = {s} mm is outside branch '{name}' (0 to {length:.2} mm)"
        ));
    }
    Ok(Place { branch, s })
}

/// How the autopilot flies a recording.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlightOptions {
    /// mm/s.
    pub speed: f64,
    /// Frames per second: the simulated time step is 1 / fps.
    pub fps: f64,
    /// Stop after this many seconds (the frames cover [0, duration)); `None` flies to the
    /// route's end.
    pub duration: Option<f64>,
}

/// The camera path of the autopilot flying `route` from its start, one sample every 1 / fps
/// simulated seconds: frame 0 at the route's first point with F above the navigator's margin,
/// looking along the route; the last where the autopilot arrives at the route's last such point
/// ([`Route::trimmed`]), or the last before `duration`. Errors for impossible options, a route with no point in the lumen, a flight
/// longer than [`MAX_FRAMES`], or an autopilot stuck against the wall.
pub fn flight(
    field: &VesselField,
    skeleton: &Skeleton,
    route: Route,
    options: &FlightOptions,
) -> Result<Vec<PathSample>, String> {
    let FlightOptions {
        speed,
        fps,
        duration,
    } = *options;
    if !(speed.is_finite() && speed > 0.0) {
        return Err(format!("the speed must be positive, not {speed} mm/s"));
    }
    if !(fps.is_finite() && (1.0..=240.0).contains(&fps)) {
        return Err(format!("the frame rate must be 1 to 240 fps, not {fps}"));
    }
    if let Some(d) = duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(format!("the duration must be positive, not {d} s"));
    }
    if duration.is_none() && route.length() / speed * fps > MAX_FRAMES as f64 {
        return Err(format!(
            "the flight of {:.0} mm at {speed} mm/s would take more than {MAX_FRAMES} frames at \
             {fps} fps: raise --speed or give --duration",
            route.length()
        ));
    }
    // A route may begin or end on an open end where the lumen's cap is within the margin:
    // the flight runs from its first point properly inside to its last.
    let route = route.trimmed(|p| field.value(p) > MARGIN);
    let start = route
        .points
        .first()
        .ok_or("no point of the route is inside the lumen")?;
    let heading = route
        .heading(0.0, 1.0, crate::navigation::autopilot::DEFAULT_LOOKAHEAD)
        .ok_or("the route has no direction")?;
    let up = if heading.cross(glam::DVec3::Z).length() > 1e-3 {
        glam::DVec3::Z
    } else {
        glam::DVec3::Y
    };
    let pose = Pose::new(start.position, heading, up).ok_or("the route's start is not finite")?;
    let (Some(mut navigator), None) = Navigator::new(field, skeleton, pose) else {
        return Err("cannot place the camera at the route's start".into());
    };
    navigator.speed = speed;
    navigator.start_route(field, route, RouteKind::Seek);
    if let Some(autopilot) = &mut navigator.autopilot {
        // The camera already faces the route's heading: no turn in place first.
        autopilot.phase = Phase::Flying;
    }
    let frame_limit = match duration {
        Some(d) => ((d * fps).round() as u64).clamp(1, MAX_FRAMES),
        None => MAX_FRAMES,
    };
    let dt = 1.0 / fps;
    let intents = Default::default();
    let mut samples = Vec::new();
    let mut progress = (0.0, 0.0);
    for frame in 0..frame_limit {
        let time = frame as f64 / fps;
        if frame > 0 {
            navigator.step(field, skeleton, &intents, dt);
        }
        samples.push(PathSample {
            frame,
            time,
            place: navigator.place(skeleton),
            pose: navigator.pose,
        });
        if navigator.arrived() {
            return Ok(samples);
        }
        let distance = navigator.autopilot.as_ref().map_or(0.0, |a| a.distance);
        if distance != progress.0 {
            progress = (distance, time);
        } else if time - progress.1 > STUCK_SECONDS {
            let p = navigator.pose.position;
            return Err(format!(
                "the autopilot is stuck at ({:.2}, {:.2}, {:.2}), {distance:.1} mm along the \
                 route: it made no progress for {STUCK_SECONDS} s",
                p.x, p.y, p.z
            ));
        }
    }
    if duration.is_none() {
        return Err(format!(
            "the flight would take more than {MAX_FRAMES} frames at {fps} fps: raise --speed or \
             give --duration"
        ));
    }
    Ok(samples)
}

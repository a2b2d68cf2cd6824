//! The autopilot: flies a [`Route`] at a set speed, the camera on the skeleton looking
//! [`Autopilot::lookahead`] mm ahead, turning with bounded angular velocity and carrying its
//! up vector by parallel transport (a rotation-minimising frame: no roll, no roll jumps). At a
//! stop (a sharp turn or reversal) it halts and turns in place before going on.

use super::pose::Pose;
use super::route::Route;

/// Default speed, mm/s.
pub const DEFAULT_SPEED: f64 = 10.0;
/// Default look-ahead, mm.
pub const DEFAULT_LOOKAHEAD: f64 = 5.0;
/// Highest angular velocity of the autopilot's camera, degrees per second.
pub const MAX_TURN_RATE: f64 = 90.0;
/// Below this angle (degrees) to its heading the turn rate falls linearly to zero, so turns
/// ease out instead of stopping abruptly.
const EASE_ANGLE: f64 = 20.0;
/// The camera moves towards the route point at up to this multiple of the speed, so it joins
/// the route from wherever it is and keeps up with it.
const CATCH_UP: f64 = 2.0;
/// Farther than this from the route point (mm), the camera is joining the route and the
/// flight waits for it.
const JOINED: f64 = 0.5;
/// A turn in place ends when the camera is this close to its heading, degrees.
const ALIGNED: f64 = 1.0;

/// What the autopilot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Flying,
    /// Halted at a stop, turning to the new heading.
    Turning,
    /// At the end of the route in the sense of travel.
    Arrived,
}

/// A flight along a route.
#[derive(Clone, Debug)]
pub struct Autopilot {
    pub route: Route,
    /// Distance flown along the route, mm.
    pub distance: f64,
    /// +1 along the route, -1 back along it.
    pub sense: f64,
    /// mm/s.
    pub speed: f64,
    pub lookahead: f64,
    pub paused: bool,
    pub phase: Phase,
}

impl Autopilot {
    /// A flight from the start of `route`, first turning to face its heading.
    pub fn new(route: Route) -> Autopilot {
        Autopilot::at(route, 0.0)
    }

    /// A flight from distance `distance` along `route`.
    pub fn at(route: Route, distance: f64) -> Autopilot {
        Autopilot {
            distance: distance.clamp(0.0, route.length()),
            route,
            sense: 1.0,
            speed: DEFAULT_SPEED,
            lookahead: DEFAULT_LOOKAHEAD,
            paused: false,
            phase: Phase::Turning,
        }
    }

    /// Turns back the way it came (turning in place first).
    pub fn reverse(&mut self) {
        self.sense = -self.sense;
        self.phase = Phase::Turning;
    }

    /// The point the camera should be at now.
    pub fn position(&self) -> glam::DVec3 {
        self.route.position(self.distance)
    }

    /// Advances the flight by `dt` seconds from `pose` (the camera's pose now) and returns
    /// where the camera should be and how it should look: moved towards `position()` by at
    /// most twice the speed times dt, and turned towards the heading by at most
    /// [`MAX_TURN_RATE`] dt. The flight waits while the camera is more than 0.5 mm from its
    /// route point (joining it, or held back by the wall).
    pub fn step(&mut self, pose: &Pose, dt: f64) -> Pose {
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        if self.paused || self.route.is_empty() {
            return *pose;
        }
        let target = self.position();
        let joining = pose.position.distance(target) > JOINED;
        if self.phase == Phase::Flying && !joining {
            let stop = self.route.next_stop(self.distance, self.sense);
            let travel = self.speed.max(0.0) * dt;
            if travel >= (stop - self.distance).abs() {
                self.distance = stop;
                let end = if self.sense > 0.0 {
                    self.route.length()
                } else {
                    0.0
                };
                self.phase = if stop == end {
                    Phase::Arrived
                } else {
                    Phase::Turning
                };
            } else {
                self.distance += self.sense * travel;
            }
        }
        let mut next = *pose;
        let reach = CATCH_UP * self.speed.max(0.0) * dt;
        next.position = pose.position + (self.position() - pose.position).clamp_length_max(reach);
        let Some(heading) = self
            .route
            .heading(self.distance, self.sense, self.lookahead)
        else {
            return next;
        };
        let angle = next.forward.angle_between(heading).to_degrees();
        let rate = MAX_TURN_RATE * (angle / EASE_ANGLE).min(1.0);
        next = next.turned_towards(heading, (rate * dt).to_radians());
        if self.phase == Phase::Turning
            && next.forward.angle_between(heading).to_degrees() < ALIGNED
        {
            self.phase = Phase::Flying;
        }
        next
    }
}

//! The camera's navigation: free six-degree-of-freedom flight, the autopilot, and guided mode
//! (the autopilot flies, the user looks around), all moved through [`move_camera`] so that
//! the camera's F stays above the margin whatever the input.

use glam::{DVec2, DVec3};

use super::autopilot::{Autopilot, Phase};
use super::collision::move_camera;
use super::pose::Pose;
use super::route::Route;
use super::skeleton::{Place, Skeleton};
use crate::field::VesselField;

/// The camera never reaches F <= this. F is about level h at the skeleton and 0 on the wall,
/// so this keeps the camera (and the raymarcher's origin) a few hundredths of a millimetre
/// off the wall in the phantoms' vessels.
pub const MARGIN: f64 = 0.05;
/// Default free-flight speed, mm/s.
pub const DEFAULT_SPEED: f64 = 10.0;
/// Speed limits, mm/s.
pub const SPEED_RANGE: (f64, f64) = (0.5, 200.0);
/// One scroll step multiplies the speed by this.
pub const SPEED_STEP: f64 = 1.25;
/// Shift multiplies the speed by this.
pub const FAST: f64 = 4.0;
/// Keyboard and stick turn rate at full deflection, degrees per second.
pub const TURN_RATE: f64 = 90.0;
/// In guided mode, the look offset starts easing back this long after the last look input, s.
const GUIDED_HOLD: f64 = 0.3;
/// ... and decays with this time constant, s.
const GUIDED_EASE: f64 = 0.4;

/// What the user asks for in one frame, device-independent (see `app::input` for how keys,
/// mouse and gamepad map onto it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Intents {
    /// Motion in the camera's frame: x right, y up, z forward, each in [-1, 1].
    pub motion: DVec3,
    /// Turn rates as fractions of [`TURN_RATE`]: x yaw (right), y pitch (up), z roll
    /// (clockwise), each in [-1, 1].
    pub turn: DVec3,
    /// Look by these angles this frame, radians: yaw (right), pitch (up). The mouse.
    pub look: DVec2,
    pub fast: bool,
    /// Speed steps: the speed is multiplied by [`SPEED_STEP`] to this power.
    pub speed_steps: f64,
    pub toggle_autopilot: bool,
    pub reverse: bool,
    pub pause: bool,
    /// -1 or +1: pick the previous or next option at the bifurcation ahead.
    pub pick: i32,
    pub recentre: bool,
}

/// Who moves the camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The user: six degrees of freedom at once.
    Free,
    /// The autopilot moves the camera along the skeleton; the user looks around, and the
    /// view eases back to the path when the user lets go.
    Guided,
    /// The autopilot moves and turns the camera.
    Autopilot,
}

/// What route the autopilot flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RouteKind {
    /// Onwards from where the camera is, taking the picked or larger branch at bifurcations.
    Ahead,
    /// Every branch, depth first, and back.
    Tour,
    /// To one place (a branch's start, a point clicked on the area plot).
    Seek,
}

/// The camera and how it is being moved.
#[derive(Clone, Debug)]
pub struct Navigator {
    pub mode: Mode,
    pub pose: Pose,
    /// Speed of free flight and of the autopilot, mm/s.
    pub speed: f64,
    pub margin: f64,
    pub autopilot: Option<Autopilot>,
    pub route_kind: RouteKind,
    /// The option picked for the bifurcation ahead (`Some(child)`, or `None` to stay on the
    /// branch); `None` for the default, the larger branch.
    pub pick: Option<Option<usize>>,
    /// Whether the last motion was stopped by the wall.
    pub blocked: bool,
    /// Guided mode: the camera's pose on the path before the user's look offset.
    path: Option<Pose>,
    /// Guided mode: the look offset (yaw, pitch), radians, and the time since the last look.
    offset: DVec2,
    idle: f64,
}

impl Navigator {
    /// A navigator in free flight at `start`. A start outside the lumen (F <= margin) or not
    /// finite is moved to the skeleton point nearest to it, looking along the skeleton, and a
    /// message says so; `None` when neither the start nor any skeleton point is in the lumen.
    pub fn new(
        field: &VesselField,
        skeleton: &Skeleton,
        start: Pose,
    ) -> (Option<Navigator>, Option<String>) {
        let mut nav = Navigator {
            mode: Mode::Free,
            pose: start,
            speed: DEFAULT_SPEED,
            margin: MARGIN,
            autopilot: None,
            route_kind: RouteKind::Ahead,
            pick: None,
            blocked: false,
            path: None,
            offset: DVec2::ZERO,
            idle: 0.0,
        };
        if field.value(start.position) > MARGIN {
            return (Some(nav), None);
        }
        if nav.recentre(field, skeleton) {
            let p = nav.pose.position;
            let message = format!(
                "the start camera ({:.2}, {:.2}, {:.2}) is outside the lumen (F = {:.3}); moved to \
                 the nearest skeleton point ({:.2}, {:.2}, {:.2})",
                start.position.x,
                start.position.y,
                start.position.z,
                field.value(start.position),
                p.x,
                p.y,
                p.z
            );
            return (Some(nav), Some(message));
        }
        let inside = skeleton.branches.iter().enumerate().find_map(|(i, b)| {
            let b = b.as_ref()?;
            let step = 0.25;
            (0..=(b.centerline.length() / step) as usize).find_map(|k| {
                let place = Place {
                    branch: i,
                    s: k as f64 * step,
                };
                let p = skeleton.point(place)?;
                (field.value(p) > MARGIN).then_some((p, skeleton.tangent(place)?))
            })
        });
        match inside.and_then(|(p, t)| Pose::new(p, t, start.up)) {
            Some(pose) => {
                nav.pose = pose;
                (Some(nav), Some("the start camera is outside the lumen; moved to the first skeleton point inside it".into()))
            }
            None => (
                None,
                Some(
                    "no point of the skeleton is inside the lumen: nowhere to put the camera"
                        .into(),
                ),
            ),
        }
    }

    /// The skeleton place the camera is at: the autopilot's route point when it flies, else
    /// the nearest skeleton point.
    pub fn place(&self, skeleton: &Skeleton) -> Option<Place> {
        if self.mode != Mode::Free
            && let Some(point) = self.autopilot.as_ref().and_then(|a| a.route.at(a.distance))
        {
            return Some(point.place);
        }
        skeleton.nearest(self.pose.position).map(|(place, _)| place)
    }

    /// Switches mode, keeping the camera where it is: the autopilot starts from the nearest
    /// skeleton point, onwards in the sense the camera faces.
    pub fn set_mode(&mut self, mode: Mode, field: &VesselField, skeleton: &Skeleton) {
        if mode == self.mode {
            return;
        }
        let was_free = self.mode == Mode::Free;
        self.mode = mode;
        self.offset = DVec2::ZERO;
        match mode {
            Mode::Free => {
                self.path = None;
            }
            Mode::Guided | Mode::Autopilot => {
                if was_free || self.autopilot.is_none() {
                    self.fly_ahead(field, skeleton);
                }
                self.path = Some(self.pose);
            }
        }
    }

    /// The autopilot onwards from the camera's nearest skeleton point.
    pub fn fly_ahead(&mut self, field: &VesselField, skeleton: &Skeleton) {
        let Some((place, _)) = skeleton.nearest(self.pose.position) else {
            return;
        };
        let forward = skeleton
            .tangent(place)
            .is_none_or(|t| t.dot(self.pose.forward) >= 0.0);
        let route = Route::ahead(skeleton, place, forward, self.pick);
        self.start_route(field, route, RouteKind::Ahead);
    }

    /// The autopilot on the tour of the whole tree, from where the route passes nearest.
    pub fn tour(&mut self, field: &VesselField, skeleton: &Skeleton) {
        if let Some(route) = Route::tour(skeleton).and_then(|r| self.in_lumen(field, &r)) {
            let d = route.nearest(self.pose.position);
            self.start_autopilot(Autopilot::at(route, d), RouteKind::Tour);
        }
    }

    /// The autopilot to `place` (its s clamped to the branch).
    pub fn seek(&mut self, field: &VesselField, skeleton: &Skeleton, place: Place) {
        let Some(from) = self.place(skeleton) else {
            return;
        };
        if let Some(route) = Route::between(skeleton, from, place) {
            self.start_route(field, route, RouteKind::Seek);
        }
    }

    /// The autopilot on `route` from its start, at the navigator's speed; free flight
    /// becomes autopilot. The route is trimmed to the lumen first ([`Route::trimmed`]), so
    /// the autopilot never presses against a cap; nothing changes where no point of it is in
    /// the lumen.
    pub fn start_route(&mut self, field: &VesselField, route: Route, kind: RouteKind) {
        if let Some(route) = self.in_lumen(field, &route) {
            self.start_autopilot(Autopilot::new(route), kind);
        }
    }

    /// `route` from its first point in the lumen (F above the margin) to its last; none
    /// where no point is in the lumen.
    fn in_lumen(&self, field: &VesselField, route: &Route) -> Option<Route> {
        let route = route.trimmed(|p| field.value(p) > self.margin);
        (!route.is_empty()).then_some(route)
    }

    fn start_autopilot(&mut self, mut autopilot: Autopilot, kind: RouteKind) {
        autopilot.speed = self.speed;
        self.autopilot = Some(autopilot);
        self.route_kind = kind;
        if self.mode == Mode::Free {
            self.mode = Mode::Autopilot;
        }
        self.path = Some(self.pose);
    }

    /// Moves the camera to the skeleton point nearest to it, looking along the skeleton in
    /// the sense it faces; false (and nothing moves) where that point is not in the lumen.
    pub fn recentre(&mut self, field: &VesselField, skeleton: &Skeleton) -> bool {
        let Some((place, _)) = skeleton.nearest(self.pose.position) else {
            return false;
        };
        let (Some(p), Some(t)) = (skeleton.point(place), skeleton.tangent(place)) else {
            return false;
        };
        let clear = field.value(p) > self.margin;
        if !clear {
            return false;
        }
        let t = if t.dot(self.pose.forward) < 0.0 {
            -t
        } else {
            t
        };
        let up = if self.pose.up.is_finite() {
            self.pose.up
        } else {
            DVec3::Z
        };
        let Some(pose) = Pose::new(p, t, up) else {
            return false;
        };
        self.pose = pose;
        if self.mode != Mode::Free {
            self.fly_ahead(field, skeleton);
        }
        true
    }

    /// One frame of `dt` seconds with the user's `intents`.
    pub fn step(&mut self, field: &VesselField, skeleton: &Skeleton, intents: &Intents, dt: f64) {
        let dt = if dt.is_finite() {
            dt.clamp(0.0, 1.0)
        } else {
            0.0
        };
        if intents.speed_steps.is_finite() && intents.speed_steps != 0.0 {
            self.speed = (self.speed * SPEED_STEP.powf(intents.speed_steps.clamp(-20.0, 20.0)))
                .clamp(SPEED_RANGE.0, SPEED_RANGE.1);
            if let Some(a) = &mut self.autopilot {
                a.speed = self.speed;
            }
        }
        if intents.recentre {
            self.recentre(field, skeleton);
        }
        if intents.toggle_autopilot {
            let mode = if self.mode == Mode::Free {
                Mode::Autopilot
            } else {
                Mode::Free
            };
            self.set_mode(mode, field, skeleton);
        }
        if intents.pick != 0 {
            self.cycle_pick(field, skeleton, intents.pick);
        }
        match self.mode {
            Mode::Free => self.fly_free(field, intents, dt),
            Mode::Guided | Mode::Autopilot => {
                if let Some(a) = &mut self.autopilot {
                    if intents.reverse {
                        a.reverse();
                    }
                    if intents.pause {
                        a.paused = !a.paused;
                    }
                }
                self.fly_route(field, intents, dt);
            }
        }
    }

    /// The options at the bifurcation ahead, the picked one marked.
    pub fn options_ahead(&self, skeleton: &Skeleton) -> Vec<(Option<usize>, bool)> {
        let Some(place) = self.place(skeleton) else {
            return Vec::new();
        };
        let Some((_, options)) = Route::options_ahead(skeleton, place) else {
            return Vec::new();
        };
        let picked = self
            .pick
            .filter(|p| options.contains(p))
            .or(options.first().copied());
        options
            .into_iter()
            .map(|o| (o, Some(o) == picked))
            .collect()
    }

    fn cycle_pick(&mut self, field: &VesselField, skeleton: &Skeleton, by: i32) {
        let options = self.options_ahead(skeleton);
        if options.is_empty() {
            return;
        }
        let current = options.iter().position(|o| o.1).unwrap_or(0) as i64;
        let n = options.len() as i64;
        let next = (current + i64::from(by)).rem_euclid(n) as usize;
        self.pick = Some(options[next].0);
        self.fly_ahead_if_flying(field, skeleton);
    }

    /// Rebuilds the autopilot's onward route from where it is with the current pick, where
    /// it flies one forwards.
    pub fn fly_ahead_if_flying(&mut self, field: &VesselField, skeleton: &Skeleton) {
        let forwards = self.autopilot.as_ref().is_some_and(|a| a.sense > 0.0);
        if self.mode == Mode::Free || self.route_kind != RouteKind::Ahead || !forwards {
            return;
        }
        if let Some(place) = self.place(skeleton) {
            let ahead = Route::ahead(skeleton, place, true, self.pick);
            if let Some(route) = self.in_lumen(field, &ahead) {
                let mut autopilot = Autopilot::new(route);
                autopilot.phase = Phase::Flying;
                self.start_autopilot(autopilot, RouteKind::Ahead);
            }
        }
    }

    fn fly_free(&mut self, field: &VesselField, intents: &Intents, dt: f64) {
        let rate = TURN_RATE.to_radians() * dt;
        let turn = clamp_unit(intents.turn);
        let look = finite2(intents.look);
        self.pose = self.pose.turned(
            look.x + turn.x * rate,
            look.y + turn.y * rate,
            turn.z * rate,
        );
        let m = clamp_unit(intents.motion);
        let direction = self.pose.right() * m.x + self.pose.up * m.y + self.pose.forward * m.z;
        let speed = self.speed * if intents.fast { FAST } else { 1.0 };
        let motion = direction.clamp_length_max(1.0) * speed * dt;
        self.translate(field, motion);
    }

    fn fly_route(&mut self, field: &VesselField, intents: &Intents, dt: f64) {
        let Some(autopilot) = &mut self.autopilot else {
            self.mode = Mode::Free;
            return;
        };
        let path = self.path.unwrap_or(self.pose);
        let mut next = autopilot.step(&path, dt);
        let motion = next.position - self.pose.position;
        self.translate(field, motion);
        next.position = self.pose.position;
        self.path = Some(next);
        if self.mode == Mode::Autopilot {
            self.pose = next;
            return;
        }
        let look = finite2(intents.look)
            + clamp_unit(intents.turn).truncate() * TURN_RATE.to_radians() * dt;
        if look != DVec2::ZERO {
            self.offset += look;
            self.offset.y = self.offset.y.clamp(-1.5, 1.5);
            self.idle = 0.0;
        } else {
            self.idle += dt;
            if self.idle > GUIDED_HOLD {
                self.offset *= (-dt / GUIDED_EASE).exp();
            }
        }
        self.pose = next.turned(self.offset.x, self.offset.y, 0.0);
    }

    fn translate(&mut self, field: &VesselField, motion: DVec3) {
        if !motion.is_finite() || motion == DVec3::ZERO {
            self.blocked = false;
            return;
        }
        let end = move_camera(field, self.pose.position, motion, self.margin);
        self.pose.position = end.position;
        self.blocked = end.blocked;
    }

    /// Whether the autopilot has reached the end of its route.
    pub fn arrived(&self) -> bool {
        self.autopilot
            .as_ref()
            .is_some_and(|a| a.phase == Phase::Arrived)
    }
}

fn clamp_unit(v: DVec3) -> DVec3 {
    if v.is_finite() {
        v.clamp(DVec3::splat(-1.0), DVec3::splat(1.0))
    } else {
        DVec3::ZERO
    }
}

fn finite2(v: DVec2) -> DVec2 {
    if v.is_finite() {
        v.clamp(DVec2::splat(-1.0), DVec2::splat(1.0))
    } else {
        DVec2::ZERO
    }
}

//! Cross-section area along a branch skeleton (`docs/field-math.md` section 8).
//!
//! A(s) is the area of the connected component of { x in the plane through S(s) with normal
//! T(s) : F(x) > 0 } that contains S(s). It is found without gridding the plane:
//!
//! 1. March from S(s) along the in-plane axis e1 in steps of [`RAY_STEP`] to the first sign
//!    change of F and refine the wall point by safeguarded false position.
//! 2. Trace the level curve F = 0 in the plane by predictor-corrector: step along its tangent
//!    (turned by the last turn, a second-order predictor), then Newton-correct back onto F = 0
//!    along the in-plane projection of grad F. The step is min(0.1 mm, r/30) for a wall at
//!    distance r from S(s), halved while the curve turns by more than [`MAX_TURN`] per step.
//!    Tracing runs counter-clockwise (lumen on the left) until it returns to its start.
//! 3. A loop that does not wind around S(s) bounds a hole of the component: its (negative)
//!    signed area is kept, the ray continues past the hole's farthest crossing, and the search
//!    repeats. The first loop that winds around S(s) is the outer boundary.
//!
//! The area is the shoelace sum of the loops, whose vertices lie on F = 0 to about 1e-8 mm,
//! so its error is that of the inscribed polygon: about P h^2 kappa / 12 for perimeter P,
//! step h and curvature kappa, 1/(6 * 30^2) relative for a circle. Holes that the ray from
//! S(s) along e1 does not cross are not found.

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::field::VesselField;
use crate::geometry::polygon::{feret_diameters, signed_area, winding_number};
use crate::geometry::{Centerline, CenterlineError, Frame, any_normal, rotation_minimising_frames};
use crate::scene::Scene;

/// Step of the ray march to the first wall, mm. Thinner F > 0 slivers or F <= 0 gaps across
/// the ray may be stepped over.
pub const RAY_STEP: f64 = 0.05;
/// Largest trace step, mm.
pub const MAX_TRACE_STEP: f64 = 0.1;
/// Smallest trace step, mm: where the curve still turns more than [`MAX_TURN`] at this step
/// (a crease of a hard union) the step is accepted anyway.
pub const MIN_TRACE_STEP: f64 = 1e-3;
/// Largest accepted turn of the level curve's tangent per trace step, radians.
pub const MAX_TURN: f64 = 0.1;
/// A contour point where the branch's own field is below this is shaped by another branch.
pub const JUNCTION_MARGIN: f64 = 0.01;
/// Farthest the ray from S(s) looks for a wall, mm: no vessel's cross-section is a metre
/// wide, and it bounds the march in scenes of absurd extent.
pub const MAX_REACH: f64 = 1000.0;
/// Default sample spacing of [`area_curve`], mm.
pub const DEFAULT_STEP: f64 = 0.25;

/// Newton stops once its correction is below this, mm.
const NEWTON_TOLERANCE: f64 = 1e-4;
const MAX_NEWTON: usize = 8;
/// Most vertices of one traced loop.
const MAX_VERTICES: usize = 100_000;
/// Most holes crossed by the ray before giving up.
const MAX_HOLES: usize = 16;
/// Most samples of one area curve.
const MAX_SAMPLES: usize = 1_000_000;

/// A cross-section plane: origin S(s) and in-plane orthonormal axes; the normal is e1 x e2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionPlane {
    pub origin: DVec3,
    pub e1: DVec3,
    pub e2: DVec3,
}

impl SectionPlane {
    /// The plane through `origin` with unit normal `normal`; e1 is `hint` made orthogonal to
    /// the normal ([`any_normal`] where that fails), e2 = normal x e1. `None` when `origin`
    /// or `normal` is not finite or `normal` is zero.
    pub fn new(origin: DVec3, normal: DVec3, hint: DVec3) -> Option<SectionPlane> {
        let n = normal.try_normalize()?;
        if !origin.is_finite() {
            return None;
        }
        let e1 = (hint - hint.dot(n) * n)
            .try_normalize()
            .unwrap_or_else(|| any_normal(n));
        Some(SectionPlane {
            origin,
            e1,
            e2: n.cross(e1),
        })
    }

    /// The world point of plane coordinates `q`.
    pub fn world(&self, q: DVec2) -> DVec3 {
        self.origin + q.x * self.e1 + q.y * self.e2
    }

    pub fn normal(&self) -> DVec3 {
        self.e1.cross(self.e2)
    }
}

/// Why a cross-section has no area, or [`SectionStatus::Valid`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum SectionStatus {
    Valid,
    /// F(S(s)) <= 0: the skeleton point is outside the lumen.
    OutsideLumen,
    /// The ray found no wall, or crossed too many holes.
    NoWall,
    /// A trace did not return to its start, or no loop wound around S(s).
    NotClosed,
    /// Non-finite input or field values, or a vanishing gradient on the wall.
    NonFinite,
}

impl std::fmt::Display for SectionStatus {
    /// As tables and panels show it: `outside the lumen`, `no wall`, ...
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SectionStatus::Valid => "valid",
            SectionStatus::OutsideLumen => "outside the lumen",
            SectionStatus::NoWall => "no wall",
            SectionStatus::NotClosed => "not closed",
            SectionStatus::NonFinite => "not finite",
        })
    }
}

/// One cross-section in plane coordinates (origin S(s), axes e1, e2).
#[derive(Clone, Debug, PartialEq)]
pub struct CrossSection {
    pub plane: Option<SectionPlane>,
    /// The outer boundary, counter-clockwise, vertices on F = 0; empty unless valid.
    pub contour: Vec<DVec2>,
    /// Boundaries of holes crossed by the ray from S(s) along e1, clockwise.
    pub holes: Vec<Vec<DVec2>>,
    /// Area of the component, mm^2: the outer area less the holes'; 0 unless valid.
    pub area: f64,
    /// Feret diameters of the outer contour, mm.
    pub feret_min: f64,
    pub feret_max: f64,
    pub status: SectionStatus,
}

impl CrossSection {
    fn failed(plane: Option<SectionPlane>, status: SectionStatus) -> CrossSection {
        CrossSection {
            plane,
            contour: Vec::new(),
            holes: Vec::new(),
            area: 0.0,
            feret_min: 0.0,
            feret_max: 0.0,
            status,
        }
    }

    pub fn is_valid(&self) -> bool {
        self.status == SectionStatus::Valid
    }

    /// Whether the section is shaped by another branch: at some contour vertex the field of
    /// `branch` alone is below -[`JUNCTION_MARGIN`], so the union's wall is not its wall.
    pub fn is_junction(&self, field: &VesselField, branch: usize) -> bool {
        let Some(plane) = self.plane else {
            return false;
        };
        std::iter::once(&self.contour)
            .chain(&self.holes)
            .flatten()
            .any(|&q| field.branch_value(branch, plane.world(q)) < -JUNCTION_MARGIN)
    }
}

/// The cross-section at arc length `s` of `centerline`: the plane through S(s) with normal
/// T(s), whose e1 is `frame.normal` made orthogonal to T(s) (pass the rotation-minimising
/// frame at s, or one near it). A non-finite `s` gives [`SectionStatus::NonFinite`].
pub fn cross_section(
    field: &VesselField,
    centerline: &Centerline,
    frame: &Frame,
    s: f64,
) -> CrossSection {
    if !s.is_finite() {
        return CrossSection::failed(None, SectionStatus::NonFinite);
    }
    match SectionPlane::new(centerline.point(s), centerline.tangent(s), frame.normal) {
        Some(plane) => section_in_plane(field, plane),
        None => CrossSection::failed(None, SectionStatus::NonFinite),
    }
}

/// The cross-section of the component of {F > 0} in `plane` that contains its origin
/// (see the module documentation for the method).
pub fn section_in_plane(field: &VesselField, plane: SectionPlane) -> CrossSection {
    let pf = PlaneField { field, plane };
    let failed = |status| CrossSection::failed(Some(plane), status);
    let f0 = pf.value(0.0);
    if !f0.is_finite() {
        return failed(SectionStatus::NonFinite);
    }
    if f0 <= 0.0 {
        return failed(SectionStatus::OutsideLumen);
    }
    let bounds = field.bounds();
    let reach = (plane
        .origin
        .distance(plane.origin.clamp(bounds.min, bounds.max))
        + bounds.size().length()
        + 1.0)
        .min(MAX_REACH);
    if !reach.is_finite() {
        return failed(SectionStatus::NonFinite);
    }
    let mut holes = Vec::new();
    let mut t = 0.0;
    let outer = loop {
        let Some(wall) = pf.crossing(t, reach, false) else {
            return failed(SectionStatus::NoWall);
        };
        let step = (wall / 30.0).clamp(10.0 * MIN_TRACE_STEP, MAX_TRACE_STEP);
        let trace = match pf.trace(DVec2::new(wall, 0.0), step) {
            Ok(trace) => trace,
            Err(status) => return failed(status),
        };
        if winding_number(&trace, DVec2::ZERO) != 0 {
            break trace;
        }
        if holes.len() >= MAX_HOLES {
            return failed(SectionStatus::NoWall);
        }
        let far = farthest_ray_crossing(&trace).max(wall);
        holes.push(trace);
        let Some(inside) = pf.crossing(far, reach, true) else {
            return failed(SectionStatus::NoWall);
        };
        t = inside;
    };
    let area = signed_area(&outer) + holes.iter().map(|h| signed_area(h)).sum::<f64>();
    if area.is_nan() || area <= 0.0 {
        return failed(SectionStatus::NotClosed);
    }
    let (feret_min, feret_max) = feret_diameters(&outer);
    CrossSection {
        plane: Some(plane),
        contour: outer,
        holes,
        area,
        feret_min,
        feret_max,
        status: SectionStatus::Valid,
    }
}

/// The largest x > 0 where the closed polygon `poly` crosses the line y = 0.
fn farthest_ray_crossing(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    (0..n)
        .filter_map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            ((a.y <= 0.0) != (b.y <= 0.0)).then(|| a.x + (b.x - a.x) * a.y / (a.y - b.y))
        })
        .fold(0.0, f64::max)
}

/// F restricted to a plane, in plane coordinates.
struct PlaneField<'a> {
    field: &'a VesselField,
    plane: SectionPlane,
}

impl PlaneField<'_> {
    /// F at distance `t` along e1.
    fn value(&self, t: f64) -> f64 {
        self.field.value(self.plane.origin + t * self.plane.e1)
    }

    /// F and its in-plane gradient at `q`.
    fn value_grad(&self, q: DVec2) -> (f64, DVec2) {
        let (f, g) = self.field.value_grad(self.plane.world(q));
        (f, DVec2::new(g.dot(self.plane.e1), g.dot(self.plane.e2)))
    }

    /// The first t in (`from`, `reach`] along e1 where `F > 0` becomes `positive`, refined to
    /// the wall by false position (Illinois); `None` if there is none or F is not finite.
    fn crossing(&self, from: f64, reach: f64, positive: bool) -> Option<f64> {
        let side = |f: f64| (f > 0.0) == positive;
        let mut a = from;
        let mut fa = self.value(a);
        let (b, fb) = loop {
            if !fa.is_finite() || a >= reach {
                return None;
            }
            let b = (a + RAY_STEP).min(reach);
            let fb = self.value(b);
            if side(fb) {
                break (b, fb);
            }
            (a, fa) = (b, fb);
        };
        if !fb.is_finite() {
            return None;
        }
        Some(self.refine(a, fa, b, fb))
    }

    /// A root of F between `a` and `b` (F changes sign between them), by the Illinois
    /// variant of false position, to 1e-12 mm.
    fn refine(&self, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64) -> f64 {
        let mut last = 0;
        for _ in 0..100 {
            if (b - a).abs() <= 1e-12 {
                break;
            }
            let m = if fa != fb {
                (b - fb * (b - a) / (fb - fa)).clamp(a.min(b), a.max(b))
            } else {
                0.5 * (a + b)
            };
            let fm = self.value(m);
            if fm == 0.0 || !fm.is_finite() {
                return m;
            }
            if (fm > 0.0) == (fb > 0.0) {
                (b, fb) = (m, fm);
                if last == -1 {
                    fa *= 0.5;
                }
                last = -1;
            } else {
                (a, fa) = (m, fm);
                if last == 1 {
                    fb *= 0.5;
                }
                last = 1;
            }
        }
        if fa.abs() <= fb.abs() { a } else { b }
    }

    /// `q` moved onto F = 0 by Newton along the gradient, with the gradient there; `None`
    /// when it does not converge or the gradient vanishes.
    fn correct(&self, mut q: DVec2) -> Option<(DVec2, DVec2)> {
        for _ in 0..MAX_NEWTON {
            let (f, g) = self.value_grad(q);
            let gg = g.length_squared();
            if !(f.is_finite() && gg > 0.0 && gg.is_finite()) {
                return None;
            }
            let d = (f / gg) * g;
            q -= d;
            if d.length() <= NEWTON_TOLERANCE {
                return Some((q, g));
            }
        }
        None
    }

    /// The closed level curve through the wall point `start`, counter-clockwise (F > 0 on the
    /// left), with largest step `max_step`.
    fn trace(&self, start: DVec2, max_step: f64) -> Result<Vec<DVec2>, SectionStatus> {
        let (q0, g0) = self.correct(start).ok_or(SectionStatus::NonFinite)?;
        let tangent0 = level_tangent(g0);
        let mut points = vec![q0];
        let (mut q, mut tangent) = (q0, tangent0);
        let mut h = max_step;
        // Turn per unit length of the last accepted step, for the predictor.
        let mut turn_rate = 0.0;
        while points.len() < MAX_VERTICES {
            let to_start = q0 - q;
            if points.len() >= 3
                && to_start.length() <= 1.5 * h
                && to_start.dot(tangent) > 0.0
                && tangent.dot(tangent0) > 0.0
            {
                return Ok(points);
            }
            let direction = DVec2::from_angle(0.5 * turn_rate * h).rotate(tangent);
            let accepted = self.correct(q + h * direction).and_then(|(next, g)| {
                let next_tangent = level_tangent(g);
                let turn = tangent
                    .perp_dot(next_tangent)
                    .atan2(tangent.dot(next_tangent));
                let advance = next - q;
                let forward = advance.dot(tangent) > 0.0 && advance.length() <= 2.0 * h;
                let smooth = turn.abs() <= MAX_TURN || h <= MIN_TRACE_STEP;
                (forward && smooth).then_some((next, next_tangent, turn, advance.length()))
            });
            match accepted {
                Some((next, next_tangent, turn, length)) => {
                    points.push(next);
                    turn_rate = turn / length.max(f64::MIN_POSITIVE);
                    (q, tangent) = (next, next_tangent);
                    if turn.abs() < 0.25 * MAX_TURN {
                        h = (1.5 * h).min(max_step);
                    }
                }
                None if h > MIN_TRACE_STEP => h = (0.5 * h).max(MIN_TRACE_STEP),
                None => return Err(SectionStatus::NotClosed),
            }
        }
        Err(SectionStatus::NotClosed)
    }
}

/// The unit tangent of the level curve with F > 0 on its left, for the in-plane gradient `g`
/// (which points into F > 0).
fn level_tangent(g: DVec2) -> DVec2 {
    DVec2::new(g.y, -g.x).normalize_or_zero()
}

/// One sample of an area curve.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AreaSample {
    /// Arc length along the centreline, mm.
    pub s: f64,
    /// The centreline point the section is centred on, world mm (the scene's frame).
    pub point: [f64; 3],
    /// A(s), mm^2; 0 unless valid.
    pub area: f64,
    /// Circle-equivalent diameter 2 sqrt(A / pi), mm.
    pub ce_diameter: f64,
    pub feret_min: f64,
    pub feret_max: f64,
    /// The section is shaped by another branch (see [`CrossSection::is_junction`]).
    pub junction: bool,
    /// `status == SectionStatus::Valid`.
    pub valid: bool,
    pub status: SectionStatus,
}

impl AreaSample {
    fn new(s: f64, point: DVec3, cross: &CrossSection, junction: bool) -> AreaSample {
        AreaSample {
            s,
            point: point.to_array(),
            area: cross.area,
            ce_diameter: 2.0 * (cross.area / std::f64::consts::PI).sqrt(),
            feret_min: cross.feret_min,
            feret_max: cross.feret_max,
            junction,
            valid: cross.is_valid(),
            status: cross.status,
        }
    }
}

/// A(s) along one branch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AreaCurve {
    pub branch: usize,
    pub name: String,
    /// Centreline length, mm.
    pub length: f64,
    /// The requested sample spacing, mm.
    pub step: f64,
    /// Samples in increasing s.
    pub samples: Vec<AreaSample>,
}

/// Why no area curve could be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AreaError {
    #[error("branch {branch} does not exist (the scene has {count})")]
    NoBranch { branch: usize, count: usize },
    /// Not a `source`: the message already includes it, and would say it twice.
    #[error("branch centreline: {0}")]
    Centerline(CenterlineError),
    #[error("sample step {0} is not a positive finite length")]
    Step(f64),
    #[error("{0} samples are too many")]
    TooManySamples(f64),
}

/// The centreline of branch `branch` of `scene`.
pub fn branch_centerline(scene: &Scene, branch: usize) -> Result<Centerline, AreaError> {
    let b = scene.branches.get(branch).ok_or(AreaError::NoBranch {
        branch,
        count: scene.branches.len(),
    })?;
    let points: Vec<DVec3> = b.centerline.iter().map(|&p| DVec3::from(p)).collect();
    Centerline::new(&points).map_err(AreaError::Centerline)
}

/// The arc lengths s = 0, step, 2 step, ... below `length`, then `length`.
pub fn sample_positions(length: f64, step: f64) -> Result<Vec<f64>, AreaError> {
    if !(step > 0.0 && step.is_finite()) {
        return Err(AreaError::Step(step));
    }
    let count = (length / step).floor();
    if count.is_nan() || count >= MAX_SAMPLES as f64 {
        return Err(AreaError::TooManySamples(count));
    }
    let mut s: Vec<f64> = (0..=count as usize).map(|k| k as f64 * step).collect();
    if length - count * step > 1e-9 * step {
        s.push(length);
    }
    Ok(s)
}

/// The area curve of branch `branch`: A(s) at [`sample_positions`]`(length, step)` of its
/// centreline (field-math.md section 8), with planes' axes carried by rotation-minimising
/// frames that start from the first section's normal. Samples run in parallel; the result
/// does not depend on the thread count.
pub fn area_curve(
    field: &VesselField,
    scene: &Scene,
    branch: usize,
    step: f64,
) -> Result<AreaCurve, AreaError> {
    let centerline = branch_centerline(scene, branch)?;
    let positions = sample_positions(centerline.length(), step)?;
    let b = &scene.branches[branch];
    let first_normal = b
        .sections
        .first()
        .map_or(DVec3::ZERO, |s| DVec3::from(s.normal));
    let frames = rotation_minimising_frames(&centerline, &positions, first_normal);
    let samples = positions
        .par_iter()
        .zip(&frames)
        .map(|(&s, frame)| {
            let cross = cross_section(field, &centerline, frame, s);
            let junction = cross.is_valid() && cross.is_junction(field, branch);
            AreaSample::new(s, centerline.point(s), &cross, junction)
        })
        .collect();
    Ok(AreaCurve {
        branch,
        name: b.name.clone(),
        length: centerline.length(),
        step,
        samples,
    })
}

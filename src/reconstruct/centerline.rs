//! The centreline stage of the reconstruction: from the skeleton's branches (the probe's, of
//! [`super::skeleton`], or centrelines given, of [`super::centerlines`]) to the evenly spaced
//! points each branch's C^2 centreline interpolates, smoothed, with the free ends mended.
//! The knots are placed along these next ([`super::model`]).

use glam::DVec3;

use super::DistanceAt;
use super::contour::whole_contour;
use super::probe::ProbedBranch;
use crate::geometry::{Centerline, Frame, any_normal};

/// How the probe's points are smoothed into a centreline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Smoothing {
    /// Laplacian passes over the probe's points amounting to a Gaussian of this fraction of
    /// the branch's median radius. A whole radius: a child leaves its parent's axis at the
    /// division point, and a sharper turn there tilts its first knots' planes against each
    /// other by more than their spacing across the merged lumen, which breaks the PSP
    /// weights' partition of unity into ridges; much more smoothing straightens the line
    /// through an eccentric lesion, off its lumen (figures: docs/reconstruction.md,
    /// "Centreline smoothing").
    pub fraction: f64,
    /// ... and more where D's ridge is flat (`straightest`): the smoothing is doubled, at
    /// most `straightening` times, while every point of the smoother centreline is at most
    /// `depth_loss` voxels (the smallest side) shallower than the `fraction` one.
    /// A crescent's medial surface is a ridge of D as deep all along its arc (to the
    /// distance map's own error, about a fifth of a voxel), and the probe's maxima zig-zag
    /// across it from step to step, tilting the sections' planes either way; a bend or an
    /// eccentric lesion is deeper on its axis than off it and keeps the lighter smoothing.
    /// The loss is counted in voxels, not radii: the flatness it tests for is the map's
    /// error, whatever the vessel's size, and a loss in radii exceeds that error on any
    /// vessel a few voxels wide, so that lesions and bends pass too and are straightened off
    /// their axes (figures: docs/reconstruction.md, "Centreline smoothing").
    pub straightening: usize,
    pub depth_loss: f64,
}

/// A branch of the skeleton the sections are fitted along: its centreline (points evenly
/// spaced, a C^2 spline through them), its parent and which of its ends are free (see
/// [`ProbedBranch::free_ends`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SkeletonBranch {
    pub line: Vec<DVec3>,
    pub parent: Option<usize>,
    pub free_ends: [bool; 2],
}

/// The centreline of the probe's branch `probe`: its points smoothed (`straightest`) and
/// its hooked free ends made straight (`unhook_free_ends`, reading D by cubic convolution
/// from `cubic`).
pub fn probed_centerline(
    d: &DistanceAt<'_>,
    cubic: &DistanceAt<'_>,
    probe: &ProbedBranch,
    smoothing: &Smoothing,
    voxel: f64,
    min_radius: f64,
) -> SkeletonBranch {
    let mut line = straightest(d, probe, smoothing, voxel);
    unhook_free_ends(cubic, &mut line, probe, voxel, min_radius);
    SkeletonBranch {
        line,
        parent: probe.parent,
        free_ends: probe.free_ends,
    }
}

/// The centreline of a given branch (another tool's, [`super::centerlines`]): its points
/// resampled along the polyline every `step` mm and smoothed as the probe's are, by
/// `fraction` of its median radius (without the straightening and the unhooking, which mend
/// the probe's own faults), and its free ends run on to the lumen's (`run_on`). vmtk's
/// lines, traced through a Voronoi diagram, kink by a few degrees from point to point;
/// sections along them tilt against each other and the PSP weights' partition of unity
/// breaks, which dips the area on a healthy vessel (figures: docs/reconstruction.md,
/// "Given centrelines").
pub fn given_centerline(
    d: &DistanceAt<'_>,
    given: &ProbedBranch,
    fraction: f64,
    step: f64,
    min_radius: f64,
) -> SkeletonBranch {
    let even = ProbedBranch {
        points: resampled(&given.points, step),
        ..given.clone()
    };
    let passes = smoothing_passes(&even, fraction);
    let mut line = smooth(&even.points, passes, step);
    let reach = even.median_radius().unwrap_or(step);
    for end in [0, 1].into_iter().filter(|&end| given.free_ends[end]) {
        run_on(d, &mut line, end, reach, min_radius);
    }
    SkeletonBranch {
        line,
        parent: given.parent,
        free_ends: given.free_ends,
    }
}

/// The free end `end` (0 the start, 1 the end) of the evenly spaced `line` run on straight,
/// along its heading over the last `reach` mm, in steps of its spacing while D stays above
/// `min_radius`: to where the lumen (or the image) ends, as the probe's traces run out.
/// vmtk's lines stop at the centre of an outlet's last Voronoi ball, short of the
/// segmentation's end, so the model would close short of the lumen's (figures:
/// docs/reconstruction.md, "Given centrelines").
fn run_on(d: &DistanceAt<'_>, line: &mut Vec<DVec3>, end: usize, reach: f64, min_radius: f64) {
    if end == 0 {
        line.reverse();
    }
    let n = line.len();
    if n >= 2 {
        let step = line[n - 1].distance(line[n - 2]);
        let back = ((reach / step).round() as usize).clamp(1, n - 1);
        let heading = (line[n - 1] - line[n - 1 - back]).normalize_or_zero();
        if step > 0.0 && heading != DVec3::ZERO {
            let limit = (4.0 * reach / step).ceil() as usize;
            let start = line[n - 1];
            line.extend(
                (1..=limit)
                    .map(|k| start + heading * (step * k as f64))
                    .take_while(|&q| d(q).is_some_and(|v| v > min_radius)),
            );
        }
    }
    if end == 0 {
        line.reverse();
    }
}

/// The polyline `points` (at least two distinct ones) resampled at even arc length, about
/// `step` apart, its ends kept.
fn resampled(points: &[DVec3], step: f64) -> Vec<DVec3> {
    let lengths: Vec<f64> = std::iter::once(0.0)
        .chain(points.windows(2).scan(0.0, |s, w| {
            *s += w[0].distance(w[1]);
            Some(*s)
        }))
        .collect();
    let total = lengths.last().copied().unwrap_or(0.0);
    let n = (total / step).ceil().max(1.0) as usize;
    let mut segment = 0;
    (0..=n)
        .map(|i| {
            let s = total * i as f64 / n as f64;
            while segment + 2 < points.len() && lengths[segment + 1] < s {
                segment += 1;
            }
            let (a, b) = (lengths[segment], lengths[segment + 1]);
            let t = if b > a {
                ((s - a) / (b - a)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            points[segment].lerp(points[segment + 1], t)
        })
        .collect()
}

/// Laplacian passes (each point halfway to its neighbours' mean, a binomial filter of
/// variance h^2 / 2 for points h apart) that amount to a Gaussian of standard deviation
/// `fraction` of the branch's median radius: the probe's points, a voxel apart and each
/// off the axis by a fraction of a voxel, would otherwise bend the centreline at every
/// point.
fn smoothing_passes(probe: &ProbedBranch, fraction: f64) -> usize {
    let n = probe.points.len();
    if n < 3 {
        return 0;
    }
    let length: f64 = probe.points.windows(2).map(|w| w[0].distance(w[1])).sum();
    let h = length / (n - 1) as f64;
    let sigma = fraction * probe.median_radius().unwrap_or(0.0);
    if !(h > 0.0 && sigma > 0.0) {
        return 0;
    }
    ((2.0 * (sigma / h).powi(2)).ceil() as usize).min(4 * n)
}

/// The centreline of `probe`, points a voxel (at least 0.5 mm) apart: its points smoothed
/// by [`Smoothing::fraction`], or by twice that, four times..., at most
/// [`Smoothing::straightening`] doublings, while every point of the smoother line is no
/// more than [`Smoothing::depth_loss`] voxels shallower than the nearest point of the
/// line smoothed by `skeleton_smoothing`.
fn straightest(
    d: &DistanceAt<'_>,
    probe: &ProbedBranch,
    smoothing: &Smoothing,
    voxel: f64,
) -> Vec<DVec3> {
    let smoothed = |fraction: f64| {
        smooth(
            &probe.points,
            smoothing_passes(probe, fraction),
            voxel.max(0.5),
        )
    };
    let depth = |p: DVec3| d(p).unwrap_or(f64::NEG_INFINITY);
    let loss = smoothing.depth_loss * voxel;
    let mut fraction = smoothing.fraction;
    let base = smoothed(fraction);
    let as_deep = |line: &[DVec3]| {
        line.iter().all(|&q| {
            let nearest = base
                .iter()
                .min_by(|a, b| a.distance_squared(q).total_cmp(&b.distance_squared(q)));
            nearest.is_some_and(|&p| depth(q) >= depth(p) - loss)
        })
    };
    let mut line = base.clone();
    for _ in 0..smoothing.straightening {
        fraction *= 2.0;
        let smoother = smoothed(fraction);
        if !as_deep(&smoother) {
            break;
        }
        line = smoother;
    }
    line
}

/// How far from a free end [`unhook_free_ends`] looks for a hook, in median radii: a flat
/// lumen's horn is a few of its half-widths from its axis.
const HOOK_REACH: f64 = 4.0;

/// The free ends of the centreline `points` of `probe` (evenly spaced) that hook, made
/// straight: from a median radius inside the innermost point within [`HOOK_REACH`] median
/// radii of the end where the line bends more tightly than its lumen is wide (the
/// curvature times the lumen's extent towards the centre of curvature, from its contour in
/// the normal plane, above 1), the line runs on along its tangent there while D stays above
/// `min_radius`.
///
/// Normal planes of a line bent to radius rho cross rho from it, towards the centre of
/// curvature: a lumen reaching further has its sections crossing inside it, and the PSP
/// weights' partition of unity breaks. No vessel bends so; a probe does, at the end of a
/// lumen wider one way than the other (a crescent, an ellipse), where D's ridge runs on
/// sideways along the end's face and the probe with it, into a horn. The sections' planes
/// there lie along the vessel and their weights reach over its whole width, which puts the
/// area out along the tube near the end (figures: docs/reconstruction.md, "Free ends").
fn unhook_free_ends(
    d: &DistanceAt<'_>,
    points: &mut Vec<DVec3>,
    probe: &ProbedBranch,
    voxel: f64,
    min_radius: f64,
) {
    let (Ok(line), Some(median)) = (Centerline::new(points), probe.median_radius()) else {
        return;
    };
    let n = points.len();
    let step = line.length() / (n - 1) as f64;
    let m = (median / step).ceil();
    if !m.is_finite() || m < 1.0 || n as f64 <= 3.0 * m + 1.0 {
        return;
    }
    let m = m as usize;
    // Each end's search stays in its half of the line, so the two stretches never meet.
    let reach = ((HOOK_REACH * m as f64) as usize).min(((n - 1) / 2).saturating_sub(2 * m));
    let hooks = |s: f64| {
        let bend = line.curvature_vector(s);
        let tangent = line.tangent(s);
        let frame = Frame {
            point: line.point(s),
            tangent,
            normal: any_normal(tangent),
        };
        let towards = glam::DVec2::new(bend.dot(frame.normal), bend.dot(frame.binormal()));
        let r = d(frame.point).unwrap_or(0.0).max(voxel);
        whole_contour(d, &frame, r, voxel, f64::INFINITY).is_some_and(|(contour, _)| {
            contour.iter().map(|q| q.dot(towards)).fold(0.0, f64::max) > 1.0
        })
    };
    // Per end: how many of its points go, and the straight run that replaces them.
    let unhooked = |end: usize| -> (usize, Vec<DVec3>) {
        let index = |i: usize| if end == 0 { i } else { n - 1 - i };
        let hook = probe.free_ends[end]
            .then(|| (0..=reach).rev().find(|&i| hooks(step * index(i) as f64)))
            .flatten();
        let Some(hook) = hook else {
            return (0, Vec::new());
        };
        let stretch = hook + m;
        let anchor = points[index(stretch)];
        let tangent = line.tangent(step * index(stretch) as f64);
        let outward = if end == 0 { -tangent } else { tangent };
        let run = (1..=n)
            .map(|j| anchor + outward * (step * j as f64))
            .take_while(|&q| d(q).is_some_and(|v| v > min_radius))
            .collect();
        (stretch, run)
    };
    let [(cut_front, front), (cut_back, back)] = [0, 1].map(unhooked);
    *points = front
        .into_iter()
        .rev()
        .chain(points[cut_front..n - cut_back].iter().copied())
        .chain(back)
        .collect();
}

/// A branch's raw points smoothed and resampled: `iterations` of Laplacian smoothing (each
/// interior point moved halfway to its neighbours' mean; the ends fixed), then points every
/// `spacing` mm along the interpolating C^2 spline through them. Noise of the probe's steps
/// (a fraction of a voxel) averages out; the vessel's own bends, many steps long, stay.
pub fn smooth(points: &[DVec3], iterations: usize, spacing: f64) -> Vec<DVec3> {
    let mut p = points.to_vec();
    for _ in 0..iterations {
        let q = p.clone();
        for i in 1..p.len().saturating_sub(1) {
            p[i] = 0.5 * q[i] + 0.25 * (q[i - 1] + q[i + 1]);
        }
    }
    let Ok(line) = crate::geometry::Centerline::new(&p) else {
        return p;
    };
    let n = (line.length() / spacing).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| line.point(line.length() * i as f64 / n as f64))
        .collect()
}

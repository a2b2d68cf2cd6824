//! Fitting a section polygon to a lumen contour.
//!
//! The level-h curve of a smoothed polygon is not the polygon: convex parts shrink and
//! concave parts fill (field-math.md section 3). [`fit_polygon`] moves the polygon's vertices
//! until the curve S = h passes through the contour at every vertex's target point, so that
//! the section's F = 0 curve lies on the lumen rather than near it.

use glam::DVec2;

use crate::field::{Kernel, section_field_grad};
use crate::geometry::polygon::signed_area;

/// What to fit: the section's kernel and level, and how many vertices the polygon gets.
#[derive(Clone, Debug)]
pub struct SectionFit {
    pub kernel: Kernel,
    /// h.
    pub level: f64,
    /// delta_i, the section's kernel width.
    pub smoothing: f64,
    /// Vertices of the fitted polygon, at least 3.
    pub vertices: usize,
    /// Stop once every target is this close to the level curve, mm.
    pub tolerance: f64,
}

/// A fitted polygon and how well its level curve meets the contour.
#[derive(Clone, Debug, PartialEq)]
pub struct FittedPolygon {
    /// CCW vertices (u, v).
    pub polygon: Vec<DVec2>,
    /// The contour points the level curve was fitted through, one per vertex.
    pub targets: Vec<DVec2>,
    /// Largest distance, mm, from a target to the level curve (first order: |F| / |grad F|).
    pub max_error: f64,
    pub iterations: usize,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FitError {
    #[error("contour has {0} distinct points; at least 3 are needed")]
    TooFewPoints(usize),
    #[error("contour has a non-finite coordinate at point {0}")]
    NotFinite(usize),
    #[error("contour encloses no area")]
    NoArea,
    #[error(
        "the fit needs at least 3 vertices, a positive smoothing and tolerance, and 0 < level < 1"
    )]
    BadParameters,
    #[error("fit did not converge: a target is still {0:.4} mm from the level curve")]
    NoConvergence(f64),
}

/// Most fixed-point iterations before giving up.
const MAX_ITERATIONS: usize = 400;

/// Fits a polygon of `fit.vertices` vertices whose level-h curve passes through the closed
/// `contour` (any orientation, first point not repeated at the end): S(q) = h at each target q.
///
/// The targets are `fit.vertices` points spaced evenly by arc length along the contour.
/// Each iteration moves every vertex along the contour's outward normal at its target by
/// (h - S) / |grad S| there: the displacement that would put the level curve on the target
/// if the whole boundary moved alike. It converges in a few tens of iterations for lumens
/// whose features are wider than the smoothing.
pub fn fit_polygon(contour: &[DVec2], fit: &SectionFit) -> Result<FittedPolygon, FitError> {
    fit_polygon_over(contour, fit, 1.0, |_| 0.0)
}

/// As [`fit_polygon`], for a section whose field is seen with `weight` W over a fixed
/// `background` (the other sections' terms at the same point): solves
/// W S(q) + background(q) = h at each target q. This is how a section is fitted in place,
/// with its neighbours along the skeleton blended in (field-math.md section 5).
pub fn fit_polygon_over(
    contour: &[DVec2],
    fit: &SectionFit,
    weight: f64,
    background: impl Fn(DVec2) -> f64,
) -> Result<FittedPolygon, FitError> {
    let closest = fit_polygon_closest(contour, fit, weight, background)?;
    if closest.max_error <= fit.tolerance {
        Ok(closest)
    } else {
        Err(FitError::NoConvergence(closest.max_error))
    }
}

/// As [`fit_polygon_over`], but where the iteration does not converge the polygon whose
/// worst target was closest to the level curve, its `max_error` saying how close: for
/// contours from images, which can have features (a cusp, a notch narrower than the
/// smoothing, a target the neighbours' terms alone already pass) that no smoothed polygon
/// meets exactly. Errors only for invalid input.
pub fn fit_polygon_closest(
    contour: &[DVec2],
    fit: &SectionFit,
    weight: f64,
    background: impl Fn(DVec2) -> f64,
) -> Result<FittedPolygon, FitError> {
    let positive = |x: f64| x > 0.0 && x.is_finite();
    let valid = fit.vertices >= 3
        && positive(weight)
        && positive(fit.smoothing)
        && positive(fit.tolerance)
        && positive(fit.level)
        && fit.level < 1.0;
    if !valid {
        return Err(FitError::BadParameters);
    }
    if let Some(i) = contour.iter().position(|p| !p.is_finite()) {
        return Err(FitError::NotFinite(i));
    }
    let mut points: Vec<DVec2> = contour.to_vec();
    points.dedup();
    while points.len() > 1 && points.first() == points.last() {
        points.pop();
    }
    if points.len() < 3 {
        return Err(FitError::TooFewPoints(points.len()));
    }
    let area = signed_area(&points);
    if area == 0.0 || !area.is_finite() {
        return Err(FitError::NoArea);
    }
    if area < 0.0 {
        points.reverse();
    }
    let targets = resample_closed(&points, fit.vertices);
    let normals = outward_normals(&targets);
    let rest: Vec<f64> = targets.iter().map(|&q| background(q)).collect();
    let mut polygon = targets.clone();
    let mut best = FittedPolygon {
        polygon: polygon.clone(),
        targets: targets.clone(),
        max_error: f64::INFINITY,
        iterations: 0,
    };
    for iteration in 1..=MAX_ITERATIONS {
        let mut worst: f64 = 0.0;
        let steps: Vec<f64> = targets
            .iter()
            .zip(&rest)
            .map(|(&q, &rest)| {
                let (s, g) = section_field_grad(&fit.kernel, &polygon, fit.smoothing, q);
                let slope = weight * g.length().max(0.05 / fit.smoothing);
                let step = (fit.level - weight * s - rest) / slope;
                worst = f64::max(worst, step.abs());
                step
            })
            .collect();
        if worst < best.max_error {
            best.polygon.clone_from(&polygon);
            best.max_error = worst;
            best.iterations = iteration;
        }
        if worst <= fit.tolerance {
            break;
        }
        for ((v, n), step) in polygon.iter_mut().zip(&normals).zip(steps) {
            *v += *n * step.clamp(-fit.smoothing, fit.smoothing);
        }
        if polygon.iter().any(|v| !v.is_finite()) {
            break;
        }
    }
    Ok(best)
}

/// Signed distance, to first order, from `at` to the level curve of `polygon`:
/// (S - h) / |grad S|, positive inside. For checking a fit between its targets.
pub fn level_offset(fit: &SectionFit, polygon: &[DVec2], at: DVec2) -> f64 {
    let (s, g) = section_field_grad(&fit.kernel, polygon, fit.smoothing, at);
    (s - fit.level) / g.length().max(1e-12)
}

/// `n` points spaced evenly by arc length along the closed polyline `points`, from points[0].
fn resample_closed(points: &[DVec2], n: usize) -> Vec<DVec2> {
    let m = points.len();
    let lengths: Vec<f64> = (0..m)
        .map(|i| points[i].distance(points[(i + 1) % m]))
        .collect();
    let perimeter: f64 = lengths.iter().sum();
    let mut out = Vec::with_capacity(n);
    let (mut edge, mut walked) = (0, 0.0);
    for k in 0..n {
        let target = perimeter * k as f64 / n as f64;
        while edge + 1 < m && walked + lengths[edge] < target {
            walked += lengths[edge];
            edge += 1;
        }
        let t = if lengths[edge] > 0.0 {
            ((target - walked) / lengths[edge]).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(points[edge].lerp(points[(edge + 1) % m], t));
    }
    out
}

/// Unit outward normals of a CCW closed polyline at its vertices (central differences).
fn outward_normals(points: &[DVec2]) -> Vec<DVec2> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let d = points[(i + 1) % n] - points[(i + n - 1) % n];
            DVec2::new(d.y, -d.x).normalize_or_zero()
        })
        .collect()
}

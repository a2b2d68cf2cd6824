//! Where the wall is in a fractional segmentation: its contours moved onto the wall by
//! fitting the image's blurred edge, so that small lumens are not shrunk by the threshold.
//!
//! A fraction image is the lumen's indicator blurred, by the voxel's box and the scanner's
//! point-spread. Its 0.5 level lies inside a convex wall: the blurred indicator's level is
//! (k1 + k2) σ² / 2 inside, k1 and k2 the wall's principal curvatures and σ² the blur's
//! variance along each axis (Verbeek & van Vliet, "On the location error of curved edges in
//! low-pass filtered 2-D and 3-D images", IEEE PAMI 16(7), 1994), and reading that level
//! between voxel centres by interpolation of a ramp clamped at 0 and 1 adds as much again.
//! So thin lumens, read at that level, come out small (figures: docs/reconstruction.md,
//! "Edge fit").
//!
//! The voxels themselves say where the wall is. Near a contour, a voxel at signed distance d
//! from it (positive inside) holds about Φ((d + δ − k σ² / 2) / σ): Φ the normal
//! distribution function, σ the edge's spread (box and point-spread together), k the wall's
//! mean curvature k1 + k2 (the contour's 2 pi / perimeter and the wall's along the
//! skeleton, from the lumen's radius there, [`axial_shapes`]) and δ how far the contours
//! lie inside the wall; d is measured to the loft of the knots' contours, so a voxel off a
//! knot's plane is compared with the wall where it is ([`loft_distance`]). [`edge_offset`] fits δ to one knot's voxels ([`EdgeSamples`]) by
//! Gauss-Newton; [`edge_spread`] finds the σ that explains the voxels of all knots best. No
//! point-spread needs to be known, and the fit reads voxel values, not an interpolation of
//! them. A mask or a level set (vmtk's), whose values are not fractions, is not refined.
//!
//! Each knot's fit sees the grid at its own phase under the knot's plane, so fitted contours
//! scatter about the wall from knot to knot; that scatter between knots a fraction of a
//! voxel apart ([`quadratic_at`]) is smoothed away by the model (`model::refine_edges`).
//! How closely the fit finds a wall: docs/reconstruction.md, "Edge fit" (measured by
//! tests/cpu/partial_volume.rs and tests/cpu/reconstruct.rs).

use glam::{DMat4, DVec2, DVec3, DVec4};
use rayon::prelude::*;

use crate::geometry::Frame;
use crate::geometry::polygon::{perimeter, signed_area, winding_number};
use crate::volume::Volume;

/// The voxels near one knot's contour: their signed distances to it in the knot's plane
/// (positive inside), their fractions, and the wall's mean curvature k1 + k2 there, 1/mm.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EdgeSamples {
    pub distances: Vec<f64>,
    pub fractions: Vec<f64>,
    pub curvature: f64,
}

/// A branch's wall as its knots' contours give it: each clear knot's plane and contour
/// ((u, v) in its frame, closed, counter-clockwise), `None` for a knot whose contour is not
/// its lumen's alone; between two neighbouring planes the wall is their contours' loft.
pub type Wall<'a> = [Option<(&'a Frame, &'a [DVec2])>];

impl EdgeSamples {
    /// The voxels of `fractions` whose centres lie within half the coarsest voxel side of
    /// knot `index`'s plane in `wall` and, projected onto it, within `band` mm of its contour;
    /// non-finite values are left out. A voxel's distance is to the wall's loft
    /// ([`loft_distance`]): between the two knots' planes it lies between, their contours'
    /// distances interpolated by its position between the planes. Where a neighbour is
    /// missing (a branch's end, a junction's knot) it is to the knot's contour moved as
    /// `axial`, the wall's shape along the skeleton there, says ([`AxialShape::moved`]).
    /// The curvature is the contour's mean, 2 pi / perimeter, plus the axial one.
    pub fn new(
        fractions: &Volume,
        wall: &Wall,
        index: usize,
        band: f64,
        axial: AxialShape,
    ) -> EdgeSamples {
        let Some(&Some((frame, contour))) = wall.get(index) else {
            return EdgeSamples::default();
        };
        let n = contour.len();
        let perimeter = perimeter(contour);
        let mut samples = EdgeSamples {
            curvature: if perimeter > 0.0 {
                std::f64::consts::TAU / perimeter + axial.curvature
            } else {
                0.0
            },
            ..EdgeSamples::default()
        };
        if n < 3 {
            return samples;
        }
        let slab = 0.5 * fractions.spacing.max_element();
        let reach = contour.iter().map(|q| q.length()).fold(0.0, f64::max) + band;
        // The index box of the disc of `reach` in the plane, `slab` thick.
        let extent = DVec3::new(
            reach * (1.0 - frame.tangent.x * frame.tangent.x).max(0.0).sqrt(),
            reach * (1.0 - frame.tangent.y * frame.tangent.y).max(0.0).sqrt(),
            reach * (1.0 - frame.tangent.z * frame.tangent.z).max(0.0).sqrt(),
        ) + frame.tangent.abs() * slab;
        let corners = (0..8).map(|c| {
            let pick = |a: usize| if (c >> a) & 1 == 1 { 1.0 } else { -1.0 };
            fractions.index_of(frame.point + extent * DVec3::new(pick(0), pick(1), pick(2)))
        });
        let (lo, hi) = corners.fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), c| (lo.min(c), hi.max(c)),
        );
        let last = DVec3::new(
            fractions.dims[0] as f64,
            fractions.dims[1] as f64,
            fractions.dims[2] as f64,
        ) - DVec3::ONE;
        let (lo, hi) = (lo.ceil().max(DVec3::ZERO), hi.floor().min(last));
        if !(lo.is_finite() && hi.is_finite()) || lo.cmpgt(hi).any() {
            return samples;
        }
        let range = |a: usize| (lo[a] as usize)..=(hi[a] as usize);
        for k in range(2) {
            for j in range(1) {
                for i in range(0) {
                    let x = fractions.world(DVec3::new(i as f64, j as f64, k as f64));
                    let along = (x - frame.point).dot(frame.tangent);
                    if along.abs() > slab {
                        continue;
                    }
                    let own = plane_distance(frame, contour, x);
                    let value = fractions.get(i, j, k).map(f64::from);
                    let (Some(value), true) = (value, own.abs() <= band) else {
                        continue;
                    };
                    if !value.is_finite() {
                        continue;
                    }
                    let distance =
                        loft_distance(wall, index, x).unwrap_or_else(|| own + axial.moved(along));
                    samples.distances.push(distance);
                    samples.fractions.push(value);
                }
            }
        }
        samples
    }
}

/// The signed distance (positive inside) from `x`, projected onto `frame`'s plane, to the
/// `contour` in it.
fn plane_distance(frame: &Frame, contour: &[DVec2], x: DVec3) -> f64 {
    let r = x - frame.point;
    let q = DVec2::new(r.dot(frame.normal), r.dot(frame.binormal()));
    let distance = polygon_distance(contour, q);
    if winding_number(contour, q) != 0 {
        distance
    } else {
        -distance
    }
}

/// Most knots [`loft_distance`] steps past, looking for the two planes around a voxel
/// (knots closer than the slab a voxel is taken from).
const LOFT_REACH: usize = 4;

/// The signed distance from `x` to the loft of `wall`'s contours near knot `index`: from the
/// knot's plane on, towards the side `x` lies on, the first two neighbouring planes that `x`
/// lies between, and the distances to their contours weighted by how near `x` is to each
/// plane (linear along the skeleton: a throat's curvature adds r'' h^2 / 8 between knots h
/// apart). `None` where a knot on the way has no contour of its own or the branch ends
/// first. On a lumen whose centre moves along the skeleton (an eccentric lesion) the wall
/// moves by other amounts on each side, which the knot's contour moved by the mean radius's
/// slope misses and the loft follows (figures: docs/reconstruction.md, "Edge fit").
pub fn loft_distance(wall: &Wall, index: usize, x: DVec3) -> Option<f64> {
    let (frame, contour) = (*wall.get(index)?)?;
    let mut along = (x - frame.point).dot(frame.tangent);
    let mut here = (frame, contour);
    let forward = along > 0.0;
    let mut at = index;
    for _ in 0..LOFT_REACH {
        if along == 0.0 {
            return Some(plane_distance(here.0, here.1, x));
        }
        at = if forward { at + 1 } else { at.checked_sub(1)? };
        let next = (*wall.get(at)?)?;
        let next_along = (x - next.0.point).dot(next.0.tangent);
        if along * next_along <= 0.0 {
            let w = along / (along - next_along);
            return Some(
                (1.0 - w) * plane_distance(here.0, here.1, x)
                    + w * plane_distance(next.0, next.1, x),
            );
        }
        (here, along) = (next, next_along);
    }
    None
}

/// Distance from `q` to the closed polygon `contour`.
fn polygon_distance(contour: &[DVec2], q: DVec2) -> f64 {
    let n = contour.len();
    (0..n)
        .map(|i| {
            let (a, b) = (contour[i], contour[(i + 1) % n]);
            let ab = b - a;
            let t = if ab.length_squared() > 0.0 {
                ((q - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
            } else {
                0.0
            };
            q.distance(a + ab * t)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Φ, the standard normal distribution function.
fn normal_cdf(z: f64) -> f64 {
    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
}

/// Gauss-Newton iterations of [`edge_offset`], and the step below which it has converged.
const OFFSET_ITERATIONS: usize = 30;
const OFFSET_CONVERGED: f64 = 1e-7;

/// How far `samples`' contour lies inside the wall, δ mm, for an edge of spread `sigma` mm,
/// and the sum of squared residuals there: the least-squares fit of the module's edge model.
/// `None` with fewer than 8 samples, without samples on both sides of the edge, or where the
/// fit does not settle within `most` mm of the contour.
pub fn edge_offset(samples: &EdgeSamples, sigma: f64, most: f64) -> Option<(f64, f64)> {
    let n = samples.distances.len();
    let inside = samples.distances.iter().filter(|&&d| d > 0.0).count();
    if n < 8 || inside == 0 || inside == n || !(sigma > 0.0 && sigma.is_finite()) {
        return None;
    }
    let lag = 0.5 * samples.curvature * sigma * sigma;
    let density = 1.0 / (sigma * std::f64::consts::TAU.sqrt());
    let residual = |delta: f64| {
        samples
            .distances
            .iter()
            .zip(&samples.fractions)
            .map(|(&d, &v)| (v - normal_cdf((d + delta - lag) / sigma)).powi(2))
            .sum::<f64>()
    };
    let mut delta = 0.0;
    for _ in 0..OFFSET_ITERATIONS {
        let (mut gradient, mut curvature) = (0.0, 0.0);
        for (&d, &v) in samples.distances.iter().zip(&samples.fractions) {
            let z = (d + delta - lag) / sigma;
            let slope = density * (-0.5 * z * z).exp();
            gradient += (v - normal_cdf(z)) * slope;
            curvature += slope * slope;
        }
        if !(curvature > 0.0 && curvature.is_finite()) {
            return None;
        }
        let step = gradient / curvature;
        delta += step;
        if !(delta.is_finite() && delta.abs() <= most) {
            return None;
        }
        if step.abs() < OFFSET_CONVERGED {
            break;
        }
    }
    Some((delta, residual(delta)))
}

/// The edge spread σ, mm, within `range`, that fits all of `knots` best: the least total
/// residual of their [`edge_offset`]s (golden-section search to 1e-4 mm). `None` when no
/// knot can be fitted.
pub fn edge_spread(knots: &[EdgeSamples], range: (f64, f64), most: f64) -> Option<f64> {
    let total = |sigma: f64| {
        let fits: Vec<f64> = knots
            .par_iter()
            .filter_map(|k| edge_offset(k, sigma, most).map(|f| f.1))
            .collect();
        (!fits.is_empty()).then(|| fits.iter().sum::<f64>() / fits.len() as f64)
    };
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = range;
    total(0.5 * (a + b))?;
    let worst = |s: f64| total(s).unwrap_or(f64::INFINITY);
    let (mut c, mut d) = (b - golden * (b - a), a + golden * (b - a));
    let (mut fc, mut fd) = (worst(c), worst(d));
    while b - a > 1e-4 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - golden * (b - a);
            fc = worst(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + golden * (b - a);
            fd = worst(d);
        }
    }
    Some(0.5 * (a + b))
}

/// How the wall runs along the skeleton at a knot: the slope of the lumen's equivalent
/// radius sqrt(A / pi) along the skeleton, r', and the wall's curvature along it,
/// -r'' / (1 + r'^2)^(3/2), 1/mm (negative at a waist: a stenosis's throat).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxialShape {
    pub slope: f64,
    pub curvature: f64,
}

impl AxialShape {
    /// How far the wall lies further out `along` mm along the skeleton than at the knot:
    /// r' a + r'' a^2 / 2.
    pub fn moved(&self, along: f64) -> f64 {
        let second = -self.curvature * (1.0 + self.slope * self.slope).powf(1.5);
        self.slope * along + 0.5 * second * along * along
    }
}

/// The [`AxialShape`] at each of a branch's knots, from their contours' areas `areas` at
/// arc lengths `s` (increasing): the slope and second derivative of the least-squares cubic
/// of the equivalent radius through the knots within `window` mm either side
/// ([`local_polynomial`]), the default where fewer than two lie on either side. A cubic
/// follows a lesion's flank, where the slope changes within the window; means differenced
/// over the window flatten it and read a flank's slope low, which on a vessel along the
/// grid (its knots' voxels all in one slice, up to a quarter of a voxel off the plane) moves
/// the fitted wall out on one flank and in on the other (figures: docs/reconstruction.md,
/// "Edge fit"). The slope serves [`EdgeSamples`] only where the loft has no neighbouring
/// contour; the curvature serves the edge model's lag everywhere.
pub fn axial_shapes(s: &[f64], areas: &[f64], window: f64) -> Vec<AxialShape> {
    let points: Vec<(f64, f64)> = s
        .iter()
        .zip(areas)
        .map(|(&s, a)| (s, (a.max(0.0) / std::f64::consts::PI).sqrt()))
        .collect();
    s.iter()
        .map(|&at| match local_polynomial(&points, at, window, 3) {
            Some(c) => {
                let (slope, second) = (c.y, 2.0 * c.z);
                AxialShape {
                    slope,
                    curvature: -second / (1.0 + slope * slope).powf(1.5),
                }
            }
            None => AxialShape::default(),
        })
        .collect()
}

/// A contour's equivalent radius sqrt(A / pi) and its perimeter, mm.
pub fn equivalent_radius(contour: &[DVec2]) -> (f64, f64) {
    let area = signed_area(contour);
    (
        (area.max(0.0) / std::f64::consts::PI).sqrt(),
        perimeter(contour),
    )
}

/// The value at `at` of the least-squares quadratic through the `points` (s, value) within
/// `window` of it ([`local_polynomial`]). A lumen's size along its skeleton is such a
/// quadratic over a few voxels (a lesion's throat and flanks too), while the contours of
/// knots a fraction of a voxel apart scatter about it by the grid's phase under each plane
/// (figures: docs/reconstruction.md, "Edge fit").
pub fn quadratic_at(points: &[(f64, f64)], at: f64, window: f64) -> Option<f64> {
    local_polynomial(points, at, window, 2).map(|c| c.x)
}

/// The coefficients (c0, c1, c2, c3) in t = s - `at` of the least-squares polynomial of
/// `degree` (2 or 3; c3 = 0 for 2) through the `points` (s, value) within `window` of `at`:
/// `None` unless at least two lie on each side of `at`, so that it interpolates rather than
/// extrapolates, or where the fit is singular.
pub fn local_polynomial(
    points: &[(f64, f64)],
    at: f64,
    window: f64,
    degree: usize,
) -> Option<DVec4> {
    let near = points.iter().filter(|p| (p.0 - at).abs() <= window);
    let (below, above) = near.clone().fold((0, 0), |(b, a), p| {
        (b + usize::from(p.0 < at), a + usize::from(p.0 > at))
    });
    if below < 2 || above < 2 || !(2..=3).contains(&degree) {
        return None;
    }
    let cubic = if degree == 3 { 1.0 } else { 0.0 };
    let (mut normal, mut right) = (DMat4::ZERO, DVec4::ZERO);
    for &(s, value) in near {
        let t = s - at;
        let phi = DVec4::new(1.0, t, t * t, cubic * t * t * t);
        normal += DMat4::from_cols(phi * phi.x, phi * phi.y, phi * phi.z, phi * phi.w);
        right += phi * value;
    }
    normal.w_axis.w += 1.0 - cubic;
    let fitted = normal.inverse() * right;
    fitted.is_finite().then_some(fitted)
}

/// `contour` ((u, v), counter-clockwise) moved outward along its normals by `delta` mm.
pub fn moved(contour: &[DVec2], delta: f64) -> Vec<DVec2> {
    let n = contour.len();
    (0..n)
        .map(|i| {
            let along = contour[(i + 1) % n] - contour[(i + n - 1) % n];
            contour[i] + DVec2::new(along.y, -along.x).normalize_or_zero() * delta
        })
        .collect()
}

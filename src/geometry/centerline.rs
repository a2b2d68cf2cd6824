//! Branch centrelines: the C^2 interpolating cubic spline through a branch's skeleton points,
//! parameterised by arc length s in mm (`docs/field-math.md` section 8).
//!
//! The spline is written by hand: the project needs an exact arc-length parameterisation and
//! frames by double reflection (see [`super::frames`]), which no well-kept crate provides in
//! this form.
//!
//! Knots are by chord length. For a C^2 cubic interpolant, chord-length knots make the curve and
//! its length fourth-order accurate (Floater 2006, "Chordal cubic spline interpolation is
//! fourth-order accurate", IMA J. Numer. Anal. 26), and they keep the parameter speed close to
//! constant, so the arc-length table is well conditioned. Centripetal knots mainly help local
//! (Catmull-Rom) splines through very unevenly spaced points, which skeletons are not.

use glam::DVec3;

/// Why a [`Centerline`] could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum CenterlineError {
    /// Fewer than two points.
    #[error("a centreline needs at least 2 points, got {0}")]
    TooFewPoints(usize),
    /// A point has a NaN or infinite coordinate.
    #[error("centreline point {0} is not finite")]
    NonFinite(usize),
    /// A point equals the one before it.
    #[error("centreline point {0} equals the point before it")]
    Coincident(usize),
    /// The coordinates are so large (or so close) that the spline overflows `f64`.
    #[error("centreline points are out of the range that f64 can measure")]
    OutOfRange,
}

/// Nodes (positive half) and weights of 16-point Gauss-Legendre quadrature on [-1, 1].
const GAUSS_16: [(f64, f64); 8] = [
    (0.095_012_509_837_637_44, 0.189_450_610_455_068_5),
    (0.281_603_550_779_258_9, 0.182_603_415_044_923_6),
    (0.458_016_777_657_227_4, 0.169_156_519_395_002_54),
    (0.617_876_244_402_643_7, 0.149_595_988_816_576_73),
    (0.755_404_408_355_003, 0.124_628_971_255_533_87),
    (0.865_631_202_387_831_7, 0.095_158_511_682_492_78),
    (0.944_575_023_073_232_6, 0.062_253_523_938_647_89),
    (0.989_400_934_991_649_9, 0.027_152_459_411_754_095),
];

/// Relative tolerance of the arc-length table: each leaf's length is accepted when two
/// quadrature levels agree to this fraction of the segment's length per unit parameter.
const ARC_TOLERANCE: f64 = 1e-13;
/// Deepest bisection of a segment when building the arc-length table.
const MAX_DEPTH: u32 = 30;
/// Samples per segment for the coarse stage of [`Centerline::nearest`].
const NEAREST_SAMPLES: usize = 16;

/// One cubic piece r(tau) = c0 + c1 tau + c2 tau^2 + c3 tau^3, tau in [0, 1].
#[derive(Debug, Clone)]
struct Segment {
    c: [DVec3; 4],
    /// Bounding box of the Bezier control points (the piece lies inside it).
    lo: DVec3,
    hi: DVec3,
    /// Index of this piece's first leaf in `Centerline::leaves`.
    first_leaf: usize,
}

/// An entry of the arc-length table: on `seg`, parameters [t0, t1] start at arc length `s0`.
/// On a leaf, one 16-point Gauss-Legendre rule gives the arc length to the table's accuracy.
#[derive(Debug, Clone, Copy)]
struct Leaf {
    seg: usize,
    t0: f64,
    t1: f64,
    s0: f64,
}

/// A C^2 interpolating cubic spline with natural end conditions (zero second derivative at both
/// ends), queried by arc length s in mm. Two points give a straight line.
///
/// Queries clamp s to [0, `length()`] (NaN counts as 0) and cost O(log n) for n points, except
/// [`Centerline::nearest`], which is O(n). Nothing here panics.
#[derive(Debug, Clone)]
pub struct Centerline {
    points: Vec<DVec3>,
    /// Chord-length knot of each point.
    knots: Vec<f64>,
    segments: Vec<Segment>,
    leaves: Vec<Leaf>,
    length: f64,
}

impl Centerline {
    /// The spline through `points`, in order.
    ///
    /// Errors for fewer than 2 points, a non-finite coordinate, a point equal to the one before
    /// it, or coordinates so extreme that the spline or its length overflows.
    pub fn new(points: &[DVec3]) -> Result<Self, CenterlineError> {
        let n = points.len();
        if n < 2 {
            return Err(CenterlineError::TooFewPoints(n));
        }
        if let Some(i) = points.iter().position(|p| !p.is_finite()) {
            return Err(CenterlineError::NonFinite(i));
        }
        let mut h = Vec::with_capacity(n - 1);
        for (i, w) in points.windows(2).enumerate() {
            let d = w[1].distance(w[0]);
            if d == 0.0 {
                return Err(CenterlineError::Coincident(i + 1));
            }
            if !d.is_finite() {
                return Err(CenterlineError::OutOfRange);
            }
            h.push(d);
        }
        let m = natural_second_derivatives(points, &h);
        let mut knots = Vec::with_capacity(n);
        knots.push(0.0);
        let mut segments = Vec::with_capacity(n - 1);
        let mut leaves = Vec::new();
        let mut length = 0.0;
        for i in 0..n - 1 {
            let (p0, p1, hh) = (points[i], points[i + 1], h[i] * h[i]);
            let c = [
                p0,
                (p1 - p0) - hh * (2.0 * m[i] + m[i + 1]) / 6.0,
                hh * m[i] / 2.0,
                hh * (m[i + 1] - m[i]) / 6.0,
            ];
            let bezier = [
                c[0],
                c[0] + c[1] / 3.0,
                c[0] + c[1] * (2.0 / 3.0) + c[2] / 3.0,
                p1,
            ];
            let lo = bezier.iter().fold(DVec3::INFINITY, |a, b| a.min(*b));
            let hi = bezier.iter().fold(DVec3::NEG_INFINITY, |a, b| a.max(*b));
            let seg = Segment {
                c,
                lo,
                hi,
                first_leaf: leaves.len(),
            };
            if !c.iter().all(|v| v.is_finite()) {
                return Err(CenterlineError::OutOfRange);
            }
            length = seg.build_leaves(i, length, &mut leaves);
            knots.push(knots[i] + h[i]);
            segments.push(seg);
        }
        if !length.is_finite() {
            return Err(CenterlineError::OutOfRange);
        }
        Ok(Self {
            points: points.to_vec(),
            knots,
            segments,
            leaves,
            length,
        })
    }

    /// The points the spline interpolates.
    pub fn points(&self) -> &[DVec3] {
        &self.points
    }

    /// Total arc length in mm (to about 1e-13 relative).
    pub fn length(&self) -> f64 {
        self.length
    }

    /// The arc length at each of [`Centerline::points`], in order: 0 at the first, the
    /// length at the last.
    pub fn point_arc_lengths(&self) -> Vec<f64> {
        let starts = self
            .segments
            .iter()
            .map(|seg| self.leaves[seg.first_leaf].s0);
        starts.chain([self.length]).collect()
    }

    /// The chord-length spline parameter at arc length s (in [0, sum of chord lengths]),
    /// solved to 1e-12 relative to the local table step.
    pub fn param(&self, s: f64) -> f64 {
        let (i, tau) = self.locate(s);
        self.knots[i] + tau * (self.knots[i + 1] - self.knots[i])
    }

    /// The point at arc length s.
    pub fn point(&self, s: f64) -> DVec3 {
        let (i, tau) = self.locate(s);
        self.segments[i].eval(tau)
    }

    /// The unit tangent dS/ds at arc length s.
    pub fn tangent(&self, s: f64) -> DVec3 {
        let (i, tau) = self.locate(s);
        arc_derivatives(&self.segments[i], tau).0
    }

    /// The curvature vector d^2 S/ds^2 at arc length s (length = curvature in 1/mm, pointing to
    /// the centre of curvature). Zero at the ends (natural end conditions).
    pub fn curvature_vector(&self, s: f64) -> DVec3 {
        let (i, tau) = self.locate(s);
        arc_derivatives(&self.segments[i], tau).1
    }

    /// The arc length of the curve point nearest to `p`, in [0, length] (the last piece's
    /// arc, summed, can round a hair past the length), and the distance to it.
    ///
    /// Global: every piece whose control-point box is nearer than the best distance found so
    /// far is sampled at 17 parameters and each sampled local minimum is refined by Newton's
    /// method on (S - p) . S' = 0. A piece's distance function is a degree-6 polynomial, so this
    /// finds the true minimum unless two of its local minima lie within 1/16 of the piece's
    /// parameter range. O(n). For a non-finite `p` the distance is NaN.
    pub fn nearest(&self, p: DVec3) -> (f64, f64) {
        let bound = |seg: &Segment| p.distance(p.clamp(seg.lo, seg.hi));
        let first = (0..self.segments.len())
            .min_by(|&a, &b| bound(&self.segments[a]).total_cmp(&bound(&self.segments[b])))
            .unwrap_or(0);
        let (t, d) = self.segments[first].nearest(p);
        let mut best = (first, t, d);
        for (i, seg) in self.segments.iter().enumerate() {
            if i != first && bound(seg) < best.2 {
                let (t, d) = seg.nearest(p);
                if d < best.2 {
                    best = (i, t, d);
                }
            }
        }
        (
            self.arc_length_at(best.0, best.1).clamp(0.0, self.length),
            best.2,
        )
    }

    /// Arc length at parameter `tau` of piece `i`.
    fn arc_length_at(&self, i: usize, tau: f64) -> f64 {
        let end = self
            .segments
            .get(i + 1)
            .map_or(self.leaves.len(), |s| s.first_leaf);
        let leaves = &self.leaves[self.segments[i].first_leaf..end];
        let k = leaves.partition_point(|l| l.t0 <= tau).saturating_sub(1);
        let leaf = leaves[k];
        leaf.s0 + self.segments[i].arc(leaf.t0, tau)
    }

    /// The piece and its parameter at arc length s: table lookup, then safeguarded Newton.
    fn locate(&self, s: f64) -> (usize, f64) {
        let s = if s.is_nan() {
            0.0
        } else {
            s.clamp(0.0, self.length)
        };
        let k = self.leaves.partition_point(|l| l.s0 <= s).saturating_sub(1);
        let leaf = self.leaves[k];
        let s1 = self.leaves.get(k + 1).map_or(self.length, |l| l.s0);
        let seg = &self.segments[leaf.seg];
        let target = s - leaf.s0;
        let span = s1 - leaf.s0;
        let (mut lo, mut hi) = (leaf.t0, leaf.t1);
        let mut tau = if span > 0.0 {
            lo + (hi - lo) * (target / span)
        } else {
            lo
        };
        for _ in 0..100 {
            let f = seg.arc(leaf.t0, tau) - target;
            if f.abs() <= 1e-12 * span {
                break;
            }
            if f < 0.0 {
                lo = tau;
            } else {
                hi = tau;
            }
            let next = tau - f / seg.speed(tau);
            tau = if next > lo && next < hi {
                next
            } else {
                0.5 * (lo + hi)
            };
            if hi - lo <= f64::EPSILON * hi.abs() {
                break;
            }
        }
        (leaf.seg, tau)
    }
}

impl Segment {
    fn eval(&self, t: f64) -> DVec3 {
        let c = &self.c;
        c[0] + t * (c[1] + t * (c[2] + t * c[3]))
    }

    fn d1(&self, t: f64) -> DVec3 {
        let c = &self.c;
        c[1] + t * (2.0 * c[2] + 3.0 * t * c[3])
    }

    fn d2(&self, t: f64) -> DVec3 {
        2.0 * self.c[2] + 6.0 * t * self.c[3]
    }

    fn speed(&self, t: f64) -> f64 {
        self.d1(t).length()
    }

    /// Arc length from `a` to `b` by 16-point Gauss-Legendre.
    fn arc(&self, a: f64, b: f64) -> f64 {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        let sum: f64 = GAUSS_16
            .iter()
            .map(|&(x, w)| w * (self.speed(mid - half * x) + self.speed(mid + half * x)))
            .sum();
        half * sum
    }

    /// Appends this piece's (index `i`) arc-length leaves, starting at arc length `s0`, by
    /// adaptive bisection; returns the arc length at its end.
    fn build_leaves(&self, i: usize, s0: f64, leaves: &mut Vec<Leaf>) -> f64 {
        let tol = ARC_TOLERANCE * self.arc(0.0, 1.0);
        let mut s = s0;
        // Depth-first, left to right, so leaves come out in parameter order.
        let mut stack = vec![(0.0, 1.0, 0)];
        while let Some((a, b, depth)) = stack.pop() {
            let m = 0.5 * (a + b);
            let (left, right) = (self.arc(a, m), self.arc(m, b));
            let converged = (left + right - self.arc(a, b)).abs() <= tol * (b - a);
            if converged || depth >= MAX_DEPTH || !(left + right).is_finite() {
                leaves.push(Leaf {
                    seg: i,
                    t0: a,
                    t1: m,
                    s0: s,
                });
                leaves.push(Leaf {
                    seg: i,
                    t0: m,
                    t1: b,
                    s0: s + left,
                });
                s += left + right;
            } else {
                stack.push((m, b, depth + 1));
                stack.push((a, m, depth + 1));
            }
        }
        s
    }

    /// Parameter in [0, 1] of this piece's point nearest to `p`, and the distance.
    fn nearest(&self, p: DVec3) -> (f64, f64) {
        let dist2 = |t: f64| self.eval(t).distance_squared(p);
        let step = 1.0 / NEAREST_SAMPLES as f64;
        let d: [f64; NEAREST_SAMPLES + 1] = std::array::from_fn(|k| dist2(k as f64 * step));
        let mut best = (0.0, d[0]);
        for k in 0..=NEAREST_SAMPLES {
            let left = k == 0 || d[k] <= d[k - 1];
            let right = k == NEAREST_SAMPLES || d[k] <= d[k + 1];
            if !(left && right) {
                continue;
            }
            let lo = (k as f64 - 1.0).max(0.0) * step;
            let hi = (k as f64 + 1.0).min(NEAREST_SAMPLES as f64) * step;
            let mut t = k as f64 * step;
            for _ in 0..30 {
                let (r, d1) = (self.eval(t) - p, self.d1(t));
                let g = r.dot(d1);
                let dg = d1.length_squared() + r.dot(self.d2(t));
                if dg <= 0.0 {
                    break;
                }
                let next = (t - g / dg).clamp(lo, hi);
                let moved = (next - t).abs();
                t = next;
                if moved <= 1e-15 {
                    break;
                }
            }
            for (t, d) in [(k as f64 * step, d[k]), (t, dist2(t))] {
                if d < best.1 {
                    best = (t, d);
                }
            }
        }
        (best.0, best.1.sqrt())
    }
}

/// Unit tangent and curvature vector (derivatives by arc length) of `seg` at `tau`. Where the
/// parameter speed vanishes (a cusp), the tangent is the direction of the second derivative and
/// the curvature vector is zero.
fn arc_derivatives(seg: &Segment, tau: f64) -> (DVec3, DVec3) {
    let (d1, d2) = (seg.d1(tau), seg.d2(tau));
    match d1.try_normalize() {
        Some(t) => (t, (d2 - d2.dot(t) * t) / d1.length_squared()),
        None => (d2.try_normalize().unwrap_or(DVec3::X), DVec3::ZERO),
    }
}

/// Second derivatives (by chord-length parameter) at the points of the natural cubic spline:
/// zero at both ends, the C^2 tridiagonal system solved by the Thomas algorithm inside. The
/// system is strictly diagonally dominant, so no pivoting is needed.
fn natural_second_derivatives(p: &[DVec3], h: &[f64]) -> Vec<DVec3> {
    let n = p.len();
    let mut cp = vec![0.0; n];
    let mut dp = vec![DVec3::ZERO; n];
    for i in 1..n - 1 {
        let (a, c) = (h[i - 1], h[i]);
        let d = 6.0 * ((p[i + 1] - p[i]) / c - (p[i] - p[i - 1]) / a);
        let w = 2.0 * (a + c) - a * cp[i - 1];
        cp[i] = c / w;
        dp[i] = (d - a * dp[i - 1]) / w;
    }
    let mut m = vec![DVec3::ZERO; n];
    for i in (1..n - 1).rev() {
        m[i] = dp[i] - cp[i] * m[i + 1];
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wiggle() -> Centerline {
        let pts: Vec<DVec3> = (0..12)
            .map(|i| {
                let x = i as f64 * 1.7;
                DVec3::new(x, 3.0 * (0.6 * x).sin(), 0.2 * x * x)
            })
            .collect();
        Centerline::new(&pts).unwrap()
    }

    #[test]
    fn c2_at_knots() {
        let c = wiggle();
        for w in c.segments.windows(2) {
            let (t0, k0) = arc_derivatives(&w[0], 1.0);
            let (t1, k1) = arc_derivatives(&w[1], 0.0);
            assert!(w[0].eval(1.0).distance(w[1].eval(0.0)) < 1e-12);
            assert!(t0.distance(t1) < 1e-12, "tangent jump {}", t0.distance(t1));
            assert!(k0.distance(k1) < 1e-9, "curvature jump {}", k0.distance(k1));
        }
    }

    /// The table's arc lengths agree with an independent composite rule (256 Gauss-Legendre
    /// panels per piece) to 1e-9 mm, and `locate` inverts them.
    #[test]
    fn arc_length_matches_dense_quadrature() {
        let c = wiggle();
        let dense = |seg: &Segment, t: f64| -> f64 {
            (0..256)
                .map(|k| seg.arc(t * k as f64 / 256.0, t * (k + 1) as f64 / 256.0))
                .sum()
        };
        let mut total = 0.0;
        for (i, seg) in c.segments.iter().enumerate() {
            for &t in &[0.13, 0.5, 0.77] {
                let s = total + dense(seg, t);
                let err = (c.arc_length_at(i, t) - s).abs();
                assert!(err < 1e-11, "arc length error {err}");
                let (j, tau) = c.locate(s);
                assert_eq!(j, i);
                assert!((tau - t).abs() < 1e-11, "tau {tau} vs {t}");
            }
            total += dense(seg, 1.0);
        }
        assert!(
            (c.length() - total).abs() < 1e-9,
            "{} vs {total}",
            c.length()
        );
    }

    #[test]
    fn param_runs_over_chord_knots() {
        let c = wiggle();
        assert_eq!(c.param(0.0), 0.0);
        assert!((c.param(c.length()) - c.knots[c.knots.len() - 1]).abs() < 1e-12);
    }
}

//! The section field S: a polygon's indicator convolved with the separable kernel
//! (field-math.md section 3, thesis eq. 4.4), evaluated exactly edge by edge.

use glam::DVec2;

use super::Kernel;
use super::work::Tally;

/// S(x, y) of `polygon` (CCW, section-local mm) with kernel width `delta`.
pub fn section_field(kernel: &Kernel, polygon: &[DVec2], delta: f64, at: DVec2) -> f64 {
    polygon_sum::<false>(kernel, polygon, delta, at, &mut ()).0
}

/// S(x, y) and its gradient (dS/dx, dS/dy), both exact: the derivatives are the same
/// edge integrals with K_m' or K_m in place of K_m or H_m, polynomials of degree 4m that the
/// same Gauss-Legendre rule integrates exactly.
pub fn section_field_grad(
    kernel: &Kernel,
    polygon: &[DVec2],
    delta: f64,
    at: DVec2,
) -> (f64, DVec2) {
    polygon_sum::<true>(kernel, polygon, delta, at, &mut ())
}

/// The bound on |grad S| of field-math.md section 7: 2 sqrt(2) c_m / delta.
pub fn section_field_lipschitz(kernel: &Kernel, delta: f64) -> f64 {
    2.0 * std::f64::consts::SQRT_2 * kernel.peak() / delta
}

/// Sums the edge terms in coordinates centred on `at` and scaled by 1/delta, where the
/// kernel has unit width: S = sum_e sigma_e integral K(X) H(L_e(X)) dX over X in [-1, 1].
/// `tally` counts the edges and pieces ([`Tally`]).
pub(super) fn polygon_sum<const GRAD: bool>(
    kernel: &Kernel,
    polygon: &[DVec2],
    delta: f64,
    at: DVec2,
    tally: &mut impl Tally,
) -> (f64, DVec2) {
    let inv = 1.0 / delta;
    let window = kernel_window(at.x, delta);
    let mut value = 0.0;
    let mut grad = DVec2::ZERO;
    let Some(&last) = polygon.last() else {
        return (0.0, DVec2::ZERO);
    };
    tally.edges(polygon.len());
    // Edges from the closing one (last -> first) on, carrying the previous vertex: the
    // shader's order, which avoids an integer modulo per edge.
    let previous = std::iter::once(last).chain(polygon.iter().copied());
    for (p, q) in previous.zip(polygon.iter().copied()) {
        if outside_window(p.x, q.x, window) {
            continue;
        }
        let a = (p - at) * inv;
        let b = (q - at) * inv;
        let (s, g) = edge_term::<GRAD>(kernel, a, b, tally);
        value += s;
        grad += g;
    }
    (value, -grad * inv)
}

/// The kernel's window in u around `x`, widened by a relative 1e-9 so that rounding can
/// never make [`outside_window`] skip an edge that [`EdgePieces::new`] would keep.
#[inline]
fn kernel_window(x: f64, delta: f64) -> (f64, f64) {
    let reach = delta * (1.0 + 1e-9);
    (x - reach, x + reach)
}

/// Whether the edge spanning u in [min(u0, u1), max(u0, u1)] misses the window: its term is
/// then exactly 0, and it is skipped before its vertices are transformed.
#[inline]
fn outside_window(u0: f64, u1: f64, window: (f64, f64)) -> bool {
    u0.max(u1) <= window.0 || u0.min(u1) >= window.1
}

/// Where a piece of an edge's integration interval lies relative to the kernel band.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Piece {
    /// The edge is at least one kernel width above: the integrand is K alone, closed form.
    Above,
    /// The edge crosses the band |L| < 1: a polynomial piece, by Gauss-Legendre.
    Band,
    /// The edge is at least one kernel width below: the piece is zero.
    Below,
}

/// One edge in unit-width coordinates, its integration interval [-1, 1] n [x_left, x_right]
/// cut where the edge line L leaves the band |L| < 1: always three pieces
/// [cuts[0], cuts[1]], [cuts[1], cuts[2]], [cuts[2], cuts[3]], some of them empty, so that the
/// shader's `EdgePieces` needs no dynamic indexing.
struct EdgePieces {
    sigma: f64,
    a: DVec2,
    slope: f64,
    cuts: [f64; 4],
}

impl EdgePieces {
    /// `None` for a vertical edge or one outside the kernel's window in x.
    #[inline]
    fn new(a: DVec2, b: DVec2) -> Option<EdgePieces> {
        if a.x == b.x {
            return None;
        }
        let lo = a.x.min(b.x).max(-1.0);
        let hi = a.x.max(b.x).min(1.0);
        if lo >= hi {
            return None;
        }
        let slope = (b.y - a.y) / (b.x - a.x);
        let (mut c1, mut c2) = (hi, hi);
        if slope != 0.0 {
            let below = a.x + (-1.0 - a.y) / slope;
            let above = a.x + (1.0 - a.y) / slope;
            c1 = below.min(above).clamp(lo, hi);
            c2 = below.max(above).clamp(lo, hi);
        }
        Some(EdgePieces {
            sigma: if a.x > b.x { 1.0 } else { -1.0 },
            a,
            slope,
            cuts: [lo, c1, c2, hi],
        })
    }

    /// L(x), the edge's height at x.
    #[inline]
    fn line(&self, x: f64) -> f64 {
        self.a.y + (x - self.a.x) * self.slope
    }

    /// Calls `f(x1, x2, piece)` for each non-empty piece, left to right.
    #[inline]
    fn for_each(&self, mut f: impl FnMut(f64, f64, Piece)) {
        for piece in self.cuts.windows(2) {
            let (x1, x2) = (piece[0], piece[1]);
            if x2 <= x1 {
                continue;
            }
            let mid = self.line(0.5 * (x1 + x2));
            let kind = if mid >= 1.0 {
                Piece::Above
            } else if mid > -1.0 {
                Piece::Band
            } else {
                Piece::Below
            };
            f(x1, x2, kind);
        }
    }
}

/// One edge's signed term of S in unit-width coordinates, and (when `GRAD`) the integrals
/// (sum of K' H, sum of K K) whose negatives over delta are dS/dx and dS/dy.
#[inline]
fn edge_term<const GRAD: bool>(
    kernel: &Kernel,
    a: DVec2,
    b: DVec2,
    tally: &mut impl Tally,
) -> (f64, DVec2) {
    let Some(edge) = EdgePieces::new(a, b) else {
        return (0.0, DVec2::ZERO);
    };
    tally.edge_in_window();
    let mut value = 0.0;
    let mut grad = DVec2::ZERO;
    edge.for_each(|x1, x2, piece| match piece {
        Piece::Above => {
            tally.piece(false);
            value += kernel.h(x2) - kernel.h(x1);
            if GRAD {
                grad.x += kernel.k(x2) - kernel.k(x1);
            }
        }
        Piece::Band => {
            tally.piece(true);
            let line = |x| edge.line(x);
            value += kernel.integrate(x1, x2, |x| kernel.k(x) * kernel.h(line(x)));
            if GRAD {
                grad.x += kernel.integrate(x1, x2, |x| kernel.dk(x) * kernel.h(line(x)));
                grad.y += kernel.integrate(x1, x2, |x| kernel.k(x) * kernel.k(line(x)));
            }
        }
        Piece::Below => {}
    });
    (edge.sigma * value, edge.sigma * grad)
}

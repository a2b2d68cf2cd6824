//! The section field S: a polygon's indicator convolved with the separable kernel
//! (sis-math.md section 3, thesis eq. 4.4), evaluated exactly edge by edge.

use glam::DVec2;

use super::Kernel;

/// S(x, y) of `polygon` (CCW, section-local mm) with kernel width `delta`.
pub fn section_field(kernel: &Kernel, polygon: &[DVec2], delta: f64, at: DVec2) -> f64 {
    polygon_sum::<false>(kernel, polygon, delta, at).0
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
    polygon_sum::<true>(kernel, polygon, delta, at)
}

/// The bound on |grad S| of sis-math.md section 7: 2 sqrt(2) c_m / delta.
pub fn section_field_lipschitz(kernel: &Kernel, delta: f64) -> f64 {
    2.0 * std::f64::consts::SQRT_2 * kernel.peak() / delta
}

/// Sums the edge terms in coordinates centred on `at` and scaled by 1/delta, where the
/// kernel has unit width: S = sum_e sigma_e integral K(X) H(L_e(X)) dX over X in [-1, 1].
fn polygon_sum<const GRAD: bool>(
    kernel: &Kernel,
    polygon: &[DVec2],
    delta: f64,
    at: DVec2,
) -> (f64, DVec2) {
    let inv = 1.0 / delta;
    let mut value = 0.0;
    let mut grad = DVec2::ZERO;
    let n = polygon.len();
    for k in 0..n {
        let a = (polygon[k] - at) * inv;
        let b = (polygon[(k + 1) % n] - at) * inv;
        let (s, g) = edge_term::<GRAD>(kernel, a, b);
        value += s;
        grad += g;
    }
    (value, -grad * inv)
}

/// One edge's signed term of S in unit-width coordinates, and (when `GRAD`) the integrals
/// (sum of K' H, sum of K K) whose negatives over delta are dS/dx and dS/dy.
#[inline]
fn edge_term<const GRAD: bool>(kernel: &Kernel, a: DVec2, b: DVec2) -> (f64, DVec2) {
    let none = (0.0, DVec2::ZERO);
    if a.x == b.x {
        return none;
    }
    let (left, right) = (a.x.min(b.x), a.x.max(b.x));
    let lo = left.max(-1.0);
    let hi = right.min(1.0);
    if lo >= hi {
        return none;
    }
    let sigma = if a.x > b.x { 1.0 } else { -1.0 };
    let slope = (b.y - a.y) / (b.x - a.x);
    let line = |x: f64| a.y + (x - a.x) * slope;
    // Split [lo, hi] where the edge crosses the kernel band |L| = 1.
    let mut cuts = [lo, hi, hi, hi];
    let mut count = 1;
    if slope != 0.0 {
        for level in [-1.0, 1.0] {
            let x = a.x + (level - a.y) / slope;
            if x > lo && x < hi {
                cuts[count] = x;
                count += 1;
            }
        }
        if count == 3 && cuts[1] > cuts[2] {
            cuts.swap(1, 2);
        }
    }
    cuts[count] = hi;
    let mut value = 0.0;
    let mut grad = DVec2::ZERO;
    for piece in cuts[..=count].windows(2) {
        let (x1, x2) = (piece[0], piece[1]);
        if x2 <= x1 {
            continue;
        }
        let mid = line(0.5 * (x1 + x2));
        if mid >= 1.0 {
            value += kernel.h(x2) - kernel.h(x1);
            if GRAD {
                grad.x += kernel.k(x2) - kernel.k(x1);
            }
        } else if mid > -1.0 {
            value += kernel.integrate(x1, x2, |x| kernel.k(x) * kernel.h(line(x)));
            if GRAD {
                grad.x += kernel.integrate(x1, x2, |x| kernel.dk(x) * kernel.h(line(x)));
                grad.y += kernel.integrate(x1, x2, |x| kernel.k(x) * kernel.k(line(x)));
            }
        }
    }
    (sigma * value, sigma * grad)
}

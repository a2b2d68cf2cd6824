//! Union of branches by the smooth maximum (field-math.md section 6, thesis eq. 4.9-4.10).

use super::Kernel;

/// |x|_delta_b = delta_b A(|x| / delta_b); |x| when `blend` = 0.
#[inline]
pub fn smooth_abs(kernel: &Kernel, blend: f64, x: f64) -> f64 {
    if blend <= 0.0 {
        x.abs()
    } else {
        blend * kernel.smooth_abs_unit(x.abs() / blend)
    }
}

/// smax(a, b) = (a + b + |a - b|_delta_b) / 2; max(a, b) when `blend` = 0.
/// smax >= max, with equality when |a - b| >= delta_b.
#[inline]
pub fn smooth_max(kernel: &Kernel, blend: f64, a: f64, b: f64) -> f64 {
    if blend <= 0.0 {
        a.max(b)
    } else {
        0.5 * (a + b + smooth_abs(kernel, blend, a - b))
    }
}

/// smax(a, b) and its partial derivatives: d/da = H_m((a - b)/delta_b), d/db = 1 - d/da.
/// For the hard union the derivative follows the larger argument (the first on a tie).
#[inline]
pub fn smooth_max_grad(kernel: &Kernel, blend: f64, a: f64, b: f64) -> (f64, f64, f64) {
    if blend <= 0.0 {
        return if a >= b { (a, 1.0, 0.0) } else { (b, 0.0, 1.0) };
    }
    let da = kernel.h((a - b) / blend);
    (smooth_max(kernel, blend, a, b), da, 1.0 - da)
}

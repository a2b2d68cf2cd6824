//! The PSP weight of a section along the skeleton (field-math.md section 2, thesis eq. 4.6-4.7).

use super::Kernel;

/// W(t) = H_m((b - t)/delta_t) - H_m((a - t)/delta_t): the indicator of `extent` = [a, b]
/// convolved with K_delta_t. In [0, 1]; exactly 0 for t outside [a - delta_t, b + delta_t].
#[inline]
pub fn psp_weight(kernel: &Kernel, extent: (f64, f64), falloff: f64, t: f64) -> f64 {
    let inv = 1.0 / falloff;
    kernel.h((extent.1 - t) * inv) - kernel.h((extent.0 - t) * inv)
}

/// W(t) and dW/dt.
#[inline]
pub fn psp_weight_grad(kernel: &Kernel, extent: (f64, f64), falloff: f64, t: f64) -> (f64, f64) {
    let inv = 1.0 / falloff;
    let (zb, za) = ((extent.1 - t) * inv, (extent.0 - t) * inv);
    let w = kernel.h(zb) - kernel.h(za);
    let dw = (kernel.k(za) - kernel.k(zb)) * inv;
    (w, dw)
}

/// The bound on |dW/dt| of field-math.md section 7: 2 c_m / delta_t, or c_m / delta_t when
/// the two kernel ramps do not overlap (b - a >= 2 delta_t).
pub fn psp_weight_lipschitz(kernel: &Kernel, extent: (f64, f64), falloff: f64) -> f64 {
    let ramps = if extent.1 - extent.0 >= 2.0 * falloff {
        1.0
    } else {
        2.0
    };
    ramps * kernel.peak() / falloff
}

//! The float64 reference ray cast that the shaders' marching is tested against: fixed fine
//! steps along the ray, then bisection, with none of the bounds or the grid that the marching
//! under test relies on (F through the support-box index, which is exactly F by brute force).

use angioscope::field::VesselField;
use glam::DVec3;

/// Step of [`reference_hit`], mm: finer than any wall the tests build (0.3 mm) by 15x.
pub const REFERENCE_STEP: f64 = 0.02;

/// The distance along the unit direction `d` from `o` to the first point where F changes
/// from its sign at `o` (F > 0 counts as inside, F <= 0 as outside), up to `far`; found by
/// steps of `step` mm and 60 bisections. `None` when F keeps its sign that far.
pub fn reference_hit(field: &VesselField, o: DVec3, d: DVec3, far: f64, step: f64) -> Option<f64> {
    let inside = |t: f64| field.value(o + d * t) > 0.0;
    let side = inside(0.0);
    let mut t0 = 0.0;
    loop {
        if t0 >= far {
            return None;
        }
        let t1 = (t0 + step).min(far);
        if inside(t1) != side {
            let (mut lo, mut hi) = (t0, t1);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if inside(mid) == side {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Some(0.5 * (lo + hi));
        }
        t0 = t1;
    }
}

//! The distance from a point in the lumen to the nearest wall, for the explorer's readout:
//! an estimate cheap enough for every frame (about a thousand evaluations of F), not a
//! certified bound (collision, in `navigation::collision`, is the certified part).

use glam::DVec3;

use crate::field::VesselField;

/// Directions the rays take: the 6 axes and the 8 diagonals.
const DIRECTIONS: usize = 14;
/// First ray step, mm; the step grows as 10% of the distance travelled, so a wall at distance
/// t is bracketed within max(0.25, 0.1 t) and then found by bisection to 1e-4 mm.
const FIRST_STEP: f64 = 0.25;
const NEWTON_STEPS: usize = 12;

/// The estimated distance from `p` to the nearest wall (F = 0) within `reach` mm: the least
/// of the distance to the foot point reached from `p` by Newton steps on F along grad F
/// (the nearest wall of a vessel that is locally a tube) and the first wall along 14 rays.
/// `None` when `p` is not in the lumen (F <= 0, NaN) or no wall was found within `reach`.
pub fn nearest_wall(field: &VesselField, p: DVec3, reach: f64) -> Option<f64> {
    let positive = |v: f64| v > 0.0;
    if !positive(field.value(p)) || !positive(reach) {
        return None;
    }
    let foot = newton_foot(field, p)
        .map(|q| q.distance(p))
        .filter(|&d| d <= reach);
    let rays = (0..DIRECTIONS).filter_map(|k| {
        let d = if k < 6 {
            let mut v = DVec3::ZERO;
            v[k / 2] = if k % 2 == 0 { 1.0 } else { -1.0 };
            v
        } else {
            let k = k - 6;
            let s = |bit: usize| if k & bit == 0 { 1.0 } else { -1.0 };
            DVec3::new(s(1), s(2), s(4)).normalize()
        };
        first_wall(field, p, d, reach)
    });
    foot.into_iter().chain(rays).min_by(f64::total_cmp)
}

/// Newton's method for F = 0 from `p` along grad F; `None` where it does not converge.
fn newton_foot(field: &VesselField, p: DVec3) -> Option<DVec3> {
    let mut q = p;
    for _ in 0..NEWTON_STEPS {
        let (f, g) = field.value_grad(q);
        let g2 = g.length_squared();
        if !(f.is_finite() && g2 > 1e-12) {
            return None;
        }
        let step = g * (f / g2);
        q -= step.clamp_length_max(1.0);
        if step.length() < 1e-6 {
            return Some(q);
        }
    }
    None
}

/// The first wall along the ray from `p` in direction `d`, by growing steps and bisection.
fn first_wall(field: &VesselField, p: DVec3, d: DVec3, reach: f64) -> Option<f64> {
    let mut t = 0.0;
    while t < reach {
        let next = (t + FIRST_STEP.max(0.1 * t)).min(reach);
        if field.value(p + d * next) <= 0.0 {
            let (mut lo, mut hi) = (t, next);
            while hi - lo > 1e-4 {
                let mid = 0.5 * (lo + hi);
                if field.value(p + d * mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Some(hi);
        }
        t = next;
    }
    None
}

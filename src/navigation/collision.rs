//! Collision with the wall by the field itself, with no potential field: a camera never
//! reaches F <= margin. Every motion is swept with steps that the Lipschitz bound of F around
//! the camera proves safe ([`region_bound`]), so no speed tunnels through a wall however thin.

use glam::DVec3;

use crate::field::{Aabb, VesselField, region_bound};

/// Steps shorter than this, mm, end a sweep: the camera is at the margin.
pub const MIN_STEP: f64 = 1e-4;
/// The reach of one step's bound, mm: the box around the camera the bound covers.
const REACH: f64 = 1.0;
/// Most sweeps of one motion: the first, then slides along the wall.
const SLIDES: usize = 3;
/// The first sweep of a motion stops this much (in F) above the margin, so that the slides
/// that follow, held to the margin itself, have room for steps of a useful length.
pub const SKIN: f64 = 0.05;

/// The end of a swept motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sweep {
    /// Where the camera ends, F > margin there.
    pub position: DVec3,
    /// Whether the wall stopped the motion short of its end.
    pub blocked: bool,
}

/// The largest step from `p` (where F = f > margin) that keeps F > margin, mm, up to REACH:
/// (f - margin) / L over the box of half-size REACH around p.
fn safe_step(field: &VesselField, p: DVec3, f: f64, margin: f64, scratch: &mut Vec<f64>) -> f64 {
    let region = Aabb {
        min: p - DVec3::splat(REACH),
        max: p + DVec3::splat(REACH),
    };
    let candidates = field.index().meeting(&region);
    let l = region_bound(field, &region, &candidates, scratch).lipschitz;
    if l <= 0.0 {
        REACH
    } else {
        ((f - margin) / l).min(REACH)
    }
}

/// Moves from `from` towards `to` in a straight line, as far as F > margin is proven along
/// the way. `from` must have F > margin (else the camera stays there, blocked).
///
/// Each step s from p satisfies s <= (F(p) - margin) / L with L bounding |grad F| within
/// REACH of p, so F > margin on the whole step (F's jumps, field-math.md section 6, happen only
/// where F < 0 <= margin; a negative or NaN margin counts as 0). Steps shrink geometrically
/// towards the wall; a step below [`MIN_STEP`] ends the sweep there.
pub fn sweep(field: &VesselField, from: DVec3, to: DVec3, margin: f64) -> Sweep {
    let margin = margin.max(0.0);
    // False for NaN too: a point is clear only when F is provably above the margin.
    let clear = |f: f64| f > margin;
    let mut scratch = Vec::new();
    let total = from.distance(to);
    let mut p = from;
    let mut f = field.value(p);
    if !clear(f) || !total.is_finite() {
        return Sweep {
            position: from,
            blocked: total > 0.0,
        };
    }
    if total == 0.0 {
        return Sweep {
            position: from,
            blocked: false,
        };
    }
    let d = (to - from) / total;
    let mut travelled = 0.0;
    while travelled < total {
        let s = safe_step(field, p, f, margin, &mut scratch).min(total - travelled);
        if s < MIN_STEP && travelled + s < total {
            return Sweep {
                position: p,
                blocked: true,
            };
        }
        travelled += s;
        let q = from + d * travelled;
        let fq = field.value(q);
        if !clear(fq) {
            // Rounding at the margin itself: stay at the last proven point.
            return Sweep {
                position: p,
                blocked: true,
            };
        }
        p = q;
        f = fq;
    }
    Sweep {
        position: p,
        blocked: false,
    }
}

/// Moves the camera by `motion` from `from`, sliding along the wall when blocked: the part of
/// the motion left is stripped of its component along grad F (into the wall) and swept again,
/// up to three times, so that a camera pushed into the wall at an angle glides along it
/// instead of stopping dead. The first sweep keeps [`SKIN`] above the margin, the slides the
/// margin itself: F > margin wherever the camera goes.
pub fn move_camera(field: &VesselField, from: DVec3, motion: DVec3, margin: f64) -> Sweep {
    let mut at = from;
    let mut left = motion;
    let mut blocked = false;
    for slide in 0..SLIDES {
        let keep = if slide == 0 { margin + SKIN } else { margin };
        let end = sweep(field, at, at + left, keep);
        let moved = end.position - at;
        at = end.position;
        blocked = end.blocked;
        if !end.blocked {
            break;
        }
        let (_, grad) = field.value_grad(at);
        let Some(n) = grad.try_normalize() else {
            break;
        };
        let rest = left - moved;
        // grad F points into the lumen; remove the part of the rest that goes against it.
        left = rest - n * rest.dot(n).min(0.0);
        if left.length() < MIN_STEP {
            break;
        }
    }
    Sweep {
        position: at,
        blocked,
    }
}

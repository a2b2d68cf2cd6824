//! How far one rendering of a view is from another, pixel by pixel: the hinted march against
//! the exact one in `bench` and the tests (docs/rendering.md, "The hinted march").

use super::view::{Frame, MISS};

/// Pixel agreement of a frame with a reference frame of the same shot.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Agreement {
    pub pixels: usize,
    /// Pixels where both met a wall within the tolerance of each other, or both missed.
    pub agreeing: usize,
    /// The largest |difference| of hit distances, mm, over pixels where both met a wall.
    pub worst_mm: f64,
    /// Pixels where the frame met a wall nearer than the reference's by more than the
    /// tolerance (or where the reference missed): a wall that is not there.
    pub nearer: usize,
    /// Pixels where the frame met a farther wall or none where the reference met one: a
    /// wall passed through.
    pub farther: usize,
}

/// `frame` against `reference` (the same shot, as depths: [`Frame::depth`]), hits agreeing
/// within `tolerance` mm. Unfinished rays agree with nothing. Frames of different sizes
/// agree nowhere.
pub fn agreement(frame: &Frame, reference: &Frame, tolerance: f64) -> Agreement {
    let mut out = Agreement {
        pixels: reference.depth.len(),
        agreeing: 0,
        worst_mm: 0.0,
        nearer: 0,
        farther: 0,
    };
    if frame.depth.len() != reference.depth.len() {
        out.farther = out.pixels;
        return out;
    }
    for (&a, &b) in frame.depth.iter().zip(&reference.depth) {
        let (a_hit, b_hit) = (a >= 0.0, b >= 0.0);
        if a_hit && b_hit {
            let difference = f64::from(a) - f64::from(b);
            out.worst_mm = out.worst_mm.max(difference.abs());
            if difference.abs() <= tolerance {
                out.agreeing += 1;
            } else if difference < 0.0 {
                out.nearer += 1;
            } else {
                out.farther += 1;
            }
        } else if a == MISS && b == MISS {
            out.agreeing += 1;
        } else if a_hit {
            out.nearer += 1;
        } else if b_hit {
            out.farther += 1;
        }
    }
    out
}

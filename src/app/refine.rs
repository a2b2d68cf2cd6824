//! Progressive refinement of a still inside view. While the camera moves the explorer draws
//! the inside view at the auto render scale, coarse where the adapter is slow. Once the
//! camera holds still, the same view is marched again at full scale, a band of rows per frame
//! sized to the frame target, and shown over the coarse one as its rows finish: a slow machine
//! shows a sharp picture of wherever the user stops, and every frame stays within its target.

use std::ops::Range;

use crate::render::{Shot, Targets};

/// A full-scale frame of one still shot, marched from the top a band at a time.
pub struct Refinement {
    pub shot: Shot,
    pub targets: Targets,
    /// Rows marched so far, from the top.
    pub rows: u32,
}

impl Refinement {
    pub fn new(shot: Shot, targets: Targets) -> Refinement {
        Refinement {
            shot,
            targets,
            rows: 0,
        }
    }

    pub fn done(&self) -> bool {
        self.rows >= self.targets.height
    }

    /// The fraction of the rows marched.
    pub fn fraction(&self) -> f64 {
        f64::from(self.rows) / f64::from(self.targets.height.max(1))
    }

    /// The next band ([`band`]).
    pub fn next_band(&self, budget_ms: f64, ms_per_pixel: f64) -> Range<u32> {
        let (width, height) = (self.targets.width, self.targets.height);
        band(self.rows, width, height, budget_ms, ms_per_pixel)
    }
}

/// The rows to march after the first `done` of a `width` x `height` frame: as many as cost
/// about `budget_ms` at `ms_per_pixel`, at least one and at most what is left; all that is
/// left where no cost is known.
pub fn band(done: u32, width: u32, height: u32, budget_ms: f64, ms_per_pixel: f64) -> Range<u32> {
    let left = height.saturating_sub(done);
    let per_row = ms_per_pixel * f64::from(width);
    let rows = if per_row > 0.0 && per_row.is_finite() {
        (budget_ms / per_row)
            .floor()
            .clamp(1.0, f64::from(left.max(1))) as u32
    } else {
        left
    };
    done..done + rows.min(left)
}

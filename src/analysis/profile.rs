//! A branch's area profile as the explorer's plot and a recording's overlay show it: the area
//! curve, its healthy trend and lesions, and the local stenosis at any s.

use std::f64::consts::PI;

use super::area::{AreaCurve, area_curve};
use super::lesions::{Lesion, LesionConfig, LesionKind, Trend, find_lesions, healthy_trend};
use crate::field::VesselField;
use crate::scene::Scene;

/// Profiles are sampled this finely (mm), or coarser for long branches so that a branch has
/// at most [`MAX_PROFILE_SAMPLES`].
pub const PROFILE_STEP: f64 = 0.25;
pub const MAX_PROFILE_SAMPLES: usize = 4000;

/// One branch's area curve, healthy trend and lesions (default [`LesionConfig`]).
#[derive(Clone, Debug)]
pub struct BranchProfile {
    pub curve: AreaCurve,
    pub trend: Option<Trend>,
    pub lesions: Vec<Lesion>,
}

impl BranchProfile {
    /// The profile of `branch` (`None` where its area curve cannot be made).
    pub fn new(field: &VesselField, scene: &Scene, branch: usize) -> Option<BranchProfile> {
        let length = super::branch_centerline(scene, branch).ok()?.length();
        let step = PROFILE_STEP.max(length / MAX_PROFILE_SAMPLES as f64);
        let curve = area_curve(field, scene, branch, step).ok()?;
        let config = LesionConfig::default();
        Some(BranchProfile {
            trend: healthy_trend(&curve, &config),
            lesions: find_lesions(&curve, &config),
            curve,
        })
    }

    /// The mean area of the valid samples, mm^2 (0 without any): how large a vessel the
    /// branch is, for choosing the main one at a division.
    pub fn mean_area(&self) -> f64 {
        let (sum, count) = self
            .curve
            .samples
            .iter()
            .filter(|p| p.valid && p.area.is_finite())
            .fold((0.0, 0usize), |(sum, n), p| (sum + p.area, n + 1));
        if count == 0 { 0.0 } else { sum / count as f64 }
    }

    /// A(s), mm^2, interpolated linearly between the valid samples around s; `None` off the
    /// curve or next to an invalid sample.
    pub fn area_at(&self, s: f64) -> Option<f64> {
        let samples = &self.curve.samples;
        let i = samples.partition_point(|p| p.s <= s);
        let (a, b) = match i {
            0 => return None,
            i if i == samples.len() => (samples[i - 1], samples[i - 1]),
            i => (samples[i - 1], samples[i]),
        };
        if !(a.valid && b.valid) || s > b.s {
            return None;
        }
        let u = if b.s > a.s {
            (s - a.s) / (b.s - a.s)
        } else {
            0.0
        };
        Some(a.area + (b.area - a.area) * u)
    }

    /// The local area stenosis at s, 1 - A(s) / A_ref: within a stenosis's extent A_ref is
    /// that lesion's reference area (so at its narrowest point this is the lesion's own
    /// figure), elsewhere the healthy trend's area pi d_trend(s)^2 / 4. Negative where the
    /// lumen is wider than its reference; `None` where the nearest sample is at a junction
    /// (its section holds another branch too) or off the curve.
    pub fn local_stenosis(&self, s: f64) -> Option<f64> {
        let area = self.area_at(s)?;
        let nearest = self
            .curve
            .samples
            .iter()
            .min_by(|a, b| (a.s - s).abs().total_cmp(&(b.s - s).abs()))?;
        if nearest.junction {
            return None;
        }
        let lesion = self
            .lesions
            .iter()
            .find(|l| l.kind == LesionKind::Stenosis && (l.start..=l.end).contains(&s));
        let reference = match lesion {
            Some(l) => l.area_ref,
            None => {
                let d = self.trend?.diameter(s);
                PI * d * d / 4.0
            }
        };
        (reference > 0.0).then(|| 1.0 - area / reference)
    }
}

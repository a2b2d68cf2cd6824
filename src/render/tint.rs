//! The wall's colouring by lumen area: where the inside view or the overview hits the wall,
//! its colour says the local area stenosis there, 1 - A(s) / A_ref(s)
//! ([`BranchProfile::local_stenosis`]: the lesion detector's reference), so that a stenosis
//! is visible from inside. The branch and s of a hit come from the evaluation of F that found
//! it (the dominant section of `fold_finish` in field.wgsl and its arc length), so the
//! colouring costs no evaluation of F.

use bytemuck::{Pod, Zeroable};

use crate::analysis::{BranchProfile, branch_centerline};
use crate::field::VesselField;
use crate::scene::Scene;

/// How the wall is coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum WallColour {
    /// The tissue's own colour everywhere.
    #[default]
    Plain,
    /// By the local area stenosis ([`TINT_STOPS`]).
    Area,
}

/// The colour ramp of [`WallColour::Area`]: (local area stenosis, linear RGB), piecewise
/// linear between the stops and constant beyond the ends. Within 15% of the reference the
/// wall keeps its own colour; narrower turns amber, then yellow and white from 70%; wider
/// turns blue.
pub const TINT_STOPS: [(f32, [f32; 3]); 6] = [
    (-0.5, [0.18, 0.38, 0.95]),
    (-0.15, [0.80, 0.36, 0.32]),
    (0.15, [0.80, 0.36, 0.32]),
    (0.4, [0.95, 0.58, 0.10]),
    (0.7, [0.98, 0.92, 0.25]),
    (0.9, [1.0, 1.0, 0.85]),
];

/// The colour of [`TINT_STOPS`] at `stenosis`, as `area_tint` in inside.wgsl computes it.
pub fn tint_colour(stenosis: f32) -> [f32; 3] {
    let (first, last) = (TINT_STOPS[0], TINT_STOPS[TINT_STOPS.len() - 1]);
    if stenosis <= first.0 {
        return first.1;
    }
    TINT_STOPS
        .windows(2)
        .find(|w| stenosis <= w[1].0)
        .map_or(last.1, |w| {
            let u = (stenosis - w[0].0) / (w[1].0 - w[0].0);
            std::array::from_fn(|k| w[0].1[k] + (w[1].1[k] - w[0].1[k]) * u)
        })
}

/// `TintSection` of inside.wgsl: section i's arc length along its branch's centreline and
/// that branch's stenosis table, `values[first..first + count]` at s = 0, step, 2 step, ...
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TintSection {
    pub arc: f32,
    pub first: u32,
    pub count: u32,
    pub step: f32,
}

/// The stenosis of `values[table.first..table.first + table.count]` (a branch's table, with
/// `count` > 0) at arc length `s`, as `table_stenosis` in inside.wgsl: the uniform
/// Catmull-Rom spline through the samples (end samples repeated), linear in a piece next to
/// an unknown sample, and [`NO_STENOSIS`] in a piece with an unknown end. The spline is C1,
/// so the colour has no crease at a sample: piecewise linear, each sample showed as a faint
/// band across the wall.
pub fn table_stenosis(table: &TintSection, values: &[f32], s: f32) -> f32 {
    let last = table.count.saturating_sub(1);
    let x = (s / table.step).clamp(0.0, last as f32);
    let k = (x as u32).min(last);
    let u = x - k as f32;
    let value = |i: u32| {
        values
            .get((table.first + i.min(last)) as usize)
            .copied()
            .unwrap_or(NO_STENOSIS)
    };
    let (v0, v1, v2, v3) = (
        value(k.saturating_sub(1)),
        value(k),
        value(k + 1),
        value(k + 2),
    );
    if v1 == NO_STENOSIS || v2 == NO_STENOSIS {
        return NO_STENOSIS;
    }
    if v0 == NO_STENOSIS || v3 == NO_STENOSIS {
        return v1 + (v2 - v1) * u;
    }
    let a = 2.0 * v0 - 5.0 * v1 + 4.0 * v2 - v3;
    let b = -v0 + 3.0 * v1 - 3.0 * v2 + v3;
    v1 + 0.5 * u * ((v2 - v0) + u * (a + u * b))
}

/// A table entry where the stenosis is not known (junctions, invalid sections, branches
/// without a profile): the wall keeps its own colour there.
pub const NO_STENOSIS: f32 = f32::MAX;

/// The tables of [`WallColour::Area`] for the GPU: one [`TintSection`] per section of the
/// field, in its order, and the stenosis values they point into.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AreaTint {
    pub sections: Vec<TintSection>,
    pub values: Vec<f32>,
}

/// The tables of `profiles` (one per branch of `scene`, `None` where there is none), each
/// branch's local stenosis sampled at its profile's step. A section's arc length is that of
/// the centreline point nearest its centre; s at a point p of section i's slab is then
/// arc_i + (p - c_i) . T_i.
pub fn area_tint(
    scene: &Scene,
    field: &VesselField,
    profiles: &[Option<BranchProfile>],
) -> AreaTint {
    let mut values = Vec::new();
    // Per branch: (first, count, step) of its table.
    let tables: Vec<(u32, u32, f32)> = (0..scene.branches.len())
        .map(|b| {
            let Some(profile) = profiles.get(b).and_then(Option::as_ref) else {
                return (0, 0, 1.0);
            };
            let step = profile.curve.step;
            let count = (profile.curve.length / step).floor() as usize + 1;
            let first = values.len() as u32;
            values.extend((0..count).map(|k| {
                profile
                    .local_stenosis(k as f64 * step)
                    .filter(|v| v.is_finite())
                    .map_or(NO_STENOSIS, |v| v as f32)
            }));
            (first, count as u32, step as f32)
        })
        .collect();
    let centerlines: Vec<_> = (0..scene.branches.len())
        .map(|b| branch_centerline(scene, b).ok())
        .collect();
    let sections = field
        .sections()
        .iter()
        .map(|s| {
            let (first, count, step) = tables.get(s.branch).copied().unwrap_or((0, 0, 1.0));
            let arc = centerlines
                .get(s.branch)
                .and_then(Option::as_ref)
                .map_or(0.0, |c| c.nearest(s.placement.center).0);
            TintSection {
                arc: arc as f32,
                first,
                count,
                step,
            }
        })
        .collect();
    AreaTint { sections, values }
}

//! Bounds of F over a box, tighter than field-math.md section 7's per-section constants: the
//! same sum over the sections whose support boxes meet the region, with each section's
//! terms bounded over the region instead of everywhere. This is what lets rays leap
//! through the lumen (render::accel) and collision sweeps take long steps.
//!
//! For section i and a region R, with t_i, (u_i, v_i) ranging over the projections of R:
//!
//! - |W_i'| is at most max(K over the range of (b - t)/delta_t, K over that of
//!   (a - t)/delta_t) / delta_t (the two ramps have opposite signs), and W_i is at most its
//!   value at the point of the t-range nearest the extent's centre (W_i is unimodal);
//! - S_i is exactly constant on R when no polygon edge meets the (u, v) range dilated by
//!   delta_i (the kernel's support): then grad S_i = 0 there, and S_i is 0 or 1 by whether
//!   the range's centre is inside the polygon. Otherwise |grad S_i| <= sqrt(2) c_m / delta_i
//!   ([`section_slope_bound`]), half of section 7's constant, and less by the kernel's decay
//!   where the polygon's edges keep away from the range.
//!
//! |grad (W_i S_i)| <= |W_i'| |T_i| max S_i + max W_i |grad S_i| gain_i, summed per branch,
//! the second terms of a run of consecutive sections bounded together by W's partition of
//! unity ([`WeightRun`]); L(R) is the largest branch sum (smax is 1-Lipschitz jointly), as in
//! section 7.
//!
//! Where one branch alone reaches R and every one of its sections has S_i constant there, F
//! is the smooth function sum_i S_i W_i(t_i) - h on R, whose Hessian is
//! sum_i S_i W_i''(t_i) T_i T_i^T; its norm is at most M2 = sum_i S_i max |W_i''| |T_i|^2, with
//! |W_i''| <= (max |K'| over the range of (b - t)/delta_t + the same for a) / delta_t^2. Then
//! F(p) >= F(c) - r |grad F(c)| - M2 r^2 / 2 and |grad F(p)| <= |grad F(c)| + M2 r within r of c:
//! second-order bounds that certify the lumen's cells, where first-order ones cannot.

use glam::{DVec2, DVec3, Vec3Swizzles};

use super::{Aabb, Kernel, PlacedSection, VesselField, psp_weight, section_field_lipschitz};
use crate::geometry::polygon::winding_number;

/// The local (u, v, t) box around the region's image in section coordinates, clipped to
/// the support box; `None` when they do not meet.
fn local_range(s: &PlacedSection, region: &Aabb) -> Option<(DVec3, DVec3)> {
    let p = &s.placement;
    let centre = p.local(region.center());
    let half = 0.5 * region.size();
    let reach = |axis: DVec3| axis.abs().dot(half);
    let extent = DVec3::new(reach(p.normal), reach(p.binormal), reach(p.tangent));
    let lo = (centre - extent).max(s.local_min);
    let hi = (centre + extent).min(s.local_max);
    lo.cmple(hi).all().then_some((lo, hi))
}

/// max K_m over [lo, hi] (K_m is unimodal about 0).
fn kernel_max(kernel: &Kernel, lo: f64, hi: f64) -> f64 {
    kernel.k(0f64.clamp(lo, hi))
}

/// The part of the segment a-b in the closed box lo..=hi (Liang-Barsky clipping); `None`
/// when they do not meet.
fn clip_segment(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> Option<(DVec2, DVec2)> {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        if d[k] == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (mut e0, mut e1) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
        if e0 > e1 {
            std::mem::swap(&mut e0, &mut e1);
        }
        t0 = t0.max(e0);
        t1 = t1.min(e1);
        if t0 > t1 {
            return None;
        }
    }
    Some((a + d * t0, a + d * t1))
}

/// The gap between the intervals [a0, a1] and [b0, b1] (either may be given reversed); 0
/// where they overlap.
fn interval_gap(a0: f64, a1: f64, b0: f64, b1: f64) -> f64 {
    (a0.min(a1) - b0.max(b1))
        .max(b0.min(b1) - a0.max(a1))
        .max(0.0)
}

/// The value of S_i on the whole (u, v) box `lo..=hi` when it is constant there (no edge
/// within delta_i of the box), else `None`.
fn constant_section_field(polygon: &[DVec2], delta: f64, lo: DVec2, hi: DVec2) -> Option<f64> {
    let (wide_lo, wide_hi) = (lo - delta * 1.000_001, hi + delta * 1.000_001);
    let last = *polygon.last()?;
    let previous = std::iter::once(last).chain(polygon.iter().copied());
    if previous
        .zip(polygon.iter().copied())
        .any(|(a, b)| clip_segment(a, b, wide_lo, wide_hi).is_some())
    {
        return None;
    }
    let inside = winding_number(polygon, 0.5 * (lo + hi)) != 0;
    Some(if inside { 1.0 } else { 0.0 })
}

/// A bound on |grad S_i| over the (u, v) box `lo..=hi`: at most sqrt(2) c_m / delta, half
/// of field-math.md section 7's constant, and less where the boundary keeps away from the box.
/// With the kernel separable, dS/du is the integral over y of K_delta(v - y) sum_c
/// +-K_delta(u - x_c(y)), the x_c being where the line at height y crosses the polygon's
/// boundary. Along a line the crossings alternate in sign (in, out, ...), and an alternating
/// sum of a unimodal function's values at sorted points is at most the largest of them (the
/// rising part's pairs are <= 0, the falling part's telescope to at most its first value).
/// Only crossings within delta of the box count (K_delta vanishes beyond), so |dS/du| <=
/// K_m(g_u / delta) / delta, g_u the least u-distance from the box to a point of an edge that
/// moves along v (such edges hold the crossings) within the box dilated by delta; 0 where
/// there is none. dS/dv likewise, with the edges that move along u.
fn section_slope_bound(
    kernel: &Kernel,
    polygon: &[DVec2],
    delta: f64,
    lo: DVec2,
    hi: DVec2,
) -> f64 {
    let (wide_lo, wide_hi) = (lo - delta * 1.000_001, hi + delta * 1.000_001);
    let last = polygon.last().copied().unwrap_or_default();
    let previous = std::iter::once(last).chain(polygon.iter().copied());
    let (mut gap_u, mut gap_v) = (f64::INFINITY, f64::INFINITY);
    for (a, b) in previous.zip(polygon.iter().copied()) {
        let Some((p, q)) = clip_segment(a, b, wide_lo, wide_hi) else {
            continue;
        };
        if a.y != b.y {
            gap_u = gap_u.min(interval_gap(p.x, q.x, lo.x, hi.x));
        }
        if a.x != b.x {
            gap_v = gap_v.min(interval_gap(p.y, q.y, lo.y, hi.y));
        }
    }
    let slope = |gap: f64| {
        if gap.is_finite() {
            kernel.k(gap / delta) / delta
        } else {
            0.0
        }
    };
    slope(gap_u).hypot(slope(gap_v))
}

/// max |K_m'| over [lo, hi]: at the ends, or at the extrema +-1/sqrt(2m - 1) inside.
fn kernel_slope_max(kernel: &Kernel, lo: f64, hi: f64) -> f64 {
    let peak = 1.0 / (2.0 * f64::from(kernel.smoothness()) - 1.0).sqrt();
    [lo, hi, peak, -peak]
        .into_iter()
        .filter(|u| (lo..=hi).contains(u))
        .map(|u| kernel.dk(u).abs())
        .fold(0.0, f64::max)
}

/// One section's bounds over a region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionBound {
    /// Bound on |grad (W_i S_i)|: `ramp + weight * section_slope`.
    pub lipschitz: f64,
    /// Bound on |grad W_i| max S_i, the ramps' share.
    pub ramp: f64,
    /// max W_i over the region.
    pub weight: f64,
    /// Bound on |grad S_i| over the region (0 where S_i is constant).
    pub section_slope: f64,
    /// The largest slopes of W_i's two ramps, max K_m((b - t)/delta_t) / delta_t and the same
    /// for a, over the region.
    pub ramps: (f64, f64),
    /// S_i's value when it is constant on the region.
    pub constant: Option<f64>,
    /// Bound on |W_i''| |T_i|^2, the norm of the Hessian of W_i(t_i(p)).
    pub weight_curvature: f64,
}

/// Section `id`'s bounds over `region`; `None` when the region misses the section's support
/// box (the term is 0 there).
pub fn section_bound(field: &VesselField, id: usize, region: &Aabb) -> Option<SectionBound> {
    let s = &field.sections()[id];
    let kernel = field.kernel();
    let (lo, hi) = local_range(s, region)?;
    let (a, b) = s.extent;
    let inv = 1.0 / s.falloff;
    let (zb, za) = (
        ((b - hi.z) * inv, (b - lo.z) * inv),
        ((a - hi.z) * inv, (a - lo.z) * inv),
    );
    let ramps = (
        kernel_max(kernel, zb.0, zb.1) * inv,
        kernel_max(kernel, za.0, za.1) * inv,
    );
    let slope = ramps.0.max(ramps.1);
    let curvature =
        (kernel_slope_max(kernel, zb.0, zb.1) + kernel_slope_max(kernel, za.0, za.1)) * inv * inv;
    let t_peak = (0.5 * (a + b)).clamp(lo.z, hi.z);
    let w_max = psp_weight(kernel, s.extent, s.falloff, t_peak).clamp(0.0, 1.0);
    let polygon = field.polygon(id);
    let constant = constant_section_field(polygon, s.smoothing, lo.xy(), hi.xy());
    let (s_max, s_grad) = match constant {
        Some(v) => (v, 0.0),
        None => {
            let chains = section_slope_bound(kernel, polygon, s.smoothing, lo.xy(), hi.xy());
            let everywhere = section_field_lipschitz(kernel, s.smoothing);
            (1.0, chains.min(everywhere) * s.placement.plane_gain())
        }
    };
    let tangent = s.placement.tangent.length();
    Some(SectionBound {
        lipschitz: slope * tangent * s_max + w_max * s_grad,
        ramp: slope * tangent * s_max,
        weight: w_max,
        section_slope: s_grad,
        ramps,
        constant,
        weight_curvature: curvature * tangent * tangent,
    })
}

/// Where the far ramp of section i meets the near ramp of its successor j over a region:
/// z_b,i = (b_i - t_i)/delta_i and z_a,j = (a_j - t_j)/delta_j, both within `lo..=hi`, and
/// |z_a,j - z_b,i| <= `gap` (the difference is linear in p).
struct RampJoin {
    gap: f64,
    lo: f64,
    hi: f64,
}

fn ramp_join(field: &VesselField, i: usize, j: usize, region: &Aabb) -> RampJoin {
    let (si, sj) = (&field.sections()[i], &field.sections()[j]);
    let centre = region.center();
    let half = 0.5 * region.size();
    let (ti, tj) = (si.placement.tangent, sj.placement.tangent);
    let zb = (si.extent.1 - si.placement.local(centre).z) / si.falloff;
    let za = (sj.extent.0 - sj.placement.local(centre).z) / sj.falloff;
    let slope = ti / si.falloff - tj / sj.falloff;
    let z_reach = (ti / si.falloff)
        .abs()
        .dot(half)
        .max((tj / sj.falloff).abs().dot(half));
    RampJoin {
        gap: (za - zb).abs() + slope.abs().dot(half),
        lo: zb.min(za) - z_reach,
        hi: zb.max(za) + z_reach,
    }
}

/// A bound over `region` on |grad (H_m(z_b,i) - H_m(z_a,j))|, the far ramp of section i and
/// the near ramp of its successor j ([`RampJoin`]). Where i and j abut (the same plane, the
/// same falloff) the two ramps cancel exactly, which is what makes W's partition of unity
/// visible to the bound: with A = K(z_b,i)/delta_i and B = K(z_a,j)/delta_j the gradient is
/// B T_j - A T_i, at most max B |T_j - T_i| + max |B - A| |T_i|, and |B - A| <= max |K'|
/// |z_a,j - z_b,i| / delta_j + max K(z_b,i) |1/delta_j - 1/delta_i|.
fn ramp_pair_bound(
    field: &VesselField,
    i: usize,
    j: usize,
    region: &Aabb,
    bi: &SectionBound,
    bj: &SectionBound,
) -> f64 {
    let (si, sj) = (&field.sections()[i], &field.sections()[j]);
    let (ti, tj) = (si.placement.tangent, sj.placement.tangent);
    let join = ramp_join(field, i, j, region);
    let kernel_slope = kernel_slope_max(field.kernel(), join.lo, join.hi);
    let difference = kernel_slope * join.gap / sj.falloff
        + bi.ramps.0 * si.falloff * (1.0 / sj.falloff - 1.0 / si.falloff).abs();
    bj.ramps.1 * (tj - ti).length() + difference * ti.length()
}

/// A bound over `region` on |H_m(z_b,i) - H_m(z_a,j)| ([`RampJoin`]): H_m' = K_m, so it is
/// at most max K_m over the two arguments' range times their largest difference. Summing W
/// over a run of consecutive sections telescopes to H_m(z_b,last) - H_m(z_a,first), at most
/// 1, plus these terms: the partition of unity, bounded.
fn ramp_value_gap(field: &VesselField, i: usize, j: usize, region: &Aabb) -> f64 {
    let join = ramp_join(field, i, j, region);
    (kernel_max(field.kernel(), join.lo, join.hi) * join.gap).min(1.0)
}

/// A run of consecutive sections of one branch, for the share sum_i W_i |grad S_i| of its
/// gradient: at most sum_i max W_i |grad S_i|, and at most max_i |grad S_i| times a bound on
/// sum_i W_i, which telescopes ([`ramp_value_gap`]) to 1 plus the gaps between abutting ramps.
struct WeightRun {
    branch: usize,
    last: usize,
    /// sum_i max W_i.
    weights: f64,
    /// 1 + the sum of the ramp gaps between consecutive sections.
    partition: f64,
    /// max_i |grad S_i|.
    steepest: f64,
    /// sum_i max W_i |grad S_i|.
    separate: f64,
}

impl WeightRun {
    fn new(branch: usize, id: usize, bound: &SectionBound) -> WeightRun {
        WeightRun {
            branch,
            last: id,
            weights: bound.weight,
            partition: 1.0,
            steepest: bound.section_slope,
            separate: bound.weight * bound.section_slope,
        }
    }

    fn extended(self, id: usize, bound: &SectionBound, gap: f64) -> WeightRun {
        WeightRun {
            branch: self.branch,
            last: id,
            weights: self.weights + bound.weight,
            partition: self.partition + gap,
            steepest: self.steepest.max(bound.section_slope),
            separate: self.separate + bound.weight * bound.section_slope,
        }
    }

    fn bound(&self) -> f64 {
        self.separate
            .min(self.steepest * self.weights.min(self.partition))
    }
}

/// Bounds of F over a region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionBound {
    /// L(region): bounds |F(p) - F(q)| / |p - q| for p, q in the region with the same active
    /// branches. Never above [`VesselField::lipschitz`].
    pub lipschitz: f64,
    /// M2, when one branch alone reaches the region and all its sections have constant S
    /// there: a bound on the norm of F's Hessian over the region.
    pub hessian: Option<f64>,
    /// How many branches reach the region (candidates are in file order, so a branch's
    /// sections come together).
    pub branches: usize,
}

/// The bounds of F over `region` from the sections among `candidates` (ids; a superset of
/// those whose boxes meet the region), as this module describes. `per_branch` is scratch.
pub fn region_bound(
    field: &VesselField,
    region: &Aabb,
    candidates: &[u32],
    per_branch: &mut Vec<f64>,
) -> RegionBound {
    per_branch.clear();
    per_branch.resize(field.branches().len(), 0.0);
    let mut branch = None;
    let mut branches = 0;
    let mut single = true;
    let mut smooth = true;
    let mut hessian = 0.0;
    // The open chain of consecutive sections with S = 1 constant: its first id and bound, the
    // last id and bound, the sum of the chain's single bounds and the chain's paired bound.
    let mut chain: Option<(usize, SectionBound, usize, SectionBound, f64, f64)> = None;
    let mut run: Option<WeightRun> = None;
    let close = |chain: Option<(usize, SectionBound, usize, SectionBound, f64, f64)>,
                 per_branch: &mut Vec<f64>| {
        if let Some((first, fb, last, lb, singles, pairs)) = chain {
            let s = field.sections();
            let ends = fb.ramps.1 * s[first].placement.tangent.length()
                + lb.ramps.0 * s[last].placement.tangent.length();
            per_branch[s[first].branch] += singles.min(pairs + ends);
        }
    };
    for &id in candidates {
        let id = id as usize;
        let Some(bound) = section_bound(field, id, region) else {
            continue;
        };
        let b = field.sections()[id].branch;
        if branch != Some(b) {
            branches += 1;
        }
        single &= branch.is_none_or(|first| first == b);
        branch = Some(b);
        match bound.constant {
            Some(s) => hessian += s * bound.weight_curvature,
            None => smooth = false,
        }
        run = match run.take() {
            Some(r) if r.last + 1 == id && r.branch == b => {
                let gap = ramp_value_gap(field, r.last, id, region);
                Some(r.extended(id, &bound, gap))
            }
            open => {
                if let Some(r) = open {
                    per_branch[r.branch] += r.bound();
                }
                Some(WeightRun::new(b, id, &bound))
            }
        };
        if bound.constant != Some(1.0) {
            close(chain.take(), per_branch);
            per_branch[b] += bound.ramp;
            continue;
        }
        chain = match chain.take() {
            Some((first, fb, last, lb, singles, pairs))
                if last + 1 == id && field.sections()[last].branch == b =>
            {
                let pair = ramp_pair_bound(field, last, id, region, &lb, &bound);
                Some((
                    first,
                    fb,
                    id,
                    bound,
                    singles + bound.lipschitz,
                    pairs + pair,
                ))
            }
            open => {
                close(open, per_branch);
                Some((id, bound, id, bound, bound.lipschitz, 0.0))
            }
        };
    }
    close(chain, per_branch);
    if let Some(r) = run {
        per_branch[r.branch] += r.bound();
    }
    RegionBound {
        lipschitz: per_branch.iter().copied().fold(0.0, f64::max),
        hessian: (single && smooth && branch.is_some()).then_some(hessian),
        branches,
    }
}

//! Bounds of F over a box, tighter than sis-math.md section 7's per-section constants: the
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
//!   the range's centre is inside the polygon. Otherwise |grad S_i| <= 2 sqrt(2) c_m / delta_i.
//!
//! |grad (W_i S_i)| <= |W_i'| |T_i| max S_i + max W_i |grad S_i| gain_i, summed per branch;
//! L(R) is the largest branch sum (smax is 1-Lipschitz jointly), as in section 7.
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

/// Whether the segment a-b meets the closed box lo..=hi (Liang-Barsky clipping).
fn segment_meets_box(a: DVec2, b: DVec2, lo: DVec2, hi: DVec2) -> bool {
    let d = b - a;
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        if d[k] == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                return false;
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
            return false;
        }
    }
    true
}

/// The value of S_i on the whole (u, v) box `lo..=hi` when it is constant there (no edge
/// within delta_i of the box), else `None`.
fn constant_section_field(polygon: &[DVec2], delta: f64, lo: DVec2, hi: DVec2) -> Option<f64> {
    let (wide_lo, wide_hi) = (lo - delta * 1.000_001, hi + delta * 1.000_001);
    let last = *polygon.last()?;
    let previous = std::iter::once(last).chain(polygon.iter().copied());
    if previous
        .zip(polygon.iter().copied())
        .any(|(a, b)| segment_meets_box(a, b, wide_lo, wide_hi))
    {
        return None;
    }
    let inside = winding_number(polygon, 0.5 * (lo + hi)) != 0;
    Some(if inside { 1.0 } else { 0.0 })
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
    /// Bound on |grad (W_i S_i)|.
    pub lipschitz: f64,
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
        None => (
            1.0,
            section_field_lipschitz(kernel, s.smoothing) * s.placement.plane_gain(),
        ),
    };
    let tangent = s.placement.tangent.length();
    Some(SectionBound {
        lipschitz: slope * tangent * s_max + w_max * s_grad,
        ramps,
        constant,
        weight_curvature: curvature * tangent * tangent,
    })
}

/// A bound over `region` on |grad (H_m(z_b,i) - H_m(z_a,j))|, the far ramp of section i and
/// the near ramp of its successor j (z_b,i = (b_i - t_i)/delta_i, z_a,j = (a_j - t_j)/delta_j).
/// Where i and j abut (the same plane, the same falloff) the two ramps cancel exactly, which
/// is what makes W's partition of unity visible to the bound: with A = K(z_b,i)/delta_i and
/// B = K(z_a,j)/delta_j the gradient is B T_j - A T_i, at most
/// max B |T_j - T_i| + max |B - A| |T_i|, and |B - A| <= max |K'| |z_a,j - z_b,i| / delta_j
/// + max K(z_b,i) |1/delta_j - 1/delta_i|, z_a,j - z_b,i being linear in p.
fn ramp_pair_bound(
    field: &VesselField,
    i: usize,
    j: usize,
    region: &Aabb,
    bi: &SectionBound,
    bj: &SectionBound,
) -> f64 {
    let (si, sj) = (&field.sections()[i], &field.sections()[j]);
    let kernel = field.kernel();
    let centre = region.center();
    let half = 0.5 * region.size();
    let (ti, tj) = (si.placement.tangent, sj.placement.tangent);
    let zb = (si.extent.1 - si.placement.local(centre).z) / si.falloff;
    let za = (sj.extent.0 - sj.placement.local(centre).z) / sj.falloff;
    let slope = ti / si.falloff - tj / sj.falloff;
    let reach = slope.abs().dot(half);
    let gap = (za - zb).abs() + reach;
    let z_reach = (ti / si.falloff)
        .abs()
        .dot(half)
        .max((tj / sj.falloff).abs().dot(half));
    let lo = zb.min(za) - z_reach;
    let hi = zb.max(za) + z_reach;
    let kernel_slope = kernel_slope_max(kernel, lo, hi);
    let difference = kernel_slope * gap / sj.falloff
        + bi.ramps.0 * si.falloff * (1.0 / sj.falloff - 1.0 / si.falloff).abs();
    bj.ramps.1 * (tj - ti).length() + difference * ti.length()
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
        if bound.constant != Some(1.0) {
            close(chain.take(), per_branch);
            per_branch[b] += bound.lipschitz;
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
    RegionBound {
        lipschitz: per_branch.iter().copied().fold(0.0, f64::max),
        hessian: (single && smooth && branch.is_some()).then_some(hessian),
        branches,
    }
}

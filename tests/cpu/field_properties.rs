//! Properties of the field that field-math.md states, checked on random inputs.

use crate::common;

use angioscope::field::probes::{near_wall_points, uniform_points};
use angioscope::field::{
    Aabb, Kernel, VesselField, psp_weight, region_bound, section_field, section_field_grad,
    smooth_max,
};
use angioscope::scene::Scene;
use glam::{DVec2, DVec3};
use proptest::prelude::*;

fn kernel(m: u32) -> Kernel {
    Kernel::new(m).unwrap()
}

fn square(lo: DVec2, hi: DVec2) -> Vec<DVec2> {
    vec![lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// field-math.md section 2: weights of abutting intervals with one falloff sum to 1.
    #[test]
    fn psp_weights_partition_unity(
        m in 1u32..=4,
        widths in prop::collection::vec(0.2f64..3.0, 2..8),
        falloff in 0.05f64..1.5,
        frac in 0.0f64..1.0,
    ) {
        let k = kernel(m);
        let mut cuts = vec![0.0];
        for w in &widths { cuts.push(cuts.last().unwrap() + w); }
        let (lo, hi) = (cuts[0] + falloff, cuts[cuts.len() - 1] - falloff);
        prop_assume!(hi > lo);
        let t = lo + frac * (hi - lo);
        let sum: f64 = cuts.windows(2).map(|c| psp_weight(&k, (c[0], c[1]), falloff, t)).sum();
        prop_assert!((sum - 1.0).abs() < 1e-12, "sum {sum}");
    }

    /// Section 3: S is a partition of unity over polygons that tile the plane. The square
    /// [-2, 2]^2 is cut by a random zig-zag from its left to its right side.
    #[test]
    fn section_fields_of_a_tiling_sum(
        m in 1u32..=4,
        delta in 0.05f64..1.5,
        cut in prop::collection::vec(-1.8f64..1.8, 2..7),
        x in -3.0f64..3.0, y in -3.0f64..3.0,
    ) {
        let k = kernel(m);
        let n = cut.len();
        let path: Vec<DVec2> = cut.iter().enumerate()
            .map(|(i, &v)| DVec2::new(-2.0 + 4.0 * i as f64 / (n - 1) as f64, v)).collect();
        let mut below = vec![DVec2::new(-2.0, -2.0), DVec2::new(2.0, -2.0)];
        below.extend(path.iter().rev());
        let mut above: Vec<DVec2> = path.clone();
        above.extend([DVec2::new(2.0, 2.0), DVec2::new(-2.0, 2.0)]);
        let at = DVec2::new(x, y);
        let whole = section_field(&k, &square(DVec2::splat(-2.0), DVec2::splat(2.0)), delta, at);
        let parts = section_field(&k, &below, delta, at) + section_field(&k, &above, delta, at);
        prop_assert!((whole - parts).abs() < 1e-12, "{whole} vs {parts}");
    }

    /// Section 3: S -> the indicator as delta -> 0, and is exactly it once the kernel's
    /// support square around the point stays on one side of the boundary.
    #[test]
    fn section_field_tends_to_indicator(
        m in 1u32..=4,
        radii in prop::collection::vec(1.0f64..3.0, 5..12),
        x in -3.5f64..3.5, y in -3.5f64..3.5,
    ) {
        let k = kernel(m);
        let n = radii.len();
        let star: Vec<DVec2> = radii.iter().enumerate().map(|(i, r)| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            *r * DVec2::new(a.cos(), a.sin())
        }).collect();
        let at = DVec2::new(x, y);
        let dist = distance_to_boundary(&star, at);
        prop_assume!(dist > 1e-3);
        let inside = winding(&star, at) != 0;
        let indicator = if inside { 1.0 } else { 0.0 };
        let delta = dist / 1.5;
        let s = section_field(&k, &star, delta, at);
        prop_assert!((s - indicator).abs() < 1e-12, "S {s} with delta {delta}, inside {inside}");
        let coarse = section_field(&k, &star, 4.0 * dist, at);
        prop_assert!((coarse - indicator).abs() >= (s - indicator).abs() - 1e-12);
    }

    /// Section 6: smax >= max, equal when |a - b| >= delta_b, never above max + A0 delta_b / 2.
    #[test]
    fn smooth_max_bounds(m in 1u32..=4, blend in 0.0f64..0.45, a in -1.0f64..1.0, b in -1.0f64..1.0) {
        let k = kernel(m);
        let s = smooth_max(&k, blend, a, b);
        prop_assert!(s >= a.max(b) - 1e-15);
        prop_assert!(s <= a.max(b) + k.smooth_abs_floor() * blend / 2.0 + 1e-15);
        if (a - b).abs() >= blend {
            prop_assert!((s - a.max(b)).abs() < 1e-15);
        }
    }

    /// The analytic gradient of S matches central differences.
    #[test]
    fn section_gradient_matches_differences(
        m in 1u32..=4, delta in 0.1f64..1.0, x in -3.0f64..3.0, y in -3.0f64..3.0,
    ) {
        let k = kernel(m);
        let poly = [DVec2::new(-2.0, -1.0), DVec2::new(2.5, -1.5), DVec2::new(1.0, 0.5),
            DVec2::new(2.0, 2.0), DVec2::new(-1.5, 1.5)];
        let at = DVec2::new(x, y);
        let (_, g) = section_field_grad(&k, &poly, delta, at);
        let e = 1e-6;
        let fd = DVec2::new(
            section_field(&k, &poly, delta, at + DVec2::X * e) - section_field(&k, &poly, delta, at - DVec2::X * e),
            section_field(&k, &poly, delta, at + DVec2::Y * e) - section_field(&k, &poly, delta, at - DVec2::Y * e),
        ) / (2.0 * e);
        prop_assert!((g - fd).length() < 1e-6 * (1.0 + g.length()), "{g} vs {fd}");
    }
}

fn distance_to_boundary(poly: &[DVec2], p: DVec2) -> f64 {
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let t = ((p - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
            // Chebyshev distance: the kernel's support is a square.
            let d = p - (a + t * (b - a));
            d.x.abs().max(d.y.abs())
        })
        .fold(f64::INFINITY, f64::min)
}

fn winding(poly: &[DVec2], p: DVec2) -> i32 {
    let mut w = 0;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        let side = (b - a).perp_dot(p - a);
        if a.y <= p.y && b.y > p.y && side > 0.0 {
            w += 1;
        } else if a.y > p.y && b.y <= p.y && side < 0.0 {
            w -= 1;
        }
    }
    w
}

fn scenes() -> Vec<(String, VesselField)> {
    [(0.2, 0.3), (0.0, 0.25), (0.45, 0.5)]
        .into_iter()
        .map(|(blend, gap)| {
            let scene = common::crossing(blend, gap);
            (
                format!("crossing blend {blend} gap {gap}"),
                VesselField::new(&scene).unwrap(),
            )
        })
        .collect()
}

/// field-math.md section 5: the index finds exactly the sections the definition sums, so F
/// via the index equals F by brute force bit for bit, also on box faces.
#[test]
fn index_equals_brute_force() {
    for (name, field) in scenes() {
        let mut probes = uniform_points(&field.bounds().padded(1.0), 20_000, 7);
        for s in field.sections().iter().step_by(3) {
            probes.extend([s.world_box.min, s.world_box.max, s.placement.center]);
            let c = s.placement.center;
            let t = s.placement.tangent;
            probes.push(c + t * s.local_max.z);
            probes.push(c + t * s.local_min.z + s.placement.normal * s.local_max.x);
        }
        for p in probes {
            let (a, b) = (field.value(p), field.value_brute_force(p));
            assert!(
                a.to_bits() == b.to_bits(),
                "{name} at {p}: index {a} brute {b}"
            );
        }
    }
}

/// grad F matches central differences away from activity changes.
#[test]
fn gradient_matches_differences() {
    for (name, field) in scenes() {
        let mut checked = 0;
        let mut probes = uniform_points(&field.bounds(), 3000, 11);
        probes.extend(near_wall_points(&field, 2000, 0.5, 13));
        for p in probes {
            let (f, g) = field.value_grad(p);
            if f < -field.level() + field.blend() + 1e-3 {
                continue;
            }
            let e = 1e-6;
            let fd = DVec3::from_array(std::array::from_fn(|k| {
                let d = DVec3::AXES[k] * e;
                (field.value(p + d) - field.value(p - d)) / (2.0 * e)
            }));
            assert!(
                (g - fd).length() < 1e-5 * (1.0 + g.length()),
                "{name} at {p}: {g} vs {fd}"
            );
            checked += 1;
        }
        assert!(
            checked > 300,
            "{name}: only {checked} points near the vessels"
        );
    }
}

/// Section 7: |F(p) - F(q)| <= L(R) |p - q| for random pairs in random regions R; where
/// the active branches differ between p and q, F may also jump by up to A0 delta_b / 2.
#[test]
fn lipschitz_bound_holds() {
    for (name, field) in scenes() {
        let branches = field.branches().len();
        let active = |p| {
            (0..branches)
                .map(|b| field.branch_active(b, p))
                .collect::<Vec<_>>()
        };
        let jump = field.kernel().smooth_abs_floor() * field.blend() / 2.0;
        let mut centres = uniform_points(&field.bounds(), 200, 3);
        centres.extend(near_wall_points(&field, 200, 0.5, 5));
        let mut tight: f64 = 0.0;
        for (i, c) in centres.iter().enumerate() {
            let half = 0.2 + 2.0 * (i % 5) as f64;
            let region = Aabb {
                min: *c - DVec3::splat(half),
                max: *c + DVec3::splat(half),
            };
            let l = field.lipschitz(&region);
            let pts = uniform_points(&region, 40, i as u64);
            for pair in pts.chunks(2) {
                let (p, q) = (pair[0], pair[1]);
                let diff = (field.value(p) - field.value(q)).abs();
                let allowed = l * p.distance(q) + if active(p) == active(q) { 0.0 } else { jump };
                assert!(
                    diff <= allowed + 1e-12,
                    "{name}: |F({p}) - F({q})| = {diff} > {allowed}"
                );
                if l > 0.0 && active(p) == active(q) {
                    tight = tight.max(diff / (l * p.distance(q)));
                }
            }
        }
        assert!(
            tight > 0.05,
            "{name}: the bound is never approached ({tight}); is the test live?"
        );
    }
}

/// F is continuous across support-box faces near the surface (|F| < 0.1).
#[test]
fn continuous_across_box_faces_near_surface() {
    for (name, field) in scenes() {
        let mut checked = 0;
        for s in field.sections() {
            let pl = &s.placement;
            for (du, dv) in [
                (0.0, 0.0),
                (0.5, 0.3),
                (-0.8, 0.6),
                (1.5, -1.0),
                (-2.0, 0.0),
                (2.4, 0.4),
            ] {
                for z in [s.local_min.z, s.local_max.z] {
                    let p = pl.center + pl.normal * du + pl.binormal * dv + pl.tangent * z;
                    let f = field.value(p);
                    if f.abs() > 0.1 {
                        continue;
                    }
                    let e = 1e-7;
                    let jump =
                        (field.value(p + pl.tangent * e) - field.value(p - pl.tangent * e)).abs();
                    let l = field.lipschitz(&Aabb { min: p, max: p }.padded(1e-6));
                    assert!(jump <= 2.0 * e * l + 1e-12, "{name} at {p}: jump {jump}");
                    checked += 1;
                }
            }
        }
        assert!(
            checked > 20,
            "{name}: only {checked} face points near the surface"
        );
    }
}

/// The work count sees what the evaluation does: every active section is a candidate, and
/// its edges are counted once each.
#[test]
fn work_counts_match_the_evaluation() {
    for (name, field) in scenes() {
        for p in near_wall_points(&field, 300, 0.5, 17) {
            let w = field.work(p);
            let active: Vec<usize> = (0..field.sections().len())
                .filter(|&i| {
                    let s = &field.sections()[i];
                    s.supports(s.placement.local(p))
                })
                .collect();
            assert_eq!(w.active_sections, active.len(), "{name} at {p}");
            assert!(w.candidates >= w.active_sections);
            let edges: usize = active.iter().map(|&i| field.polygon(i).len()).sum();
            assert!(w.section.edges <= edges && w.section.edges_in_window <= w.section.edges);
            assert_eq!(w.flops() > 0, w.candidates > 0, "{name} at {p}: {w:?}");
        }
    }
}

/// Scenes far from the origin or spanning absurd distances still index exactly.
#[test]
fn index_is_exact_for_far_and_vast_scenes() {
    let mut far = common::crossing(0.2, 0.3);
    let mut vast = common::crossing(0.2, 0.3);
    for (scene, shift) in [(&mut far, 1e5), (&mut vast, 1e9)] {
        let branch = &mut scene.branches[2];
        for s in &mut branch.sections {
            s.center[0] += shift;
        }
    }
    for scene in [far, vast] {
        let field = VesselField::new(&scene).unwrap();
        let mut probes = near_wall_points(&field, 500, 0.5, 23);
        probes.extend(field.sections().iter().map(|s| s.placement.center));
        for p in probes {
            assert_eq!(
                field.value(p).to_bits(),
                field.value_brute_force(p).to_bits(),
                "at {p}"
            );
        }
    }
}

/// field::region_bound never exceeds the section 7 bound and is never exceeded by F, neither
/// by a difference quotient nor by |grad F| at a point, on boxes of the acceleration grid's
/// size and larger, uniform and near the wall, on convex, concave and crescent-shaped sections
/// and junctions; and it is much tighter than section 7 inside the lumen.
#[test]
fn region_bound_holds() {
    let phantoms = ["stenosis", "carotid", "crescent", "aneurysm", "tree"].map(|name| {
        (
            name.to_string(),
            VesselField::new(&common::scene(name)).unwrap(),
        )
    });
    for (name, field) in scenes().into_iter().chain(phantoms) {
        let branches = field.branches().len();
        let active = |p| {
            (0..branches)
                .map(|b| field.branch_active(b, p))
                .collect::<Vec<_>>()
        };
        let mut centres = uniform_points(&field.bounds(), 300, 11);
        centres.extend(near_wall_points(&field, 300, 0.5, 13));
        let mut tight: f64 = 0.0;
        let mut scratch = Vec::new();
        let (mut region_sum, mut section7_sum) = (0.0, 0.0);
        for (i, c) in centres.iter().enumerate() {
            let half = [0.05, 0.125, 0.25, 0.5][i % 4];
            let region = Aabb {
                min: *c - DVec3::splat(half),
                max: *c + DVec3::splat(half),
            };
            let candidates = field.index().meeting(&region);
            let l = region_bound(&field, &region, &candidates, &mut scratch).lipschitz;
            let l7 = field.lipschitz(&region);
            assert!(
                l <= l7 * (1.0 + 1e-12),
                "{name}: region bound {l} above section 7's {l7}"
            );
            region_sum += l;
            section7_sum += l7;
            let pts = uniform_points(&region, 40, 100 + i as u64);
            for &p in &pts {
                let slope = field.value_grad(p).1.length();
                assert!(
                    slope <= l * (1.0 + 1e-9) + 1e-12,
                    "{name}: |grad F({p})| = {slope} > {l} in {region:?}"
                );
                if slope > 1e-9 {
                    tight = tight.max(slope / l);
                }
            }
            for pair in pts.chunks(2) {
                let (p, q) = (pair[0], pair[1]);
                if active(p) != active(q) {
                    continue;
                }
                let diff = (field.value(p) - field.value(q)).abs();
                let allowed = l * p.distance(q);
                assert!(
                    diff <= allowed * (1.0 + 1e-9) + 1e-12,
                    "{name}: |F({p}) - F({q})| = {diff} > {allowed} in {region:?}"
                );
                if diff > 1e-9 {
                    tight = tight.max(diff / allowed);
                }
            }
        }
        eprintln!(
            "{name}: region bounds average {:.2} of section 7's; tightest ratio {tight:.2}",
            region_sum / section7_sum
        );
        assert!(
            tight > 0.2,
            "{name}: the bound is never approached ({tight})"
        );
        assert!(
            region_sum < 0.8 * section7_sum,
            "{name}: no tighter than section 7"
        );
    }
}

/// field::region_bound holds on sections whose boundary zigzags: random star polygons (each
/// vertex at its own radius, so a line meets the boundary many times), sharp and smooth, at
/// every scale of box: |grad F| at random points of a box never exceeds its bound.
#[test]
fn region_bound_holds_on_zigzag_sections() {
    let mut next = common::xorshift(0x9e37_79b9_7f4a_7c15);
    let mut unit = move || (next() >> 11) as f64 / (1u64 << 53) as f64;
    for case in 0..12 {
        let mut tube = common::tube("star", DVec3::ZERO, DVec3::Z, 2.0, 1.0, 9);
        let vertices = 6 + (unit() * 42.0) as usize;
        let smoothing = 0.05 + unit() * 0.5;
        for section in &mut tube.sections {
            section.polygon = (0..vertices)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / vertices as f64;
                    let r = 2.0 * (0.35 + 0.65 * unit());
                    [r * a.cos(), r * a.sin()]
                })
                .collect();
            section.smoothing = smoothing;
        }
        let scene = Scene {
            format: 1,
            name: "stars".into(),
            field: common::crossing(0.2, 1.0).field,
            branches: vec![tube],
            camera: None,
            notes: None,
        };
        let field = VesselField::new(&scene).unwrap();
        let mut scratch = Vec::new();
        let centres = uniform_points(&field.bounds(), 200, 31 + case);
        for (i, c) in centres.iter().enumerate() {
            let half = [0.02, 0.125, 0.25, 1.0][i % 4];
            let region = Aabb {
                min: *c - DVec3::splat(half),
                max: *c + DVec3::splat(half),
            };
            let candidates = field.index().meeting(&region);
            let l = region_bound(&field, &region, &candidates, &mut scratch).lipschitz;
            for p in uniform_points(&region, 30, 1000 + i as u64) {
                let slope = field.value_grad(p).1.length();
                assert!(
                    slope <= l * (1.0 + 1e-9) + 1e-12,
                    "case {case} ({vertices} vertices, smoothing {smoothing}): |grad F({p})| = \
                     {slope} > {l} in {region:?}"
                );
            }
        }
    }
}

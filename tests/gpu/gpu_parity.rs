//! The WGSL field (float32, on whatever adapter wgpu finds: lavapipe in CI) against the
//! float64 CPU path, at >= 100,000 points per scene: random, near the wall, on support-box
//! faces and at junctions.

use crate::common;

use angioscope::field::VesselField;
use angioscope::field::probes::{Probe, near_wall_points, uniform_points};
use angioscope::render::{FieldEvaluator, Gpu, PackedField};
use glam::DVec3;

const TOLERANCE: f64 = 2e-5;

/// `points` as the GPU sees them, rounded to float32 in the packed field's frame: the CPU is
/// compared there, so that only the evaluation differs.
fn as_seen(packed: &PackedField, points: &[DVec3]) -> Vec<DVec3> {
    points
        .iter()
        .map(|&p| packed.origin + glam::Vec3::from(packed.local(p)).as_dvec3())
        .collect()
}

/// Points on the faces of every section's support box, where terms switch on and off.
fn box_face_points(field: &VesselField, n: usize, seed: u64) -> Vec<DVec3> {
    let mut probe = Probe::new(seed);
    let sections = field.sections();
    (0..n)
        .map(|i| {
            let s = &sections[i % sections.len()];
            let mut local = s.local_min
                + (s.local_max - s.local_min)
                    * DVec3::new(probe.next_unit(), probe.next_unit(), probe.next_unit());
            let axis = i % 3;
            local[axis] = if probe.next_unit() < 0.5 {
                s.local_min[axis]
            } else {
                s.local_max[axis]
            };
            let p = &s.placement;
            p.center + p.normal * local.x + p.binormal * local.y + p.tangent * local.z
        })
        .collect()
}

/// Points around where child branches leave their parents.
fn junction_points(
    field: &VesselField,
    scene: &angioscope::scene::Scene,
    n: usize,
    seed: u64,
) -> Vec<DVec3> {
    let mut probe = Probe::new(seed);
    let starts: Vec<DVec3> = scene
        .branches
        .iter()
        .filter(|b| b.parent.is_some())
        .map(|b| DVec3::from(b.sections[0].center))
        .collect();
    assert!(!starts.is_empty());
    let _ = field;
    (0..n)
        .map(|i| {
            let c = starts[i % starts.len()];
            c + DVec3::new(
                probe.next_unit() - 0.5,
                probe.next_unit() - 0.5,
                probe.next_unit() - 0.5,
            ) * 12.0
        })
        .collect()
}

/// How far float32 rounding can move a scene-local point relative to a section, with
/// margin, mm.
const ROUNDING: f64 = 1e-5;

/// For every support-box face within ROUNDING of p, p moved to just across it: where a
/// float32 box test may decide differently from the float64 one.
fn across_faces(field: &VesselField, p: DVec3) -> Vec<DVec3> {
    let mut out = Vec::new();
    for s in field.sections() {
        let local = s.placement.local(p);
        let axes = [
            s.placement.normal,
            s.placement.binormal,
            s.placement.tangent,
        ];
        for k in 0..3 {
            for face in [s.local_min[k], s.local_max[k]] {
                let d = face - local[k];
                if d.abs() < ROUNDING {
                    // d > 0: p is below the face, so step just above it; else just below.
                    let beyond = if d > 0.0 { face + 1e-9 } else { face - 1e-9 };
                    out.push(p + axes[k] * (beyond - local[k]));
                }
            }
        }
    }
    out
}

#[test]
fn gpu_field_matches_cpu_float64() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("{e}"));
    eprintln!("adapter: {}", gpu.name());
    for name in ["carotid", "tree"] {
        let scene = common::scene(name);
        let field = VesselField::new(&scene).unwrap();
        let mut points = uniform_points(&field.bounds().padded(1.0), 30_000, 1);
        points.extend(near_wall_points(&field, 40_000, 0.5, 2));
        points.extend(box_face_points(&field, 15_000, 3));
        points.extend(junction_points(&field, &scene, 15_000, 4));
        assert!(points.len() >= 100_000, "{name}: {} points", points.len());
        let packed = PackedField::new(&field);
        let seen = as_seen(&packed, &points);
        let evaluator = FieldEvaluator::new(&gpu, packed);
        let gpu_values = evaluator.evaluate(&gpu, &seen).unwrap();
        let mut worst = (0.0, DVec3::ZERO, 0.0, 0.0);
        let mut straddling = 0;
        for (&p, &g) in seen.iter().zip(&gpu_values) {
            let c = field.value(p);
            let mut err = (g as f64 - c).abs();
            if err > TOLERANCE {
                // field-math.md section 6 makes F jump where the set of active branches changes
                // (far from the wall); float32 and float64 box tests may put a point within
                // rounding of a box face on different sides. Compare with the CPU value just
                // across the face, on the side the GPU took.
                let across = across_faces(&field, p);
                if !across.is_empty() {
                    straddling += 1;
                    err = across
                        .into_iter()
                        .map(|q| (g as f64 - field.value(q)).abs())
                        .fold(err, f64::min);
                }
            }
            if err.is_nan() || err > worst.0 {
                worst = (err, p, c, g as f64);
            }
        }
        eprintln!(
            "{name}: {} points ({straddling} within rounding of an activity change), max |F_gpu - F_cpu| = {:.2e} at {} (cpu {}, gpu {})",
            seen.len(),
            worst.0,
            worst.1,
            worst.2,
            worst.3
        );
        assert!(
            worst.0 <= TOLERANCE,
            "{name}: {:.3e} at {}: cpu {} gpu {}",
            worst.0,
            worst.1,
            worst.2,
            worst.3
        );
        assert!(
            straddling * 100 < seen.len(),
            "{name}: {straddling} points straddle activity changes"
        );
    }
}

/// grad F in WGSL (the normal of the raymarched views) against the float64
/// `VesselField::value_grad` near the wall and at junctions, where the smooth maximum mixes
/// branches' gradients; points within rounding of an activity change (where F jumps, far from
/// the wall) are left out, as their side differs between the two.
#[test]
fn gpu_gradient_matches_cpu_float64() {
    let gpu = Gpu::headless().unwrap_or_else(|e| panic!("{e}"));
    for name in ["carotid", "tree"] {
        let scene = common::scene(name);
        let field = VesselField::new(&scene).unwrap();
        let mut points = near_wall_points(&field, 20_000, 0.5, 5);
        points.extend(junction_points(&field, &scene, 5_000, 6));
        let packed = PackedField::new(&field);
        let seen = as_seen(&packed, &points);
        let evaluator = FieldEvaluator::new(&gpu, packed);
        let samples = evaluator.evaluate_grad(&gpu, &seen).unwrap();
        let (mut worst, mut at, mut compared) = (0.0f64, DVec3::ZERO, 0);
        for (&p, &(value, grad)) in seen.iter().zip(&samples) {
            let (f, g) = field.value_grad(p);
            if (f64::from(value) - f).abs() > TOLERANCE || !across_faces(&field, p).is_empty() {
                continue;
            }
            compared += 1;
            let err = (grad.as_dvec3() - g).length() / (1.0 + g.length());
            if err.is_nan() || err > worst {
                (worst, at) = (err, p);
            }
        }
        eprintln!("{name}: {compared} gradients, max |dg| / (1 + |g|) = {worst:.2e} at {at}");
        assert!(compared > 20_000, "{name}: only {compared} points compared");
        assert!(worst <= 5e-4, "{name}: gradient off by {worst:.3e} at {at}");
    }
}

//! Collision by the field: swept motions never end at F <= margin, never tunnel through a thin
//! wall at any speed, and slide along the wall instead of stopping dead.

use crate::common;

use angioscope::field::VesselField;
use angioscope::field::probes::Probe;
use angioscope::navigation::{move_camera, sweep};
use glam::DVec3;

const MARGIN: f64 = 0.05;

#[test]
fn random_motions_stay_in_the_lumen() {
    for name in ["carotid", "tree", "stenosis"] {
        let field = VesselField::new(&common::scene(name)).unwrap();
        let mut probe = Probe::new(21);
        let bounds = field.bounds();
        let mut starts = Vec::new();
        while starts.len() < 300 {
            let p = probe.next_in(&bounds);
            if field.value(p) > MARGIN {
                starts.push(p);
            }
        }
        let mut blocked = 0;
        for (i, &p) in starts.iter().enumerate() {
            let unit = DVec3::new(
                probe.next_unit() - 0.5,
                probe.next_unit() - 0.5,
                probe.next_unit() - 0.5,
            );
            let length = [0.1, 1.0, 10.0, 100.0][i % 4];
            let motion = unit.normalize_or_zero() * length;
            let end = move_camera(&field, p, motion, MARGIN);
            let f = field.value(end.position);
            assert!(f > MARGIN, "{name}: ended at F = {f} from {p} by {motion}");
            // The straight line to the end is clear too (sampled finely).
            let s = sweep(&field, p, p + motion, MARGIN);
            for k in 0..=200 {
                let q = p.lerp(s.position, k as f64 / 200.0);
                assert!(
                    field.value(q) > MARGIN,
                    "{name}: the sweep from {p} crossed F <= margin at {q}"
                );
            }
            blocked += usize::from(end.blocked);
        }
        assert!(
            blocked > 30,
            "{name}: only {blocked} motions met the wall; is the test live?"
        );
    }
}

/// Two lumens 0.24 mm of wall apart: a 20 mm jump from one at the other ends in the first.
#[test]
fn no_tunnelling_through_a_thin_wall() {
    let gap = 0.25;
    let field = VesselField::new(&common::crossing(0.0, gap)).unwrap();
    assert!(field.value(DVec3::new(3.0 + 0.5 * gap, 0.0, -8.0)) < 0.0);
    for y in [-1.0, 0.0, 1.5] {
        let from = DVec3::new(1.0, y, -8.0);
        let end = move_camera(&field, from, DVec3::new(20.0, 0.0, 0.0), MARGIN);
        assert!(end.blocked);
        assert!(
            end.position.x < 3.0 + 0.5 * gap,
            "tunnelled to {}",
            end.position
        );
        assert!(field.value(end.position) > MARGIN);
    }
}

/// Pushed into a straight wall at 45 degrees, the camera glides along it.
#[test]
fn blocked_motion_slides_along_the_wall() {
    let field = VesselField::new(&common::scene("tube")).unwrap();
    let from = DVec3::new(0.0, 0.0, 10.0);
    let motion = DVec3::new(10.0, 0.0, 10.0);
    let end = move_camera(&field, from, motion, MARGIN);
    assert!(
        end.position.z - from.z > 8.0,
        "stopped dead at {}",
        end.position
    );
    assert!(field.value(end.position) > MARGIN);
}

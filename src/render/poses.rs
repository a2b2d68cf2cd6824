//! Cameras that benchmarks and tests render a scene from: the fixed bench poses on the
//! longest branch, and random poses in the lumen, the same for every run of a seed.

use glam::DVec3;

use super::Camera;
use crate::analysis::area::branch_centerline;
use crate::field::VesselField;
use crate::scene::Scene;

/// The bench poses: on the longest branch's centreline at 15, 35, 55 and 75% of its length,
/// looking 10 mm ahead along it. Empty where no branch has a centreline.
pub fn bench_poses(scene: &Scene) -> Vec<Camera> {
    let longest = (0..scene.branches.len())
        .filter_map(|b| branch_centerline(scene, b).ok())
        .max_by(|a, b| a.length().total_cmp(&b.length()));
    let Some(line) = longest else {
        return Vec::new();
    };
    [0.15, 0.35, 0.55, 0.75]
        .iter()
        .map(|&f| {
            let s = f * line.length();
            let p = line.point(s);
            Camera::new(p, p + line.tangent(s) * 10.0)
        })
        .collect()
}

/// SplitMix64 (Steele, Lea and Flood 2014): a few lines of a well-known generator, so that
/// the poses of a seed are the same on every platform and in every version, which a random
/// number crate does not promise across its releases.
struct SplitMix(u64);

impl SplitMix {
    /// A uniform number in [0, 1).
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A uniform point in the unit ball.
    fn in_ball(&mut self) -> DVec3 {
        loop {
            let p = DVec3::new(self.next(), self.next(), self.next()) * 2.0 - DVec3::ONE;
            if p.length_squared() <= 1.0 {
                return p;
            }
        }
    }
}

/// `count` cameras in the lumen of `scene` (F above 0.05 at each), in random directions: on
/// a branch chosen with probability proportional to its length, at a uniform arc length,
/// moved off the centreline by up to 3 mm while that stays in the lumen. The same `seed`
/// gives the same poses. Fewer where the scene has no branch with a centreline, or where 64
/// tries a pose find no such point.
pub fn lumen_poses(scene: &Scene, field: &VesselField, count: usize, seed: u64) -> Vec<Camera> {
    let lines: Vec<_> = (0..scene.branches.len())
        .filter_map(|b| branch_centerline(scene, b).ok())
        .filter(|line| line.length() > 0.0)
        .collect();
    let total: f64 = lines.iter().map(|l| l.length()).sum();
    if lines.is_empty() || !total.is_finite() {
        return Vec::new();
    }
    let mut random = SplitMix(seed);
    let mut poses = Vec::with_capacity(count);
    for _ in 0..64 * count {
        if poses.len() == count {
            break;
        }
        let mut pick = random.next() * total;
        let line = lines
            .iter()
            .find(|l| {
                pick -= l.length();
                pick < 0.0
            })
            .unwrap_or(&lines[lines.len() - 1]);
        let centre = line.point(random.next() * line.length());
        let position = (0..16)
            .map(|_| centre + random.in_ball() * 3.0)
            .find(|&p| field.value(p) > 0.05)
            .unwrap_or(centre);
        let direction = random.in_ball().normalize_or_zero();
        let camera = Camera::new(position, position + direction * 10.0);
        if field.value(position) > 0.05 && camera.basis().is_some() {
            poses.push(camera);
        }
    }
    poses
}

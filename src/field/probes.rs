//! Reproducible point sets for testing and benchmarking the field: uniform in a box, and
//! near the wall.

use glam::DVec3;

use super::{Aabb, VesselField};

/// SplitMix64 (Steele, Lea, Flood 2014): a fixed generator, so that a seed gives the same
/// points on every machine and every build; `rand`'s standard generators promise no such
/// stability across versions.
#[derive(Clone, Debug)]
pub struct Probe(u64);

impl Probe {
    pub fn new(seed: u64) -> Probe {
        Probe(seed)
    }

    /// Uniform in [0, 1).
    pub fn next_unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `bounds`.
    pub fn next_in(&mut self, bounds: &Aabb) -> DVec3 {
        let u = DVec3::new(self.next_unit(), self.next_unit(), self.next_unit());
        bounds.min + bounds.size() * u
    }
}

/// `n` points uniform in `bounds`.
pub fn uniform_points(bounds: &Aabb, n: usize, seed: u64) -> Vec<DVec3> {
    let mut probe = Probe::new(seed);
    (0..n).map(|_| probe.next_in(bounds)).collect()
}

/// `n` points within `band` mm of the wall F = 0 (to first order), inside and outside:
/// points uniform in the union of the support boxes (uniform in the field's box, kept where
/// a section is active), moved onto the wall by Newton steps along grad F, then offset along
/// the normal by a uniform amount in [-band, band]. Fewer than `n` when the field has no
/// wall to find.
pub fn near_wall_points(field: &VesselField, n: usize, band: f64, seed: u64) -> Vec<DVec3> {
    let mut probe = Probe::new(seed);
    let bounds = field.bounds();
    let supported = |p: DVec3| {
        field.index().candidates(p).iter().any(|&id| {
            let s = &field.sections()[id as usize];
            s.supports(s.placement.local(p))
        })
    };
    let mut out = Vec::with_capacity(n);
    for _ in 0..n.saturating_mul(200) {
        if out.len() == n {
            break;
        }
        let mut p = probe.next_in(&bounds);
        if !supported(p) {
            continue;
        }
        for _ in 0..10 {
            let (f, g) = field.value_grad(p);
            if g.length_squared() < 1e-12 {
                break;
            }
            p -= g * (f / g.length_squared());
        }
        let (f, g) = field.value_grad(p);
        if f.abs() < 1e-9 && g.length_squared() > 1e-12 {
            out.push(p + g.normalize() * band * (2.0 * probe.next_unit() - 1.0));
        }
    }
    out
}

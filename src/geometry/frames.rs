//! Rotation-minimising frames along a centreline by the double reflection method of Wang,
//! Juttler, Zheng and Liu, "Computation of rotation minimizing frames", ACM Trans. Graph. 27(1),
//! 2008. Sections are placed with these frames (`docs/field-math.md` section 4) instead of the
//! Frenet frame, which flips at inflections and is undefined on straight runs.

use glam::DVec3;

use super::Centerline;

/// A point on a curve with a right-handed orthonormal frame (N, B, T), B = T x N
/// (`docs/field-math.md` section 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    pub point: DVec3,
    /// Unit tangent T.
    pub tangent: DVec3,
    /// Unit normal N, orthogonal to T.
    pub normal: DVec3,
}

impl Frame {
    /// B = T x N.
    pub fn binormal(&self) -> DVec3 {
        self.tangent.cross(self.normal)
    }
}

/// A unit vector orthogonal to `t`, chosen deterministically from `t` alone. For a zero or
/// non-finite `t` it returns X.
pub fn any_normal(t: DVec3) -> DVec3 {
    t.try_normalize()
        .map_or(DVec3::X, |t| t.any_orthonormal_vector())
}

/// Frames at the arc lengths `s` of `curve` (each clamped as in [`Centerline::point`]), in the
/// given order, by double reflection (Wang et al. 2008, algorithm in section 4).
///
/// The first normal is `first_normal` projected orthogonal to the first tangent, or
/// [`any_normal`] of that tangent where `first_normal` is (nearly) parallel to it, zero or not
/// finite. Each later normal is the previous one reflected twice and then re-orthonormalised
/// against its tangent, so every normal is unit and orthogonal to its tangent to about 1e-15.
/// The frames are rotation minimising to O(h^4) in the step h between successive s, so pass a
/// monotone, fine sampling.
pub fn rotation_minimising_frames(
    curve: &Centerline,
    s: &[f64],
    first_normal: DVec3,
) -> Vec<Frame> {
    let mut frames: Vec<Frame> = Vec::with_capacity(s.len());
    for &si in s {
        let point = curve.point(si);
        let tangent = curve.tangent(si);
        let guess = match frames.last() {
            None => first_normal,
            Some(prev) => double_reflection(prev, point, tangent),
        };
        let normal = orthonormalise(guess, tangent);
        frames.push(Frame {
            point,
            tangent,
            normal,
        });
    }
    frames
}

/// The previous frame's normal carried to (`point`, `tangent`): reflected in the bisecting plane
/// of the two points, then in the plane that maps the reflected tangent onto `tangent`.
fn double_reflection(prev: &Frame, point: DVec3, tangent: DVec3) -> DVec3 {
    let v1 = point - prev.point;
    let c1 = v1.length_squared();
    let (r, t) = if c1 > 0.0 {
        (
            prev.normal - (2.0 / c1) * v1.dot(prev.normal) * v1,
            prev.tangent - (2.0 / c1) * v1.dot(prev.tangent) * v1,
        )
    } else {
        (prev.normal, prev.tangent)
    };
    let v2 = tangent - t;
    let c2 = v2.length_squared();
    if c2 > 0.0 {
        r - (2.0 / c2) * v2.dot(r) * v2
    } else {
        r
    }
}

/// `n` with its component along the unit `t` removed, normalised; [`any_normal`] where that
/// component is all of `n` but 1e-9 of its length, or `n` is zero or not finite.
pub fn orthonormalise(n: DVec3, t: DVec3) -> DVec3 {
    let p = n - n.dot(t) * t;
    let n = if p.length() > 1e-9 * n.length() {
        p.try_normalize().unwrap_or_else(|| any_normal(t))
    } else {
        any_normal(t)
    };
    // A second pass removes the rounding left by the first.
    (n - n.dot(t) * t).normalize()
}

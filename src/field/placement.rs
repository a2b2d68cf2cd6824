//! Where a section sits in the world: its local coordinates u, v, t (field-math.md section 4).

use glam::{DMat3, DVec3};

use super::Aabb;

/// The section frame as stored in the scene: centre c, tangent T, normal N, B = T x N.
/// Used as stored (not re-orthonormalised), so that every implementation of the field
/// computes the same u, v, t from the same file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub center: DVec3,
    pub normal: DVec3,
    pub binormal: DVec3,
    pub tangent: DVec3,
}

impl Placement {
    pub fn new(center: DVec3, tangent: DVec3, normal: DVec3) -> Placement {
        Placement {
            center,
            normal,
            binormal: tangent.cross(normal),
            tangent,
        }
    }

    /// (u, v, t) = ((p - c).N, (p - c).B, (p - c).T).
    #[inline]
    pub fn local(&self, p: DVec3) -> DVec3 {
        let d = p - self.center;
        DVec3::new(
            d.dot(self.normal),
            d.dot(self.binormal),
            d.dot(self.tangent),
        )
    }

    /// The largest factor by which the map p -> (u, v) stretches a displacement: 1 for an
    /// orthonormal frame, within about 2e-3 of it for any frame a valid scene holds.
    pub fn plane_gain(&self) -> f64 {
        let (nn, bb, nb) = (
            self.normal.length_squared(),
            self.binormal.length_squared(),
            self.normal.dot(self.binormal),
        );
        let mean = 0.5 * (nn + bb);
        let spread = (0.25 * (nn - bb) * (nn - bb) + nb * nb).sqrt();
        (mean + spread).sqrt()
    }

    /// The world box of the local box `lo..=hi` (in u, v, t): the box around the eight
    /// corners of the parallelepiped { p : lo <= local(p) <= hi }.
    pub fn world_box(&self, lo: DVec3, hi: DVec3) -> Aabb {
        let rows = DMat3::from_cols(self.normal, self.binormal, self.tangent).transpose();
        let to_world = rows.inverse();
        Aabb::around((0..8).map(|corner| {
            let pick = |bit: u32, l: f64, h: f64| if corner & bit == 0 { l } else { h };
            let q = DVec3::new(
                pick(1, lo.x, hi.x),
                pick(2, lo.y, hi.y),
                pick(4, lo.z, hi.z),
            );
            self.center + to_world * q
        }))
    }
}

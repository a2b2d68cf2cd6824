//! The camera's pose: where it is and which way it looks, with rotations that keep its frame
//! orthonormal.

use glam::{DQuat, DVec3};

use crate::render::{Camera, DEFAULT_FOV_Y};

/// A position and an orthonormal viewing frame: `forward` and `up` unit and orthogonal; right
/// is forward x up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub position: DVec3,
    pub forward: DVec3,
    pub up: DVec3,
}

impl Pose {
    /// The pose at `position` looking along `forward`, with `up` made orthogonal to it (any
    /// perpendicular where `up` is parallel or zero). `None` for a zero or non-finite forward
    /// or a non-finite position.
    pub fn new(position: DVec3, forward: DVec3, up: DVec3) -> Option<Pose> {
        if !position.is_finite() {
            return None;
        }
        let forward = forward.try_normalize()?;
        let up = (up - forward * up.dot(forward))
            .try_normalize()
            .unwrap_or_else(|| forward.any_orthonormal_vector());
        Some(Pose {
            position,
            forward,
            up,
        })
    }

    /// The pose of a render camera.
    pub fn from_camera(camera: &Camera) -> Option<Pose> {
        Pose::new(camera.position, camera.look_at - camera.position, camera.up)
    }

    pub fn right(&self) -> DVec3 {
        self.forward.cross(self.up)
    }

    /// The render camera of this pose, with the default field of view.
    pub fn camera(&self) -> Camera {
        Camera {
            position: self.position,
            look_at: self.position + self.forward,
            up: self.up,
            fov_y: DEFAULT_FOV_Y,
        }
    }

    /// Turned in its own frame: `yaw` about up (positive turns right), `pitch` about right
    /// (positive looks up), `roll` about forward (positive rolls clockwise as seen), radians.
    pub fn turned(&self, yaw: f64, pitch: f64, roll: f64) -> Pose {
        let q = DQuat::from_axis_angle(self.up, -yaw)
            * DQuat::from_axis_angle(self.right(), pitch)
            * DQuat::from_axis_angle(self.forward, roll);
        self.rotated(q)
    }

    /// Rotated by `q` about its position.
    pub fn rotated(&self, q: DQuat) -> Pose {
        Pose::new(self.position, q * self.forward, q * self.up).unwrap_or(*self)
    }

    /// Turned towards the unit direction `towards` by at most `max_angle` radians, along the
    /// shortest arc, with up carried by the same rotation: parallel transport of the frame,
    /// which is what keeps a rotation-minimising frame free of roll.
    pub fn turned_towards(&self, towards: DVec3, max_angle: f64) -> Pose {
        let Some(towards) = towards.try_normalize() else {
            return *self;
        };
        let angle = self.forward.angle_between(towards);
        let turning = angle > 0.0;
        if !turning {
            return *self;
        }
        let axis = self
            .forward
            .cross(towards)
            .try_normalize()
            .unwrap_or(self.up);
        self.rotated(DQuat::from_axis_angle(axis, angle.min(max_angle.max(0.0))))
    }

    /// The angle of the rotation from this pose's frame to `other`'s, radians.
    pub fn angle_to(&self, other: &Pose) -> f64 {
        let frame =
            |p: &Pose| DQuat::from_mat3(&glam::DMat3::from_cols(p.right(), p.up, -p.forward));
        frame(self).angle_between(frame(other))
    }
}

//! A pinhole camera, and the rays it casts: the same formula here and in the shaders
//! (`shaders/camera.wgsl`, which [`GpuCamera`] feeds).

use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use super::PackedField;

use crate::field::Aabb;
use crate::scene::Scene;

/// A camera at `position` looking at `look_at`, with `up` as the image's vertical.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Vertical field of view, degrees. Endoscopes are wide: the default is 75.
    pub fov_y: f64,
}

/// The camera's orthonormal basis: forward, right, up (right-handed: right = forward x up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraBasis {
    pub forward: DVec3,
    pub right: DVec3,
    pub up: DVec3,
}

pub const DEFAULT_FOV_Y: f64 = 75.0;

impl Camera {
    pub fn new(position: DVec3, look_at: DVec3) -> Camera {
        Camera {
            position,
            look_at,
            up: DVec3::Z,
            fov_y: DEFAULT_FOV_Y,
        }
    }

    /// The scene's start camera (scene-format.md: `camera`, else just inside the first
    /// section of the first branch, looking along its tangent).
    pub fn start(scene: &Scene) -> Option<Camera> {
        if let Some(c) = scene.camera {
            return Some(Camera::new(c.position.into(), c.look_at.into()));
        }
        let s = scene.branches.first()?.sections.first()?;
        let c = DVec3::from(s.center);
        let t = DVec3::from(s.tangent);
        Some(Camera::new(c + t * s.extent.1, c + t * (s.extent.1 + 10.0)))
    }

    /// The overview's orbit camera: looking at the centre of `bounds` from azimuth `azimuth`
    /// and elevation `elevation` (degrees; azimuth 0 is +x, elevation 90 looks down -z),
    /// far enough that the sphere around `bounds` fills `fov_y` with a 5% margin.
    pub fn orbit(bounds: &Aabb, azimuth: f64, elevation: f64) -> Camera {
        let (az, el) = (azimuth.to_radians(), elevation.to_radians());
        let direction = DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        let centre = bounds.center();
        let radius = (0.5 * bounds.size().length()).max(1.0);
        let distance = 1.05 * radius / (0.5 * DEFAULT_FOV_Y.to_radians()).sin();
        Camera::new(centre + direction * distance, centre)
    }

    /// Forward, right and up; `up` is made orthogonal to forward (or replaced by any
    /// perpendicular when parallel). `None` when position and look-at coincide.
    pub fn basis(&self) -> Option<CameraBasis> {
        let forward = (self.look_at - self.position).try_normalize()?;
        let right = forward
            .cross(self.up)
            .try_normalize()
            .unwrap_or_else(|| forward.any_orthonormal_vector());
        Some(CameraBasis {
            forward,
            right,
            up: right.cross(forward),
        })
    }
}

impl CameraBasis {
    /// The unit direction through the centre of pixel (x, y) of a `width` x `height` image
    /// (row 0 at the top) for vertical field of view `fov_y` degrees. `ray_direction` in
    /// `shaders/camera.wgsl` is the same formula.
    pub fn ray(&self, x: u32, y: u32, width: u32, height: u32, fov_y: f64) -> DVec3 {
        self.ray_through(x as f64 + 0.5, y as f64 + 0.5, width, height, fov_y)
    }

    /// The ray through image point (x, y) in pixels from the top-left corner.
    pub fn ray_through(&self, x: f64, y: f64, width: u32, height: u32, fov_y: f64) -> DVec3 {
        let tan_half = (0.5 * fov_y.to_radians()).tan();
        let aspect = width as f64 / height as f64;
        let sx = (2.0 * x / width as f64 - 1.0) * aspect * tan_half;
        let sy = (1.0 - 2.0 * y / height as f64) * tan_half;
        (self.forward + self.right * sx + self.up * sy).normalize()
    }

    /// Where `p` (seen from `position`) lands in a `width` x `height` image, in pixels from
    /// the top-left corner; `None` behind the camera. The inverse of
    /// [`CameraBasis::ray_through`], as `project` in `shaders/camera.wgsl`.
    pub fn project(
        &self,
        position: DVec3,
        p: DVec3,
        width: u32,
        height: u32,
        fov_y: f64,
    ) -> Option<(f64, f64)> {
        let q = p - position;
        let z = q.dot(self.forward);
        if z <= 0.0 {
            return None;
        }
        let tan_half = (0.5 * fov_y.to_radians()).tan();
        let aspect = width as f64 / height as f64;
        let sx = q.dot(self.right) / (z * tan_half * aspect);
        let sy = q.dot(self.up) / (z * tan_half);
        Some((
            0.5 * (sx + 1.0) * width as f64,
            0.5 * (1.0 - sy) * height as f64,
        ))
    }
}

/// `Camera` of camera.wgsl: a camera in scene-local coordinates and the `width` x `height`
/// image it sees, as the marched views and the lines over them read it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(super) struct GpuCamera {
    pub(super) position: [f32; 3],
    pub(super) tan_half_fov: f32,
    pub(super) forward: [f32; 3],
    pub(super) aspect: f32,
    pub(super) right: [f32; 3],
    pub(super) width: f32,
    pub(super) up: [f32; 3],
    pub(super) height: f32,
}

impl GpuCamera {
    /// `camera` seeing a `width` x `height` image, at its place in `packed`'s coordinates;
    /// `None` where it has no basis (position and look-at coincide).
    pub(super) fn new(
        camera: &Camera,
        width: u32,
        height: u32,
        packed: &PackedField,
    ) -> Option<GpuCamera> {
        let basis = camera.basis()?;
        let f3 = |v: DVec3| -> [f32; 3] { v.as_vec3().into() };
        Some(GpuCamera {
            position: packed.local(camera.position),
            tan_half_fov: (0.5 * camera.fov_y.to_radians()).tan() as f32,
            forward: f3(basis.forward),
            aspect: width as f32 / height as f32,
            right: f3(basis.right),
            width: width as f32,
            up: f3(basis.up),
            height: height as f32,
        })
    }
}

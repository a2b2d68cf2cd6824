// The pinhole camera both ways, as src/render/camera.rs has it: the ray through a pixel (the
// marched views, inside.wgsl) and where a point lands in the image (the lines drawn over them,
// lines.wgsl), from one camera struct, so that the lines sit exactly on the marched image.
// src/render/shaders.rs puts it before inside.wgsl and lines.wgsl.

// camera.rs: GpuCamera. A camera in scene-local coordinates and the image it sees, `width` x
// `height` pixels with `aspect` = width / height.
struct Camera {
    position: vec3<f32>,
    tan_half_fov: f32,
    forward: vec3<f32>,
    aspect: f32,
    right: vec3<f32>,
    width: f32,
    up: vec3<f32>,
    height: f32,
}

// camera.rs: CameraBasis::ray_through, the unit direction through image point (x, y) in pixels
// from the top-left corner.
fn ray_direction(c: Camera, x: f32, y: f32) -> vec3<f32> {
    let sx = (2.0 * x / c.width - 1.0) * c.aspect * c.tan_half_fov;
    let sy = (1.0 - 2.0 * y / c.height) * c.tan_half_fov;
    return normalize(c.forward + c.right * sx + c.up * sy);
}

struct Projected {
    ndc: vec2<f32>,
    depth: f32,
}

// camera.rs: CameraBasis::project, in normalised device coordinates; depth <= 0 behind the
// camera.
fn project(c: Camera, p: vec3<f32>) -> Projected {
    let q = p - c.position;
    let z = dot(q, c.forward);
    let zs = max(z, 1e-4);
    let sx = dot(q, c.right) / (zs * c.tan_half_fov * c.aspect);
    let sy = dot(q, c.up) / (zs * c.tan_half_fov);
    return Projected(vec2<f32>(sx, sy), z);
}

// The rasterizer's near plane, mm in front of the camera.
const NEAR: f32 = 1e-3;

// p in clip coordinates, for the rasterized hint mesh (hint.wgsl): x and y those of
// `project` times the depth z, and reversed depth NEAR / z (1 at the near plane, falling to 0
// at infinity, with no far plane), so that float32 depth keeps the same relative precision at
// every distance. With a right-handed (right, up, -forward), a triangle counter-clockwise
// seen from the camera's side is front-facing.
fn clip_position(c: Camera, p: vec3<f32>) -> vec4<f32> {
    let q = p - c.position;
    let x = dot(q, c.right) / (c.tan_half_fov * c.aspect);
    let y = dot(q, c.up) / c.tan_half_fov;
    return vec4<f32>(x, y, NEAR, dot(q, c.forward));
}

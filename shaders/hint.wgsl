// The hint pass: the hint mesh (src/render/hint.rs) rasterized from the view's camera with
// the nearest triangle kept (reversed depth, camera.wgsl's clip_position), so that every
// pixel knows where its ray meets the mesh. After camera.wgsl; the Rust side is
// src/render/hint.rs (the mesh) and src/render/view.rs (the pass, Targets::hints).

@group(0) @binding(0) var<uniform> camera: Camera;

struct MeshPoint {
    @builtin(position) clip: vec4<f32>,
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
}

@vertex
fn hint_vertex(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> MeshPoint {
    return MeshPoint(clip_position(camera, position), position, normal);
}

// The pixel's hint, as march in inside.wgsl reads it: x the distance along the ray to the
// mesh, y the cosine between the ray and the mesh's outward normal there, negative where
// the triangle is front-facing (the ray meets the mesh from outside: the camera is outside
// the lumen), positive where it meets it from inside. Pixels the mesh does not cover keep
// the clear value, x < 0: no hint.
@fragment
fn hint_fragment(m: MeshPoint, @builtin(front_facing) front: bool) -> @location(0) vec2<f32> {
    let q = m.position - camera.position;
    let t = length(q);
    let scale = length(m.normal) * t;
    let facing = select(0.0, abs(dot(m.normal, q)) / scale, scale > 0.0);
    return vec2<f32>(t, select(facing, -facing, front));
}

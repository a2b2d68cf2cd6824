// Lines over a raymarched view: the overview's skeleton, the route and the inside camera's
// arrow. Each instance is one segment, drawn as a screen-space quad of constant pixel width
// with the rays' own pinhole projection (`project` of camera.wgsl, which comes before this
// file), so that the lines sit exactly on the marched image. The Rust side is
// src/render/lines.rs.

// lines.rs: GpuLineView. The camera (camera.wgsl) and the lines' width, pixels.
struct LineView {
    camera: Camera,
    line_width: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

// lines.rs: Segment.
struct Segment {
    a: vec3<f32>,
    _pad0: f32,
    b: vec3<f32>,
    _pad1: f32,
    colour: vec4<f32>,
}

@group(0) @binding(0) var<uniform> line_view: LineView;
@group(0) @binding(1) var<storage, read> segments: array<Segment>;

struct Corner {
    @builtin(position) position: vec4<f32>,
    @location(0) colour: vec4<f32>,
}

@vertex
fn segment_corner(@builtin(vertex_index) v: u32, @builtin(instance_index) i: u32) -> Corner {
    let s = segments[i];
    let a = project(line_view.camera, s.a);
    let b = project(line_view.camera, s.b);
    let pixels = vec2<f32>(line_view.camera.width, line_view.camera.height);
    let along = (b.ndc - a.ndc) * pixels;
    let len = length(along);
    let dir = select(vec2<f32>(1.0, 0.0), along / len, len > 0.0);
    let normal = vec2<f32>(-dir.y, dir.x) * line_view.line_width / pixels;
    let end = select(a.ndc, b.ndc, v == 1u || v == 2u || v == 4u);
    let offset = select(-normal, normal, v == 2u || v == 4u || v == 5u);
    var out: Corner;
    // A segment reaching behind the camera is dropped (moved outside the clip volume).
    let visible = a.depth > 0.0 && b.depth > 0.0;
    out.position = select(vec4<f32>(2.0, 2.0, 2.0, 1.0), vec4<f32>(end + offset, 0.0, 1.0), visible);
    out.colour = s.colour;
    return out;
}

@fragment
fn segment_colour(c: Corner) -> @location(0) vec4<f32> {
    return c.colour;
}

// What the full-screen passes share (src/render/shaders.rs puts it before inside.wgsl and
// blit.wgsl): the triangle that covers the viewport, and the sRGB transfer functions.

struct ScreenCorner {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

// One triangle that covers the viewport; uv (0, 0) at its top-left.
@vertex
fn full_screen(@builtin(vertex_index) i: u32) -> ScreenCorner {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return ScreenCorner(vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0), uv);
}

// sRGB encoding of a linear colour, as an Rgba8Unorm target stores it.
fn encode_srgb(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055, 12.92 * x, x <= vec3<f32>(0.0031308));
}

// The linear colour of an sRGB-encoded one (encode_srgb's inverse).
fn decode_srgb(s: vec3<f32>) -> vec3<f32> {
    return select(pow((s + 0.055) / 1.055, vec3<f32>(2.4)), s / 12.92, s <= vec3<f32>(0.04045));
}

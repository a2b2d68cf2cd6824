// Shows a texture over the viewport: the inside view (drawn at the render scale) upscaled into
// its rectangle of the window, and the composed window onto the swapchain. Mirrors
// src/app/blit.rs. The source holds sRGB-encoded values (as the inside view writes them);
// `to_linear` decodes them for an sRGB swapchain, whose hardware encodes again.

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var source_sampler: sampler;

struct Corner {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

// One triangle that covers the viewport; uv (0, 0) at its top-left.
@vertex
fn full_viewport(@builtin(vertex_index) i: u32) -> Corner {
    let uv = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return Corner(vec4<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, 0.0, 1.0), uv);
}

@fragment
fn as_stored(c: Corner) -> @location(0) vec4<f32> {
    return textureSample(source, source_sampler, c.uv);
}

fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        return v / 12.92;
    }
    return pow((v + 0.055) / 1.055, 2.4);
}

@fragment
fn to_linear(c: Corner) -> @location(0) vec4<f32> {
    let s = textureSample(source, source_sampler, c.uv);
    return vec4<f32>(srgb_to_linear(s.r), srgb_to_linear(s.g), srgb_to_linear(s.b), s.a);
}

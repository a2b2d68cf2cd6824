// Shows a texture over the viewport: the inside view (drawn at the render scale) upscaled into
// its rectangle of the window, and the composed window onto the swapchain. Mirrors
// src/app/blit.rs. The source holds sRGB-encoded values (as the inside view writes them);
// `to_linear` decodes them for an sRGB swapchain, whose hardware encodes again. After
// screen.wgsl (full_screen, decode_srgb).

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var source_sampler: sampler;

@fragment
fn as_stored(c: ScreenCorner) -> @location(0) vec4<f32> {
    return textureSample(source, source_sampler, c.uv);
}

@fragment
fn to_linear(c: ScreenCorner) -> @location(0) vec4<f32> {
    let s = textureSample(source, source_sampler, c.uv);
    return vec4<f32>(decode_srgb(s.rgb), s.a);
}

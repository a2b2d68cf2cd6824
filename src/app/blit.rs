//! Copies a texture into a rectangle of a render target, scaling with linear filtering
//! (`shaders/blit.wgsl`): the inside view, drawn at the render scale, into its part of the
//! window; the composed window onto the swapchain.

use crate::render::colour_pass;

/// A blit pipeline for one target format.
pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

/// What a copy does to the rest of its target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Over {
    /// Cleared to this colour first.
    Cleared(wgpu::Color),
    /// Kept.
    Kept,
    /// Kept, and only the pixels in this rectangle (x, y, width, height) are written.
    Clipped([u32; 4]),
}

impl Blit {
    /// A blit into `format`; `decode` turns the source's sRGB-encoded values linear, for an
    /// sRGB target that encodes them again.
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat, decode: bool) -> Blit {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(crate::render::shaders::blit_program().into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("full_screen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(if decode { "to_linear" } else { "as_stored" }),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Blit {
            pipeline,
            layout,
            sampler,
        }
    }

    /// Records the copy of `source` into `viewport` (x, y, width, height in pixels) of
    /// `target`; `over` says what becomes of the rest of the target.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        source: &wgpu::TextureView,
        target: &wgpu::TextureView,
        viewport: [f32; 4],
        over: Over,
    ) {
        let clear = match over {
            Over::Cleared(colour) => Some(colour),
            Over::Kept | Over::Clipped(_) => None,
        };
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(source),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });
        let mut pass = colour_pass(encoder, "blit", target, clear);
        let [x, y, w, h] = viewport;
        if w >= 1.0 && h >= 1.0 {
            if let Over::Clipped([cx, cy, cw, ch]) = over {
                let size = target.texture().size();
                let (cx, cy) = (cx.min(size.width), cy.min(size.height));
                let (cw, ch) = (cw.min(size.width - cx), ch.min(size.height - cy));
                if cw == 0 || ch == 0 {
                    return;
                }
                pass.set_scissor_rect(cx, cy, cw, ch);
            }
            pass.set_viewport(x, y, w, h, 0.0, 1.0);
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

//! The hint pass (`shaders/hint.wgsl`): the [`HintMesh`] rasterized at the view's own
//! resolution before the march, the nearest triangle kept by a reversed depth buffer, so that
//! every pixel's ray has its hint (the distance to the mesh and the signed cosine there).

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::camera::GpuCamera;
use super::hint::HintMesh;
use super::{Gpu, uniform_buffer};

/// One vertex of the mesh as `hint_vertex` reads it: scene-local position, outward normal.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct HintVertex {
    position: [f32; 3],
    normal: [f32; 3],
}

/// The hint targets' format: x the distance, y the signed cosine (see hint.wgsl).
pub(super) const HINT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Float;
/// The depth buffer's format: reversed depth NEAR / z (camera.wgsl's clip_position).
pub(super) const HINT_DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A view kind's camera uniform and the pass's group 0 over it: the inside view and the
/// overview each have their own, so that both can be recorded into one submission.
struct HintCamera {
    uniforms: wgpu::Buffer,
    group: wgpu::BindGroup,
}

/// The pass's pipeline and the layout of its group 0 (the camera): no scene in them, so that
/// they compile while the mesh is built.
pub(super) struct HintPipeline {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
}

impl HintPipeline {
    pub(super) fn new(device: &wgpu::Device) -> HintPipeline {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("hint.wgsl"),
            source: wgpu::ShaderSource::Wgsl(super::shaders::hint_program().into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hint"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("hint"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("hint"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("hint_vertex"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<HintVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                })],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("hint_fragment"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: HINT_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: HINT_DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        HintPipeline { pipeline, layout }
    }
}

/// The mesh on the GPU, the pipeline that rasterizes it and each view kind's camera.
pub(super) struct HintPass {
    pipeline: wgpu::RenderPipeline,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    inside: HintCamera,
    overview: HintCamera,
}

impl HintPass {
    pub(super) fn new(gpu: &Gpu, pipeline: HintPipeline, mesh: &HintMesh) -> HintPass {
        let device = &gpu.device;
        let HintPipeline { pipeline, layout } = pipeline;
        let vertices: Vec<HintVertex> = mesh
            .positions
            .iter()
            .zip(&mesh.normals)
            .map(|(&position, &normal)| HintVertex { position, normal })
            .collect();
        // A zero-sized vertex or index buffer cannot be bound: an empty mesh gets one
        // degenerate vertex and draws no index.
        let vertex_bytes: &[u8] = if vertices.is_empty() {
            &[0; std::mem::size_of::<HintVertex>()]
        } else {
            bytemuck::cast_slice(&vertices)
        };
        let index_bytes: &[u8] = if mesh.triangles.is_empty() {
            &[0; 12]
        } else {
            bytemuck::cast_slice(&mesh.triangles)
        };
        let buffer = |label, contents, usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let camera = |label| {
            let uniforms = uniform_buffer::<GpuCamera>(device, label);
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                }],
            });
            HintCamera { uniforms, group }
        };
        HintPass {
            pipeline,
            vertices: buffer("hint vertices", vertex_bytes, wgpu::BufferUsages::VERTEX),
            indices: buffer("hint indices", index_bytes, wgpu::BufferUsages::INDEX),
            index_count: 3 * mesh.triangles.len() as u32,
            inside: camera("inside hint camera"),
            overview: camera("overview hint camera"),
        }
    }

    /// Writes `camera` into the uniforms of its view kind (`overview` or not) and records
    /// the mesh rasterized into `hints`, cleared to no hint, with `depth` cleared to the far
    /// end (0 in reversed depth).
    pub(super) fn encode(
        &self,
        gpu: &Gpu,
        camera: &GpuCamera,
        overview: bool,
        hints: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        let kind = if overview {
            &self.overview
        } else {
            &self.inside
        };
        gpu.queue
            .write_buffer(&kind.uniforms, 0, bytemuck::bytes_of(camera));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("hint"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: hints,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: -1.0,
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &kind.group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}

//! Rendering and GPU evaluation of the field, with wgpu: the device ([`Gpu`]), the scene
//! packed for the shaders ([`PackedField`]), the acceleration grid ([`accel`]), the hint mesh
//! whose rasterized depth starts every ray ([`hint`]), the raymarched views ([`Renderer`])
//! and the compute evaluation ([`FieldEvaluator`]), all built on `shaders/field.wgsl`; the
//! poses and the pixel agreement that benchmarks and tests compare views with.

pub mod accel;
mod camera;
mod evaluate;
mod gpu;
mod grid_values;
pub mod hint;
mod hint_pass;
mod lines;
mod pack;
mod parity;
mod poses;
pub mod shaders;
mod tint;
mod view;

pub use camera::{Camera, CameraBasis, DEFAULT_FOV_Y};
pub use evaluate::FieldEvaluator;
pub use gpu::{Gpu, GpuError};
pub use grid_values::evaluate_grid;
pub use lines::{ARROW, ROUTE, SKELETON};
pub use pack::{EDGES_PER_ITERATION, GpuField, GpuSection, PackedField};
pub use parity::{Agreement, agreement};
pub use poses::{bench_poses, lumen_poses};
pub use tint::{
    AreaTint, NO_STENOSIS, TINT_STOPS, TintSection, WallColour, area_tint, table_stenosis,
    tint_colour,
};
pub use view::{Frame, MISS, Marching, Outcome, Renderer, Shot, Targets, UNFINISHED, ViewKind};

use wgpu::util::DeviceExt;

/// A read-only storage buffer holding `bytes`. A zero-sized storage binding is invalid, so an
/// empty array gets 256 zero bytes, more than one element of any array the shaders declare.
pub(crate) fn storage_buffer(device: &wgpu::Device, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    let contents = if bytes.is_empty() {
        &[0u8; 256][..]
    } else {
        bytes
    };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE,
    })
}

/// A render pass into the one colour target `view`: cleared to `clear` first, or drawn over
/// what it holds when `clear` is `None`.
pub fn colour_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    view: &wgpu::TextureView,
    clear: Option<wgpu::Color>,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: clear.map_or(wgpu::LoadOp::Load, wgpu::LoadOp::Clear),
                store: wgpu::StoreOp::Store,
            },
        })],
        ..Default::default()
    })
}

/// A uniform buffer of one `T`, zeroed, that `queue.write_buffer` fills before each use.
pub(crate) fn uniform_buffer<T: bytemuck::Pod>(device: &wgpu::Device, label: &str) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: std::mem::size_of::<T>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The packed field as group 0 of every program on it (bindings 0-4 of field.wgsl): made once
/// per scene and bound as it is by every draw and dispatch; a program's own bindings are in
/// its groups from 1.
pub(crate) struct FieldGroup {
    pub(crate) layout: wgpu::BindGroupLayout,
    pub(crate) group: wgpu::BindGroup,
}

impl FieldGroup {
    /// The group's layout, visible to `stages`: it depends on no scene, so that pipelines
    /// can be compiled before the scene is packed.
    pub(crate) fn layout(
        device: &wgpu::Device,
        stages: wgpu::ShaderStages,
    ) -> wgpu::BindGroupLayout {
        let entries: Vec<_> = (0..5)
            .map(|binding| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: stages,
                ty: wgpu::BindingType::Buffer {
                    ty: if binding == 0 {
                        wgpu::BufferBindingType::Uniform
                    } else {
                        wgpu::BufferBindingType::Storage { read_only: true }
                    },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            })
            .collect();
        device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("field"),
            entries: &entries,
        })
    }

    /// `packed`'s buffers in a group of `layout` ([`FieldGroup::layout`]).
    pub(crate) fn new(
        device: &wgpu::Device,
        packed: &PackedField,
        layout: wgpu::BindGroupLayout,
    ) -> FieldGroup {
        let storage = |label, bytes: &[u8]| storage_buffer(device, label, bytes);
        let buffers = [
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("field"),
                contents: bytemuck::bytes_of(&packed.field),
                usage: wgpu::BufferUsages::UNIFORM,
            }),
            storage("sections", bytemuck::cast_slice(&packed.sections)),
            storage("vertices", bytemuck::cast_slice(&packed.vertices)),
            storage("cell_starts", bytemuck::cast_slice(&packed.cell_starts)),
            storage("cell_ids", bytemuck::cast_slice(&packed.cell_ids)),
        ];
        let entries: Vec<_> = (0..)
            .zip(&buffers)
            .map(|(binding, buffer)| wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            })
            .collect();
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("field"),
            layout: &layout,
            entries: &entries,
        });
        FieldGroup { layout, group }
    }
}

/// Waits for the GPU and reads a mappable buffer of `T`s.
pub fn read_buffer<T: bytemuck::Pod>(gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Vec<T>, GpuError> {
    let slice = buffer.slice(..);
    slice.map_async(wgpu::MapMode::Read, |_| {});
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Lost(e.to_string()))?;
    let view = slice
        .get_mapped_range()
        .map_err(|e| GpuError::Lost(e.to_string()))?;
    let data = bytemuck::cast_slice(&view).to_vec();
    drop(view);
    buffer.unmap();
    Ok(data)
}

/// Waits for the GPU and reads `texture` (a format of 4 bytes per texel: RGBA8, R32Float,
/// R32Uint) back, rows top to bottom without padding.
pub fn read_texture(gpu: &Gpu, texture: &wgpu::Texture) -> Result<Vec<u8>, GpuError> {
    let (w, h) = (texture.width(), texture.height());
    let row =
        (4 * w).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(row) * u64::from(h),
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(row),
                rows_per_image: Some(h),
            },
        },
        texture.size(),
    );
    gpu.queue.submit([encoder.finish()]);
    let bytes = read_buffer::<u8>(gpu, &buffer)?;
    Ok(bytes
        .chunks(row as usize)
        .flat_map(|r| r[..4 * w as usize].iter().copied())
        .collect())
}

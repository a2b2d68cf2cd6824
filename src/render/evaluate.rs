//! F at many points on the GPU, from the same WGSL the renderer uses: for CPU/GPU parity
//! tests, and for evaluating the field on the GPU (mesh export later).

use glam::DVec3;
use wgpu::util::DeviceExt;

use super::{FieldGroup, Gpu, GpuError, PackedField};

/// Points one dispatch evaluates at most (65,535 workgroups of 64).
const MAX_DISPATCH: usize = 65_535 * 64;

/// The `evaluate` compute pipeline of `shaders/evaluate.wgsl` with a scene's buffers.
pub struct FieldEvaluator {
    pipeline: wgpu::ComputePipeline,
    field: FieldGroup,
    /// Group 1: the points and their values, bound per dispatch.
    points_layout: wgpu::BindGroupLayout,
    packed: PackedField,
}

impl FieldEvaluator {
    pub fn new(gpu: &Gpu, packed: PackedField) -> FieldEvaluator {
        let device = &gpu.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("evaluate.wgsl"),
            source: wgpu::ShaderSource::Wgsl(
                super::shaders::evaluate_program(&packed.kernel).into(),
            ),
        });
        let field = FieldGroup::new(
            device,
            &packed,
            FieldGroup::layout(device, wgpu::ShaderStages::COMPUTE),
        );
        let entries =
            [(0, true), (1, false)].map(|(binding, read_only)| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Storage { read_only },
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            });
        let points_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("points"),
            entries: &entries,
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("evaluate"),
            bind_group_layouts: &[Some(&field.layout), Some(&points_layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("evaluate"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("evaluate"),
            compilation_options: Default::default(),
            cache: None,
        });
        FieldEvaluator {
            pipeline,
            field,
            points_layout,
            packed,
        }
    }

    /// F at `points` (world mm), float32, in order.
    pub fn evaluate(&self, gpu: &Gpu, points: &[DVec3]) -> Result<Vec<f32>, GpuError> {
        Ok(self
            .samples(gpu, points, false)?
            .iter()
            .map(|s| s[0])
            .collect())
    }

    /// F and grad F at `points` (world mm), float32, in order: the shaders'
    /// `VesselField::value_grad`.
    pub fn evaluate_grad(
        &self,
        gpu: &Gpu,
        points: &[DVec3],
    ) -> Result<Vec<(f32, glam::Vec3)>, GpuError> {
        Ok(self
            .samples(gpu, points, true)?
            .iter()
            .map(|s| (s[0], glam::Vec3::new(s[1], s[2], s[3])))
            .collect())
    }

    fn samples(&self, gpu: &Gpu, points: &[DVec3], grad: bool) -> Result<Vec<[f32; 4]>, GpuError> {
        let mut out = Vec::with_capacity(points.len());
        for chunk in points.chunks(MAX_DISPATCH) {
            out.extend(self.evaluate_chunk(gpu, chunk, grad)?);
        }
        Ok(out)
    }

    fn evaluate_chunk(
        &self,
        gpu: &Gpu,
        points: &[DVec3],
        grad: bool,
    ) -> Result<Vec<[f32; 4]>, GpuError> {
        let device = &gpu.device;
        if points.is_empty() {
            return Ok(Vec::new());
        }
        let local: Vec<[f32; 4]> = points
            .iter()
            .map(|&p| {
                let [x, y, z] = self.packed.local(p);
                [x, y, z, if grad { 1.0 } else { 0.0 }]
            })
            .collect();
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("points"),
            contents: bytemuck::cast_slice(&local),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let size = (points.len() * 16) as u64;
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("values"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let points_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("points"),
            layout: &self.points_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.field.group, &[]);
            pass.set_bind_group(1, &points_group, &[]);
            pass.dispatch_workgroups(points.len().div_ceil(64) as u32, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, size);
        gpu.queue.submit([encoder.finish()]);
        super::read_buffer(gpu, &readback)
    }
}

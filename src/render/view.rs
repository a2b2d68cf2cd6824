//! The raymarched views (`shaders/inside.wgsl`): the inside view, from a camera in the lumen,
//! and the overview, the whole tree from an orbit camera with the skeleton and the inside
//! camera's arrow drawn over it (`shaders/lines.wgsl`). [`Renderer`] holds a scene's GPU
//! state; the viewer drives [`Renderer::draw`] every frame, `render` and tests use
//! [`Renderer::render`].

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::accel::{Acceleration, bake};
use super::camera::GpuCamera;
use super::lines::{GpuLineView, Segment, camera_arrow, route_segments, skeleton_segments};
use super::tint::{AreaTint, WallColour};
use super::{
    Camera, FieldBuffers, Gpu, GpuError, PackedField, field_bind_group_entries,
    field_layout_entries, storage_buffer,
};
use crate::field::VesselField;
use crate::scene::Scene;

/// `View` of inside.wgsl: the camera whose rays are marched, and how they are marched and
/// shaded ([`Marching`]).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(super) struct GpuView {
    pub(super) camera: GpuCamera,
    pub(super) far: f32,
    pub(super) resolution: f32,
    pub(super) accelerated: u32,
    pub(super) max_steps: u32,
    pub(super) global_lipschitz: f32,
    pub(super) light_falloff: f32,
    pub(super) fog_distance: f32,
    pub(super) overview: u32,
    pub(super) bracket: f32,
    pub(super) wall_colour: u32,
    pub(super) pad: [f32; 2],
}

/// Which view a [`Shot`] renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ViewKind {
    /// From the camera, which should be in the lumen: the endoscope's view.
    #[default]
    Inside,
    /// The whole tree from outside, with its skeleton and an arrow for the inside camera.
    Overview,
}

/// How rays are marched (the contract of `march` in inside.wgsl) and the wall is lit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Marching {
    /// The acceleration grid: cell bounds, cells of the camera's side crossed without
    /// evaluating F, indexed evaluation. Off, every evaluation visits every section and one
    /// global bound steps every ray.
    pub accelerated: bool,
    /// Rays stop here with no wall, mm: they show the background.
    pub far: f64,
    /// Longest step that may hold the wall, mm: within it the first sign change is taken
    /// as the wall, so a lumen (F > 0) thinner than this behind a wall is not seen. Walls of
    /// any thickness are never crossed: the marching is certified (see `march`).
    pub bracket: f64,
    /// The wall is located to within this along the ray, mm (regula falsi in the bracket).
    pub resolution: f64,
    /// Most iterations per ray; a ray that runs out shows the background.
    pub max_steps: u32,
    /// The headlight's intensity halves at this distance, mm.
    pub light_falloff: f64,
    /// Fog reaches 1/e at this distance, mm.
    pub fog_distance: f64,
    /// The wall's colour; [`WallColour::Area`] needs the renderer's tables
    /// ([`Renderer::set_tint`]), and keeps the plain colour where it has none.
    pub wall_colour: WallColour,
}

impl Default for Marching {
    fn default() -> Marching {
        Marching {
            accelerated: true,
            far: 250.0,
            bracket: 0.2,
            resolution: 1e-3,
            max_steps: 4096,
            light_falloff: 12.0,
            fog_distance: 80.0,
            wall_colour: WallColour::Plain,
        }
    }
}

/// One frame to render.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shot {
    pub kind: ViewKind,
    /// The inside camera: the view's own camera, or the arrow in the overview.
    pub camera: Camera,
    /// The overview's orbit camera (ignored by the inside view).
    pub orbit: Camera,
    pub width: u32,
    pub height: u32,
    pub marching: Marching,
}

/// A rendered frame: RGBA8 sRGB pixels (row 0 at the top), every pixel's ray's hit distance
/// (mm; [`MISS`] for a ray that met no wall, [`UNFINISHED`] for one that ran out of steps),
/// the field evaluations the ray took and the acceleration cells it looked up.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
    pub depth: Vec<f32>,
    pub evaluations: Vec<u32>,
    /// The acceleration cells each ray looked up, crossed or marched (0 unaccelerated).
    pub cells: Vec<u32>,
}

/// [`Frame::depth`] of a ray that left the model or passed `far` without meeting a wall.
pub const MISS: f32 = -1.0;
/// [`Frame::depth`] of a ray that ran out of steps (`max_steps`, or the driver's loop limit)
/// before it met a wall or left the model; drawn in a dark violet no wall has.
pub const UNFINISHED: f32 = -2.0;

/// The render targets of one frame size.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    colour: wgpu::Texture,
    depth: wgpu::Texture,
    evaluations: wgpu::Texture,
    cells: wgpu::Texture,
}

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
const EVALUATIONS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

impl Targets {
    /// The colour target (RGBA8 holding sRGB-encoded values, as [`Frame::rgba`]), for a
    /// window to show.
    pub fn colour(&self) -> &wgpu::Texture {
        &self.colour
    }

    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Targets {
        let texture = |label, format| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST
                    | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
        };
        Targets {
            width,
            height,
            colour: texture("colour", COLOUR_FORMAT),
            depth: texture("depth", DEPTH_FORMAT),
            evaluations: texture("evaluations", EVALUATIONS_FORMAT),
            cells: texture("cells", EVALUATIONS_FORMAT),
        }
    }
}

/// A scene on the GPU: the packed field, its acceleration grid, the pipelines, the skeleton.
pub struct Renderer {
    march: wgpu::RenderPipeline,
    march_layout: wgpu::BindGroupLayout,
    lines: wgpu::RenderPipeline,
    lines_layout: wgpu::BindGroupLayout,
    buffers: FieldBuffers,
    cells: wgpu::Buffer,
    /// [`AreaTint`]'s tables (empty until [`Renderer::set_tint`]).
    tint_sections: wgpu::Buffer,
    tint_values: wgpu::Buffer,
    accel: Acceleration,
    packed: PackedField,
    skeleton: Vec<Segment>,
    /// The route drawn over the overview (see [`Renderer::set_route`]).
    route: Vec<Segment>,
    /// The arrow's length, mm: 6% of the tree's box diagonal.
    arrow_length: f64,
}

fn layout_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    ty: wgpu::BufferBindingType,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn colour_target(format: wgpu::TextureFormat) -> Option<wgpu::ColorTargetState> {
    Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })
}

fn pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    module: &wgpu::ShaderModule,
    entry_points: (&str, &str),
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(entry_points.0),
            compilation_options: Default::default(),
            buffers: &[],
        },
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry_points.1),
            compilation_options: Default::default(),
            targets,
        }),
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        multiview_mask: None,
        cache: None,
    })
}

impl Renderer {
    /// Packs `field`, bakes its acceleration grid and builds the pipelines; `scene` gives
    /// the skeleton.
    pub fn new(gpu: &Gpu, field: &VesselField, scene: &Scene) -> Result<Renderer, GpuError> {
        gpu.checked("build the renderer", || Renderer::build(gpu, field, scene))
    }

    fn build(gpu: &Gpu, field: &VesselField, scene: &Scene) -> Renderer {
        let device = &gpu.device;
        let accel = bake(field);
        let packed = PackedField::new(field).with_index(
            accel.origin,
            accel.cell,
            accel.dims,
            &accel.cell_starts,
            &accel.cell_ids,
        );
        let march_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("inside.wgsl"),
            source: wgpu::ShaderSource::Wgsl(super::shaders::inside_program(&packed.kernel).into()),
        });
        let stages = wgpu::ShaderStages::FRAGMENT;
        let mut entries = field_layout_entries(stages);
        entries.push(layout_entry(5, stages, wgpu::BufferBindingType::Uniform));
        for binding in 6..=8 {
            entries.push(layout_entry(
                binding,
                stages,
                wgpu::BufferBindingType::Storage { read_only: true },
            ));
        }
        let march_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("march"),
            entries: &entries,
        });
        let march = pipeline(
            device,
            "march",
            &march_layout,
            &march_module,
            ("full_screen", "march_pixel"),
            &[
                colour_target(COLOUR_FORMAT),
                colour_target(DEPTH_FORMAT),
                colour_target(EVALUATIONS_FORMAT),
                colour_target(EVALUATIONS_FORMAT),
            ],
        );
        let lines_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lines.wgsl"),
            source: wgpu::ShaderSource::Wgsl(super::shaders::lines_program().into()),
        });
        let vertex_fragment = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let lines_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lines"),
            entries: &[
                layout_entry(0, vertex_fragment, wgpu::BufferBindingType::Uniform),
                layout_entry(
                    1,
                    vertex_fragment,
                    wgpu::BufferBindingType::Storage { read_only: true },
                ),
            ],
        });
        let lines = pipeline(
            device,
            "lines",
            &lines_layout,
            &lines_module,
            ("segment_corner", "segment_colour"),
            &[colour_target(COLOUR_FORMAT)],
        );
        let cells = storage_buffer(device, "cell_bounds", bytemuck::cast_slice(&accel.cells));
        let bounds = field.bounds();
        Renderer {
            march,
            march_layout,
            lines,
            lines_layout,
            buffers: FieldBuffers::new(device, &packed),
            cells,
            tint_sections: storage_buffer(device, "tint_sections", &[]),
            tint_values: storage_buffer(device, "tint_values", &[]),
            skeleton: skeleton_segments(scene, &packed),
            route: Vec::new(),
            arrow_length: if bounds.is_empty() {
                1.0
            } else {
                0.06 * bounds.size().length()
            },
            accel,
            packed,
        }
    }

    /// The route the overview draws from now on (the autopilot's), a polyline through
    /// `points`; empty for none. At most about 2,000 segments are kept.
    pub fn set_route(&mut self, points: &[glam::DVec3]) {
        self.route = route_segments(points, points.len().div_ceil(2000), &self.packed);
    }

    /// The tables that [`WallColour::Area`] colours the wall by, from now on.
    pub fn set_tint(&mut self, gpu: &Gpu, tint: &AreaTint) {
        let device = &gpu.device;
        self.tint_sections = storage_buffer(
            device,
            "tint_sections",
            bytemuck::cast_slice(&tint.sections),
        );
        self.tint_values =
            storage_buffer(device, "tint_values", bytemuck::cast_slice(&tint.values));
    }

    /// The acceleration grid this renderer baked.
    pub fn acceleration(&self) -> &Acceleration {
        &self.accel
    }

    fn view(&self, shot: &Shot) -> Result<GpuView, GpuError> {
        let camera = match shot.kind {
            ViewKind::Inside => &shot.camera,
            ViewKind::Overview => &shot.orbit,
        };
        let camera = GpuCamera::new(camera, shot.width, shot.height, &self.packed)
            .ok_or_else(|| GpuError::Camera("its position and look-at point coincide".into()))?;
        let m = &shot.marching;
        Ok(GpuView {
            camera,
            far: m.far as f32,
            resolution: m.resolution as f32,
            accelerated: u32::from(m.accelerated),
            max_steps: m.max_steps,
            global_lipschitz: self.accel.global_lipschitz as f32,
            light_falloff: m.light_falloff as f32,
            fog_distance: m.fog_distance as f32,
            overview: u32::from(shot.kind == ViewKind::Overview),
            bracket: m.bracket as f32,
            wall_colour: match m.wall_colour {
                WallColour::Plain => 0,
                WallColour::Area => 1,
            },
            pad: [0.0; 2],
        })
    }

    /// Records and submits `shot` into `targets` (of the shot's size); returns at once.
    pub fn draw(&self, gpu: &Gpu, shot: &Shot, targets: &Targets) -> Result<(), GpuError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let view = self.encode_march(gpu, shot, targets, None, &mut encoder)?;
        if shot.kind == ViewKind::Overview {
            let colour = targets.colour.create_view(&Default::default());
            self.draw_lines(gpu, shot, &view, &colour, &mut encoder);
        }
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// As [`Renderer::draw`], without the overview's lines: the base that
    /// [`Renderer::redraw_lines`] draws them over.
    pub fn draw_march(&self, gpu: &Gpu, shot: &Shot, targets: &Targets) -> Result<(), GpuError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.encode_march(gpu, shot, targets, None, &mut encoder)?;
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// Marches only the pixel rows `rows` of `shot` (clipped to its height) into `targets`,
    /// keeping the others as they were: a frame drawn a band at a time, the same pixels as
    /// [`Renderer::draw_march`] draws.
    pub fn draw_rows(
        &self,
        gpu: &Gpu,
        shot: &Shot,
        targets: &Targets,
        rows: std::ops::Range<u32>,
    ) -> Result<(), GpuError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.encode_march(gpu, shot, targets, Some(rows), &mut encoder)?;
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }

    fn encode_march(
        &self,
        gpu: &Gpu,
        shot: &Shot,
        targets: &Targets,
        rows: Option<std::ops::Range<u32>>,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<GpuView, GpuError> {
        let device = &gpu.device;
        let view = self.view(shot)?;
        let view_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("view"),
            contents: bytemuck::bytes_of(&view),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let mut entries = field_bind_group_entries(&self.buffers);
        entries.push(wgpu::BindGroupEntry {
            binding: 5,
            resource: view_buffer.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: 6,
            resource: self.cells.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: 7,
            resource: self.tint_sections.as_entire_binding(),
        });
        entries.push(wgpu::BindGroupEntry {
            binding: 8,
            resource: self.tint_values.as_entire_binding(),
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("march"),
            layout: &self.march_layout,
            entries: &entries,
        });
        let views = [
            &targets.colour,
            &targets.depth,
            &targets.evaluations,
            &targets.cells,
        ]
        .map(|t| t.create_view(&wgpu::TextureViewDescriptor::default()));
        let attachment = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: match rows {
                        Some(_) => wgpu::LoadOp::Load,
                        None => wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    },
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("march"),
                color_attachments: &[
                    attachment(&views[0]),
                    attachment(&views[1]),
                    attachment(&views[2]),
                    attachment(&views[3]),
                ],
                ..Default::default()
            });
            if let Some(rows) = &rows {
                let top = rows.start.min(targets.height);
                let bottom = rows.end.clamp(top, targets.height);
                if bottom == top {
                    return Ok(view);
                }
                pass.set_scissor_rect(0, top, targets.width, bottom - top);
            }
            pass.set_pipeline(&self.march);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        Ok(view)
    }

    /// The overview's lines for `shot` (skeleton, route, camera arrow) over a copy of
    /// `base`'s colour, into `targets` of the same size: `base` holds the overview's march for
    /// the same orbit ([`Renderer::draw_march`]), so the march, the costly part, is not
    /// repeated when only the camera moved. Depth, evaluations and cells of `targets` are left as
    /// they were.
    pub fn redraw_lines(
        &self,
        gpu: &Gpu,
        shot: &Shot,
        base: &Targets,
        targets: &Targets,
    ) -> Result<(), GpuError> {
        if (base.width, base.height) != (targets.width, targets.height) {
            return Err(GpuError::Refused {
                what: "redraw the overview's lines".into(),
                message: format!(
                    "the base is {}x{}, the target {}x{}",
                    base.width, base.height, targets.width, targets.height
                ),
            });
        }
        let view = self.view(shot)?;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_texture(
            base.colour.as_image_copy(),
            targets.colour.as_image_copy(),
            base.colour.size(),
        );
        let target = targets.colour.create_view(&Default::default());
        self.draw_lines(gpu, shot, &view, &target, &mut encoder);
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// The skeleton and the inside camera's arrow over the overview.
    fn draw_lines(
        &self,
        gpu: &Gpu,
        shot: &Shot,
        view: &GpuView,
        target: &wgpu::TextureView,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        let device = &gpu.device;
        let mut segments = self.skeleton.clone();
        segments.extend_from_slice(&self.route);
        segments.extend(camera_arrow(&shot.camera, self.arrow_length, &self.packed));
        let line_view = GpuLineView {
            camera: view.camera,
            line_width: (shot.height as f32 / 180.0).max(1.0),
            pad: [0.0; 3],
        };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("line_view"),
            contents: bytemuck::bytes_of(&line_view),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let storage = storage_buffer(device, "segments", bytemuck::cast_slice(&segments));
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lines"),
            layout: &self.lines_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: storage.as_entire_binding(),
                },
            ],
        });
        let mut pass = super::colour_pass(encoder, "lines", target, None);
        pass.set_pipeline(&self.lines);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..6, 0..segments.len() as u32);
    }

    /// Waits for the GPU and reads `targets` back.
    pub fn read(&self, gpu: &Gpu, targets: &Targets) -> Result<Frame, GpuError> {
        Ok(Frame {
            width: targets.width,
            height: targets.height,
            rgba: super::read_texture(gpu, &targets.colour)?,
            depth: bytemuck::pod_collect_to_vec(&super::read_texture(gpu, &targets.depth)?),
            evaluations: bytemuck::pod_collect_to_vec(&super::read_texture(
                gpu,
                &targets.evaluations,
            )?),
            cells: bytemuck::pod_collect_to_vec(&super::read_texture(gpu, &targets.cells)?),
        })
    }

    /// Renders `shot` and reads it back.
    pub fn render(&self, gpu: &Gpu, shot: &Shot) -> Result<Frame, GpuError> {
        let what = format!("render a {}x{} frame", shot.width, shot.height);
        let targets = gpu.checked(&what, || Targets::new(gpu, shot.width, shot.height))?;
        gpu.checked(&what, || self.draw(gpu, shot, &targets))??;
        gpu.checked(&what, || self.read(gpu, &targets))?
    }
}

//! The raymarched views (`shaders/inside.wgsl`): the inside view, from a camera in the lumen,
//! and the overview, the whole tree from an orbit camera with the skeleton and the inside
//! camera's arrow drawn over it (`shaders/lines.wgsl`). Hinted views rasterize the hint mesh
//! first ([`super::hint`], `shaders/hint.wgsl`) and start each ray's march where it says the
//! wall is. [`Renderer`] holds a scene's GPU state; the viewer drives [`Renderer::draw`] every
//! frame, `render` and tests use [`Renderer::render`].

use bytemuck::{Pod, Zeroable};

use super::accel::{Acceleration, bake};
use super::camera::GpuCamera;
use super::hint::{HintMesh, hint_mesh};
use super::hint_pass::{HINT_DEPTH_FORMAT, HINT_FORMAT, HintPass, HintPipeline};
use super::lines::{
    ARROW_SEGMENTS, GpuLineView, Segment, camera_arrow, route_segments, skeleton_segments,
};
use super::tint::{AreaTint, WallColour};
use super::{Camera, FieldGroup, Gpu, GpuError, PackedField, storage_buffer, uniform_buffer};
use crate::field::{Kernel, VesselField};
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
    pub(super) hinted: u32,
    pub(super) hint_distance: f32,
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
    /// Start each ray at its hint, where the rasterized hint mesh meets it, and place the
    /// wall there with F (`march` in inside.wgsl); a ray whose hint does not hold is marched
    /// exactly, and counted ([`Outcome`]). Off, every ray is marched from the camera (the
    /// exact march, the reference).
    pub hinted: bool,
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
            hinted: true,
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

/// How a pixel's ray was marched (`Hit.outcome` in inside.wgsl, whose `OUTCOME_` constants
/// are generated from these codes). Every kind but [`Outcome::Hinted`] ends with the exact
/// march, from the camera or from within the hint's window.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The exact march from the camera: the view is not hinted.
    Exact = 0,
    /// The wall placed on F = 0 from the pixel's hint, or a miss past `far` there.
    Hinted = 1,
    /// The lumen went on past the hint's window: the exact march on from there.
    Beyond = 2,
    /// The wall came before the hint's window: the exact march from the camera.
    Before = 3,
    /// Newton from the hint did not converge in its window: the exact march from the camera.
    Rejected = 4,
    /// The mesh does not cover the pixel: the exact march from the camera.
    NoHint = 5,
}

impl Outcome {
    /// Every outcome, in the order of their codes.
    pub const ALL: [Outcome; 6] = [
        Outcome::Exact,
        Outcome::Hinted,
        Outcome::Beyond,
        Outcome::Before,
        Outcome::Rejected,
        Outcome::NoHint,
    ];

    /// The name reports and `bench --json` use.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Exact => "exact",
            Outcome::Hinted => "hinted",
            Outcome::Beyond => "beyond",
            Outcome::Before => "before",
            Outcome::Rejected => "rejected",
            Outcome::NoHint => "no hint",
        }
    }
}

impl Shot {
    /// The inside view from `camera`, `width` x `height` pixels, marched as `marching` says
    /// (the orbit, which the inside view ignores, is the camera itself).
    pub fn inside(camera: Camera, width: u32, height: u32, marching: Marching) -> Shot {
        Shot {
            kind: ViewKind::Inside,
            camera,
            orbit: camera,
            width,
            height,
            marching,
        }
    }
}

/// A rendered frame: RGBA8 sRGB pixels (row 0 at the top), every pixel's ray's hit distance
/// (mm; [`MISS`] for a ray that met no wall, [`UNFINISHED`] for one that ran out of steps),
/// the field evaluations the ray took, the acceleration cells it looked up and how it was
/// marched.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
    pub depth: Vec<f32>,
    pub evaluations: Vec<u32>,
    /// Of `evaluations`, those of F with its gradient (the normal, and the hinted Newton
    /// steps).
    pub gradients: Vec<u32>,
    /// The acceleration cells each ray looked up, crossed or marched (0 unaccelerated).
    pub cells: Vec<u32>,
    pub outcomes: Vec<Outcome>,
}

impl Frame {
    /// The fraction of the pixels marched with `outcome`.
    pub fn fraction(&self, outcome: Outcome) -> f64 {
        let n = self.outcomes.iter().filter(|&&o| o == outcome).count();
        n as f64 / self.outcomes.len().max(1) as f64
    }
}

/// [`Frame::depth`] of a ray that left the model or passed `far` without meeting a wall.
pub const MISS: f32 = -1.0;
/// [`Frame::depth`] of a ray that ran out of steps (`max_steps`, or the driver's loop limit)
/// before it met a wall or left the model; drawn in a dark violet no wall has.
pub const UNFINISHED: f32 = -2.0;

/// The render targets of one frame size, with the views a march draws into, and the hint
/// pass's.
pub struct Targets {
    pub width: u32,
    pub height: u32,
    colour: wgpu::Texture,
    depth: wgpu::Texture,
    evaluations: wgpu::Texture,
    cells: wgpu::Texture,
    outcomes: wgpu::Texture,
    gradients: wgpu::Texture,
    /// Views of colour, depth, evaluations, cells, outcomes and gradients, the march's
    /// attachments in order.
    attachments: [wgpu::TextureView; 6],
    /// The hint pass's output, which the march reads, and its depth buffer.
    hints: wgpu::TextureView,
    hint_depth: wgpu::TextureView,
    /// Whose hints `hints` holds: the renderer's id and the camera's bytes. A frame marched a
    /// band at a time rasterizes the mesh for its first band only.
    hinted_for: std::cell::RefCell<Option<(u64, Vec<u8>)>>,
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
        let texture = |label, format: wgpu::TextureFormat| {
            let usage = if format.is_depth_stencil_format() {
                wgpu::TextureUsages::RENDER_ATTACHMENT
            } else {
                wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_SRC
                    | wgpu::TextureUsages::COPY_DST
                    | wgpu::TextureUsages::TEXTURE_BINDING
            };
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
                usage,
                view_formats: &[],
            })
        };
        let colour = texture("colour", COLOUR_FORMAT);
        let depth = texture("depth", DEPTH_FORMAT);
        let evaluations = texture("evaluations", EVALUATIONS_FORMAT);
        let cells = texture("cells", EVALUATIONS_FORMAT);
        let outcomes = texture("outcomes", EVALUATIONS_FORMAT);
        let gradients = texture("gradients", EVALUATIONS_FORMAT);
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let attachments = [&colour, &depth, &evaluations, &cells, &outcomes, &gradients].map(view);
        Targets {
            width,
            height,
            hints: view(&texture("hints", HINT_FORMAT)),
            hint_depth: view(&texture("hint depth", HINT_DEPTH_FORMAT)),
            hinted_for: Default::default(),
            colour,
            depth,
            evaluations,
            cells,
            outcomes,
            gradients,
            attachments,
        }
    }
}

/// One view kind's uniforms ([`GpuView`]) and the march's group 1 over them and the scene's
/// tables. Each kind has its own, so that an inside view and an overview recorded into one
/// submission each read theirs; one kind is drawn once per submission.
struct MarchView {
    uniforms: wgpu::Buffer,
    group: wgpu::BindGroup,
}

/// The lines' uniforms ([`GpuLineView`]), a buffer of segments with room for `capacity`
/// (the skeleton, then the route, then the arrow) and the lines' group 0 over both. The
/// lines of one overview are drawn per submission.
struct LineBuffers {
    uniforms: wgpu::Buffer,
    segments: wgpu::Buffer,
    capacity: usize,
    group: wgpu::BindGroup,
}

impl LineBuffers {
    fn new(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, capacity: usize) -> LineBuffers {
        let uniforms = uniform_buffer::<GpuLineView>(device, "line_view");
        let segments = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("segments"),
            size: (capacity * std::mem::size_of::<Segment>()) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lines"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: segments.as_entire_binding(),
                },
            ],
        });
        LineBuffers {
            uniforms,
            segments,
            capacity,
            group,
        }
    }

    /// Writes `segments` from segment `first` on.
    fn write(&self, gpu: &Gpu, first: usize, segments: &[Segment]) {
        let offset = (first * std::mem::size_of::<Segment>()) as u64;
        gpu.queue
            .write_buffer(&self.segments, offset, bytemuck::cast_slice(segments));
    }
}

/// A scene on the GPU: the packed field, its acceleration grid, the pipelines, the skeleton,
/// and the uniforms and bind groups every draw reuses.
pub struct Renderer {
    march: wgpu::RenderPipeline,
    /// The layout of the march's group 1 (its view and the scene's tables).
    march_layout: wgpu::BindGroupLayout,
    /// The layout of the march's group 2, the hints of the targets it draws into.
    hints_layout: wgpu::BindGroupLayout,
    hint: HintMesh,
    hint_pass: HintPass,
    /// This renderer among all built in the process: whose hints a target holds.
    id: u64,
    lines: wgpu::RenderPipeline,
    lines_layout: wgpu::BindGroupLayout,
    field: FieldGroup,
    cells: wgpu::Buffer,
    /// [`AreaTint`]'s tables (empty until [`Renderer::set_tint`]).
    tint_sections: wgpu::Buffer,
    tint_values: wgpu::Buffer,
    inside: MarchView,
    overview: MarchView,
    line_buffers: LineBuffers,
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
    layouts: &[&wgpu::BindGroupLayout],
    module: &wgpu::ShaderModule,
    entry_points: (&str, &str),
    targets: &[Option<wgpu::ColorTargetState>],
) -> wgpu::RenderPipeline {
    let layouts: Vec<_> = layouts.iter().copied().map(Some).collect();
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &layouts,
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
        gpu.checked("build the renderer", || Renderer::build(gpu, field, scene))?
    }

    fn build(gpu: &Gpu, field: &VesselField, scene: &Scene) -> Result<Renderer, GpuError> {
        let device = &gpu.device;
        // The pipelines depend on the scene only through its kernel: the driver compiles
        // them on a thread of their own while this one bakes the grid and builds the hint
        // mesh (the load's three costs, of which only the compilation is single-threaded).
        // Error scopes are per thread, so the compilation checks its own.
        let (pipelines, accel, packed, hint) = std::thread::scope(|s| {
            let pipelines = s.spawn(|| {
                gpu.checked("compile the views' pipelines", || {
                    Pipelines::new(device, field.kernel())
                })
            });
            let accel = bake(field);
            let packed = PackedField::new(field).with_index(
                accel.origin,
                accel.cell,
                accel.dims,
                &accel.cell_starts,
                &accel.cell_ids,
            );
            let hint = hint_mesh(field, &accel, &packed);
            let pipelines = pipelines
                .join()
                .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
            (pipelines, accel, packed, hint)
        });
        let Pipelines {
            march,
            field_layout,
            march_layout,
            hints_layout,
            lines,
            lines_layout,
            hint: hint_pipeline,
        } = pipelines?;
        let field_group = FieldGroup::new(device, &packed, field_layout);
        let hint_pass = HintPass::new(gpu, hint_pipeline, &hint);
        let cells = storage_buffer(device, "cell_bounds", bytemuck::cast_slice(&accel.cells));
        let tint_sections = storage_buffer(device, "tint_sections", &[]);
        let tint_values = storage_buffer(device, "tint_values", &[]);
        let march_view = |label| {
            let uniforms = uniform_buffer::<GpuView>(device, label);
            let group = march_group(
                device,
                &march_layout,
                [&uniforms, &cells, &tint_sections, &tint_values],
            );
            MarchView { uniforms, group }
        };
        let inside = march_view("inside view");
        let overview = march_view("overview");
        let skeleton = skeleton_segments(scene, &packed);
        let line_buffers = LineBuffers::new(
            device,
            &lines_layout,
            (skeleton.len() + ARROW_SEGMENTS).next_power_of_two(),
        );
        line_buffers.write(gpu, 0, &skeleton);
        let bounds = field.bounds();
        static BUILT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Ok(Renderer {
            id: BUILT.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            march,
            march_layout,
            hints_layout,
            hint,
            hint_pass,
            lines,
            lines_layout,
            field: field_group,
            cells,
            tint_sections,
            tint_values,
            inside,
            overview,
            line_buffers,
            skeleton,
            route: Vec::new(),
            arrow_length: if bounds.is_empty() {
                1.0
            } else {
                0.06 * bounds.size().length()
            },
            accel,
            packed,
        })
    }

    /// The route the overview draws from now on (the autopilot's), a polyline through
    /// `points`; empty for none. At most about 2,000 segments are kept.
    pub fn set_route(&mut self, gpu: &Gpu, points: &[glam::DVec3]) {
        let route = route_segments(points, points.len().div_ceil(2000), &self.packed);
        if route == self.route {
            return;
        }
        self.route = route;
        let needed = self.skeleton.len() + self.route.len() + ARROW_SEGMENTS;
        if needed > self.line_buffers.capacity {
            self.line_buffers =
                LineBuffers::new(&gpu.device, &self.lines_layout, needed.next_power_of_two());
            self.line_buffers.write(gpu, 0, &self.skeleton);
        }
        self.line_buffers
            .write(gpu, self.skeleton.len(), &self.route);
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
        for view in [&mut self.inside, &mut self.overview] {
            view.group = march_group(
                device,
                &self.march_layout,
                [
                    &view.uniforms,
                    &self.cells,
                    &self.tint_sections,
                    &self.tint_values,
                ],
            );
        }
    }

    /// The acceleration grid this renderer baked.
    pub fn acceleration(&self) -> &Acceleration {
        &self.accel
    }

    /// The hint mesh this renderer built.
    pub fn hint_mesh(&self) -> &HintMesh {
        &self.hint
    }

    /// The camera `shot`'s kind sees, at the shot's size.
    fn camera(&self, shot: &Shot) -> Result<GpuCamera, GpuError> {
        let camera = match shot.kind {
            ViewKind::Inside => &shot.camera,
            ViewKind::Overview => &shot.orbit,
        };
        GpuCamera::new(camera, shot.width, shot.height, &self.packed)
            .ok_or_else(|| GpuError::Camera("its position and look-at point coincide".into()))
    }

    fn view(&self, shot: &Shot) -> Result<GpuView, GpuError> {
        let m = &shot.marching;
        Ok(GpuView {
            camera: self.camera(shot)?,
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
            hinted: u32::from(m.hinted),
            hint_distance: self.hint.distance as f32,
        })
    }

    /// Records and submits `shot` into `targets` (of the shot's size); returns at once.
    pub fn draw(&self, gpu: &Gpu, shot: &Shot, targets: &Targets) -> Result<(), GpuError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let view = self.encode_march(gpu, shot, targets, None, &mut encoder)?;
        if shot.kind == ViewKind::Overview {
            self.draw_lines(
                gpu,
                shot,
                view.camera,
                &targets.attachments[0],
                &mut encoder,
            );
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

    /// Writes `shot`'s view into its kind's uniforms and records its march into `targets`
    /// (only `rows`, when given); returns the view.
    fn encode_march(
        &self,
        gpu: &Gpu,
        shot: &Shot,
        targets: &Targets,
        rows: Option<std::ops::Range<u32>>,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<GpuView, GpuError> {
        let view = self.view(shot)?;
        let march_view = match shot.kind {
            ViewKind::Inside => &self.inside,
            ViewKind::Overview => &self.overview,
        };
        gpu.queue
            .write_buffer(&march_view.uniforms, 0, bytemuck::bytes_of(&view));
        let key = (self.id, bytemuck::bytes_of(&view.camera).to_vec());
        if shot.marching.hinted && targets.hinted_for.borrow().as_ref() != Some(&key) {
            targets.hinted_for.replace(Some(key));
            self.hint_pass.encode(
                gpu,
                &view.camera,
                shot.kind == ViewKind::Overview,
                &targets.hints,
                &targets.hint_depth,
                encoder,
            );
        }
        let hints = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("hints"),
            layout: &self.hints_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&targets.hints),
            }],
        });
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
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("march"),
            color_attachments: &targets.attachments.each_ref().map(attachment),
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
        pass.set_bind_group(0, &self.field.group, &[]);
        pass.set_bind_group(1, &march_view.group, &[]);
        pass.set_bind_group(2, &hints, &[]);
        pass.draw(0..3, 0..1);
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
        let camera = self.camera(shot)?;
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_texture(
            base.colour.as_image_copy(),
            targets.colour.as_image_copy(),
            base.colour.size(),
        );
        self.draw_lines(gpu, shot, camera, &targets.attachments[0], &mut encoder);
        gpu.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// The skeleton, the route and the inside camera's arrow over the overview, projected
    /// with `camera`: writes the lines' uniforms and the arrow, and records the draw.
    fn draw_lines(
        &self,
        gpu: &Gpu,
        shot: &Shot,
        camera: GpuCamera,
        target: &wgpu::TextureView,
        encoder: &mut wgpu::CommandEncoder,
    ) {
        let lines = &self.line_buffers;
        let line_view = GpuLineView {
            camera,
            line_width: (shot.height as f32 / 180.0).max(1.0),
            pad: [0.0; 3],
        };
        gpu.queue
            .write_buffer(&lines.uniforms, 0, bytemuck::bytes_of(&line_view));
        let mut count = self.skeleton.len() + self.route.len();
        if let Some(arrow) = camera_arrow(&shot.camera, self.arrow_length, &self.packed) {
            lines.write(gpu, count, &arrow);
            count += arrow.len();
        }
        let mut pass = super::colour_pass(encoder, "lines", target, None);
        pass.set_pipeline(&self.lines);
        pass.set_bind_group(0, &lines.group, &[]);
        pass.draw(0..6, 0..count as u32);
    }

    /// Waits for the GPU and reads `targets` back.
    pub fn read(&self, gpu: &Gpu, targets: &Targets) -> Result<Frame, GpuError> {
        let words = |texture| -> Result<Vec<u32>, GpuError> {
            Ok(bytemuck::pod_collect_to_vec(&super::read_texture(
                gpu, texture,
            )?))
        };
        Ok(Frame {
            width: targets.width,
            height: targets.height,
            rgba: super::read_texture(gpu, &targets.colour)?,
            depth: bytemuck::pod_collect_to_vec(&super::read_texture(gpu, &targets.depth)?),
            evaluations: words(&targets.evaluations)?,
            gradients: words(&targets.gradients)?,
            cells: words(&targets.cells)?,
            // The march writes only the codes of Outcome; a pixel it did not draw reads 0.
            outcomes: words(&targets.outcomes)?
                .into_iter()
                .map(|code| {
                    Outcome::ALL
                        .get(code as usize)
                        .copied()
                        .unwrap_or(Outcome::Exact)
                })
                .collect(),
        })
    }

    /// Waits for the GPU and reads back the hit distances of `targets` ([`Frame::depth`]).
    pub fn read_depth(&self, gpu: &Gpu, targets: &Targets) -> Result<Vec<f32>, GpuError> {
        Ok(bytemuck::pod_collect_to_vec(&super::read_texture(
            gpu,
            &targets.depth,
        )?))
    }

    /// Renders `shot` and reads it back.
    pub fn render(&self, gpu: &Gpu, shot: &Shot) -> Result<Frame, GpuError> {
        let what = format!("render a {}x{} frame", shot.width, shot.height);
        let targets = gpu.checked(&what, || Targets::new(gpu, shot.width, shot.height))?;
        gpu.checked(&what, || self.draw(gpu, shot, &targets))??;
        gpu.checked(&what, || self.read(gpu, &targets))?
    }
}

/// The views' pipelines and the layouts of their groups.
struct Pipelines {
    march: wgpu::RenderPipeline,
    field_layout: wgpu::BindGroupLayout,
    march_layout: wgpu::BindGroupLayout,
    hints_layout: wgpu::BindGroupLayout,
    lines: wgpu::RenderPipeline,
    lines_layout: wgpu::BindGroupLayout,
    hint: HintPipeline,
}

impl Pipelines {
    /// The pipelines of the views of a field of smoothness `kernel`.
    fn new(device: &wgpu::Device, kernel: &Kernel) -> Pipelines {
        let march_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("inside.wgsl"),
            source: wgpu::ShaderSource::Wgsl(super::shaders::inside_program(kernel).into()),
        });
        let stages = wgpu::ShaderStages::FRAGMENT;
        let field_layout = FieldGroup::layout(device, stages);
        let storage = wgpu::BufferBindingType::Storage { read_only: true };
        let march_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("march"),
            entries: &[
                layout_entry(0, stages, wgpu::BufferBindingType::Uniform),
                layout_entry(1, stages, storage),
                layout_entry(2, stages, storage),
                layout_entry(3, stages, storage),
            ],
        });
        let hints_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("hints"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: stages,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: false },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let march = pipeline(
            device,
            "march",
            &[&field_layout, &march_layout, &hints_layout],
            &march_module,
            ("full_screen", "march_pixel"),
            &[
                colour_target(COLOUR_FORMAT),
                colour_target(DEPTH_FORMAT),
                colour_target(EVALUATIONS_FORMAT),
                colour_target(EVALUATIONS_FORMAT),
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
                layout_entry(1, vertex_fragment, storage),
            ],
        });
        let lines = pipeline(
            device,
            "lines",
            &[&lines_layout],
            &lines_module,
            ("segment_corner", "segment_colour"),
            &[colour_target(COLOUR_FORMAT)],
        );
        Pipelines {
            march,
            field_layout,
            march_layout,
            hints_layout,
            lines,
            lines_layout,
            hint: HintPipeline::new(device),
        }
    }
}

/// The march's group 1: a view's uniforms, then the cell bounds and the tint's two tables.
fn march_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    buffers: [&wgpu::Buffer; 4],
) -> wgpu::BindGroup {
    let entries: Vec<_> = (0..)
        .zip(buffers)
        .map(|(binding, buffer)| wgpu::BindGroupEntry {
            binding,
            resource: buffer.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("march"),
        layout,
        entries: &entries,
    })
}

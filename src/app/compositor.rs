//! Composes the window from what each frame drew: the inside view scaled into its rectangle,
//! the rows of its refinement done so far over it, the panels (egui-wgpu) over all, into one
//! window-sized texture (which screenshots read) that is then copied onto the swapchain. It
//! holds the inside view's targets and the overview inset that the views are drawn into.

use std::path::Path;

use anyhow::{Context as _, Result, anyhow};

use super::blit::{Blit, Over};
use super::refine::Refinement;
use super::surface::Surface;
use crate::io::png::save_png;
use crate::render::{Gpu, Renderer, Shot, Targets, WallColour, colour_pass};

/// The composed window's format: the inside view's colour (sRGB-encoded bytes), which
/// egui-wgpu draws into as a gamma-space target.
const WINDOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The window's colour where no view or panel is.
const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.05,
    g: 0.05,
    b: 0.06,
    a: 1.0,
};

/// The panels of one frame, as egui tessellated them, and the rectangle they leave for the
/// inside view.
pub struct Panels {
    pub jobs: Vec<egui::ClippedPrimitive>,
    pub textures: egui::TexturesDelta,
    pub pixels_per_point: f32,
    /// Points; not positive where the panels left none.
    pub view_rect: egui::Rect,
}

impl Panels {
    /// The inside view's rectangle (x, y, width, height) in pixels of a `size` window,
    /// clamped to it; the whole window where the panels left no rectangle.
    pub fn viewport(&self, size: (u32, u32)) -> [f32; 4] {
        let (w, h) = (size.0 as f32, size.1 as f32);
        let (rect, ppp) = (self.view_rect, self.pixels_per_point);
        if !rect.is_positive() {
            return [0.0, 0.0, w, h];
        }
        let x0 = (rect.min.x * ppp).clamp(0.0, w).round();
        let y0 = (rect.min.y * ppp).clamp(0.0, h).round();
        let x1 = (rect.max.x * ppp).clamp(0.0, w).round();
        let y1 = (rect.max.y * ppp).clamp(0.0, h).round();
        [x0, y0, (x1 - x0).max(1.0), (y1 - y0).max(1.0)]
    }
}

/// The overview inset: its march (drawn once per wall colour), what is shown (the march with
/// the lines of this frame) and the egui texture showing it.
struct Overview {
    /// The overview's march, drawn with this wall colour.
    base: Targets,
    colour: WallColour,
    shown: Targets,
    id: egui::TextureId,
}

/// The window's composition and the targets it composes from.
pub struct Compositor {
    to_window: Blit,
    to_surface: Blit,
    /// egui-wgpu: the panels' textures and their drawing.
    painter: egui_wgpu::Renderer,
    /// The last composed window.
    composed: Option<wgpu::Texture>,
    inside: Option<Targets>,
    overview: Option<Overview>,
}

impl Compositor {
    /// A compositor for a swapchain of `surface_format`.
    pub fn new(gpu: &Gpu, surface_format: wgpu::TextureFormat) -> Compositor {
        Compositor {
            to_window: Blit::new(&gpu.device, WINDOW_FORMAT, false),
            to_surface: Blit::new(&gpu.device, surface_format, surface_format.is_srgb()),
            painter: egui_wgpu::Renderer::new(
                &gpu.device,
                WINDOW_FORMAT,
                egui_wgpu::RendererOptions::default(),
            ),
            composed: None,
            inside: None,
            overview: None,
        }
    }

    /// The inside view's targets, once [`Compositor::resize_inside`] made them.
    pub fn inside(&self) -> Option<&Targets> {
        self.inside.as_ref()
    }

    /// Makes the inside view's targets `width` x `height`; `true` where they are new (what
    /// they held is gone), `false` where the last frame's had that size.
    pub fn resize_inside(&mut self, gpu: &Gpu, width: u32, height: u32) -> Result<bool> {
        if self
            .inside
            .as_ref()
            .is_some_and(|t| (t.width, t.height) == (width, height))
        {
            return Ok(false);
        }
        let targets = gpu.checked("allocate the inside view", || {
            Targets::new(gpu, width, height)
        })?;
        self.inside = Some(targets);
        Ok(true)
    }

    /// The overview inset's egui texture and its size in pixels, once drawn.
    pub fn overview_inset(&self) -> Option<(egui::TextureId, (u32, u32))> {
        self.overview
            .as_ref()
            .map(|o| (o.id, (o.shown.width, o.shown.height)))
    }

    /// Draws the overview inset for `shot` (an overview): its march where there is none yet
    /// or the wall colour changed, then the lines (`renderer`'s route and the camera's arrow)
    /// over a copy of it.
    pub fn draw_overview(&mut self, gpu: &Gpu, renderer: &Renderer, shot: &Shot) -> Result<()> {
        let colour = shot.marching.wall_colour;
        if let Some(o) = &mut self.overview
            && o.colour != colour
        {
            renderer.draw_march(gpu, shot, &o.base)?;
            o.colour = colour;
        }
        let overview = match &mut self.overview {
            Some(o) => o,
            None => {
                let base = Targets::new(gpu, shot.width, shot.height);
                renderer.draw_march(gpu, shot, &base)?;
                let shown = Targets::new(gpu, shot.width, shot.height);
                let view = shown.colour().create_view(&Default::default());
                let id = self.painter.register_native_texture(
                    &gpu.device,
                    &view,
                    wgpu::FilterMode::Linear,
                );
                self.overview.insert(Overview {
                    base,
                    colour,
                    shown,
                    id,
                })
            }
        };
        renderer.redraw_lines(gpu, shot, &overview.base, &overview.shown)?;
        Ok(())
    }

    /// Drops the overview inset (a new scene's is drawn afresh).
    pub fn forget_overview(&mut self) {
        if let Some(o) = self.overview.take() {
            self.painter.free_texture(&o.id);
        }
    }

    /// Composes the window and presents it on `surface`: the inside view into `viewport`
    /// (pixels) over the background, the rows of `refinement` marched so far over it, and
    /// `panels` over all.
    pub fn present(
        &mut self,
        gpu: &Gpu,
        surface: &mut Surface,
        panels: &Panels,
        viewport: [f32; 4],
        refinement: Option<&Refinement>,
    ) {
        let (width, height) = surface.size();
        let composed = self.composed_texture(gpu, width, height);
        let composed_view = composed.create_view(&Default::default());
        let device = &gpu.device;
        let mut encoder = device.create_command_encoder(&Default::default());
        // The live inside view, then the rows of a still view's refinement done so far.
        let mut layers: Vec<(&wgpu::Texture, Over)> = Vec::new();
        if let Some(inside) = &self.inside {
            layers.push((inside.colour(), Over::Cleared(BACKGROUND)));
        }
        if let Some(r) = refinement.filter(|r| r.rows > 0) {
            let [x, y, w, h] = viewport;
            let done = (h * r.fraction() as f32).ceil();
            let clip = [x, y, w, done].map(|v| v.max(0.0) as u32);
            layers.push((r.targets.colour(), Over::Clipped(clip)));
        }
        for (texture, over) in layers {
            let source = texture.create_view(&Default::default());
            self.to_window.draw(
                device,
                &mut encoder,
                &source,
                &composed_view,
                viewport,
                over,
            );
        }
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [width, height],
            pixels_per_point: panels.pixels_per_point,
        };
        for (id, deltas) in &panels.textures.set {
            for delta in deltas {
                self.painter.update_texture(device, &gpu.queue, *id, delta);
            }
        }
        self.painter
            .update_buffers(device, &gpu.queue, &mut encoder, &panels.jobs, &screen);
        {
            let pass = colour_pass(&mut encoder, "egui", &composed_view, None);
            self.painter
                .render(&mut pass.forget_lifetime(), &panels.jobs, &screen);
        }
        let image = surface.next_image(gpu);
        if let Some(image) = &image {
            let target = image.texture.create_view(&Default::default());
            let full = [0.0, 0.0, width as f32, height as f32];
            self.to_surface.draw(
                device,
                &mut encoder,
                &composed_view,
                &target,
                full,
                Over::Kept,
            );
        }
        gpu.queue.submit([encoder.finish()]);
        for id in &panels.textures.free {
            self.painter.free_texture(id);
        }
        if let Some(image) = image {
            surface.present(gpu, image);
        }
    }

    /// The composed window of `width` x `height`: the last frame's texture where it has that
    /// size.
    fn composed_texture(&mut self, gpu: &Gpu, width: u32, height: u32) -> wgpu::Texture {
        if let Some(t) = &self.composed
            && (t.width(), t.height()) == (width, height)
        {
            return t.clone();
        }
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("window"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: WINDOW_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        self.composed = Some(texture.clone());
        texture
    }

    /// Writes the last composed window (what the user sees) to `path` as PNG.
    pub fn save_screenshot(&self, gpu: &Gpu, path: &Path) -> Result<()> {
        let texture = self
            .composed
            .as_ref()
            .ok_or_else(|| anyhow!("nothing drawn yet"))?;
        let rgba = crate::render::read_texture(gpu, texture)?;
        save_png(path, texture.width(), texture.height(), &rgba)
            .with_context(|| format!("cannot write {}", path.display()))
    }
}

//! The overlay drawn into a recording's frames: the branch name, s, the area and the local %
//! stenosis at the camera, over a small area plot of the branch with the camera's marker
//! (the explorer's [`profile_plot`], compact). egui renders it offscreen, with egui-wgpu,
//! onto the frame's colour target; its size follows the frame's height so that it reads
//! the same at any resolution.

use crate::analysis::BranchProfile;
use crate::analysis::profile_plot::{Quantity, profile_plot};
use crate::analysis::{PlotPath, PlotSegment};
use crate::render::{Gpu, GpuError, colour_pass};

/// What the overlay shows for one frame.
#[derive(Clone, Copy, Debug)]
pub struct OverlayFacts<'a> {
    pub branch: &'a str,
    pub s: f64,
    pub area: Option<f64>,
    /// Local area stenosis, a fraction ([`BranchProfile::local_stenosis`]).
    pub stenosis: Option<f64>,
    pub profile: Option<&'a BranchProfile>,
}

/// egui and its renderer for overlays on RGBA8 (sRGB-encoded) targets.
pub struct Overlay {
    ctx: egui::Context,
    painter: egui_wgpu::Renderer,
}

/// Frames this tall (pixels) draw the overlay at one pixel per point; others scale.
const REFERENCE_HEIGHT: f32 = 540.0;

impl Overlay {
    pub fn new(gpu: &Gpu) -> Overlay {
        let ctx = egui::Context::default();
        ctx.set_visuals(egui::Visuals::dark());
        Overlay {
            ctx,
            painter: egui_wgpu::Renderer::new(
                &gpu.device,
                wgpu::TextureFormat::Rgba8Unorm,
                egui_wgpu::RendererOptions::default(),
            ),
        }
    }

    /// Draws the overlay of `facts` over `target` (RGBA8, a render attachment) and submits.
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        target: &wgpu::Texture,
        facts: &OverlayFacts<'_>,
    ) -> Result<(), GpuError> {
        let (width, height) = (target.width(), target.height());
        let ppp = (height as f32 / REFERENCE_HEIGHT).clamp(0.5, 4.0);
        let size = egui::vec2(width as f32 / ppp, height as f32 / ppp);
        let mut raw = egui::RawInput {
            screen_rect: Some(egui::Rect::from_min_size(egui::Pos2::ZERO, size)),
            max_texture_side: Some(gpu.device.limits().max_texture_dimension_2d as usize),
            ..Default::default()
        };
        raw.viewports
            .entry(egui::ViewportId::ROOT)
            .or_default()
            .native_pixels_per_point = Some(ppp);
        let output = self.ctx.run_ui(raw, |ui| panel(ui, size, facts));
        let jobs = self.ctx.tessellate(output.shapes, output.pixels_per_point);
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [width, height],
            pixels_per_point: output.pixels_per_point,
        };
        gpu.checked("draw the overlay", || {
            let device = &gpu.device;
            for (id, deltas) in &output.textures_delta.set {
                for delta in deltas {
                    self.painter.update_texture(device, &gpu.queue, *id, delta);
                }
            }
            let mut encoder = device.create_command_encoder(&Default::default());
            self.painter
                .update_buffers(device, &gpu.queue, &mut encoder, &jobs, &screen);
            let view = target.create_view(&Default::default());
            {
                let pass = colour_pass(&mut encoder, "overlay", &view, None);
                self.painter
                    .render(&mut pass.forget_lifetime(), &jobs, &screen);
            }
            gpu.queue.submit([encoder.finish()]);
            for id in &output.textures_delta.free {
                self.painter.free_texture(id);
            }
        })
    }
}

/// The overlay's panel in the bottom-left corner of a `size` (points) frame.
fn panel(ui: &mut egui::Ui, size: egui::Vec2, facts: &OverlayFacts<'_>) {
    let margin = 10.0;
    let width = (0.42 * size.x)
        .clamp(160.0, 420.0)
        .min(size.x - 2.0 * margin);
    let plot_height = (0.22 * size.y).clamp(50.0, 160.0);
    let height = plot_height + 52.0;
    let rect = egui::Rect::from_min_size(
        egui::pos2(margin, (size.y - height - margin).max(0.0)),
        egui::vec2(width.max(1.0), height),
    );
    ui.scope_builder(egui::UiBuilder::new().max_rect(rect), |ui| {
        egui::Frame::new()
            .fill(egui::Color32::from_black_alpha(170))
            .corner_radius(4.0)
            .inner_margin(6.0)
            .show(ui, |ui| {
                ui.label(
                    egui::RichText::new(format!("{}    s = {:.1} mm", facts.branch, facts.s))
                        .strong()
                        .color(egui::Color32::WHITE),
                );
                let area = facts
                    .area
                    .map_or("area -".into(), |a| format!("area {a:.1} mm²"));
                let stenosis = facts.stenosis.map_or(String::new(), |p| {
                    format!("    stenosis {:.0}%", 100.0 * p.max(0.0))
                });
                ui.label(egui::RichText::new(area + &stenosis).color(egui::Color32::LIGHT_GRAY));
                if let Some(profile) = facts.profile {
                    let whole = PlotSegment::whole(&profile.curve, &profile.lesions, profile.trend);
                    let path = PlotPath {
                        segments: vec![whole],
                    };
                    ui.allocate_ui(egui::vec2(ui.available_width(), plot_height), |ui| {
                        profile_plot(
                            ui,
                            "overlay_plot",
                            &path,
                            Quantity::Area,
                            Some(facts.s),
                            true,
                        );
                    });
                }
            });
    });
}

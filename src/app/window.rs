//! The explorer's window: winit for the window and its events, gilrs for gamepads, wgpu for
//! the inside view and the overview (the [`Renderer`]), egui through egui-winit and
//! egui-wgpu for the panels. Each frame: input -> [`InputState`] -> the explorer's update ->
//! panels -> inside view into the panels' free rectangle at the render scale -> composed
//! into a window-sized texture (which screenshots read) -> the swapchain.
//!
//! Under `--script` the clock is simulated: every frame advances it by [`SCRIPT_DT`]
//! whatever the frame really took, so that a script replays the same on any machine.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{Context as _, Result, anyhow};
use winit::application::ApplicationHandler;
use winit::event::{DeviceEvent, ElementState, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{CursorGrabMode, Window, WindowId};

use super::blit::{Blit, Over};
use super::explorer::Explorer;
use super::input::{Command, GamepadAxis, GamepadButton, InputEvent, InputState, Key, MouseButton};
use super::recorder::{RecordSettings, Recorder};
use super::refine::Refinement;
use super::script::Script;
use super::ui::{FrameStats, UiAction, UiState, panels};
use crate::navigation::Mode;
use crate::record::PathSample;
use crate::render::{
    Camera, Gpu, GpuError, Marching, Renderer, Shot, Targets, ViewKind, WallColour, area_tint,
    colour_pass, save_png,
};

/// Simulated seconds per frame under a script.
pub const SCRIPT_DT: f64 = 1.0 / 30.0;
/// The composed window's format: the inside view's colour (sRGB-encoded bytes), which
/// egui-wgpu draws into as a gamma-space target.
const WINDOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// The overview inset's size, pixels. Its march is drawn once per scene; its lines (route,
/// camera arrow) every frame over a copy.
const OVERVIEW_SIZE: (u32, u32) = (240, 150);

/// What `angioscope view` was asked to do.
pub struct ViewOptions {
    pub script: Option<Script>,
    /// Quit after this many frames.
    pub exit_after: Option<u64>,
    /// Save the last frame here (with `exit_after`), or where F12 saves when given.
    pub screenshot: Option<PathBuf>,
    /// Inner size of the window, pixels.
    pub size: (u32, u32),
    /// How recordings (F9, F8) are made, until the panel changes it.
    pub record: RecordSettings,
    /// The walls coloured by lumen area from the start (`K` toggles it).
    pub colour_by_area: bool,
}

/// The state at exit, printed as JSON by `view --exit-after`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Ending {
    pub frames: u64,
    pub clock: f64,
    pub position: [f64; 3],
    pub value: f64,
    pub mode: String,
    pub screenshot: Option<String>,
    /// The recordings made, finished before the program ends.
    pub recordings: Vec<String>,
    /// The median time between frames, ms, the first frame (which waits for the set-up) left
    /// out; `None` with fewer than two frames.
    pub median_frame_ms: Option<f64>,
    /// The inside view's size at the last frame, pixels.
    pub inside_size: [u32; 2],
}

/// Opens the window on `explorer` and runs until it is closed (or `exit_after` frames).
pub fn run(explorer: Explorer, options: ViewOptions) -> Result<Option<Ending>> {
    const NO_DISPLAY: &str = "The explorer needs a display (X11 or Wayland); without one, run it \
         under Xvfb (xvfb-run angioscope view ...) or use `angioscope render` for headless images";
    #[cfg(all(unix, not(target_os = "macos")))]
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        anyhow::bail!(
            "cannot open a window: neither DISPLAY nor WAYLAND_DISPLAY is set. {NO_DISPLAY}"
        );
    }
    let event_loop =
        EventLoop::new().map_err(|e| anyhow!("cannot open a window ({e}). {NO_DISPLAY}"))?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App {
        title: explorer.scene.name.clone(),
        explorer: Some(explorer),
        options,
        window: None,
        error: None,
        ending: None,
    };
    event_loop
        .run_app(&mut app)
        .context("the window's event loop failed")?;
    let recordings = app.window.take().map(|mut shown| {
        if shown.recorder.live.is_some() {
            let e = &shown.explorer;
            eprintln!("{}", shown.recorder.stop(&e.scene, &e.field, &e.skeleton));
        }
        finish_recordings(shown.recorder)
    });
    match app.error {
        Some(e) => Err(e),
        None => {
            let (written, failed) = recordings.unwrap_or_default();
            if let Some(e) = failed {
                return Err(e);
            }
            Ok(app.ending.map(|ending| Ending {
                recordings: written,
                ..ending
            }))
        }
    }
}

/// Waits for the recordings still being rendered (with a progress bar on the terminal) and
/// reports them: the outputs written, and the first failure.
fn finish_recordings(recorder: Recorder) -> (Vec<String>, Option<anyhow::Error>) {
    let pending = recorder.pending();
    let bar = (pending > 0).then(|| {
        let bar = indicatif::ProgressBar::new(0).with_message(format!(
            "finishing {pending} recording(s) before quitting; Ctrl-C abandons them"
        ));
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{msg} {wide_bar} {pos}/{len} frames, {eta} left",
        ) {
            bar.set_style(style);
        }
        bar
    });
    let results = recorder.finish(&mut |done, total| {
        if let Some(bar) = &bar {
            bar.set_length(total);
            bar.set_position(done);
        }
    });
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let mut written = Vec::new();
    let mut failed = None;
    for (output, result) in results {
        match result {
            Ok(r) => {
                eprintln!(
                    "recorded {} frames to {} (camera path {})",
                    r.frames,
                    output.display(),
                    r.path_csv.display()
                );
                written.push(output.display().to_string());
            }
            Err(e) => {
                eprintln!("recording {} failed: {e}", output.display());
                failed.get_or_insert_with(|| anyhow!("recording {} failed: {e}", output.display()));
            }
        }
    }
    (written, failed)
}

struct App {
    title: String,
    /// Until the window opens.
    explorer: Option<Explorer>,
    options: ViewOptions,
    window: Option<Shown>,
    error: Option<anyhow::Error>,
    ending: Option<Ending>,
}

/// The renderer of the explorer's scene, with the tables of the wall's colouring by area
/// from its profiles.
fn scene_renderer(gpu: &Gpu, explorer: &Explorer) -> Result<Renderer, GpuError> {
    let mut renderer = Renderer::new(gpu, &explorer.field, &explorer.scene)?;
    let tint = area_tint(&explorer.scene, &explorer.field, &explorer.profiles);
    renderer.set_tint(gpu, &tint);
    Ok(renderer)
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

/// Everything that lives while the window is open.
struct Shown {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    renderer: Renderer,
    explorer: Explorer,
    input: InputState,
    gamepads: Option<gilrs::Gilrs>,
    egui: egui_winit::State,
    painter: egui_wgpu::Renderer,
    ui: UiState,
    to_window: Blit,
    to_surface: Blit,
    composed: Option<wgpu::Texture>,
    inside: Option<Targets>,
    overview: Option<Overview>,
    stats: FrameStats,
    last_frame: Instant,
    fps_window: (Instant, u32),
    frames: u64,
    /// The last inside shot drawn at the render scale: the view holds still while it repeats.
    last_live: Option<Shot>,
    /// The still view being refined to full scale.
    refinement: Option<Refinement>,
    /// The inside view's last measured cost, ms per pixel, and the last frame's time spent
    /// on it (live or refining), ms.
    ms_per_pixel: f64,
    view_ms: f64,
    /// The last frame drew the inside view at the render scale, so its time is what the
    /// auto render scale adapts to (refinement frames are sized to the target instead).
    live_frame: bool,
    /// Every frame's time since the one before, ms, from the second frame on.
    frame_times: Vec<f64>,
    script: Option<Script>,
    script_next: usize,
    screenshot_to: Option<PathBuf>,
    screenshot_wanted: bool,
    recorder: Recorder,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(shown) => {
                shown.window.request_redraw();
                self.window = Some(shown);
            }
            Err(e) => {
                self.error = Some(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(shown) = &mut self.window else {
            return;
        };
        let consumed = shown.egui.on_window_event(&shown.window, &event).consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                shown.config.width = size.width.max(1);
                shown.config.height = size.height.max(1);
                shown.surface.configure(&shown.gpu.device, &shown.config);
            }
            WindowEvent::Focused(false) => shown.input.release_all(),
            WindowEvent::DroppedFile(path) => shown.open_scene(path),
            WindowEvent::KeyboardInput { event, .. } if !event.repeat => {
                let pressed = event.state == ElementState::Pressed;
                if let Some(key) = key_of(event.physical_key) {
                    if !pressed {
                        shown.input.apply(InputEvent::KeyUp(key));
                    } else if !consumed && !shown.egui.egui_ctx().egui_wants_keyboard_input() {
                        shown.input.apply(InputEvent::KeyDown(key));
                    }
                }
            }
            WindowEvent::MouseInput { state, button, .. } => {
                let button = match button {
                    winit::event::MouseButton::Left => MouseButton::Left,
                    winit::event::MouseButton::Right => MouseButton::Right,
                    winit::event::MouseButton::Middle => MouseButton::Middle,
                    _ => return,
                };
                if state == ElementState::Released {
                    shown.input.apply(InputEvent::ButtonUp(button));
                } else if !consumed {
                    shown.input.apply(InputEvent::ButtonDown(button));
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                shown.input.apply(InputEvent::Scroll(lines));
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = shown.frame() {
                    self.error = Some(e);
                    event_loop.exit();
                    return;
                }
                if self.options.exit_after.is_some_and(|n| shown.frames >= n) {
                    match shown.finish(self.options.screenshot.clone()) {
                        Ok(ending) => self.ending = Some(ending),
                        Err(e) => self.error = Some(e),
                    }
                    event_loop.exit();
                    return;
                }
                shown.window.request_redraw();
            }
            _ => {}
        }
    }

    fn device_event(&mut self, _: &ActiveEventLoop, _: winit::event::DeviceId, event: DeviceEvent) {
        if let (Some(shown), DeviceEvent::MouseMotion { delta }) = (&mut self.window, event)
            && shown.script.is_none()
        {
            shown
                .input
                .apply(InputEvent::MouseMove(glam::DVec2::new(delta.0, delta.1)));
        }
    }
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Shown> {
        let (w, h) = self.options.size;
        let attributes = Window::default_attributes()
            .with_title(format!("angioscope: {}", self.title))
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("cannot create the window")?,
        );
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(window.clone())),
        );
        let surface = instance
            .create_surface(window.clone())
            .context("cannot draw into the window (no surface)")?;
        let gpu = Gpu::for_surface(&instance, &surface)?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| anyhow!("the window's surface offers no format on {}", gpu.name()))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let explorer = self
            .explorer
            .take()
            .ok_or_else(|| anyhow!("the window was opened twice"))?;
        let renderer = scene_renderer(&gpu, &explorer)?;
        let ctx = egui::Context::default();
        let egui = egui_winit::State::new(
            ctx,
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let painter = egui_wgpu::Renderer::new(
            &gpu.device,
            WINDOW_FORMAT,
            egui_wgpu::RendererOptions::default(),
        );
        let gamepads = match gilrs::Gilrs::new() {
            Ok(g) => Some(g),
            Err(e) => {
                eprintln!("gamepads unavailable: {e}");
                None
            }
        };
        let stats = FrameStats {
            adapter: gpu.name(),
            ..FrameStats::default()
        };
        Ok(Shown {
            to_window: Blit::new(&gpu.device, WINDOW_FORMAT, false),
            to_surface: Blit::new(&gpu.device, format, format.is_srgb()),
            window,
            surface,
            config,
            renderer,
            explorer,
            input: InputState::default(),
            gamepads,
            egui,
            painter,
            ui: UiState {
                colour_by_area: self.options.colour_by_area,
                ..UiState::default()
            },
            composed: None,
            inside: None,
            overview: None,
            stats,
            last_frame: Instant::now(),
            fps_window: (Instant::now(), 0),
            frames: 0,
            last_live: None,
            refinement: None,
            ms_per_pixel: 0.0,
            view_ms: 0.0,
            live_frame: true,
            frame_times: Vec::new(),
            script: self.options.script.take(),
            script_next: 0,
            screenshot_to: self.options.screenshot.clone(),
            screenshot_wanted: false,
            recorder: Recorder::new(self.options.record.clone()),
            gpu,
        })
    }
}

impl Shown {
    /// One frame: input, update, panels, inside view, overview, composition, present.
    fn frame(&mut self) -> Result<()> {
        let now = Instant::now();
        let wall_ms = now.duration_since(self.last_frame).as_secs_f64() * 1e3;
        self.last_frame = now;
        let dt = if self.script.is_some() {
            SCRIPT_DT
        } else {
            (wall_ms / 1e3).min(0.25)
        };
        if self.frames > 0 {
            self.stats.frame_ms = wall_ms;
            self.frame_times.push(wall_ms);
            if self.live_frame {
                self.explorer.scale.update(wall_ms);
            }
        }
        self.fps_window.1 += 1;
        let since = now.duration_since(self.fps_window.0).as_secs_f64();
        if since >= 1.0 {
            self.stats.fps = f64::from(self.fps_window.1) / since;
            self.fps_window = (now, 0);
        }
        if let Some(script) = &self.script {
            for &(_, event) in script.due(&mut self.script_next, self.explorer.clock + dt) {
                self.input.apply(event);
            }
        }
        self.poll_gamepads();
        let (intents, commands) = self.input.frame();
        for c in commands {
            self.command(c);
        }
        self.explorer.update(&intents, dt);
        if self.recorder.live.is_some() {
            self.recorder.capture(
                self.explorer.clock,
                PathSample {
                    frame: 0,
                    time: 0.0,
                    place: self.explorer.place(),
                    pose: self.explorer.navigator.pose,
                },
            );
        }

        let raw = self.egui.take_egui_input(&self.window);
        let overview = self.overview.as_ref().map(|o| {
            let (t, id) = (&o.shown, &o.id);
            let ppp = self.egui.egui_ctx().pixels_per_point();
            (
                *id,
                egui::Vec2::new(t.width as f32 / ppp, t.height as f32 / ppp),
            )
        });
        let mut view_rect = egui::Rect::NOTHING;
        let mut actions = Vec::new();
        let ctx = self.egui.egui_ctx().clone();
        let output = ctx.run_ui(raw, |ui| {
            let (rect, a) = panels(
                ui,
                &mut self.explorer,
                &mut self.ui,
                &self.stats,
                &mut self.recorder,
                overview,
            );
            view_rect = rect;
            actions = a;
        });
        self.egui
            .handle_platform_output(&self.window, output.platform_output);
        let ppp = output.pixels_per_point;
        let jobs = ctx.tessellate(output.shapes, ppp);
        for a in actions {
            match a {
                UiAction::Screenshot => self.screenshot_wanted = true,
                UiAction::ToggleRecording => self.command(Command::ToggleRecording),
                UiAction::RecordRoute => self.command(Command::RecordRoute),
            }
        }

        let (width, height) = (self.config.width, self.config.height);
        let viewport = clamp_rect(view_rect, ppp, width, height);
        self.draw_views(viewport)?;
        let composed = self.composed_texture(width, height);
        let composed_view = composed.create_view(&Default::default());
        let device = &self.gpu.device;
        let mut encoder = device.create_command_encoder(&Default::default());
        // The live inside view, then the rows of a still view's refinement done so far.
        let mut layers: Vec<(&wgpu::Texture, Over)> = Vec::new();
        if let Some(inside) = &self.inside {
            layers.push((inside.colour(), Over::Cleared(BACKGROUND)));
        }
        if let Some(r) = self.refinement.as_ref().filter(|r| r.rows > 0) {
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
            pixels_per_point: ppp,
        };
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                self.painter
                    .update_texture(device, &self.gpu.queue, *id, delta);
            }
        }
        self.painter
            .update_buffers(device, &self.gpu.queue, &mut encoder, &jobs, &screen);
        {
            let pass = colour_pass(&mut encoder, "egui", &composed_view, None);
            self.painter
                .render(&mut pass.forget_lifetime(), &jobs, &screen);
        }
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => Some(f),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(device, &self.config);
                None
            }
            _ => None,
        };
        if let Some(frame) = &frame {
            let target = frame.texture.create_view(&Default::default());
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
        self.gpu.queue.submit([encoder.finish()]);
        for id in &output.textures_delta.free {
            self.painter.free_texture(id);
        }
        if let Some(frame) = frame {
            self.window.pre_present_notify();
            self.gpu.queue.present(frame);
        }
        self.frames += 1;
        if std::mem::take(&mut self.screenshot_wanted) {
            let path = self
                .screenshot_to
                .clone()
                .unwrap_or_else(|| default_screenshot_path(self.frames));
            match self.save_screenshot(&path) {
                Ok(()) => self.say(format!("screenshot saved to {}", path.display())),
                Err(e) => self.say(format!("screenshot failed: {e:#}")),
            }
        }
        Ok(())
    }

    /// The inside view into its targets at the render scale, or, while it holds still, the
    /// next band of its refinement to full scale; and the overview's lines.
    fn draw_views(&mut self, viewport: [f32; 4]) -> Result<()> {
        let (vw, vh) = (viewport[2].max(1.0) as u32, viewport[3].max(1.0) as u32);
        let (w, h) = self.explorer.scale.size(vw, vh);
        if self
            .inside
            .as_ref()
            .is_none_or(|t| (t.width, t.height) != (w, h))
        {
            self.inside = Some(
                self.gpu
                    .checked("allocate the inside view", || Targets::new(&self.gpu, w, h))?,
            );
            self.last_live = None;
        }
        let camera = self.explorer.navigator.pose.camera();
        let bounds = self.explorer.field.bounds();
        let shot = |kind, width, height| Shot {
            kind,
            camera,
            orbit: Camera::orbit(&bounds, -60.0, 20.0),
            width,
            height,
            marching: Marching {
                wall_colour: self.ui.wall_colour(),
                ..Marching::default()
            },
        };
        let live = shot(ViewKind::Inside, w, h);
        let (fw, fh) = self.explorer.scale.full_size(vw, vh);
        let still = self.last_live == Some(live) && (fw, fh) != (w, h);
        self.live_frame = !still;
        // The queue runs in order: wait for the last frame's composition first, so that the
        // time measured is the inside view's own.
        self.gpu
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| anyhow!("the GPU did not finish the last frame: {e}"))?;
        let started = Instant::now();
        if still {
            let full = shot(ViewKind::Inside, fw, fh);
            if self.refinement.as_ref().is_none_or(|r| r.shot != full) {
                let targets = self.gpu.checked("allocate the refined view", || {
                    Targets::new(&self.gpu, fw, fh)
                })?;
                self.refinement = Some(Refinement::new(full, targets));
            }
            if let Some(r) = &mut self.refinement
                && !r.done()
            {
                // The band may take as long as the rest of the frame does, where that
                // alone exceeds the target: the refinement then at most halves the frame
                // rate, instead of crawling at a row a frame.
                let rest_ms = self.stats.frame_ms - self.view_ms;
                let budget = self.explorer.scale.target_ms.max(rest_ms);
                let band = r.next_band(budget, self.ms_per_pixel);
                let pixels = f64::from(fw * (band.end - band.start));
                self.renderer
                    .draw_rows(&self.gpu, &full, &r.targets, band.clone())?;
                self.gpu
                    .device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| anyhow!("the GPU did not finish the inside view: {e}"))?;
                r.rows = band.end;
                self.ms_per_pixel = started.elapsed().as_secs_f64() * 1e3 / pixels;
            }
            self.view_ms = started.elapsed().as_secs_f64() * 1e3;
        } else {
            self.refinement = None;
            if let Some(inside) = &self.inside {
                self.renderer.draw(&self.gpu, &live, inside)?;
                self.gpu
                    .device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| anyhow!("the GPU did not finish the inside view: {e}"))?;
            }
            self.last_live = Some(live);
            self.stats.inside_ms = started.elapsed().as_secs_f64() * 1e3;
            self.stats.inside_size = (w, h);
            self.ms_per_pixel = self.stats.inside_ms / f64::from(w * h);
            self.view_ms = self.stats.inside_ms;
        }
        self.stats.refined = self.refinement.as_ref().map(Refinement::fraction);
        if self.ui.show_overview {
            let overview = shot(ViewKind::Overview, OVERVIEW_SIZE.0, OVERVIEW_SIZE.1);
            if let Some(o) = &mut self.overview
                && o.colour != overview.marching.wall_colour
            {
                self.renderer.draw_march(&self.gpu, &overview, &o.base)?;
                o.colour = overview.marching.wall_colour;
            }
            if self.overview.is_none() {
                let base = Targets::new(&self.gpu, OVERVIEW_SIZE.0, OVERVIEW_SIZE.1);
                self.renderer.draw_march(&self.gpu, &overview, &base)?;
                let shown = Targets::new(&self.gpu, OVERVIEW_SIZE.0, OVERVIEW_SIZE.1);
                let view = shown.colour().create_view(&Default::default());
                let id = self.painter.register_native_texture(
                    &self.gpu.device,
                    &view,
                    wgpu::FilterMode::Linear,
                );
                self.overview = Some(Overview {
                    base,
                    colour: overview.marching.wall_colour,
                    shown,
                    id,
                });
            }
            let route: Vec<glam::DVec3> = match &self.explorer.navigator.autopilot {
                Some(a) if self.explorer.navigator.mode != Mode::Free => {
                    a.route.points.iter().map(|p| p.position).collect()
                }
                _ => Vec::new(),
            };
            self.renderer.set_route(&self.gpu, &route);
            if let Some(o) = &self.overview {
                self.renderer
                    .redraw_lines(&self.gpu, &overview, &o.base, &o.shown)?;
            }
        }
        Ok(())
    }

    fn composed_texture(&mut self, width: u32, height: u32) -> wgpu::Texture {
        if let Some(t) = &self.composed
            && (t.width(), t.height()) == (width, height)
        {
            return t.clone();
        }
        let texture = self.gpu.device.create_texture(&wgpu::TextureDescriptor {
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

    /// Writes the composed window (what the user sees) to `path` as PNG.
    fn save_screenshot(&self, path: &std::path::Path) -> Result<()> {
        let texture = self
            .composed
            .as_ref()
            .ok_or_else(|| anyhow!("nothing drawn yet"))?;
        let rgba = crate::render::read_texture(&self.gpu, texture)?;
        save_png(path, texture.width(), texture.height(), &rgba)
            .with_context(|| format!("cannot write {}", path.display()))
    }

    fn command(&mut self, command: Command) {
        match command {
            Command::Screenshot => self.screenshot_wanted = true,
            Command::ToggleHelp => self.ui.show_help = !self.ui.show_help,
            Command::ToggleOverview => self.ui.show_overview = !self.ui.show_overview,
            Command::ToggleAreaColour => self.ui.colour_by_area = !self.ui.colour_by_area,
            Command::ToggleCapture => self.capture(!self.input.captured),
            Command::SetMode(mode) => self.explorer.set_mode(mode),
            Command::Tour => self
                .explorer
                .navigator
                .tour(&self.explorer.field, &self.explorer.skeleton),
            Command::ToggleRecording => {
                let e = &self.explorer;
                let message = if self.recorder.live.is_some() {
                    self.recorder.stop(&e.scene, &e.field, &e.skeleton)
                } else {
                    self.recorder.start(e.clock);
                    "recording the flight: F9 again to stop".into()
                };
                self.say(message);
            }
            Command::RecordRoute => {
                let e = &self.explorer;
                let message = match &e.navigator.autopilot {
                    Some(a) if e.navigator.mode != Mode::Free => self.recorder.record_route(
                        &e.scene,
                        &e.field,
                        &e.skeleton,
                        a.route.clone(),
                        e.navigator.speed,
                    ),
                    _ => {
                        "no route to record: start the autopilot (Space) or a tour (T) first".into()
                    }
                };
                self.say(message);
            }
            Command::Release => {
                self.capture(false);
                self.ui.show_help = false;
            }
        }
    }

    /// Captures the mouse for looking around (or releases it).
    fn capture(&mut self, on: bool) {
        let grab = if on {
            self.window
                .set_cursor_grab(CursorGrabMode::Locked)
                .or_else(|_| self.window.set_cursor_grab(CursorGrabMode::Confined))
        } else {
            self.window.set_cursor_grab(CursorGrabMode::None)
        };
        if let Err(e) = grab {
            self.say(format!("cannot capture the mouse: {e}"));
        }
        self.window.set_cursor_visible(!on);
        self.input.captured = on;
    }

    fn poll_gamepads(&mut self) {
        let Some(gilrs) = &mut self.gamepads else {
            return;
        };
        let mut messages = Vec::new();
        while let Some(gilrs::Event { event, id, .. }) = gilrs.next_event() {
            use gilrs::EventType as E;
            let mapped = match event {
                E::ButtonPressed(b, _) => pad_button(b).map(InputEvent::GamepadButtonDown),
                E::ButtonReleased(b, _) => pad_button(b).map(InputEvent::GamepadButtonUp),
                E::ButtonChanged(gilrs::Button::LeftTrigger2, v, _) => Some(
                    InputEvent::GamepadAxis(GamepadAxis::LeftTrigger, f64::from(v)),
                ),
                E::ButtonChanged(gilrs::Button::RightTrigger2, v, _) => Some(
                    InputEvent::GamepadAxis(GamepadAxis::RightTrigger, f64::from(v)),
                ),
                E::AxisChanged(a, v, _) => {
                    pad_axis(a).map(|a| InputEvent::GamepadAxis(a, f64::from(v)))
                }
                E::Connected => {
                    messages.push(format!("gamepad connected: {}", gilrs.gamepad(id).name()));
                    None
                }
                E::Disconnected => {
                    messages.push("gamepad disconnected".to_string());
                    None
                }
                _ => None,
            };
            if let Some(e) = mapped {
                self.input.apply(e);
            }
        }
        for m in messages {
            self.say(m);
        }
    }

    /// Replaces the scene with the file dropped on the window; a bad file leaves the current
    /// scene and says why.
    fn open_scene(&mut self, path: PathBuf) {
        let name = path.display().to_string();
        let opened = Explorer::load(&path).and_then(|explorer| {
            let renderer = scene_renderer(&self.gpu, &explorer).map_err(|e| e.to_string())?;
            Ok((renderer, explorer))
        });
        match opened {
            Ok((renderer, explorer)) => {
                for m in &explorer.messages {
                    eprintln!("{m}");
                }
                self.renderer = renderer;
                self.explorer = explorer;
                if let Some(o) = self.overview.take() {
                    self.painter.free_texture(&o.id);
                }
                self.window
                    .set_title(&format!("angioscope: {}", self.explorer.scene.name));
                self.say(format!("opened {name}"));
            }
            Err(e) => self.say(format!("cannot open {name}: {e}")),
        }
    }

    fn say(&mut self, message: String) {
        eprintln!("{message}");
        self.explorer.messages.push(message);
    }

    /// The last frame's screenshot (when asked) and the state at exit.
    fn finish(&mut self, screenshot: Option<PathBuf>) -> Result<Ending> {
        if let Some(path) = &screenshot {
            self.save_screenshot(path)?;
        }
        let p = self.explorer.navigator.pose.position;
        Ok(Ending {
            frames: self.frames,
            clock: self.explorer.clock,
            position: p.into(),
            value: self.explorer.field.value(p),
            mode: format!("{:?}", self.explorer.navigator.mode).to_lowercase(),
            screenshot: screenshot.map(|p| p.display().to_string()),
            recordings: Vec::new(),
            median_frame_ms: crate::analysis::median(self.frame_times.clone()),
            inside_size: self.stats.inside_size.into(),
        })
    }
}

const BACKGROUND: wgpu::Color = wgpu::Color {
    r: 0.05,
    g: 0.05,
    b: 0.06,
    a: 1.0,
};

/// `rect` (points) in pixels, clamped to the window.
fn clamp_rect(rect: egui::Rect, ppp: f32, width: u32, height: u32) -> [f32; 4] {
    let (w, h) = (width as f32, height as f32);
    if !rect.is_positive() {
        return [0.0, 0.0, w, h];
    }
    let x0 = (rect.min.x * ppp).clamp(0.0, w).round();
    let y0 = (rect.min.y * ppp).clamp(0.0, h).round();
    let x1 = (rect.max.x * ppp).clamp(0.0, w).round();
    let y1 = (rect.max.y * ppp).clamp(0.0, h).round();
    [x0, y0, (x1 - x0).max(1.0), (y1 - y0).max(1.0)]
}

fn default_screenshot_path(frame: u64) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from(format!("angioscope-{secs}-{frame}.png"))
}

fn key_of(key: PhysicalKey) -> Option<Key> {
    let PhysicalKey::Code(code) = key else {
        return None;
    };
    Some(match code {
        KeyCode::KeyW => Key::W,
        KeyCode::KeyA => Key::A,
        KeyCode::KeyS => Key::S,
        KeyCode::KeyD => Key::D,
        KeyCode::KeyQ => Key::Q,
        KeyCode::KeyE => Key::E,
        KeyCode::KeyR => Key::R,
        KeyCode::KeyF => Key::F,
        KeyCode::KeyG => Key::G,
        KeyCode::KeyP => Key::P,
        KeyCode::KeyX => Key::X,
        KeyCode::KeyC => Key::C,
        KeyCode::KeyT => Key::T,
        KeyCode::KeyO => Key::O,
        KeyCode::KeyK => Key::K,
        KeyCode::KeyM => Key::M,
        KeyCode::Space => Key::Space,
        KeyCode::ShiftLeft | KeyCode::ShiftRight => Key::Shift,
        KeyCode::ArrowLeft => Key::Left,
        KeyCode::ArrowRight => Key::Right,
        KeyCode::ArrowUp => Key::Up,
        KeyCode::ArrowDown => Key::Down,
        KeyCode::BracketLeft => Key::BracketLeft,
        KeyCode::BracketRight => Key::BracketRight,
        KeyCode::F8 => Key::F8,
        KeyCode::F9 => Key::F9,
        KeyCode::F12 => Key::F12,
        KeyCode::Slash => Key::Question,
        KeyCode::Escape => Key::Escape,
        _ => return None,
    })
}

fn pad_button(b: gilrs::Button) -> Option<GamepadButton> {
    use gilrs::Button as B;
    Some(match b {
        B::South => GamepadButton::A,
        B::East => GamepadButton::B,
        B::West => GamepadButton::X,
        B::North => GamepadButton::Y,
        B::LeftTrigger => GamepadButton::LeftBumper,
        B::RightTrigger => GamepadButton::RightBumper,
        B::DPadLeft => GamepadButton::DPadLeft,
        B::DPadRight => GamepadButton::DPadRight,
        B::DPadUp => GamepadButton::DPadUp,
        B::DPadDown => GamepadButton::DPadDown,
        B::Start => GamepadButton::Start,
        _ => return None,
    })
}

fn pad_axis(a: gilrs::Axis) -> Option<GamepadAxis> {
    use gilrs::Axis as A;
    Some(match a {
        A::LeftStickX => GamepadAxis::LeftX,
        A::LeftStickY => GamepadAxis::LeftY,
        A::RightStickX => GamepadAxis::RightX,
        A::RightStickY => GamepadAxis::RightY,
        _ => return None,
    })
}

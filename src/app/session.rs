//! What the explorer's window runs from frame to frame: the explorer and its scene on the GPU,
//! the input (keyboard and mouse, gamepads, a script's events) and the commands it gives,
//! the panels' state, the frame clock and its statistics, the inside view's timing (the auto
//! render scale, the refinement of a still view) and the recordings.
//!
//! Under `--script` the clock is simulated: every frame advances it by [`SCRIPT_DT`]
//! whatever the frame really took, so that a script replays the same on any machine.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Result, anyhow};

use super::compositor::{Compositor, Panels};
use super::explorer::Explorer;
use super::gamepads::Gamepads;
use super::input::{Command, InputState};
use super::recorder::Recorder;
use super::refine::Refinement;
use super::script::Script;
use super::surface::Surface;
use super::ui::{FrameStats, UiAction, UiState, panels};
use super::window::{Ending, ViewOptions};
use crate::navigation::Mode;
use crate::record::PathSample;
use crate::render::{
    Camera, Gpu, GpuError, Marching, Renderer, Shot, Targets, UNFINISHED, ViewKind, area_tint,
};

/// Simulated seconds per frame under a script.
pub const SCRIPT_DT: f64 = 1.0 / 30.0;
/// The overview inset's size, pixels. Its march is drawn once per scene; its lines (route,
/// camera arrow) every frame over a copy.
const OVERVIEW_SIZE: (u32, u32) = (240, 150);

/// The explorer's state while its window is open.
pub struct Session {
    pub explorer: Explorer,
    /// The explorer's scene on the GPU.
    renderer: Renderer,
    pub input: InputState,
    gamepads: Gamepads,
    /// egui's side of the window: its events, and the panels' context.
    pub egui: egui_winit::State,
    ui: UiState,
    pub script: Option<Script>,
    script_next: usize,
    pub recorder: Recorder,
    /// Frames begun so far.
    pub frames: u64,
    last_frame: Instant,
    fps_window: (Instant, u32),
    stats: FrameStats,
    /// Every frame's time since the one before, ms, from the second frame on.
    frame_times: Vec<f64>,
    /// Each frame's share of inside-view pixels located for its camera (see
    /// [`Ending::exact_fraction`]).
    located: Vec<f64>,
    /// The last inside shot drawn at the render scale: the view holds still while it repeats.
    last_live: Option<Shot>,
    /// The still view being refined to full scale.
    pub refinement: Option<Refinement>,
    /// The inside view's last measured cost, ms per pixel, and the last frame's time spent
    /// on it (live or refining), ms.
    ms_per_pixel: f64,
    view_ms: f64,
    /// The last frame drew the inside view at the render scale, so its time is what the
    /// auto render scale adapts to (refinement frames are sized to the target instead).
    live_frame: bool,
    screenshot_to: Option<PathBuf>,
    screenshot_wanted: bool,
}

/// The renderer of the explorer's scene, with the tables of the wall's colouring by area
/// from its profiles.
fn scene_renderer(gpu: &Gpu, explorer: &Explorer) -> Result<Renderer, GpuError> {
    let mut renderer = Renderer::new(gpu, &explorer.field, &explorer.scene)?;
    let tint = area_tint(&explorer.scene, &explorer.field, &explorer.profiles);
    renderer.set_tint(gpu, &tint);
    Ok(renderer)
}

impl Session {
    /// The session of `explorer` in `surface`'s window, as `options` ask (its script is taken).
    pub fn new(
        gpu: &Gpu,
        surface: &Surface,
        explorer: Explorer,
        options: &mut ViewOptions,
    ) -> Result<Session> {
        let renderer = scene_renderer(gpu, &explorer)?;
        let window = surface.window();
        let egui = egui_winit::State::new(
            egui::Context::default(),
            egui::ViewportId::ROOT,
            window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        Ok(Session {
            explorer,
            renderer,
            input: InputState::default(),
            gamepads: Gamepads::new(),
            egui,
            ui: UiState {
                colour_by_area: options.colour_by_area,
                ..UiState::default()
            },
            script: options.script.take(),
            script_next: 0,
            recorder: Recorder::new(options.record.clone()),
            frames: 0,
            last_frame: Instant::now(),
            fps_window: (Instant::now(), 0),
            stats: FrameStats {
                adapter: gpu.name(),
                ..FrameStats::default()
            },
            frame_times: Vec::new(),
            located: Vec::new(),
            last_live: None,
            refinement: None,
            ms_per_pixel: 0.0,
            view_ms: 0.0,
            live_frame: true,
            screenshot_to: options.screenshot.clone(),
            screenshot_wanted: false,
        })
    }

    /// Begins a frame: the clock advances (by [`SCRIPT_DT`] under a script, else by the
    /// time since the last frame, at most 0.25 s), whose time goes into the statistics and,
    /// after a live frame, into the auto render scale; then the script's events due, the
    /// gamepads, the input's commands and the explorer's update, and a live recording's
    /// sample of the pose.
    pub fn advance(&mut self, surface: &Surface) {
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
            self.located.extend(self.stats.located);
            if self.live_frame {
                self.explorer.scale.update(self.stats.inside_ms);
            }
        }
        self.frames += 1;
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
        for m in self.gamepads.poll(&mut self.input) {
            self.say(m);
        }
        let (intents, commands) = self.input.frame();
        for c in commands {
            self.command(surface, c);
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
    }

    /// The frame's panels (with the overview `inset`, its egui texture and size in pixels,
    /// where drawn), after the actions they asked for.
    pub fn panels(
        &mut self,
        surface: &Surface,
        inset: Option<(egui::TextureId, (u32, u32))>,
    ) -> Panels {
        let raw = self.egui.take_egui_input(surface.window());
        let ctx = self.egui.egui_ctx().clone();
        let ppp = ctx.pixels_per_point();
        let overview =
            inset.map(|(id, (w, h))| (id, egui::Vec2::new(w as f32 / ppp, h as f32 / ppp)));
        let mut view_rect = egui::Rect::NOTHING;
        let mut actions = Vec::new();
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
            .handle_platform_output(surface.window(), output.platform_output);
        let pixels_per_point = output.pixels_per_point;
        let jobs = ctx.tessellate(output.shapes, pixels_per_point);
        for a in actions {
            match a {
                UiAction::Screenshot => self.screenshot_wanted = true,
                UiAction::ToggleRecording => self.command(surface, Command::ToggleRecording),
                UiAction::RecordRoute => self.command(surface, Command::RecordRoute),
            }
        }
        Panels {
            jobs,
            textures: output.textures_delta,
            pixels_per_point,
            view_rect,
        }
    }

    /// Draws the views into `compositor`'s targets: the inside view into `viewport`
    /// (pixels) at the render scale, or, while it holds still, the next band of its
    /// refinement to full scale, sized to the frame target; and the overview inset, when
    /// shown.
    pub fn draw_views(
        &mut self,
        gpu: &Gpu,
        compositor: &mut Compositor,
        viewport: [f32; 4],
    ) -> Result<()> {
        let (vw, vh) = (viewport[2].max(1.0) as u32, viewport[3].max(1.0) as u32);
        let (w, h) = self.explorer.scale.size(vw, vh);
        if compositor.resize_inside(gpu, w, h)? {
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
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| anyhow!("the GPU did not finish the last frame: {e}"))?;
        let started = Instant::now();
        if still {
            let full = shot(ViewKind::Inside, fw, fh);
            if self.refinement.as_ref().is_none_or(|r| r.shot != full) {
                let targets =
                    gpu.checked("allocate the refined view", || Targets::new(gpu, fw, fh))?;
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
                    .draw_rows(gpu, &full, &r.targets, band.clone())?;
                gpu.device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| anyhow!("the GPU did not finish the inside view: {e}"))?;
                r.rows = band.end;
                self.ms_per_pixel = started.elapsed().as_secs_f64() * 1e3 / pixels;
            }
            self.view_ms = started.elapsed().as_secs_f64() * 1e3;
        } else {
            self.refinement = None;
            if let Some(inside) = compositor.inside() {
                self.renderer.draw(gpu, &live, inside)?;
                gpu.device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| anyhow!("the GPU did not finish the inside view: {e}"))?;
            }
            self.last_live = Some(live);
            self.stats.inside_ms = started.elapsed().as_secs_f64() * 1e3;
            if let Some(inside) = compositor.inside() {
                let depth = self.renderer.read_depth(gpu, inside)?;
                let located = depth.iter().filter(|&&d| d != UNFINISHED).count();
                self.stats.located = Some(located as f64 / depth.len().max(1) as f64);
            }
            self.stats.inside_size = (w, h);
            self.ms_per_pixel = self.stats.inside_ms / f64::from(w * h);
            self.view_ms = self.stats.inside_ms;
        }
        self.stats.refined = self.refinement.as_ref().map(Refinement::fraction);
        if self.ui.show_overview {
            let overview = shot(ViewKind::Overview, OVERVIEW_SIZE.0, OVERVIEW_SIZE.1);
            let route: Vec<glam::DVec3> = match &self.explorer.navigator.autopilot {
                Some(a) if self.explorer.navigator.mode != Mode::Free => {
                    a.route.points.iter().map(|p| p.position).collect()
                }
                _ => Vec::new(),
            };
            self.renderer.set_route(gpu, &route);
            compositor.draw_overview(gpu, &self.renderer, &overview)?;
        }
        Ok(())
    }

    /// Where the screenshot asked for this frame (F12 or the panel) goes: `--screenshot`,
    /// else a file named by the time and the frame; `None` where none was asked for.
    pub fn screenshot_due(&mut self) -> Option<PathBuf> {
        std::mem::take(&mut self.screenshot_wanted).then(|| {
            self.screenshot_to
                .clone()
                .unwrap_or_else(|| default_screenshot_path(self.frames))
        })
    }

    fn command(&mut self, surface: &Surface, command: Command) {
        match command {
            Command::Screenshot => self.screenshot_wanted = true,
            Command::ToggleHelp => self.ui.show_help = !self.ui.show_help,
            Command::ToggleOverview => self.ui.show_overview = !self.ui.show_overview,
            Command::ToggleAreaColour => self.ui.colour_by_area = !self.ui.colour_by_area,
            Command::ToggleCapture => self.capture(surface, !self.input.captured),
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
                self.capture(surface, false);
                self.ui.show_help = false;
            }
        }
    }

    /// Captures the mouse for looking around (or releases it).
    fn capture(&mut self, surface: &Surface, on: bool) {
        if let Err(e) = surface.capture_cursor(on) {
            self.say(format!("cannot capture the mouse: {e}"));
        }
        self.input.captured = on;
    }

    /// Replaces the scene with the one in `path`; `false` where it cannot be opened, which
    /// leaves the current scene and says why.
    pub fn open_scene(&mut self, gpu: &Gpu, path: PathBuf) -> bool {
        let name = path.display().to_string();
        let opened = Explorer::load(&path).and_then(|explorer| {
            let renderer = scene_renderer(gpu, &explorer).map_err(|e| e.to_string())?;
            Ok((renderer, explorer))
        });
        match opened {
            Ok((renderer, explorer)) => {
                for m in &explorer.messages {
                    eprintln!("{m}");
                }
                self.renderer = renderer;
                self.explorer = explorer;
                self.say(format!("opened {name}"));
                true
            }
            Err(e) => {
                self.say(format!("cannot open {name}: {e}"));
                false
            }
        }
    }

    /// Shows `message` in the panel's messages and on stderr.
    pub fn say(&mut self, message: String) {
        eprintln!("{message}");
        self.explorer.messages.push(message);
    }

    /// The state at exit, with the screenshot saved to `screenshot`.
    pub fn ending(&self, screenshot: Option<PathBuf>) -> Ending {
        let p = self.explorer.navigator.pose.position;
        Ending {
            frames: self.frames,
            clock: self.explorer.clock,
            position: p.into(),
            value: self.explorer.field.value(p),
            mode: format!("{:?}", self.explorer.navigator.mode).to_lowercase(),
            screenshot: screenshot.map(|p| p.display().to_string()),
            recordings: Vec::new(),
            median_frame_ms: crate::analysis::median(self.frame_times.clone()),
            inside_size: self.stats.inside_size.into(),
            exact_fraction: (!self.located.is_empty())
                .then(|| self.located.iter().sum::<f64>() / self.located.len() as f64),
        }
    }
}

fn default_screenshot_path(frame: u64) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    PathBuf::from(format!("angioscope-{secs}-{frame}.png"))
}

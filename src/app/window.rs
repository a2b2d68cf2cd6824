//! The explorer's window: winit for the window and its events, gilrs for gamepads, wgpu for
//! the inside view and the overview (the [`Renderer`](crate::render::Renderer)), egui
//! through egui-winit and egui-wgpu for the panels. While it is open three parts live: the
//! window and its surface, the compositor that puts the views and panels on it, and the
//! session (the explorer, input, clock, recordings). Each frame: the clock and the input ->
//! the explorer's update -> panels -> the views (the inside view into the panels' free
//! rectangle at the render scale, the overview inset) -> composed into a window-sized texture
//! (which screenshots read) -> the swapchain.

use std::path::PathBuf;

use anyhow::{Context as _, Result, anyhow};
use winit::application::ApplicationHandler;
use winit::event::{DeviceEvent, ElementState, MouseScrollDelta, WindowEvent};
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::WindowId;

use super::compositor::Compositor;
use super::explorer::Explorer;
use super::input::{InputEvent, Key, MouseButton};
use super::recorder::{RecordSettings, Recorder};
use super::script::Script;
use super::session::Session;
use super::surface::Surface;
use crate::render::Gpu;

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
    /// The mean over the frames shown of the share of the inside view's pixels located on
    /// F = 0 (or finished as a miss) for that frame's camera: every pixel but rays that ran
    /// out of steps. A frame that refines a still view shows the live frame of the same
    /// camera under its refined rows, and counts as that frame. `None` before a live frame.
    pub exact_fraction: Option<f64>,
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
    let recordings = app.window.take().map(|shown| {
        let mut session = shown.session;
        if session.recorder.live.is_some() {
            let e = &session.explorer;
            eprintln!("{}", session.recorder.stop(&e.scene, &e.field, &e.skeleton));
        }
        finish_recordings(session.recorder)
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

/// Everything that lives while the window is open.
struct Shown {
    gpu: Gpu,
    surface: Surface,
    compositor: Compositor,
    session: Session,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.window.is_some() {
            return;
        }
        match self.open(event_loop) {
            Ok(shown) => {
                shown.surface.window().request_redraw();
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
        let session = &mut shown.session;
        let consumed = session
            .egui
            .on_window_event(shown.surface.window(), &event)
            .consumed;
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                shown.surface.resize(&shown.gpu, size);
            }
            WindowEvent::Focused(false) => session.input.release_all(),
            WindowEvent::DroppedFile(path) => shown.open_scene(path),
            WindowEvent::KeyboardInput { event, .. } if !event.repeat => {
                let pressed = event.state == ElementState::Pressed;
                if let Some(key) = key_of(event.physical_key) {
                    if !pressed {
                        session.input.apply(InputEvent::KeyUp(key));
                    } else if !consumed && !session.egui.egui_ctx().egui_wants_keyboard_input() {
                        session.input.apply(InputEvent::KeyDown(key));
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
                    session.input.apply(InputEvent::ButtonUp(button));
                } else if !consumed {
                    session.input.apply(InputEvent::ButtonDown(button));
                }
            }
            WindowEvent::MouseWheel { delta, .. } if !consumed => {
                let lines = match delta {
                    MouseScrollDelta::LineDelta(_, y) => f64::from(y),
                    MouseScrollDelta::PixelDelta(p) => p.y / 40.0,
                };
                session.input.apply(InputEvent::Scroll(lines));
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = shown.frame() {
                    self.error = Some(e);
                    event_loop.exit();
                    return;
                }
                if self
                    .options
                    .exit_after
                    .is_some_and(|n| shown.session.frames >= n)
                {
                    match shown.finish(self.options.screenshot.clone()) {
                        Ok(ending) => self.ending = Some(ending),
                        Err(e) => self.error = Some(e),
                    }
                    event_loop.exit();
                    return;
                }
                shown.surface.window().request_redraw();
            }
            _ => {}
        }
    }

    fn device_event(&mut self, _: &ActiveEventLoop, _: winit::event::DeviceId, event: DeviceEvent) {
        if let (Some(shown), DeviceEvent::MouseMotion { delta }) = (&mut self.window, event)
            && shown.session.script.is_none()
        {
            shown
                .session
                .input
                .apply(InputEvent::MouseMove(glam::DVec2::new(delta.0, delta.1)));
        }
    }
}

impl App {
    fn open(&mut self, event_loop: &ActiveEventLoop) -> Result<Shown> {
        let title = format!("angioscope: {}", self.title);
        let (surface, gpu) = Surface::open(event_loop, &title, self.options.size)?;
        let explorer = self
            .explorer
            .take()
            .ok_or_else(|| anyhow!("the window was opened twice"))?;
        let session = Session::new(&gpu, &surface, explorer, &mut self.options)?;
        Ok(Shown {
            compositor: Compositor::new(&gpu, surface.format()),
            gpu,
            surface,
            session,
        })
    }
}

impl Shown {
    /// One frame, in its steps: the clock (with the input and the explorer's update it
    /// drives), the panels, the views, the composed window presented, and the screenshot
    /// asked for.
    fn frame(&mut self) -> Result<()> {
        self.session.advance(&self.surface);
        let panels = self
            .session
            .panels(&self.surface, self.compositor.overview_inset());
        let viewport = panels.viewport(self.surface.size());
        self.session
            .draw_views(&self.gpu, &mut self.compositor, viewport)?;
        self.compositor.present(
            &self.gpu,
            &mut self.surface,
            &panels,
            viewport,
            self.session.refinement.as_ref(),
        );
        self.screenshot();
        Ok(())
    }

    /// Saves the screenshot asked for this frame, if any, and says where (or why not).
    fn screenshot(&mut self) {
        if let Some(path) = self.session.screenshot_due() {
            match self.compositor.save_screenshot(&self.gpu, &path) {
                Ok(()) => self
                    .session
                    .say(format!("screenshot saved to {}", path.display())),
                Err(e) => self.session.say(format!("screenshot failed: {e:#}")),
            }
        }
    }

    /// Replaces the scene with the file dropped on the window; a bad file leaves the current
    /// scene and says why.
    fn open_scene(&mut self, path: PathBuf) {
        if self.session.open_scene(&self.gpu, path) {
            self.compositor.forget_overview();
            let name = &self.session.explorer.scene.name;
            self.surface
                .window()
                .set_title(&format!("angioscope: {name}"));
        }
    }

    /// The last frame's screenshot (when asked) and the state at exit.
    fn finish(&mut self, screenshot: Option<PathBuf>) -> Result<Ending> {
        if let Some(path) = &screenshot {
            self.compositor.save_screenshot(&self.gpu, path)?;
        }
        Ok(self.session.ending(screenshot))
    }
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

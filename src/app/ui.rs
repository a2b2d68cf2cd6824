//! The explorer's panels, in egui alone (no window, no GPU): scene and branches, navigation,
//! readouts, the cross-section at the camera, the area plot, the overview inset and the help.
//! [`panels`] returns the rectangle left for the inside view.

use egui::{Color32, Pos2, Rect, Sense, Stroke, Vec2};

use super::explorer::Explorer;
use super::input::CONTROLS;
use super::recorder::Recorder;
use crate::analysis::paths::leaves_below;
use crate::analysis::profile_plot::{LESION, MARKER, Quantity, profile_plot};
use crate::navigation::{Mode, SPEED_RANGE};
use crate::record::OutputKind;
use crate::render::{TINT_STOPS, WallColour, tint_colour};

/// The panels' own state.
#[derive(Clone, Debug)]
pub struct UiState {
    pub show_help: bool,
    pub show_overview: bool,
    /// The wall coloured by the local area stenosis ([`WallColour::Area`]).
    pub colour_by_area: bool,
    pub quantity: Quantity,
}

impl UiState {
    pub fn wall_colour(&self) -> WallColour {
        if self.colour_by_area {
            WallColour::Area
        } else {
            WallColour::Plain
        }
    }
}

impl Default for UiState {
    fn default() -> UiState {
        UiState {
            show_help: false,
            show_overview: true,
            colour_by_area: false,
            quantity: Quantity::Area,
        }
    }
}

/// Timings the readout panel shows.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    /// The last frame, ms, and frames per second over the last second.
    pub frame_ms: f64,
    pub fps: f64,
    /// The inside view's last draw, ms, and its size in pixels.
    pub inside_ms: f64,
    pub inside_size: (u32, u32),
    /// The fraction of the still view refined to full scale, while there is one.
    pub refined: Option<f64>,
    /// The last live inside view's share of pixels located on F = 0 or finished as a miss
    /// (all but the rays that ran out of steps).
    pub located: Option<f64>,
    pub adapter: String,
}

/// What the panels ask of the window.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UiAction {
    Screenshot,
    /// Start or stop capturing the flight for a recording.
    ToggleRecording,
    /// Record the autopilot's route, flown from its start.
    RecordRoute,
}

/// Draws every panel into `ui` (the root) and returns the rectangle left for the inside view,
/// in points, with the actions asked for. `overview` is the overview's texture, when drawn.
pub fn panels(
    ui: &mut egui::Ui,
    explorer: &mut Explorer,
    state: &mut UiState,
    stats: &FrameStats,
    recorder: &mut Recorder,
    overview: Option<(egui::TextureId, Vec2)>,
) -> (Rect, Vec<UiAction>) {
    let mut actions = Vec::new();
    egui::Panel::left("scene")
        .resizable(true)
        .default_size(270.0)
        .show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                scene_section(ui, explorer);
                navigation_section(ui, explorer, state);
                readout_section(ui, explorer, stats, &mut actions);
                recording_section(ui, explorer, recorder, &mut actions);
                section_view(ui, explorer);
                for m in explorer.messages.iter().rev().take(3) {
                    ui.separator();
                    ui.label(egui::RichText::new(m).small());
                }
            });
        });
    egui::Panel::bottom("area")
        .resizable(true)
        .default_size(190.0)
        .show(ui, |ui| {
            area_plot(ui, explorer, state);
        });
    let view = ui.available_rect_before_wrap();
    let ctx = ui.ctx().clone();
    if state.show_overview
        && let Some((texture, size)) = overview
    {
        egui::Window::new("Overview")
            .anchor(egui::Align2::RIGHT_TOP, Vec2::new(-8.0, 8.0))
            .resizable(false)
            .collapsible(true)
            .show(&ctx, |ui| {
                ui.image((texture, size));
            });
    }
    if state.show_help {
        egui::Window::new("Controls")
            .anchor(egui::Align2::CENTER_CENTER, Vec2::ZERO)
            .collapsible(false)
            .open(&mut state.show_help)
            .show(&ctx, |ui| {
                egui::Grid::new("controls").striped(true).show(ui, |ui| {
                    for (keys, what) in CONTROLS {
                        ui.strong(*keys);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
            });
    }
    (view, actions)
}

fn scene_section(ui: &mut egui::Ui, explorer: &mut Explorer) {
    egui::CollapsingHeader::new("Scene")
        .default_open(true)
        .show(ui, |ui| {
            ui.label(egui::RichText::new(&explorer.scene.name).strong());
            ui.label(egui::RichText::new(&explorer.name).small());
            ui.label(format!(
                "{} branches, {} sections",
                explorer.scene.branches.len(),
                explorer.scene.section_count()
            ));
            let here = explorer.place().map(|p| p.branch);
            let mut fly = None;
            for (i, b) in explorer.skeleton.branches.iter().enumerate() {
                let Some(b) = b else { continue };
                let text = format!("{}  {:.1} mm", b.name, b.centerline.length());
                if ui
                    .selectable_label(here == Some(i), text)
                    .on_hover_text("fly to its start")
                    .clicked()
                {
                    fly = Some(i);
                }
            }
            if let Some(i) = fly {
                explorer.fly_to_branch(i);
            }
        });
}

fn navigation_section(ui: &mut egui::Ui, explorer: &mut Explorer, state: &mut UiState) {
    egui::CollapsingHeader::new("Navigation")
        .default_open(true)
        .show(ui, |ui| {
            let mut mode = explorer.navigator.mode;
            ui.horizontal(|ui| {
                ui.radio_value(&mut mode, Mode::Free, "free");
                ui.radio_value(&mut mode, Mode::Guided, "guided");
                ui.radio_value(&mut mode, Mode::Autopilot, "autopilot");
            });
            if mode != explorer.navigator.mode {
                explorer.set_mode(mode);
            }
            let mut speed = explorer.navigator.speed;
            ui.add(
                egui::Slider::new(&mut speed, SPEED_RANGE.0..=SPEED_RANGE.1)
                    .logarithmic(true)
                    .suffix(" mm/s")
                    .text("speed"),
            );
            if speed != explorer.navigator.speed {
                explorer.navigator.speed = speed;
                if let Some(a) = &mut explorer.navigator.autopilot {
                    a.speed = speed;
                }
            }
            ui.horizontal(|ui| {
                if ui
                    .button("tour")
                    .on_hover_text("every branch, depth first, and back (T)")
                    .clicked()
                {
                    explorer.navigator.tour(&explorer.field, &explorer.skeleton);
                }
                if let Some(a) = &mut explorer.navigator.autopilot {
                    if ui
                        .button(if a.paused { "resume" } else { "pause" })
                        .clicked()
                    {
                        a.paused = !a.paused;
                    }
                    if ui.button("reverse").clicked() {
                        a.reverse();
                    }
                }
            });
            let options = explorer.navigator.options_ahead(&explorer.skeleton);
            if !options.is_empty() {
                ui.label("next bifurcation ([ / ]):");
                ui.horizontal_wrapped(|ui| {
                    for (option, picked) in options {
                        let name = match option {
                            Some(c) => explorer
                                .skeleton
                                .branch(c)
                                .map_or("?".into(), |b| b.name.clone()),
                            None => "straight on".into(),
                        };
                        if ui.selectable_label(picked, name).clicked() && !picked {
                            explorer.navigator.pick = Some(option);
                            explorer
                                .navigator
                                .fly_ahead_if_flying(&explorer.field, &explorer.skeleton);
                        }
                    }
                });
            }
            ui.separator();
            let scale = &mut explorer.scale;
            ui.checkbox(&mut scale.auto, "auto render scale");
            ui.add(egui::Slider::new(&mut scale.max, 0.1..=1.0).text("max scale"));
            ui.add(
                egui::Slider::new(&mut scale.target_ms, 8.0..=200.0)
                    .suffix(" ms")
                    .text("frame target"),
            );
            if !scale.auto {
                ui.add(egui::Slider::new(&mut scale.scale, 0.05..=1.0).text("scale"));
            }
            ui.checkbox(&mut state.show_overview, "overview (O)");
            ui.checkbox(&mut state.colour_by_area, "colour by lumen area (K)");
            if state.colour_by_area {
                area_legend(ui);
            }
        });
}

/// The ramp of [`WallColour::Area`] as a strip, labelled with the local area stenosis.
fn area_legend(ui: &mut egui::Ui) {
    let width = ui.available_width().min(220.0);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(width, 14.0), egui::Sense::hover());
    let (lo, hi) = (TINT_STOPS[0].0, TINT_STOPS[TINT_STOPS.len() - 1].0);
    let steps = 64;
    for k in 0..steps {
        let at = |k: usize| rect.left() + rect.width() * k as f32 / steps as f32;
        let stenosis = lo + (hi - lo) * (k as f32 + 0.5) / steps as f32;
        let [r, g, b] = tint_colour(stenosis);
        let strip = egui::Rect::from_x_y_ranges(at(k)..=at(k + 1), rect.y_range());
        ui.painter().rect_filled(
            strip,
            0.0,
            egui::Color32::from(egui::Rgba::from_rgb(r, g, b)),
        );
    }
    ui.horizontal(|ui| {
        ui.spacing_mut().item_spacing.x = 0.0;
        let label = |ui: &mut egui::Ui, text: &str, stenosis: f32| {
            let x = rect.left() + rect.width() * (stenosis - lo) / (hi - lo);
            let galley = ui.painter().layout_no_wrap(
                text.into(),
                egui::FontId::proportional(10.0),
                ui.visuals().text_color(),
            );
            let at = egui::pos2(
                (x - 0.5 * galley.size().x).clamp(rect.left(), rect.right() - galley.size().x),
                rect.bottom() + 1.0,
            );
            ui.painter().galley(at, galley, ui.visuals().text_color());
        };
        label(ui, "wider", lo);
        label(ui, "0", 0.0);
        label(ui, "40%", 0.4);
        label(ui, "70%", 0.7);
    });
    ui.add_space(12.0);
    ui.label("local area stenosis against the healthy trend");
}

fn readout_section(
    ui: &mut egui::Ui,
    explorer: &Explorer,
    stats: &FrameStats,
    actions: &mut Vec<UiAction>,
) {
    egui::CollapsingHeader::new("Readouts")
        .default_open(true)
        .show(ui, |ui| {
            ui.label(format!(
                "{:.1} ms/frame, {:.1} fps",
                stats.frame_ms, stats.fps
            ));
            ui.label(format!(
                "inside view {}x{} at scale {:.2}: {:.1} ms",
                stats.inside_size.0, stats.inside_size.1, explorer.scale.scale, stats.inside_ms
            ));
            if let Some(f) = stats.located {
                ui.label(format!(
                    "{:.2}% of its pixels on F = 0 or a miss",
                    100.0 * f
                ));
            }
            if let Some(f) = stats.refined {
                ui.label(format!("still: refined to full scale {:.0}%", 100.0 * f));
            }
            ui.label(egui::RichText::new(&stats.adapter).small());
            ui.label(format!("F at the camera: {:.4}", explorer.camera_value));
            match explorer.wall_distance {
                Some(d) => ui.label(format!("nearest wall: {d:.2} mm")),
                None => ui.label("nearest wall: none within 40 mm"),
            };
            if let Some(place) = explorer.place() {
                let name = explorer
                    .skeleton
                    .branch(place.branch)
                    .map_or("?", |b| b.name.as_str());
                ui.label(format!("on {name} at s = {:.2} mm", place.s));
            }
            if explorer.navigator.blocked {
                ui.colored_label(LESION, "at the wall");
            }
            if ui.button("screenshot (F12)").clicked() {
                actions.push(UiAction::Screenshot);
            }
        });
}

/// Recording: the record button, "record this route", the settings and the queued jobs.
fn recording_section(
    ui: &mut egui::Ui,
    explorer: &Explorer,
    recorder: &mut Recorder,
    actions: &mut Vec<UiAction>,
) {
    egui::CollapsingHeader::new("Recording")
        .default_open(false)
        .show(ui, |ui| {
            ui.horizontal(|ui| {
                let label = match &recorder.live {
                    Some(live) => format!("⏹ stop (F9), {:.1} s", explorer.clock - live.started),
                    None => "⏺ record (F9)".into(),
                };
                if ui.button(label).clicked() {
                    actions.push(UiAction::ToggleRecording);
                }
                let flying =
                    explorer.navigator.mode != Mode::Free && explorer.navigator.autopilot.is_some();
                if ui
                    .add_enabled(flying, egui::Button::new("record this route (F8)"))
                    .clicked()
                {
                    actions.push(UiAction::RecordRoute);
                }
            });
            let settings = &mut recorder.settings;
            ui.horizontal(|ui| {
                egui::ComboBox::from_id_salt("record_kind")
                    .selected_text(kind_name(settings.kind))
                    .show_ui(ui, |ui| {
                        for kind in [OutputKind::Mp4, OutputKind::Webm, OutputKind::Frames] {
                            ui.selectable_value(&mut settings.kind, kind, kind_name(kind));
                        }
                    });
                egui::ComboBox::from_id_salt("record_size")
                    .selected_text(format!("{}x{}", settings.size.0, settings.size.1))
                    .show_ui(ui, |ui| {
                        for size in [(640, 360), (1280, 720), (1920, 1080)] {
                            ui.selectable_value(
                                &mut settings.size,
                                size,
                                format!("{}x{}", size.0, size.1),
                            );
                        }
                    });
                egui::ComboBox::from_id_salt("record_fps")
                    .selected_text(format!("{} fps", settings.fps))
                    .show_ui(ui, |ui| {
                        for fps in [24.0, 30.0, 60.0] {
                            ui.selectable_value(&mut settings.fps, fps, format!("{fps} fps"));
                        }
                    });
            });
            ui.checkbox(
                &mut settings.overlay,
                "overlay: branch, s, area, stenosis, plot",
            );
            ui.checkbox(&mut settings.colour_by_area, "walls coloured by lumen area");
            ui.horizontal(|ui| {
                ui.label("into");
                let mut folder = settings.folder.display().to_string();
                if ui.text_edit_singleline(&mut folder).changed() {
                    settings.folder = folder.into();
                }
            });
            for job in &recorder.jobs {
                ui.separator();
                let name = job.output.file_name().map_or_else(
                    || job.output.display().to_string(),
                    |n| n.to_string_lossy().into(),
                );
                ui.label(format!("{name}: the {}", job.label));
                let result = job.progress.result.lock().ok().and_then(|r| r.clone());
                match result {
                    None => {
                        let done = job.progress.done.load(std::sync::atomic::Ordering::Relaxed);
                        let total = job
                            .progress
                            .total
                            .load(std::sync::atomic::Ordering::Relaxed);
                        ui.horizontal(|ui| {
                            let fraction = if total > 0 {
                                done as f32 / total as f32
                            } else {
                                0.0
                            };
                            ui.add(
                                egui::ProgressBar::new(fraction)
                                    .desired_width(150.0)
                                    .text(format!("{done}/{total} frames")),
                            );
                            if ui.small_button("cancel").clicked() {
                                job.progress
                                    .cancel
                                    .store(true, std::sync::atomic::Ordering::Relaxed);
                            }
                        });
                    }
                    Some(Ok(r)) => {
                        ui.label(format!("{} frames, {:.1} s: written", r.frames, r.seconds));
                    }
                    Some(Err(e)) => {
                        ui.colored_label(LESION, e);
                    }
                }
            }
        });
}

fn kind_name(kind: OutputKind) -> &'static str {
    match kind {
        OutputKind::Mp4 => "MP4",
        OutputKind::Webm => "WebM",
        OutputKind::Frames => "PNG frames",
    }
}

/// The lumen's F = 0 contour in the plane at the camera's s, as the camera sees it (x right,
/// y up), to scale on a 1 mm grid, with its measures.
fn section_view(ui: &mut egui::Ui, explorer: &Explorer) {
    egui::CollapsingHeader::new("Cross-section")
        .default_open(true)
        .show(ui, |ui| {
            let Some(readout) = &explorer.section else {
                ui.label("no skeleton point near the camera");
                return;
            };
            let cross = &readout.section;
            let (Some(plane), true) = (cross.plane, cross.is_valid()) else {
                ui.label(format!("no section here ({})", cross.status));
                return;
            };
            let pose = explorer.navigator.pose;
            let view: Vec<(f64, f64)> = cross
                .contour
                .iter()
                .map(|&q| {
                    let w = plane.world(q) - plane.origin;
                    (w.dot(pose.right()), w.dot(pose.up))
                })
                .collect();
            let extent = view
                .iter()
                .fold(1.0f64, |m, &(x, y)| m.max(x.abs()).max(y.abs()))
                * 1.1;
            let side = ui.available_width().min(240.0);
            let (response, painter) = ui.allocate_painter(Vec2::splat(side), Sense::hover());
            let rect = response.rect;
            let scale = side as f64 / (2.0 * extent);
            let to_screen = |x: f64, y: f64| {
                Pos2::new(
                    rect.center().x + (x * scale) as f32,
                    rect.center().y - (y * scale) as f32,
                )
            };
            painter.rect_filled(rect, 2.0, Color32::from_gray(20));
            let grid = Stroke::new(1.0, Color32::from_gray(50));
            let lines = extent.ceil() as i64;
            for k in -lines..=lines {
                let k = k as f64;
                painter.line_segment([to_screen(k, -extent), to_screen(k, extent)], grid);
                painter.line_segment([to_screen(-extent, k), to_screen(extent, k)], grid);
            }
            let points: Vec<Pos2> = view.iter().map(|&(x, y)| to_screen(x, y)).collect();
            painter.add(egui::Shape::closed_line(
                points,
                Stroke::new(2.0, Color32::from_rgb(240, 170, 140)),
            ));
            painter.circle_filled(to_screen(0.0, 0.0), 2.5, MARKER);
            let name = explorer
                .skeleton
                .branch(readout.place.branch)
                .map_or("?", |b| b.name.as_str());
            ui.label(format!("{name}, s = {:.2} mm (grid 1 mm)", readout.place.s));
            ui.label(format!(
                "area {:.2} mm²   circle-equivalent {:.2} mm",
                cross.area,
                2.0 * (cross.area / std::f64::consts::PI).sqrt()
            ));
            ui.label(format!(
                "Feret min {:.2} mm   max {:.2} mm",
                cross.feret_min, cross.feret_max
            ));
        });
}

/// The area (or circle-equivalent diameter) along the plotted path against s, lesions
/// marked, the camera's s as a vertical line; a click flies there. The path runs through the
/// camera's branch (or the one chosen) to the leaf chosen, else as [`Explorer::replot`] says.
fn area_plot(ui: &mut egui::Ui, explorer: &mut Explorer, state: &mut UiState) {
    let name = |explorer: &Explorer, b: usize| {
        explorer
            .skeleton
            .branch(b)
            .map_or("?".into(), |b| b.name.clone())
    };
    ui.horizontal(|ui| {
        ui.label("through");
        egui::ComboBox::from_id_salt("plot_branch")
            .selected_text(name(explorer, explorer.plot_branch))
            .show_ui(ui, |ui| {
                for i in 0..explorer.skeleton.branches.len() {
                    if explorer.skeleton.branch(i).is_some()
                        && ui
                            .selectable_label(explorer.plot_branch == i, name(explorer, i))
                            .clicked()
                    {
                        explorer.show_branch(i);
                    }
                }
            });
        ui.checkbox(&mut explorer.follow_camera_branch, "follow the camera");
        ui.label("to");
        let leaves = leaves_below(&explorer.scene, explorer.plot_branch);
        egui::ComboBox::from_id_salt("plot_leaf")
            .selected_text(explorer.plot_leaf.map_or("?".into(), |b| name(explorer, b)))
            .show_ui(ui, |ui| {
                for leaf in leaves {
                    if ui
                        .selectable_label(explorer.plot_leaf == Some(leaf), name(explorer, leaf))
                        .clicked()
                    {
                        explorer.show_leaf(leaf);
                    }
                }
            });
        ui.radio_value(&mut state.quantity, Quantity::Area, "area (mm²)");
        ui.radio_value(&mut state.quantity, Quantity::Diameter, "diameter (mm)");
        ui.label(egui::RichText::new("click the plot to fly there").small());
    });
    let marker = explorer.marker();
    let Some(path) = explorer.plot() else {
        ui.label("no area curve along this path");
        return;
    };
    let response = profile_plot(ui, "area_plot", &path, state.quantity, marker, false);
    if response.response.clicked()
        && let Some(pos) = response.response.interact_pointer_pos()
    {
        let s = response.transform.value_from_position(pos).x;
        explorer.seek_plot(s);
    }
}

//! The explorer's cost per frame beyond the inside view: the logic (navigation with
//! collision, the readouts: F, wall distance, cross-section) and the panels (egui layout,
//! the area plot, tessellation), on the default scene at 1280x720. The budget is
//! 2 ms per frame for both together.

use angioscope::app::ui::{FrameStats, UiState, panels};
use angioscope::app::{Explorer, RecordSettings, Recorder};
use angioscope::field::VesselField;
use angioscope::navigation::{Intents, Mode};
use angioscope::scene::load_scene;
use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;

fn carotid() -> Explorer {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/carotid.ron");
    let scene = load_scene(std::path::Path::new(path)).unwrap().scene;
    let field = VesselField::new(&scene).unwrap();
    Explorer::new("carotid", scene, field).unwrap()
}

fn input() -> egui::RawInput {
    egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1280.0, 720.0),
        )),
        ..Default::default()
    }
}

fn explorer_frame(c: &mut Criterion) {
    let mut explorer = carotid();
    explorer.set_mode(Mode::Guided);
    let look = Intents {
        look: glam::DVec2::new(0.01, 0.0),
        motion: DVec3::Z,
        ..Intents::default()
    };
    let mut group = c.benchmark_group("explorer");
    group.bench_function("logic (guided flight, readouts)", |b| {
        b.iter(|| {
            explorer.update(&look, 1.0 / 60.0);
            if explorer.navigator.arrived() {
                explorer.navigator.autopilot.as_mut().unwrap().reverse();
            }
        })
    });
    let ctx = egui::Context::default();
    let mut state = UiState::default();
    let stats = FrameStats::default();
    let mut recorder = Recorder::new(RecordSettings::default());
    group.bench_function("panels (egui pass and tessellation)", |b| {
        b.iter(|| {
            let output = ctx.run_ui(input(), |ui| {
                panels(ui, &mut explorer, &mut state, &stats, &mut recorder, None);
            });
            ctx.tessellate(output.shapes, output.pixels_per_point)
        })
    });
    group.bench_function("frame (logic and panels)", |b| {
        b.iter(|| {
            explorer.update(&look, 1.0 / 60.0);
            if explorer.navigator.arrived() {
                explorer.navigator.autopilot.as_mut().unwrap().reverse();
            }
            let output = ctx.run_ui(input(), |ui| {
                panels(ui, &mut explorer, &mut state, &stats, &mut recorder, None);
            });
            ctx.tessellate(output.shapes, output.pixels_per_point)
        })
    });
    group.finish();
}

criterion_group!(benches, explorer_frame);
criterion_main!(benches);

//! The explorer's logic without a window: the area plot's path runs through the camera's
//! branch, its marker follows the camera and a click flies there; the render scale follows the frame time; input maps to intents with
//! dead zones; scripts parse, and bad ones say where.

use crate::common;

use angioscope::analysis::LesionKind;
use angioscope::analysis::paths::{leaves_below, path_through};
use angioscope::app::input::{GamepadAxis, STICK_DEAD_ZONE};
use angioscope::app::{Explorer, InputEvent, InputState, Key, RenderScale, Script};
use angioscope::field::VesselField;
use angioscope::navigation::{Intents, MARGIN, Mode};
use glam::DVec2;

fn carotid() -> Explorer {
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    Explorer::new("carotid", scene, field).unwrap()
}

#[test]
fn plot_marker_follows_the_camera_and_a_click_seeks_there() {
    let mut e = carotid();
    let idle = Intents::default();
    e.set_mode(Mode::Autopilot);
    let mut marked = 0;
    for _ in 0..45 {
        e.update(&idle, 1.0 / 30.0);
        let place = e.place().unwrap();
        assert_eq!(
            e.plot_branch, place.branch,
            "the plot follows the camera's branch"
        );
        let span = *e
            .plot_spans
            .iter()
            .find(|span| span.branch == place.branch)
            .unwrap();
        if (span.from..=span.to).contains(&place.s) {
            assert_eq!(e.marker(), Some(span.path_s(place.s)));
            marked += 1;
        }
        let (nearest, _) = e.skeleton.nearest(e.navigator.pose.position).unwrap();
        assert_eq!(nearest.branch, place.branch);
        assert!(
            (nearest.s - place.s).abs() < 0.6,
            "marker {} vs camera {}",
            place.s,
            nearest.s
        );
    }
    assert!(marked > 40, "the marker shown {marked} times of 45");
    // The lesion on the ICA: plot the path through it and click at the lesion's s.
    let ica = (0..e.scene.branches.len())
        .find(|&i| e.scene.branches[i].name == "ICA")
        .unwrap();
    e.show_branch(ica);
    let plot = e.plot().unwrap();
    assert_eq!(plot.heading(), "CCA > ICA");
    let segment = plot.segments[1];
    let lesion = *segment
        .lesions
        .iter()
        .find(|l| l.kind == LesionKind::Stenosis)
        .unwrap();
    assert!(lesion.area_stenosis > 0.5);
    let lesion_on_path = segment.path_s(lesion.s);
    e.seek_plot(lesion_on_path);
    let mut frames = 0;
    while !e.navigator.arrived() {
        e.update(&idle, 1.0 / 30.0);
        assert!(e.camera_value > MARGIN);
        frames += 1;
        assert!(frames < 3000, "the seek never arrives");
    }
    let place = e.place().unwrap();
    assert_eq!(place.branch, ica);
    assert!(
        (place.s - lesion.s).abs() < 1e-6,
        "arrived at s = {} for a click at {}",
        place.s,
        lesion.s
    );
    let marker = e.marker().unwrap();
    assert!(
        (marker - lesion_on_path).abs() < 1e-6,
        "{marker} {lesion_on_path}"
    );
    // The cross-section at the lesion is the narrow one the plot shows.
    let section = &e.section.as_ref().unwrap().section;
    assert!(section.is_valid());
    let plotted = e.profiles[ica]
        .as_ref()
        .unwrap()
        .curve
        .samples
        .iter()
        .min_by(|a, b| (a.s - lesion.s).abs().total_cmp(&(b.s - lesion.s).abs()));
    assert!((section.area - plotted.unwrap().area).abs() < 0.05 * plotted.unwrap().area);
    let wall = e.wall_distance.unwrap();
    assert!(
        wall <= 0.505 * section.feret_min,
        "nearest wall {wall} mm, Feret {} - {} mm",
        section.feret_min,
        section.feret_max
    );
}

/// The plot's path through a branch of the tree (0 > 1 > 2|3, 0 > 4 > 5|6): its ancestors,
/// then toward the leaf shown before where it lies below, else the larger child; a leaf
/// keeps its own path whatever was shown before.
#[test]
fn the_plotted_path_runs_through_the_branch_toward_the_last_leaf() {
    let tree = common::scene("tree");
    let size = |b: usize| if b == 3 || b == 5 { 2.0 } else { 1.0 };
    assert_eq!(path_through(&tree, 0, None, size), [0, 1, 3]);
    assert_eq!(path_through(&tree, 0, Some(6), size), [0, 4, 6]);
    assert_eq!(path_through(&tree, 4, Some(2), size), [0, 4, 5]);
    assert_eq!(path_through(&tree, 1, Some(2), size), [0, 1, 2]);
    assert_eq!(path_through(&tree, 6, Some(2), size), [0, 4, 6]);
    assert_eq!(leaves_below(&tree, 4), [5, 6]);
    assert_eq!(leaves_below(&tree, 2), [2]);
    // Through the explorer: a leaf picked, then the camera's branch moving back up keeps it.
    let field = VesselField::new(&tree).unwrap();
    let mut e = Explorer::new("tree", tree, field).unwrap();
    e.show_branch(0);
    e.show_leaf(6);
    let branches: Vec<usize> = e.plot_spans.iter().map(|s| s.branch).collect();
    assert_eq!(branches, [0, 4, 6]);
    e.show_branch(4);
    assert_eq!(e.plot_leaf, Some(6));
    let path = e.plot().unwrap();
    assert_eq!(path.segments.len(), 3);
    for pair in path.segments.windows(2) {
        assert!((pair[0].span.end() - pair[1].span.offset).abs() < 1e-12);
    }
}

#[test]
fn render_scale_drops_when_slow_and_climbs_back() {
    let mut scale = RenderScale::default();
    scale.update(132.0);
    assert!(
        (scale.scale - 0.5).abs() < 1e-9,
        "4x over the target halves the scale: {}",
        scale.scale
    );
    for _ in 0..20 {
        scale.update(200.0);
    }
    assert_eq!(scale.scale, RenderScale::MIN);
    for _ in 0..200 {
        scale.update(5.0);
    }
    assert_eq!(scale.scale, 1.0);
    scale.max = 0.5;
    scale.update(5.0);
    assert_eq!(scale.scale, 0.5);
    assert_eq!(scale.size(640, 360), (320, 180));
    scale.auto = false;
    scale.update(1000.0);
    assert_eq!(scale.scale, 0.5);
    scale.update(f64::NAN);
    assert_eq!(scale.size(1, 1), (1, 1));
}

#[test]
fn input_maps_to_intents_with_dead_zones() {
    let mut input = InputState::default();
    input.apply(InputEvent::KeyDown(Key::W));
    input.apply(InputEvent::KeyDown(Key::Shift));
    input.apply(InputEvent::GamepadAxis(
        GamepadAxis::RightX,
        0.5 * STICK_DEAD_ZONE,
    ));
    input.apply(InputEvent::MouseMove(DVec2::new(100.0, 0.0)));
    let (intents, _) = input.frame();
    assert_eq!(intents.motion.z, 1.0);
    assert!(intents.fast);
    assert_eq!(intents.turn.x, 0.0, "inside the dead zone");
    assert_eq!(
        intents.look,
        DVec2::ZERO,
        "the mouse looks only with the right button held"
    );
    input.apply(InputEvent::ButtonDown(
        angioscope::app::input::MouseButton::Right,
    ));
    input.apply(InputEvent::MouseMove(DVec2::new(100.0, 0.0)));
    input.apply(InputEvent::GamepadAxis(GamepadAxis::RightX, 1.0));
    input.apply(InputEvent::KeyDown(Key::Space));
    let (intents, _) = input.frame();
    assert!(intents.look.x > 0.0);
    assert_eq!(intents.turn.x, 1.0);
    assert!(intents.toggle_autopilot);
    let (intents, _) = input.frame();
    assert!(!intents.toggle_autopilot, "a press toggles once");
    assert_eq!(intents.look, DVec2::ZERO, "mouse motion is used once");
    input.apply(InputEvent::KeyUp(Key::W));
    assert_eq!(input.frame().0.motion.z, 0.0);
}

#[test]
fn scripts_parse_and_errors_say_where() {
    let text = "# a flight\n0.0 key_down W\n0.5 mouse_move 10 -4  # look\n1 gamepad_axis left_x 0.5\n\
                1.5 gamepad_button a\n0.2 scroll 2\n2 key_up w\n";
    let script = Script::parse(text, "fly.txt").unwrap();
    assert_eq!(script.events.len(), 7);
    assert!(
        script.events.windows(2).all(|w| w[0].0 <= w[1].0),
        "sorted by time"
    );
    let mut next = 0;
    assert_eq!(script.due(&mut next, 0.3).len(), 2);
    assert_eq!(script.due(&mut next, 0.3).len(), 0);
    assert_eq!(script.due(&mut next, 10.0).len(), 5);
    for (text, line, column, what) in [
        ("0 key_down W\nx key_down W", 2, 1, "time"),
        ("0 key_down Z", 1, 12, "unknown key"),
        ("0 fly", 1, 3, "unknown event"),
        ("-1 key_up W", 1, 1, "negative"),
        ("1 mouse_move 1", 1, 15, "DY"),
        ("1 scroll 1 2", 1, 12, "unexpected"),
        ("1 gamepad_axis left_z 1", 1, 16, "axis"),
    ] {
        let e = Script::parse(text, "s.txt").unwrap_err();
        assert_eq!((e.line, e.column), (line, column), "{text}: {e}");
        assert!(
            e.to_string()
                .starts_with(&format!("s.txt:{line}:{column}:")),
            "{e}"
        );
        assert!(e.message.contains(what), "{text}: {e}");
    }
}

#[test]
fn nearest_wall_matches_the_tube_radius() {
    let scene = common::scene("tube");
    let field = VesselField::new(&scene).unwrap();
    let centre = |k: usize| glam::DVec3::from(scene.branches[0].sections[k].center);
    let n = scene.branches[0].sections.len();
    let axis = (centre(n - 1) - centre(0)).normalize();
    let side = axis.any_orthonormal_vector();
    let mid = centre(n / 2);
    // The tube's truth: A = 9 pi, so its wall is at 3 mm from the axis.
    for offset in [0.0, 1.0, 2.0, 2.9] {
        let d = angioscope::analysis::nearest_wall(&field, mid + side * offset, 40.0).unwrap();
        assert!(
            (d - (3.0 - offset)).abs() < 0.01,
            "at {offset} mm off the axis: {d}"
        );
    }
    assert_eq!(
        angioscope::analysis::nearest_wall(&field, mid + side * 3.5, 40.0),
        None
    );
}

#[test]
fn opening_a_file_says_what_is_wrong_and_moves_a_bad_start_camera() {
    let dir = std::env::temp_dir().join(format!("angioscope-explorer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = Explorer::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/tube.ron"
    )))
    .unwrap();
    assert_eq!(good.scene.name, "tube");
    assert!(good.messages.is_empty(), "{:?}", good.messages);
    let bad = dir.join("bad.ron");
    std::fs::write(&bad, "Scene(format: 1, name: \"x\",\n  field: Field(smoothness: 9, level: 0.5, blend: 0.1),\n  branches: [])\n").unwrap();
    let e = Explorer::load(&bad).err().unwrap();
    assert!(e.contains("bad.ron:2:"), "{e}");
    let missing = Explorer::load(&dir.join("missing.ron")).err().unwrap();
    assert!(missing.contains("missing.ron"), "{missing}");
    // A start camera outside the lumen is moved onto the skeleton, with a message.
    let mut scene = common::scene("tube");
    scene.camera = Some(angioscope::scene::CameraStart {
        position: [20.0, 0.0, 10.0],
        look_at: [20.0, 0.0, 20.0],
    });
    let field = VesselField::new(&scene).unwrap();
    let e = Explorer::new("tube", scene, field).unwrap();
    assert!(e.camera_value > MARGIN);
    assert!(
        e.messages.iter().any(|m| m.contains("outside the lumen")),
        "{:?}",
        e.messages
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_recorder_captures_at_increasing_times_and_refuses_a_flight_too_short() {
    use angioscope::app::{RecordSettings, Recorder};
    use angioscope::record::{OutputKind, PathSample};
    let e = carotid();
    let mut recorder = Recorder::new(RecordSettings {
        kind: OutputKind::Frames,
        size: (64, 36),
        fps: 10.0,
        overlay: false,
        colour_by_area: false,
        folder: std::env::temp_dir(),
    });
    let sample = PathSample {
        frame: 7,
        time: 99.0,
        place: e.place(),
        pose: e.navigator.pose,
    };
    assert_eq!(
        recorder.stop(&e.scene, &e.field, &e.skeleton),
        "not recording"
    );
    recorder.capture(1.0, sample);
    assert!(recorder.live.is_none(), "nothing captured before start");
    recorder.start(5.0);
    for clock in [5.0, 5.0, 5.05, 5.04, 5.08] {
        recorder.capture(clock, sample);
    }
    let live = recorder.live.as_ref().unwrap();
    let times: Vec<f64> = live.samples.iter().map(|s| s.time).collect();
    assert_eq!(
        times.len(),
        3,
        "repeated and earlier clocks dropped: {times:?}"
    );
    assert!(times[0] == 0.0 && (times[1] - 0.05).abs() < 1e-12 && (times[2] - 0.08).abs() < 1e-12);
    let frames: Vec<u64> = live.samples.iter().map(|s| s.frame).collect();
    assert_eq!(frames, [0, 1, 2]);
    // 0.08 s at 10 fps is one frame: too short to render, and no job is queued.
    let message = recorder.stop(&e.scene, &e.field, &e.skeleton);
    assert!(message.contains("too short"), "{message}");
    assert!(recorder.live.is_none() && recorder.jobs.is_empty());
}

/// A still view's refinement takes bands that fit the budget at the measured cost, at least
/// a row and never past the bottom.
#[test]
fn refinement_bands_fit_the_budget() {
    use angioscope::app::refine::band;
    assert_eq!(band(0, 100, 40, 30.0, 0.01), 0..30, "30 ms at 1 ms a row");
    assert_eq!(band(0, 100, 40, 0.001, 0.01), 0..1, "at least a row");
    assert_eq!(
        band(0, 100, 40, 30.0, 0.0),
        0..40,
        "no cost measured: all of it"
    );
    assert_eq!(
        band(0, 100, 40, 30.0, f64::NAN),
        0..40,
        "no cost measured: all of it"
    );
    assert_eq!(
        band(35, 100, 40, 30.0, 0.01),
        35..40,
        "never past the bottom"
    );
    assert_eq!(band(40, 100, 40, 30.0, 0.01), 40..40, "nothing left");
}

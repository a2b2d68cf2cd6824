//! Navigation: random input sequences never take the camera out of the lumen, on every scene;
//! the autopilot flies the whole tour of `tree` inside the lumen with bounded angular velocity
//! and ends where the route ends; routes go through the tree as they should.

use crate::common;

use angioscope::field::VesselField;
use angioscope::field::probes::Probe;
use angioscope::navigation::{
    Autopilot, Intents, MARGIN, Mode, Navigator, Phase, Place, Pose, Route, Skeleton,
    autopilot::MAX_TURN_RATE,
};
use angioscope::scene::Scene;
use glam::{DVec2, DVec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};

struct World {
    name: String,
    field: VesselField,
    skeleton: Skeleton,
    /// Start poses: random lumen points, junctions, open ends, facing random ways.
    starts: Vec<Pose>,
}

fn world(name: &str, scene: Scene) -> World {
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let mut probe = Probe::new(7);
    let unit = |probe: &mut Probe| {
        DVec3::new(
            probe.next_unit() - 0.5,
            probe.next_unit() - 0.5,
            probe.next_unit() - 0.5,
        )
        .normalize_or(DVec3::X)
    };
    let mut points = Vec::new();
    for (i, b) in skeleton.branches.iter().enumerate() {
        let Some(b) = b else { continue };
        // Open ends, and where each branch leaves its parent.
        for s in [0.0, 0.3, b.centerline.length() - 0.3, b.centerline.length()] {
            points.push(skeleton.point(Place { branch: i, s }).unwrap());
        }
    }
    let bounds = field.bounds();
    while points.len() < 60 {
        points.push(probe.next_in(&bounds));
    }
    let starts = points
        .into_iter()
        .filter(|&p| field.value(p) > MARGIN)
        .map(|p| Pose::new(p, unit(&mut probe), DVec3::Z).unwrap())
        .collect::<Vec<_>>();
    assert!(starts.len() >= 8, "{name}: too few start poses");
    World {
        name: name.into(),
        field,
        skeleton,
        starts,
    }
}

fn worlds() -> Vec<World> {
    let mut w: Vec<World> = [
        "tube", "bend", "stenosis", "aneurysm", "ellipse", "crescent", "carotid", "tree",
    ]
    .into_iter()
    .map(|n| world(n, common::scene(n)))
    .collect();
    // A 0.25 mm wall between two parallel lumens, and a hard-union junction.
    w.push(world("crossing", common::crossing(0.0, 0.25)));
    w
}

/// One frame's input: held motion and turn (often full deflection, straight at a wall),
/// mouse look, speed changes, mode switches.
fn frame() -> impl Strategy<Value = (Intents, f64)> {
    let axis = prop_oneof![Just(0.0), Just(1.0), Just(-1.0), -1.0..1.0f64];
    (
        (axis.clone(), axis.clone(), axis.clone()),
        (axis.clone(), axis.clone(), axis),
        (-0.2..0.2f64, -0.2..0.2f64),
        any::<bool>(),
        prop_oneof![8 => Just(0.0), 1 => Just(30.0), 1 => -3.0..3.0f64],
        prop_oneof![20 => Just(0u8), 1 => Just(1), 1 => Just(2), 1 => Just(3), 1 => Just(4)],
        prop_oneof![Just(1.0 / 60.0), Just(0.25), 0.001..0.5f64],
    )
        .prop_map(|(m, t, look, fast, speed_steps, toggle, dt)| {
            (
                Intents {
                    motion: DVec3::new(m.0, m.1, m.2),
                    turn: DVec3::new(t.0, t.1, t.2),
                    look: DVec2::new(look.0, look.1),
                    fast,
                    speed_steps,
                    toggle_autopilot: toggle == 1,
                    reverse: toggle == 2,
                    pick: if toggle == 3 { 1 } else { 0 },
                    recentre: toggle == 4,
                    pause: false,
                },
                dt,
            )
        })
}

#[test]
fn random_input_never_leaves_the_lumen() {
    let worlds = worlds();
    // 3,000 sequences of up to 23 frames, about 330 a scene (it ran 10,000, most of CI's CPU
    // time): the input is mostly held at full deflection, so each sequence drives the camera
    // into a wall, and every scene's junctions, open ends and thin walls are start poses.
    let per_world = 3_000u32.div_ceil(worlds.len() as u32);
    for w in &worlds {
        let mut runner = TestRunner::new(Config {
            cases: per_world,
            failure_persistence: None,
            ..Config::default()
        });
        let strategy = (
            0..w.starts.len(),
            prop::collection::vec(frame(), 1..24),
            any::<bool>(),
        );
        runner
            .run(&strategy, |(start, frames, guided)| {
                let (nav, _) = Navigator::new(&w.field, &w.skeleton, w.starts[start]);
                let mut nav = nav.unwrap();
                if guided {
                    nav.set_mode(Mode::Guided, &w.field, &w.skeleton);
                }
                for (k, (intents, dt)) in frames.iter().enumerate() {
                    nav.step(&w.field, &w.skeleton, intents, *dt);
                    let f = w.field.value(nav.pose.position);
                    prop_assert!(
                        f > MARGIN,
                        "{}: frame {k}: F = {f} at {}",
                        w.name,
                        nav.pose.position
                    );
                    prop_assert!(nav.pose.forward.is_normalized() && nav.pose.up.is_normalized());
                }
                Ok(())
            })
            .unwrap_or_else(|e| panic!("{}: {e}", w.name));
    }
}

#[test]
fn start_outside_the_lumen_moves_to_the_skeleton() {
    let scene = common::scene("tube");
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let outside = Pose::new(DVec3::new(50.0, 50.0, 50.0), DVec3::X, DVec3::Z).unwrap();
    let (nav, message) = Navigator::new(&field, &skeleton, outside);
    let nav = nav.unwrap();
    assert!(field.value(nav.pose.position) > MARGIN);
    assert!(message.unwrap().contains("outside the lumen"));
    let (_, d) = skeleton.nearest(nav.pose.position).unwrap();
    assert!(d < 1e-6, "not on the skeleton: {d} mm off");
}

#[test]
fn tour_of_tree_stays_inside_turns_smoothly_and_ends_at_the_end() {
    tour_stays_inside_turns_smoothly_and_ends_at_the_end("tree");
}

#[test]
fn tour_of_the_reconstructed_vmtk_aorta_stays_inside_the_real_aorta() {
    // The scene `reconstruct` made from vmtk's segmentation of an MR angiogram: the aorta
    // and both iliacs, flown out and back.
    tour_stays_inside_turns_smoothly_and_ends_at_the_end("vmtk-aorta");
}

/// The autopilot's tour of scene `name`: every branch flown to within a millimetre of its
/// end, F > 0 at every frame, turning no faster than the limit, ending at the route's end.
fn tour_stays_inside_turns_smoothly_and_ends_at_the_end(name: &str) {
    let scene = common::scene(name);
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let route = Route::tour(&skeleton).unwrap();
    // Every branch is flown to its end.
    for (i, b) in skeleton.branches.iter().enumerate() {
        let b = b.as_ref().unwrap();
        let reach = route
            .points
            .iter()
            .filter(|p| p.place.branch == i)
            .map(|p| p.place.s)
            .fold(0.0, f64::max);
        assert!(
            reach >= b.centerline.length() - 1.01,
            "{}: reached s = {reach} of {}",
            b.name,
            b.centerline.length()
        );
    }
    assert!(!route.stops.is_empty(), "a tour reverses at branch ends");
    let start = route.at(0.0).unwrap().position;
    let heading = route.heading(0.0, 1.0, 5.0).unwrap();
    let mut pose = Pose::new(start, heading, DVec3::Z).unwrap();
    let mut autopilot = Autopilot::new(route.clone());
    autopilot.speed = 20.0;
    let dt = 1.0 / 30.0;
    let mut frames = 0;
    let mut turned = 0.0f64;
    while autopilot.phase != Phase::Arrived {
        let next = autopilot.step(&pose, dt);
        let f = field.value(next.position);
        assert!(
            f > 0.0,
            "frame {frames}: F = {f} at {} (route distance {})",
            next.position,
            autopilot.distance
        );
        let rate = pose.angle_to(&next).to_degrees() / dt;
        assert!(
            rate <= MAX_TURN_RATE * 1.0001,
            "frame {frames}: turning at {rate} deg/s"
        );
        turned = turned.max(rate);
        pose = next;
        frames += 1;
        assert!(frames < 200_000, "the tour never ends");
    }
    let end = route.at(route.length()).unwrap();
    assert!(
        pose.position.distance(end.position) < 1e-9,
        "ended {} mm from the route's end",
        pose.position.distance(end.position)
    );
    assert!(
        turned > 0.5 * MAX_TURN_RATE,
        "the tour turns around: {turned} deg/s at most"
    );
    // At least the route's length at 20 mm/s.
    assert!(frames as f64 * dt >= route.length() / 20.0);
}

#[test]
fn routes_follow_the_tree() {
    let scene = common::scene("tree");
    let skeleton = Skeleton::new(&scene);
    let name = |i: usize| skeleton.branch(i).unwrap().name.clone();
    let leaf = (0..skeleton.branches.len())
        .find(|&i| name(i) == "L2.1")
        .unwrap();
    let other = (0..skeleton.branches.len())
        .find(|&i| name(i) == "L1.2")
        .unwrap();
    let route = Route::between(
        &skeleton,
        Place {
            branch: other,
            s: 3.0,
        },
        Place {
            branch: leaf,
            s: 5.0,
        },
    )
    .unwrap();
    let mut visited: Vec<usize> = Vec::new();
    for p in &route.points {
        if visited.last() != Some(&p.place.branch) {
            visited.push(p.place.branch);
        }
    }
    let names: Vec<String> = visited.into_iter().map(name).collect();
    // L1 and L2 both leave at the root's end, so the root's part of the route has no length.
    let expected: Vec<&str> = ["L1.2", "L1", "root", "L2", "L2.1"]
        .into_iter()
        .filter(|&n| n != "root" || names.iter().any(|m| m == "root"))
        .collect();
    assert_eq!(names, expected);
    let end = route.at(route.length()).unwrap().place;
    assert_eq!(end.branch, leaf);
    assert!((end.s - 5.0).abs() < 1e-9);
    // Consecutive points are close: the route never jumps.
    for w in route.points.windows(2) {
        assert!(w[0].position.distance(w[1].position) <= 0.25 + 1e-9);
    }
    // Ahead from the root's start takes the larger branch at each bifurcation and ends at a leaf.
    let ahead = Route::ahead(&skeleton, Place { branch: 0, s: 0.0 }, true, None);
    let last = ahead.at(ahead.length()).unwrap().place;
    let b = skeleton.branch(last.branch).unwrap();
    assert!(b.children.is_empty() && (last.s - b.centerline.length()).abs() < 1e-9);
    let (_, options) = Route::options_ahead(&skeleton, Place { branch: 0, s: 0.0 }).unwrap();
    assert!(options.len() >= 2);
    let sizes: Vec<f64> = options
        .iter()
        .map(|o| skeleton.branch(o.unwrap_or(0)).unwrap().size)
        .collect();
    assert!(
        sizes.windows(2).all(|w| w[0] >= w[1]),
        "options largest first: {sizes:?}"
    );
    // Picking the other option takes it.
    let picked = Route::ahead(
        &skeleton,
        Place { branch: 0, s: 0.0 },
        true,
        Some(options[1]),
    );
    assert!(
        picked
            .points
            .iter()
            .any(|p| Some(p.place.branch) == options[1])
    );
}

#[test]
fn switching_modes_keeps_the_camera_and_guided_eases_back() {
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let start = Pose::from_camera(&angioscope::render::Camera::start(&scene).unwrap()).unwrap();
    let (nav, _) = Navigator::new(&field, &skeleton, start);
    let mut nav = nav.unwrap();
    let before = nav.pose.position;
    nav.set_mode(Mode::Autopilot, &field, &skeleton);
    assert_eq!(
        nav.pose.position, before,
        "switching modes moved the camera"
    );
    let idle = Intents::default();
    for _ in 0..60 {
        nav.step(&field, &skeleton, &idle, 1.0 / 30.0);
    }
    let a = nav.autopilot.as_ref().unwrap();
    assert!(
        a.distance > 5.0,
        "the autopilot flew {} mm in 2 s",
        a.distance
    );
    nav.set_mode(Mode::Guided, &field, &skeleton);
    let look = Intents {
        look: DVec2::new(0.5, 0.0),
        ..Intents::default()
    };
    nav.step(&field, &skeleton, &look, 1.0 / 30.0);
    let path = nav
        .autopilot
        .as_ref()
        .unwrap()
        .route
        .heading(nav.autopilot.as_ref().unwrap().distance, 1.0, 5.0)
        .unwrap();
    let off = nav.pose.forward.angle_between(path).to_degrees();
    assert!(
        off > 20.0,
        "looking around turned the view by {off} degrees"
    );
    for _ in 0..90 {
        nav.step(&field, &skeleton, &idle, 1.0 / 30.0);
    }
    let a = nav.autopilot.as_ref().unwrap();
    let path = a.route.heading(a.distance, 1.0, 5.0).unwrap();
    let off = nav.pose.forward.angle_between(path).to_degrees();
    assert!(
        off < 5.0,
        "3 s after letting go the view is {off} degrees off the path"
    );
    let here = nav.pose.position;
    nav.set_mode(Mode::Free, &field, &skeleton);
    assert_eq!(nav.pose.position, here);
}

#[test]
fn a_route_that_ends_outside_the_lumen_is_flown_to_its_last_point_inside() {
    use angioscope::record::{FlightOptions, flight};
    // A tube whose centreline runs 6 mm past its last section: the route's end is outside
    // the lumen, where the autopilot would press against the cap.
    let mut tube = common::tube("tube", DVec3::ZERO, DVec3::Z, 2.0, 1.0, 21);
    tube.centerline[1] = [0.0, 0.0, 26.0];
    let scene = Scene {
        format: 1,
        name: "overlong".into(),
        field: common::crossing(0.2, 1.0).field,
        branches: vec![tube],
        camera: None,
        notes: None,
    };
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let length = skeleton.branches[0].as_ref().unwrap().centerline.length();
    let route = Route::between(
        &skeleton,
        Place { branch: 0, s: 0.0 },
        Place {
            branch: 0,
            s: length,
        },
    )
    .unwrap();
    let end = route.points.last().unwrap().position;
    assert!(
        field.value(end) <= MARGIN,
        "the route's end is outside: F = {}",
        field.value(end)
    );
    let inside = |p: DVec3| field.value(p) > MARGIN;
    let trimmed = route.trimmed(inside);
    let last = trimmed.points.last().unwrap().position;
    assert!(
        inside(last) && last.z > 18.0 && last.z < 24.0,
        "trimmed to {last}"
    );
    assert!(trimmed.length() < route.length());
    let options = FlightOptions {
        speed: 10.0,
        fps: 30.0,
        duration: None,
    };
    let samples = flight(&field, &skeleton, route, &options).unwrap();
    let arrived = samples.last().unwrap().pose.position;
    assert!(
        arrived.distance(last) < 1e-6,
        "arrived at {arrived}, not {last}"
    );
    // The explorer's autopilot, switched on in the lumen, builds its route ahead the same way.
    let start = Pose::new(DVec3::new(0.0, 0.0, 2.0), DVec3::Z, DVec3::X).unwrap();
    let (nav, _) = Navigator::new(&field, &skeleton, start);
    let mut nav = nav.unwrap();
    nav.speed = 10.0;
    nav.set_mode(Mode::Autopilot, &field, &skeleton);
    for _ in 0..90 {
        nav.step(&field, &skeleton, &Intents::default(), 1.0 / 30.0);
    }
    let a = nav.autopilot.as_ref().unwrap();
    assert_eq!(a.phase, Phase::Arrived, "after 3 s at 10 mm/s over 20 mm");
    assert!(
        nav.pose.position.distance(last) < 0.5,
        "the live autopilot stopped at {}, not at {last}",
        nav.pose.position
    );
}

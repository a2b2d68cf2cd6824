//! The hinted march against the exact one (docs/rendering.md, "The hinted march"): the same
//! hits to 1e-3 mm on every committed scene's start camera, the bench poses and random poses
//! in the lumen; one or two evaluations of F for nearly every pixel; every pixel's outcome
//! accounted for; and the limit the hint mesh sets, a wall thinner than its lattice resolves,
//! shown where it is.

use crate::common;
use crate::shared::shared;

use angioscope::field::VesselField;
use angioscope::render::{
    Camera, Frame, Gpu, Marching, Outcome, Renderer, Shot, ViewKind, agreement, bench_poses,
    lumen_poses,
};
use glam::DVec3;

const COMMITTED: [&str; 9] = [
    "tube",
    "bend",
    "stenosis",
    "crescent",
    "ellipse",
    "aneurysm",
    "carotid",
    "tree",
    "vmtk-aorta",
];

fn shot(camera: Camera, hinted: bool, (width, height): (u32, u32)) -> Shot {
    let marching = Marching {
        hinted,
        ..Marching::default()
    };
    Shot::inside(camera, width, height, marching)
}

/// The hinted and the exact frame of each of `cameras` in the committed scene `name`.
fn both_in(name: &str, cameras: &[Camera], size: (u32, u32)) -> Vec<(Frame, Frame)> {
    let s = shared(name);
    both(&s.gpu, &s.renderer(), cameras, size)
}

/// The hinted and the exact frame of each of `cameras`.
fn both(
    gpu: &Gpu,
    renderer: &Renderer,
    cameras: &[Camera],
    size: (u32, u32),
) -> Vec<(Frame, Frame)> {
    cameras
        .iter()
        .map(|&c| {
            (
                renderer.render(gpu, &shot(c, true, size)).unwrap(),
                renderer.render(gpu, &shot(c, false, size)).unwrap(),
            )
        })
        .collect()
}

/// Mean evaluations of F per pixel.
fn mean(evaluations: &[u32]) -> f64 {
    evaluations.iter().map(|&e| f64::from(e)).sum::<f64>() / evaluations.len().max(1) as f64
}

/// Pixels agreeing within 1e-3 mm over all `frames`, and the pixels.
fn agreeing(name: &str, frames: &[(Frame, Frame)]) -> (usize, usize) {
    let mut total = (0, 0);
    for (hinted, exact) in frames {
        let a = agreement(hinted, exact, 1e-3);
        eprintln!(
            "{name}: {}/{} agree, {} nearer, {} farther, worst {:.2e} mm; {:.2} evaluations a \
             pixel hinted, {:.1} exact; outcomes hinted {:.4}, beyond {:.4}, before {:.4}, \
             rejected {:.4}, no hint {:.4}",
            a.agreeing,
            a.pixels,
            a.nearer,
            a.farther,
            a.worst_mm,
            mean(&hinted.evaluations),
            mean(&exact.evaluations),
            hinted.fraction(Outcome::Hinted),
            hinted.fraction(Outcome::Beyond),
            hinted.fraction(Outcome::Before),
            hinted.fraction(Outcome::Rejected),
            hinted.fraction(Outcome::NoHint),
        );
        assert!(
            exact.outcomes.iter().all(|&o| o == Outcome::Exact),
            "{name}: the exact frame has hinted pixels"
        );
        assert!(
            hinted.outcomes.iter().all(|&o| o != Outcome::Exact),
            "{name}: a hinted frame's pixel has no outcome"
        );
        total.0 += a.agreeing;
        total.1 += a.pixels;
    }
    total
}

/// At least 99.9% of the pixels agree, of `(agreeing, pixels)`.
fn assert_most_agree((agreeing, pixels): (usize, usize)) {
    assert!(
        agreeing as f64 >= 0.999 * pixels as f64,
        "{agreeing} of {pixels} pixels agree"
    );
}

/// Every committed scene from its start camera, and carotid's bench poses: at least 99.9% of
/// the pixels (of all of them together) meet the same wall to 1e-3 mm; at most 3 evaluations
/// of F per pixel from each start camera; at the bench poses at most 3, at least 90% of the
/// pixels in one or two, and the 99th percentile at most 20.
#[test]
fn the_hinted_march_meets_the_exact_walls_in_one_or_two_evaluations() {
    let size = (48, 27);
    let mut total = (0, 0);
    for name in COMMITTED {
        let start = Camera::start(&shared(name).scene).unwrap();
        let frames = both_in(name, &[start], size);
        let (a, n) = agreeing(name, &frames);
        total = (total.0 + a, total.1 + n);
        let hinted = &frames[0].0;
        assert!(
            mean(&hinted.evaluations) <= 3.0,
            "{name}: {:.2} evaluations per pixel from the start camera",
            mean(&hinted.evaluations)
        );
    }
    let frames = both_in("carotid", &bench_poses(&shared("carotid").scene), size);
    let (a, n) = agreeing("carotid bench poses", &frames);
    total = (total.0 + a, total.1 + n);
    let mut evaluations: Vec<u32> = frames
        .iter()
        .flat_map(|(h, _)| h.evaluations.iter().copied())
        .collect();
    evaluations.sort_unstable();
    let within_two = evaluations.iter().filter(|&&e| e <= 2).count() as f64;
    let p99 = evaluations[(0.99 * evaluations.len() as f64) as usize];
    eprintln!(
        "bench poses: {:.2} evaluations per pixel, {:.1}% in at most 2, p99 {p99}",
        mean(&evaluations),
        100.0 * within_two / evaluations.len() as f64
    );
    assert!(mean(&evaluations) <= 3.0);
    assert!(within_two >= 0.9 * evaluations.len() as f64);
    assert!(p99 <= 20);
    assert_most_agree(total);
}

/// Random poses in the lumen of carotid, tree and the vmtk aorta (seeded): at least 99.9% of
/// their pixels meet the exact march's wall to 1e-3 mm.
#[test]
fn random_poses_in_the_lumen_agree_with_the_exact_march() {
    let mut total = (0, 0);
    for name in ["carotid", "tree", "vmtk-aorta"] {
        let s = shared(name);
        let poses = lumen_poses(&s.scene, &s.field, 6, 7);
        assert_eq!(poses.len(), 6, "{name}: no poses in the lumen");
        for pose in &poses {
            assert!(s.field.value(pose.position) > 0.0);
        }
        let (a, n) = agreeing(name, &both_in(name, &poses, (32, 18)));
        total = (total.0 + a, total.1 + n);
    }
    assert_most_agree(total);
}

/// The limit of the hint mesh, next to what it does resolve: two parallel lumens (A and C of
/// `common::crossing`, hard union), the camera in A looking across at C. With 0.5 mm of wall
/// between them, more than sqrt(3) lattice cells (0.25 mm), the hinted march stops at A's
/// wall on every pixel, as the exact march does. With 0.24 mm, thinner than the lattice
/// resolves, the mesh has no wall there and hinted rays go on into C and stop at its far
/// wall, on F = 0 but past the first wall: the documented limit (docs/rendering.md). The
/// exact march stops at A's wall at both gaps.
#[test]
fn a_wall_thinner_than_the_lattice_is_the_hint_meshs_limit() {
    for (gap, resolved) in [(0.5, true), (0.24, false)] {
        let scene = common::crossing(0.0, gap);
        let field = VesselField::new(&scene).unwrap();
        let camera = Camera::new(DVec3::new(1.5, 0.0, -8.0), DVec3::new(10.0, 0.0, -8.0));
        let size = (48, 48);
        let gpu = Gpu::headless().unwrap();
        let renderer = Renderer::new(&gpu, &field, &scene).unwrap();
        let frames = both(&gpu, &renderer, &[camera], size);
        let basis = camera.basis().unwrap();
        let beyond = |frame: &Frame| {
            (0..frame.depth.len())
                .filter(|&i| {
                    let t = frame.depth[i];
                    let d = basis.ray(
                        i as u32 % size.0,
                        i as u32 / size.0,
                        size.0,
                        size.1,
                        camera.fov_y,
                    );
                    t >= 0.0 && (camera.position + d * t as f64).x > 3.0 + 0.5 * gap
                })
                .count()
        };
        let (hinted, exact) = &frames[0];
        eprintln!(
            "gap {gap} mm: {} hinted and {} exact rays beyond the wall",
            beyond(hinted),
            beyond(exact)
        );
        assert_eq!(
            beyond(exact),
            0,
            "gap {gap}: the exact march crossed the wall"
        );
        if resolved {
            assert_eq!(
                beyond(hinted),
                0,
                "gap {gap}: a hinted ray crossed the wall"
            );
        } else {
            assert!(
                beyond(hinted) > 0,
                "gap {gap}: the limit is not where docs/rendering.md says it is"
            );
            assert!(field.value(camera.position) > 0.0);
        }
    }
}

/// A frame is the same every time it is drawn (recordings are byte-identical run to run),
/// and so is a frame marched a band of rows at a time.
#[test]
fn hinted_frames_repeat_exactly() {
    let shared = shared("carotid");
    let (gpu, renderer) = (&shared.gpu, shared.renderer());
    let s = shot(bench_poses(&shared.scene)[1], true, (40, 30));
    let first = renderer.render(gpu, &s).unwrap();
    assert_eq!(renderer.render(gpu, &s).unwrap(), first);
    let banded = angioscope::render::Targets::new(gpu, 40, 30);
    for top in (0..30).step_by(8) {
        renderer.draw_rows(gpu, &s, &banded, top..top + 8).unwrap();
    }
    assert_eq!(renderer.read(gpu, &banded).unwrap(), first);
}

/// The overview from the default orbit, hinted, meets the exact overview's walls: rays from
/// outside, front-facing hints.
#[test]
fn the_hinted_overview_meets_the_exact_walls() {
    for name in ["carotid", "vmtk-aorta"] {
        let shared = shared(name);
        let renderer = shared.renderer();
        let orbit = Camera::orbit(&shared.field.bounds(), -60.0, 20.0);
        let overview = |hinted| {
            let mut s = shot(orbit, hinted, (48, 48));
            s.kind = ViewKind::Overview;
            renderer.render(&shared.gpu, &s).unwrap()
        };
        let frames = [(overview(true), overview(false))];
        let walls = frames[0].1.depth.iter().filter(|&&d| d >= 0.0).count();
        assert!(walls > 40, "{name}: {walls} wall pixels");
        let (a, n) = agreeing(&format!("{name} overview"), &frames);
        assert!(a as f64 >= 0.999 * n as f64, "{name}: {a} of {n} agree");
    }
}

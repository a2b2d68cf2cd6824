//! The raymarched views on whatever adapter wgpu finds (lavapipe in CI): every pixel's hit
//! distance against the float64 reference ray cast, a wall thinner than 0.3 mm between two
//! lumens, and the images themselves (not blank, the overview's arrow where the camera is,
//! its route where it is set).

use crate::common;
use crate::reference::{REFERENCE_STEP, reference_hit};
use crate::shared::shared;

use angioscope::field::VesselField;
use angioscope::render::{
    ARROW, Camera, Frame, Gpu, MISS, Marching, ROUTE, Renderer, Shot, Targets, UNFINISHED, ViewKind,
};
use glam::DVec3;
use rayon::prelude::*;

const SIZE: u32 = 64;

fn shot(kind: ViewKind, camera: Camera, field: &VesselField) -> Shot {
    Shot {
        kind,
        camera,
        orbit: Camera::orbit(&field.bounds(), -60.0, 20.0),
        width: SIZE,
        height: SIZE,
        marching: Marching::default(),
    }
}

/// `shot` marched exactly, from the camera: the certified march the reference checks
/// (the hinted march is checked against it in `hinted.rs`).
fn exact_shot(kind: ViewKind, camera: Camera, field: &VesselField) -> Shot {
    let mut s = shot(kind, camera, field);
    s.marching.hinted = false;
    s
}

/// The reference distance of every pixel's ray (`MISS` where F keeps its sign to `far`).
fn reference(field: &VesselField, camera: &Camera, far: f64) -> Vec<f32> {
    let basis = camera.basis().unwrap();
    (0..SIZE * SIZE)
        .into_par_iter()
        .map(|i| {
            let d = basis.ray(i % SIZE, i / SIZE, SIZE, SIZE, camera.fov_y);
            reference_hit(field, camera.position, d, far, REFERENCE_STEP).map_or(MISS, |t| t as f32)
        })
        .collect()
}

/// Per-pixel agreement: the share of pixels within 0.01 mm or 0.1%; the pixels where the
/// GPU saw no wall or a farther one than the CPU found (a skipped wall); the rays that ran out
/// of steps (marked as such, not passed off as misses; they count against the share).
struct Agreement {
    within: f64,
    skipped: usize,
    unfinished: usize,
    worst: f64,
}

fn agreement(gpu: &[f32], cpu: &[f32]) -> Agreement {
    let mut within = 0;
    let mut skipped = 0;
    let mut unfinished = 0;
    let mut worst = 0.0f64;
    for (&g, &c) in gpu.iter().zip(cpu) {
        let tolerance = (0.01f64).max(1e-3 * c as f64);
        let ok = if c < 0.0 {
            g == MISS
        } else {
            g >= 0.0 && ((g - c) as f64).abs() <= tolerance
        };
        if g == UNFINISHED {
            unfinished += 1;
        } else if c >= 0.0 && (g < 0.0 || (g - c) as f64 > tolerance) {
            skipped += 1;
        }
        if c >= 0.0 && g >= 0.0 {
            worst = worst.max(((g - c) as f64).abs());
        }
        within += usize::from(ok);
    }
    Agreement {
        within: within as f64 / gpu.len() as f64,
        skipped,
        unfinished,
        worst,
    }
}

fn check_parity(name: &str, gpu: &Gpu, renderer: &Renderer, field: &VesselField, camera: Camera) {
    let s = exact_shot(ViewKind::Inside, camera, field);
    let frame = renderer.render(gpu, &s).unwrap();
    let cpu = reference(field, &camera, s.marching.far);
    let a = agreement(&frame.depth, &cpu);
    if std::env::var("PARITY_DETAIL").is_ok() {
        for (i, (&g, &c)) in frame.depth.iter().zip(&cpu).enumerate() {
            if (g - c).abs() as f64 > 0.01f64.max(1e-3 * c as f64) {
                eprintln!(
                    "  pixel ({}, {}): gpu {g} cpu {c} evaluations {}",
                    i as u32 % SIZE,
                    i as u32 / SIZE,
                    frame.evaluations[i]
                );
            }
        }
    }
    let evaluations =
        frame.evaluations.iter().map(|&e| e as f64).sum::<f64>() / frame.evaluations.len() as f64;
    eprintln!(
        "{name}: {:.2}% of pixels within 0.01 mm or 0.1%, {} skipped walls, {} unfinished rays, \
         worst {:.2e} mm, {evaluations:.1} evaluations per pixel",
        100.0 * a.within,
        a.skipped,
        a.unfinished,
        a.worst
    );
    assert!(
        cpu.iter().any(|&c| c >= 0.0),
        "{name}: the pose sees no wall"
    );
    assert_eq!(a.skipped, 0, "{name}: the GPU missed walls the CPU found");
    assert!(
        a.within >= 0.995,
        "{name}: only {:.2}% agree",
        100.0 * a.within
    );
}

#[test]
fn ray_parity_phantoms() {
    for (name, position, look_at) in [
        (
            "tube",
            DVec3::new(0.5, -0.8, 6.0),
            DVec3::new(1.0, 0.5, 20.0),
        ),
        (
            "bend",
            DVec3::new(0.0, 0.0, 4.0),
            DVec3::new(0.0, 2.0, 14.0),
        ),
        (
            "stenosis",
            DVec3::new(0.0, 0.0, 18.0),
            DVec3::new(0.0, 0.0, 30.0),
        ),
        (
            "crescent",
            DVec3::new(0.0, 0.0, 6.0),
            DVec3::new(1.0, 0.0, 20.0),
        ),
    ] {
        let s = shared(name);
        check_parity(
            name,
            &s.gpu,
            &s.renderer(),
            &s.field,
            Camera::new(position, look_at),
        );
    }
}

#[test]
fn ray_parity_carotid_and_tree() {
    let carotid = shared("carotid");
    let start = Camera::start(&carotid.scene).unwrap();
    let renderer = carotid.renderer();
    check_parity(
        "carotid (start)",
        &carotid.gpu,
        &renderer,
        &carotid.field,
        start,
    );
    let tree = shared("tree");
    let first = &tree.scene.branches[0].sections[4];
    let c = DVec3::from(first.center);
    let t = DVec3::from(first.tangent);
    let camera = Camera::new(c, c + t * 10.0 + DVec3::X * 3.0);
    check_parity("tree", &tree.gpu, &tree.renderer(), &tree.field, camera);
}

/// The overview from the default orbit against the float64 reference, on every committed
/// scene, including the vmtk aorta 200 mm from the origin: the rays enter the grid from
/// outside, where float32 places a ray's entry point on either side of the grid's face. The
/// reference steps only inside the field's bounds (F = -h beyond them).
#[test]
fn overview_parity_on_every_scene() {
    for name in ["tube", "stenosis", "carotid", "tree", "vmtk-aorta"] {
        let shared = shared(name);
        let (gpu, field, renderer) = (&shared.gpu, &shared.field, shared.renderer());
        let orbit = Camera::orbit(&field.bounds(), -60.0, 20.0);
        let s = exact_shot(ViewKind::Overview, orbit, field);
        let frame = renderer.render(gpu, &s).unwrap();
        let bounds = field.bounds();
        let basis = orbit.basis().unwrap();
        let cpu: Vec<f32> = (0..SIZE * SIZE)
            .into_par_iter()
            .map(|i| {
                let d = basis.ray(i % SIZE, i / SIZE, SIZE, SIZE, orbit.fov_y);
                let (lo, hi) = (
                    (bounds.min - orbit.position) / d,
                    (bounds.max - orbit.position) / d,
                );
                let near = lo.min(hi).max_element().max(0.0);
                let far = lo.max(hi).min_element();
                if near >= far {
                    return MISS;
                }
                let o = orbit.position + d * near;
                reference_hit(field, o, d, far - near, REFERENCE_STEP)
                    .map_or(MISS, |t| (t + near) as f32)
            })
            .collect();
        let a = agreement(&frame.depth, &cpu);
        let walls = cpu.iter().filter(|&&c| c >= 0.0).count();
        eprintln!(
            "{name} overview: {walls} wall pixels, {:.2}% within 0.01 mm or 0.1%, {} missed, {} \
             unfinished",
            100.0 * a.within,
            a.skipped,
            a.unfinished
        );
        assert!(
            walls > 100,
            "{name}: the overview shows {walls} wall pixels"
        );
        assert_eq!(
            a.skipped, 0,
            "{name}: the overview missed walls the CPU found"
        );
        assert!(
            a.within >= 0.995,
            "{name}: only {:.2}% agree",
            100.0 * a.within
        );
    }
}

/// Two parallel lumens (A and C of `common::crossing`) whose walls are 0.25 mm apart, hard
/// union: from inside A, looking across at C, every ray of the exact march must stop at A's
/// wall (the hinted march's limit is this wall: `hinted.rs`).
#[test]
fn thin_wall_is_never_crossed() {
    let gap = 0.25;
    let scene = common::crossing(0.0, gap);
    let field = VesselField::new(&scene).unwrap();
    let mid = DVec3::new(3.0 + 0.5 * gap, 0.0, -8.0);
    assert!(
        field.value(mid) < 0.0,
        "the premise: a wall between the lumens"
    );
    let x = |f: &dyn Fn(f64) -> bool| {
        (0..2000)
            .map(|i| 2.5 + 1e-3 * i as f64)
            .filter(|&x| f(x))
            .count()
    };
    let wall = x(&|x| field.value(DVec3::new(x, 0.0, -8.0)) <= 0.0) as f64 * 1e-3;
    eprintln!("wall thickness on the line between the axes: {wall:.3} mm");
    assert!(wall > 0.0 && wall < 0.3);
    let camera = Camera::new(DVec3::new(1.5, 0.0, -8.0), DVec3::new(10.0, 0.0, -8.0));
    let gpu = Gpu::headless().unwrap();
    let renderer = Renderer::new(&gpu, &field, &scene).unwrap();
    check_parity("thin wall", &gpu, &renderer, &field, camera);
    let frame = renderer
        .render(&gpu, &exact_shot(ViewKind::Inside, camera, &field))
        .unwrap();
    let basis = camera.basis().unwrap();
    for (i, &t) in frame.depth.iter().enumerate() {
        let d = basis.ray(i as u32 % SIZE, i as u32 / SIZE, SIZE, SIZE, camera.fov_y);
        let hit = camera.position + d * t as f64;
        assert!(
            t >= 0.0 && hit.x < 3.0 + 0.5 * gap,
            "pixel {i}: the ray reached x = {:.3}, beyond the wall",
            hit.x
        );
    }
}

fn distinct_colours(frame: &Frame) -> usize {
    let mut colours: Vec<&[u8]> = frame.rgba.chunks(4).collect();
    colours.sort();
    colours.dedup();
    colours.len()
}

#[test]
fn images_are_not_blank_and_the_overview_shows_the_camera() {
    let shared = shared("carotid");
    let (gpu, field, renderer) = (&shared.gpu, &shared.field, shared.renderer());
    let camera = Camera::start(&shared.scene).unwrap();
    let inside = renderer
        .render(gpu, &shot(ViewKind::Inside, camera, field))
        .unwrap();
    let hits = inside.depth.iter().filter(|&&d| d >= 0.0).count();
    assert!(hits as f64 > 0.9 * inside.depth.len() as f64);
    // Marched a band of rows at a time, as the explorer refines a still view, the frame is
    // the same, pixel for pixel.
    let banded = Targets::new(gpu, SIZE, SIZE);
    let still = shot(ViewKind::Inside, camera, field);
    for top in (0..SIZE).step_by(7) {
        renderer
            .draw_rows(gpu, &still, &banded, top..top + 7)
            .unwrap();
    }
    assert_eq!(
        renderer.read(gpu, &banded).unwrap(),
        inside,
        "banded frame differs"
    );
    assert!(
        distinct_colours(&inside) > 200,
        "the inside view is nearly uniform"
    );
    let overview_shot = shot(ViewKind::Overview, camera, field);
    let overview = renderer.render(gpu, &overview_shot).unwrap();
    assert!(
        distinct_colours(&overview) > 50,
        "the overview is nearly uniform"
    );
    let walls = overview.depth.iter().filter(|&&d| d >= 0.0).count();
    assert!(walls > 20, "the overview shows no vessel");
    let arrow: Vec<u8> = ARROW[..3]
        .iter()
        .map(|c| (c * 255.0).round() as u8)
        .collect();
    let is_arrow = |x: i64, y: i64| {
        (0..SIZE as i64).contains(&x) && (0..SIZE as i64).contains(&y) && {
            let i = 4 * (y as usize * SIZE as usize + x as usize);
            overview.rgba[i..i + 3]
                .iter()
                .zip(&arrow)
                .all(|(a, b)| a.abs_diff(*b) <= 2)
        }
    };
    let basis = overview_shot.orbit.basis().unwrap();
    let (px, py) = basis
        .project(
            overview_shot.orbit.position,
            camera.position,
            SIZE,
            SIZE,
            overview_shot.orbit.fov_y,
        )
        .unwrap();
    let near = (-2..=2)
        .flat_map(|dy| (-2..=2).map(move |dx| (dx, dy)))
        .filter(|(dx, dy)| is_arrow(px as i64 + dx, py as i64 + dy))
        .count();
    let anywhere = (0..SIZE as i64)
        .flat_map(|y| (0..SIZE as i64).map(move |x| (x, y)))
        .filter(|&(x, y)| is_arrow(x, y))
        .count();
    eprintln!("arrow pixels: {near} around the camera at ({px:.1}, {py:.1}), {anywhere} in all");
    assert!(near > 0, "no arrow pixel around the camera's projection");
    assert!(anywhere < 200, "the arrow colour is everywhere");

    // The explorer's inset: the march drawn once, the lines redrawn over a copy of it, is
    // the same image as drawing both at once; and a camera that moved moves the arrow.
    let base = Targets::new(gpu, SIZE, SIZE);
    let shown = Targets::new(gpu, SIZE, SIZE);
    renderer.draw_march(gpu, &overview_shot, &base).unwrap();
    renderer
        .redraw_lines(gpu, &overview_shot, &base, &shown)
        .unwrap();
    assert_eq!(renderer.read(gpu, &shown).unwrap().rgba, overview.rgba);
    let mut moved = overview_shot;
    moved.camera.position += DVec3::new(0.0, 0.0, 20.0);
    moved.camera.look_at += DVec3::new(0.0, 0.0, 20.0);
    renderer.redraw_lines(gpu, &moved, &base, &shown).unwrap();
    assert_eq!(
        renderer.read(gpu, &shown).unwrap().rgba,
        renderer.render(gpu, &moved).unwrap().rgba
    );
    assert_ne!(renderer.read(gpu, &shown).unwrap().rgba, overview.rgba);
    let small = Targets::new(gpu, SIZE / 2, SIZE);
    assert!(renderer.redraw_lines(gpu, &moved, &base, &small).is_err());
}

/// The route over the overview, in its colour where it is set; its buffer grows for a long
/// route, and an empty route leaves the overview as it was before any.
#[test]
fn the_overview_draws_the_route_it_is_given() {
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let gpu = Gpu::headless().unwrap();
    let mut renderer = Renderer::new(&gpu, &field, &scene).unwrap();
    let overview_shot = shot(ViewKind::Overview, Camera::start(&scene).unwrap(), &field);
    let before = renderer.render(&gpu, &overview_shot).unwrap();
    let route: Vec<u8> = ROUTE[..3]
        .iter()
        .map(|c| (c * 255.0).round() as u8)
        .collect();
    let route_pixels = |frame: &Frame| {
        frame
            .rgba
            .chunks(4)
            .filter(|p| p[..3].iter().zip(&route).all(|(a, b)| a.abs_diff(*b) <= 2))
            .count()
    };
    assert_eq!(route_pixels(&before), 0);
    // Along the first branch's centreline, 21 points, then 4,000: more segments than the
    // skeleton and the arrow take.
    let centreline: Vec<DVec3> = scene.branches[0]
        .centerline
        .iter()
        .map(|&p| DVec3::from(p))
        .collect();
    let points: Vec<DVec3> = (0..4000)
        .map(|i| {
            let x = i as f64 / 3999.0 * (centreline.len() - 1) as f64;
            let k = (x as usize).min(centreline.len() - 2);
            centreline[k].lerp(centreline[k + 1], x - k as f64)
        })
        .collect();
    let few: Vec<DVec3> = points.iter().copied().step_by(3999 / 20).collect();
    for route in [few, points] {
        renderer.set_route(&gpu, &route);
        let frame = renderer.render(&gpu, &overview_shot).unwrap();
        let n = route.len();
        eprintln!("route of {n} points: {} pixels", route_pixels(&frame));
        assert!(
            route_pixels(&frame) > 5,
            "the route of {n} points is not drawn"
        );
    }
    renderer.set_route(&gpu, &[]);
    assert_eq!(renderer.render(&gpu, &overview_shot).unwrap(), before);
}

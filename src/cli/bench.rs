//! `angioscope bench FILE [--size WxH] [--frames N] [--march hinted|exact] [--exact-frames N]
//! [--naive-frames N] [--parity N] [--record] [--json]`: GPU frame times of the inside view at a fixed set
//! of poses, hinted (or exact) against the exact march and, when asked, the unaccelerated one
//! in the same run, their pixels compared, the hint mesh's build, and the cost of a second set
//! of poses (the start camera, across every bifurcation), and with `--parity N` the pixels of
//! N random poses in the lumen hinted against exact; with `--record`, frames of a
//! recording (the inside view, the overlay, the read back and the PNG encoding) against the
//! inside view alone at the same poses, in one run.

use std::path::PathBuf;
use std::time::Instant;

use angioscope::analysis::area::branch_centerline;
use angioscope::analysis::median;
use angioscope::field::VesselField;
use angioscope::field::probes::near_wall_points;
use angioscope::navigation::Skeleton;
use angioscope::record::{
    FlightOptions, PathSample, RecordOptions, RecordScene, RouteSpec, flight, record,
};
use angioscope::render::accel::{Acceleration, MIXED, bake};
use angioscope::render::{
    Camera, FieldEvaluator, Frame, Gpu, Marching, Outcome, PackedField, Renderer, Shot, Targets,
    UNFINISHED, WallColour, agreement, bench_poses, lumen_poses,
};
use angioscope::scene::Scene;
use anyhow::{Result, ensure};

use super::render::MarchArg;
use glam::{DVec3, IVec3};
use indicatif::ProgressBar;
use rayon::prelude::*;

#[derive(clap::Args)]
pub struct Args {
    /// Scene file (.ron).
    file: PathBuf,
    /// Image size in pixels.
    #[arg(long, value_name = "WxH", value_parser = super::parse::parse_size, default_value = "640x360")]
    size: (u32, u32),
    /// Frames to time with --march (the poses repeat in turn).
    #[arg(long, default_value_t = 12)]
    frames: usize,
    /// How the timed frames are marched, as `render --march`.
    #[arg(long, value_enum, default_value = "hinted")]
    march: MarchArg,
    /// Frames of the exact march to time as the baseline (the poses in turn; their pixels
    /// are compared with the hinted frames'); 0 skips it. Ignored with --march exact.
    #[arg(long, default_value_t = 4)]
    exact_frames: usize,
    /// Unaccelerated frames to time (they are slow: every section at every step); 0 skips
    /// the baseline.
    #[arg(long, default_value_t = 0)]
    naive_frames: usize,
    /// Also render N random poses in the lumen (seed 1) both hinted and exact at --size, and
    /// report how their pixels agree.
    #[arg(long, value_name = "N", default_value_t = 0)]
    parity: usize,
    /// Time recording frames instead: the first --frames frames of the scene's tour at 30 fps,
    /// 1 s apart, recorded with the overlay to PNG, against the inside view alone.
    #[arg(long)]
    record: bool,
    /// Print the figures as JSON.
    #[arg(long)]
    json: bool,
}

/// Median, min and max of `ms`.
fn summary(ms: &mut [f64]) -> serde_json::Value {
    ms.sort_by(f64::total_cmp);
    let n = ms.len();
    let median = if n % 2 == 1 {
        ms[n / 2]
    } else {
        0.5 * (ms[n / 2 - 1] + ms[n / 2])
    };
    serde_json::json!({ "median": median, "min": ms[0], "max": ms[n - 1] })
}

/// `summary(..)[key]` as a number (NaN when absent), for printing with a precision.
fn at(summary: &serde_json::Value, key: &str) -> f64 {
    summary[key].as_f64().unwrap_or(f64::NAN)
}

struct Timing {
    ms: Vec<f64>,
    evaluations: f64,
    /// Of the evaluations, those of F with its gradient, per pixel.
    gradients: f64,
    /// The fraction of the pixels of each outcome, over all frames.
    outcomes: Vec<(Outcome, f64)>,
    unfinished: f64,
    /// Acceleration cells looked up per pixel.
    cells: f64,
    /// Each pose's frame (the same every time it is drawn).
    per_pose: Vec<Frame>,
}

impl Timing {
    /// Each pose's evaluations per pixel.
    fn pose_evaluations(&self) -> impl Iterator<Item = &[u32]> {
        self.per_pose.iter().map(|f| f.evaluations.as_slice())
    }

    /// Evaluations per pixel in value-equivalents: one of F with its gradient counts
    /// `grad_ratio`.
    fn value_equivalent(&self, grad_ratio: f64) -> f64 {
        self.evaluations + (grad_ratio - 1.0) * self.gradients
    }
}

/// The median over mixed cells near the wall (F above -0.3 somewhere in them) of a cell's
/// bound L over the largest |grad F| sampled in it (4 x 4 x 4 points, corners included): how
/// far the certified steps are from the field's own slope. Every 7th such cell is sampled.
fn bound_ratio(field: &VesselField, accel: &Acceleration) -> Option<f64> {
    let dims = accel.dims;
    let mut ratios: Vec<f64> = (0..accel.cells.len())
        .into_par_iter()
        .filter(|&c| accel.cells[c].side == MIXED && c % 7 == 0)
        .filter_map(|c| {
            let c = c as i32;
            let index = IVec3::new(c % dims.x, (c / dims.x) % dims.y, c / (dims.x * dims.y));
            let lo = accel.origin + index.as_dvec3() * accel.cell;
            let (mut slope, mut high) = (0.0f64, f64::NEG_INFINITY);
            for k in 0..64 {
                let at = DVec3::new((k % 4) as f64, ((k / 4) % 4) as f64, (k / 16) as f64);
                let (f, grad) = field.value_grad(lo + at / 3.0 * accel.cell);
                slope = slope.max(grad.length());
                high = high.max(f);
            }
            (high > -0.3 && slope > 0.0)
                .then(|| f64::from(accel.cells[c as usize].lipschitz) / slope)
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    ratios.get(ratios.len() / 2).copied()
}

/// The cost of F with its gradient over F alone on the GPU, from the compute evaluator's times
/// at 200,000 points within 0.5 mm of the wall (each the median of three runs): what one
/// value-and-gradient evaluation counts as in value-equivalents.
fn gradient_cost_ratio(gpu: &Gpu, field: &VesselField) -> Result<f64> {
    let evaluator = FieldEvaluator::new(gpu, PackedField::new(field));
    let points = near_wall_points(field, 200_000, 0.5, 1);
    let time = |grad: bool| -> Result<f64> {
        let mut ms = Vec::new();
        for _ in 0..3 {
            let start = Instant::now();
            if grad {
                evaluator.evaluate_grad(gpu, &points)?;
            } else {
                evaluator.evaluate(gpu, &points)?;
            }
            ms.push(start.elapsed().as_secs_f64());
        }
        Ok(median(ms).unwrap_or(f64::NAN))
    };
    time(false)?;
    let value = time(false)?;
    let with_grad = time(true)?;
    eprintln!(
        "F at {} points near the wall: {:.0} ms, with its gradient {:.0} ms",
        points.len(),
        value * 1e3,
        with_grad * 1e3
    );
    Ok(with_grad / value)
}

/// How the evaluations of F per pixel are spread: the mean, the fraction of pixels done in at
/// most two (the floor a hint aims at) and the 99th percentile.
fn spread(evaluations: &[u32]) -> serde_json::Value {
    let mut sorted = evaluations.to_vec();
    sorted.sort_unstable();
    let n = sorted.len().max(1) as f64;
    let mean = sorted.iter().map(|&e| f64::from(e)).sum::<f64>() / n;
    let within_two = sorted.iter().filter(|&&e| e <= 2).count() as f64 / n;
    let p99 = sorted
        .get(((0.99 * n).ceil() as usize).saturating_sub(1))
        .copied()
        .unwrap_or(0);
    serde_json::json!({ "mean": mean, "within_two": within_two, "p99": p99 })
}

fn time_frames(
    gpu: &Gpu,
    renderer: &Renderer,
    shots: &[Shot],
    frames: usize,
    progress: &ProgressBar,
) -> Result<Timing> {
    let targets = Targets::new(gpu, shots[0].width, shots[0].height);
    let mut ms = Vec::with_capacity(frames);
    let mut evaluations = 0.0;
    let mut gradients = 0.0;
    let mut outcomes = vec![0.0; Outcome::ALL.len()];
    let mut unfinished = 0.0;
    let mut cells = 0.0;
    let mut per_pose = Vec::with_capacity(shots.len());
    for i in 0..frames {
        let shot = &shots[i % shots.len()];
        let start = Instant::now();
        renderer.draw(gpu, shot, &targets)?;
        gpu.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| anyhow::anyhow!("the GPU did not finish: {e}"))?;
        ms.push(start.elapsed().as_secs_f64() * 1e3);
        let frame: Frame = renderer.read(gpu, &targets)?;
        let pixels = frame.depth.len() as f64;
        evaluations += frame.evaluations.iter().map(|&e| e as f64).sum::<f64>() / pixels;
        gradients += frame.gradients.iter().map(|&e| e as f64).sum::<f64>() / pixels;
        for (share, &outcome) in outcomes.iter_mut().zip(&Outcome::ALL) {
            *share += frame.fraction(outcome);
        }
        unfinished += frame.depth.iter().filter(|&&d| d == UNFINISHED).count() as f64 / pixels;
        cells += frame.cells.iter().map(|&c| f64::from(c)).sum::<f64>() / pixels;
        if i < shots.len() {
            per_pose.push(frame);
        }
        progress.inc(1);
    }
    let n = frames as f64;
    Ok(Timing {
        ms,
        evaluations: evaluations / n,
        gradients: gradients / n,
        outcomes: Outcome::ALL
            .iter()
            .zip(outcomes)
            .map(|(&o, share)| (o, share / n))
            .collect(),
        unfinished: unfinished / frames as f64,
        cells: cells / frames as f64,
        per_pose,
    })
}

/// `--record`: seconds per recording frame (from the progress callback's times, the first
/// frame, which waits for the set-up, left out) and per inside view alone, same poses.
fn bench_recording(args: &Args) -> Result<()> {
    ensure!(args.frames >= 2, "--record needs --frames of at least 2");
    let gpu = Gpu::headless()?;
    let (scene, field) = super::open(Some(&args.file))?;
    let skeleton = Skeleton::new(&scene);
    let route = RouteSpec::Tour
        .route(&skeleton)
        .map_err(anyhow::Error::msg)?;
    let options = FlightOptions {
        speed: 10.0,
        fps: 30.0,
        duration: None,
    };
    let flown = flight(&field, &skeleton, route, &options).map_err(anyhow::Error::msg)?;
    let samples: Vec<PathSample> = flown
        .iter()
        .step_by(30)
        .take(args.frames + 1)
        .copied()
        .collect();
    let (width, height) = args.size;
    let progress = ProgressBar::new(2 * samples.len() as u64);
    let dir = std::env::temp_dir().join(format!("angioscope-bench-{}", std::process::id()));
    let mut stamps = Vec::new();
    let recorded = record(
        &gpu,
        &RecordScene {
            scene: &scene,
            field: &field,
            skeleton: &skeleton,
        },
        &samples,
        &RecordOptions {
            width,
            height,
            fps: 30.0,
            overlay: true,
            wall_colour: WallColour::Plain,
            hinted: args.march.hinted(),
        },
        &dir,
        &mut |_, _| {
            stamps.push(Instant::now());
            progress.inc(1);
            true
        },
    );
    // The frames were only timed: removing them may fail without consequence.
    let _ = std::fs::remove_dir_all(&dir);
    recorded?;
    let mut recording_ms: Vec<f64> = stamps
        .windows(2)
        .map(|w| (w[1] - w[0]).as_secs_f64() * 1e3)
        .collect();
    let renderer = Renderer::new(&gpu, &field, &scene)?;
    let shots: Vec<Shot> = samples[1..]
        .iter()
        .map(|s| {
            let marching = Marching {
                hinted: args.march.hinted(),
                ..Marching::default()
            };
            Shot::inside(s.pose.camera(), width, height, marching)
        })
        .collect();
    progress.inc(1);
    let mut inside = time_frames(&gpu, &renderer, &shots, shots.len(), &progress)?;
    progress.finish_and_clear();
    let recording = summary(&mut recording_ms);
    let view = summary(&mut inside.ms);
    let median = |v: &serde_json::Value| at(v, "median");
    let report = serde_json::json!({
        "adapter": gpu.name(),
        "size": [width, height],
        "frames": shots.len(),
        "recording_ms": recording,
        "recording_fps": 1e3 / median(&recording),
        "inside_view_ms": view,
        "ratio": median(&recording) / median(&view),
    });
    if args.json {
        println!("{report}");
        return Ok(());
    }
    println!(
        "{} on {}, {width}x{height}, {} frames of the tour",
        args.file.display(),
        gpu.name(),
        shots.len()
    );
    println!(
        "recording frame (inside view, overlay, read back, PNG): median {:.1} ms (min {:.1}, \
         max {:.1}): {:.3} frames/s",
        median(&recording),
        at(&recording, "min"),
        at(&recording, "max"),
        1e3 / median(&recording)
    );
    println!(
        "inside view alone, same poses: median {:.1} ms (min {:.1}, max {:.1}); recording / \
         view {:.2}",
        median(&view),
        at(&view, "min"),
        at(&view, "max"),
        median(&recording) / median(&view)
    );
    Ok(())
}

/// The second set of poses, views a user lingers on: the scene's start camera, and at every
/// bifurcation a camera on the parent's centreline 8 mm before the child's first point,
/// looking across the bifurcation at the child's centreline 5 mm in. Each is labelled.
fn views(scene: &Scene) -> Vec<(String, Camera)> {
    let mut views: Vec<(String, Camera)> = Camera::start(scene)
        .map(|c| ("start camera".to_string(), c))
        .into_iter()
        .collect();
    for (b, branch) in scene.branches.iter().enumerate() {
        let Some(parent) = branch.parent else {
            continue;
        };
        let (Ok(line), Ok(child)) = (
            branch_centerline(scene, parent),
            branch_centerline(scene, b),
        ) else {
            continue;
        };
        let (s, _) = line.nearest(child.point(0.0));
        let target = child.point(5f64.min(0.5 * child.length()));
        let camera = Camera::new(line.point((s - 8.0).max(0.0)), target);
        if camera.basis().is_some() {
            let name = if branch.name.is_empty() {
                format!("branch {b}")
            } else {
                branch.name.clone()
            };
            views.push((format!("across the bifurcation into {name}"), camera));
        }
    }
    views
}

/// `poses` rendered hinted and exact at `size`: how their pixels agree (hits within 1e-3
/// mm), summed over the poses, with the hinted frames' evaluations and outcomes; null for no
/// poses.
fn random_parity(
    gpu: &Gpu,
    renderer: &Renderer,
    poses: &[Camera],
    (width, height): (u32, u32),
    progress: &ProgressBar,
) -> Result<serde_json::Value> {
    if poses.is_empty() {
        return Ok(serde_json::Value::Null);
    }
    let shot = |camera: Camera, hinted: bool| {
        let marching = Marching {
            hinted,
            ..Marching::default()
        };
        Shot::inside(camera, width, height, marching)
    };
    let hinted: Vec<Shot> = poses.iter().map(|&c| shot(c, true)).collect();
    let exact: Vec<Shot> = poses.iter().map(|&c| shot(c, false)).collect();
    let fast = time_frames(gpu, renderer, &hinted, hinted.len(), progress)?;
    let slow = time_frames(gpu, renderer, &exact, exact.len(), progress)?;
    let per_pose: Vec<_> = fast
        .per_pose
        .iter()
        .zip(&slow.per_pose)
        .map(|(f, e)| agreement(f, e, 1e-3))
        .collect();
    let sum =
        |f: fn(&angioscope::render::Agreement) -> usize| per_pose.iter().map(f).sum::<usize>();
    let pixels = sum(|a| a.pixels);
    Ok(serde_json::json!({
        "poses": poses.len(),
        "pixels": pixels,
        "agreeing_fraction": sum(|a| a.agreeing) as f64 / pixels.max(1) as f64,
        "nearer": sum(|a| a.nearer),
        "farther": sum(|a| a.farther),
        "worst_mm": per_pose.iter().map(|a| a.worst_mm).fold(0.0, f64::max),
        "evals_per_pixel": fast.evaluations,
        "exact_evals_per_pixel": slow.evaluations,
        "outcomes": outcome_json(&fast),
    }))
}

/// The counted work of one evaluation of F ([`VesselField::work`], the float64 path with its
/// support-box index) at the walls `frames` met from `cameras` (every 7th pixel with a hit),
/// and the candidates the GPU's lists offer there (the acceleration grid's cell lists).
fn work_at_hits(
    field: &VesselField,
    accel: &Acceleration,
    cameras: &[Camera],
    frames: &[Frame],
) -> serde_json::Value {
    let hits: Vec<DVec3> = cameras
        .iter()
        .zip(frames)
        .filter_map(|(camera, frame)| Some((camera, camera.basis()?, frame)))
        .flat_map(|(camera, basis, frame)| {
            (0..frame.depth.len())
                .step_by(7)
                .filter(|&i| frame.depth[i] >= 0.0)
                .map(move |i| {
                    let (x, y) = (i as u32 % frame.width, i as u32 / frame.width);
                    let d = basis.ray(x, y, frame.width, frame.height, camera.fov_y);
                    camera.position + d * f64::from(frame.depth[i])
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let n = hits.len().max(1) as f64;
    let mean = |f: &dyn Fn(&angioscope::field::EvalWork) -> usize| {
        hits.iter().map(|&p| f(&field.work(p)) as f64).sum::<f64>() / n
    };
    let gpu_candidates = hits
        .iter()
        .map(|&p| {
            let c = ((p - accel.origin) / accel.cell).floor().as_ivec3();
            let inside = c.cmpge(IVec3::ZERO).all() && c.cmplt(accel.dims).all();
            if !inside {
                return 0.0;
            }
            let k = (c.x + accel.dims.x * (c.y + accel.dims.y * c.z)) as usize;
            f64::from(accel.cell_starts[k + 1] - accel.cell_starts[k])
        })
        .sum::<f64>()
        / n;
    serde_json::json!({
        "points": hits.len(),
        "candidates": mean(&|w| w.candidates),
        "gpu_candidates": gpu_candidates,
        "active_sections": mean(&|w| w.active_sections),
        "edges": mean(&|w| w.section.edges),
        "edges_in_window": mean(&|w| w.section.edges_in_window),
        "quadrature_pieces": mean(&|w| w.section.quadrature_pieces),
        "flops": mean(&|w| w.flops()),
    })
}

/// `timing`'s outcome fractions as a JSON object keyed by [`Outcome::name`].
fn outcome_json(timing: &Timing) -> serde_json::Value {
    timing
        .outcomes
        .iter()
        .map(|(o, share)| (o.name().to_string(), serde_json::json!(share)))
        .collect::<serde_json::Map<_, _>>()
        .into()
}

pub fn run(args: Args) -> Result<()> {
    if args.record {
        return bench_recording(&args);
    }
    ensure!(args.frames >= 1, "--frames must be at least 1");
    let gpu = Gpu::headless()?;
    let start = Instant::now();
    let (scene, field) = super::open(Some(&args.file))?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let renderer = Renderer::new(&gpu, &field, &scene)?;
    let renderer_ms = start.elapsed().as_secs_f64() * 1e3 - load_ms;
    let cameras = bench_poses(&scene);
    ensure!(
        !cameras.is_empty(),
        "the scene has no branch with a centreline to place cameras on"
    );
    let (width, height) = args.size;
    let hinted = args.march.hinted();
    let shot = |camera: Camera, hinted: bool, accelerated: bool| {
        let marching = Marching {
            hinted,
            accelerated,
            ..Marching::default()
        };
        Shot::inside(camera, width, height, marching)
    };
    renderer.render(&gpu, &shot(cameras[0], hinted, true))?;
    let first_frame_ms = start.elapsed().as_secs_f64() * 1e3;
    let second_views = views(&scene);
    let exact_frames = if hinted { args.exact_frames } else { 0 };
    let random = lumen_poses(&scene, &field, args.parity, 1);
    let progress = ProgressBar::new(
        (args.frames + exact_frames + args.naive_frames + second_views.len() + 2 * random.len())
            as u64,
    );
    let timed: Vec<Shot> = cameras.iter().map(|&c| shot(c, hinted, true)).collect();
    let exact: Vec<Shot> = cameras.iter().map(|&c| shot(c, false, true)).collect();
    let naive: Vec<Shot> = cameras.iter().map(|&c| shot(c, false, false)).collect();
    let mut fast = time_frames(&gpu, &renderer, &timed, args.frames, &progress)?;
    let baseline = |shots: &[Shot], frames: usize| -> Result<Option<Timing>> {
        (frames > 0)
            .then(|| time_frames(&gpu, &renderer, shots, frames, &progress))
            .transpose()
    };
    let exact = baseline(&exact, exact_frames)?;
    let slow = baseline(&naive, args.naive_frames)?;
    let second: Vec<(String, Shot)> = second_views
        .into_iter()
        .map(|(label, c)| (label, shot(c, hinted, true)))
        .collect();
    let mut second_report = Vec::with_capacity(second.len());
    for (label, s) in &second {
        let timed = time_frames(&gpu, &renderer, std::slice::from_ref(s), 1, &progress)?;
        second_report.push(serde_json::json!({
            "pose": label,
            "ms": timed.ms[0],
            "evals": spread(&timed.per_pose[0].evaluations),
            "cells_per_pixel": timed.cells,
            "unfinished_fraction": timed.unfinished,
            "outcomes": outcome_json(&timed),
        }));
    }
    let random_parity = random_parity(&gpu, &renderer, &random, (width, height), &progress)?;
    progress.finish_and_clear();
    let grad_ratio = gradient_cost_ratio(&gpu, &field)?;
    let value_equivalent = fast.value_equivalent(grad_ratio);
    let bake_started = Instant::now();
    bake(&field);
    let bake_ms = bake_started.elapsed().as_secs_f64() * 1e3;
    let accel = renderer.acceleration();
    let (inside, outside, mixed) = accel.census();
    let grid = serde_json::json!({
        "cell_mm": accel.cell,
        "dims": [accel.dims.x, accel.dims.y, accel.dims.z],
        "inside": inside,
        "outside": outside,
        "mixed": mixed,
        "bound_ratio_median": bound_ratio(&field, accel),
        "bake_ms": bake_ms,
    });
    let work = work_at_hits(&field, accel, &cameras, &fast.per_pose);
    let mesh = renderer.hint_mesh();
    let hint = serde_json::json!({
        "build_ms": mesh.build_ms,
        "triangles": mesh.triangles.len(),
        "vertices": mesh.positions.len(),
        "distance_mm": mesh.distance,
        "unmeasured_triangles": mesh.unmeasured,
        "spacing_mm": mesh.spacing,
    });
    // The hinted frames against the exact ones at the same poses, hits within 1e-3 mm.
    let parity = exact.as_ref().map(|exact| {
        let per_pose: Vec<_> = fast
            .per_pose
            .iter()
            .zip(&exact.per_pose)
            .map(|(f, e)| agreement(f, e, 1e-3))
            .collect();
        let pixels: usize = per_pose.iter().map(|a| a.pixels).sum();
        let agreeing: usize = per_pose.iter().map(|a| a.agreeing).sum();
        serde_json::json!({
            "agreeing_fraction": agreeing as f64 / pixels.max(1) as f64,
            "pixels": pixels,
            "worst_mm": per_pose.iter().map(|a| a.worst_mm).fold(0.0, f64::max),
            "per_pose": per_pose,
        })
    });
    let fast_ms = summary(&mut fast.ms);
    let exact_ms = exact.as_ref().map(|s| summary(&mut s.ms.clone()));
    let slow_ms = slow.as_ref().map(|s| summary(&mut s.ms.clone()));
    let median = |v: &serde_json::Value| at(v, "median");
    let report = serde_json::json!({
        "adapter": gpu.name(),
        "size": [width, height],
        "march": if hinted { "hinted" } else { "exact" },
        "frames": args.frames,
        "accelerated_ms": fast_ms,
        "exact_ms": exact_ms,
        "exact_frames": exact_frames,
        "speedup_over_exact": exact_ms.as_ref().map(|e| median(e) / median(&fast_ms)),
        "naive_ms": slow_ms,
        "naive_frames": args.naive_frames,
        "first_frame_ms": first_frame_ms,
        "load_ms": load_ms,
        "renderer_ms": renderer_ms,
        "evals_per_pixel": fast.evaluations,
        "gradients_per_pixel": fast.gradients,
        "evals_value_equivalent": value_equivalent,
        "cells_per_pixel": fast.cells,
        "gradient_cost_ratio": grad_ratio,
        "evals_spread": spread(&fast.pose_evaluations().flatten().copied().collect::<Vec<_>>()),
        "evals_per_pose": fast.pose_evaluations().map(spread).collect::<Vec<_>>(),
        "outcomes": outcome_json(&fast),
        "exact_evals_per_pixel": exact.as_ref().map(|s| s.evaluations),
        "exact_evals_value_equivalent": exact.as_ref().map(|s| s.value_equivalent(grad_ratio)),
        "parity": parity,
        "random_parity": random_parity,
        "naive_evals_per_pixel": slow.as_ref().map(|s| s.evaluations),
        "unfinished_fraction": fast.unfinished,
        "naive_unfinished_fraction": slow.as_ref().map(|s| s.unfinished),
        "second_poses": second_report,
        "sections": field.sections().len(),
        "grid": grid,
        "hint": hint,
        "work_at_hits": work,
    });
    if args.json {
        println!("{report}");
        return Ok(());
    }
    println!("{} on {}", args.file.display(), gpu.name());
    println!(
        "inside view {width}x{height}, {} poses on the longest branch, {} sections",
        cameras.len(),
        field.sections().len()
    );
    let spread = &report["evals_spread"];
    println!(
        "{}: median {:.1} ms (min {:.1}, max {:.1}) over {} frames; {:.2} evaluations of F per \
         pixel ({:.1}% of pixels in at most 2, p99 {}); {:.2}% of rays unfinished",
        report["march"].as_str().unwrap_or_default(),
        median(&fast_ms),
        at(&fast_ms, "min"),
        at(&fast_ms, "max"),
        args.frames,
        fast.evaluations,
        100.0 * at(spread, "within_two"),
        spread["p99"],
        100.0 * fast.unfinished
    );
    println!(
        "in value-equivalents {value_equivalent:.2} a pixel (F with its gradient costs \
         {grad_ratio:.2} evaluations of F on this adapter); {:.1} grid cells looked up a pixel",
        fast.cells
    );
    let shares: Vec<String> = fast
        .outcomes
        .iter()
        .filter(|(_, share)| *share > 0.0)
        .map(|(o, share)| format!("{} {:.3}%", o.name(), 100.0 * share))
        .collect();
    println!("pixels by outcome: {}", shares.join(", "));
    if let (Some(exact), Some(exact_ms), Some(parity)) =
        (&exact, &exact_ms, &report["parity"].as_object())
    {
        println!(
            "exact:       median {:.1} ms (min {:.1}, max {:.1}) over {exact_frames} frames; {:.1} \
             evaluations per pixel; {:.1}x the hinted frame's time; {:.3}% of pixels agree \
             within 1e-3 mm (worst {:.2e} mm)",
            median(exact_ms),
            at(exact_ms, "min"),
            at(exact_ms, "max"),
            exact.evaluations,
            median(exact_ms) / median(&fast_ms),
            100.0 * parity["agreeing_fraction"].as_f64().unwrap_or(f64::NAN),
            parity["worst_mm"].as_f64().unwrap_or(f64::NAN),
        );
    }
    if let (Some(slow), Some(slow_ms)) = (&slow, &slow_ms) {
        println!(
            "naive:       median {:.1} ms (min {:.1}, max {:.1}) over {} frames; {:.1} \
             evaluations per pixel; {:.2}% of rays unfinished; {:.1}x the timed frame's time",
            median(slow_ms),
            at(slow_ms, "min"),
            at(slow_ms, "max"),
            args.naive_frames,
            slow.evaluations,
            100.0 * slow.unfinished,
            median(slow_ms) / median(&fast_ms)
        );
    }
    if let Some(random) = random_parity.as_object() {
        println!(
            "{} random poses in the lumen: {:.3}% of pixels agree within 1e-3 mm (worst {:.2e} \
             mm; {} nearer, {} farther); {:.2} evaluations of F per pixel; outcomes {}",
            random["poses"],
            100.0 * random["agreeing_fraction"].as_f64().unwrap_or(f64::NAN),
            random["worst_mm"].as_f64().unwrap_or(f64::NAN),
            random["nearer"],
            random["farther"],
            random["evals_per_pixel"].as_f64().unwrap_or(f64::NAN),
            random["outcomes"],
        );
    }
    for pose in &second_report {
        println!(
            "{}: {:.1} ms; {:.2} evaluations of F per pixel ({:.1}% in at most 2, p99 {}); \
             {:.2}% of rays unfinished",
            pose["pose"].as_str().unwrap_or_default(),
            at(pose, "ms"),
            at(&pose["evals"], "mean"),
            100.0 * at(&pose["evals"], "within_two"),
            pose["evals"]["p99"],
            100.0 * at(pose, "unfinished_fraction")
        );
    }
    println!(
        "grid: {:.3} mm cells baked in {bake_ms:.0} ms, {inside} inside, {outside} outside, \
         {mixed} mixed; median bound over sampled |grad F| in mixed cells near the wall {:.1}",
        accel.cell,
        at(&grid, "bound_ratio_median")
    );
    println!(
        "one evaluation of F at the walls the poses met (float64, counted): {:.1} candidates \
         ({:.1} in the GPU's lists), {:.2} active sections, {:.1} edges of which {:.1} in the \
         kernel's window, {:.2} quadrature pieces, about {:.0} flops",
        at(&work, "candidates"),
        at(&work, "gpu_candidates"),
        at(&work, "active_sections"),
        at(&work, "edges"),
        at(&work, "edges_in_window"),
        at(&work, "quadrature_pieces"),
        at(&work, "flops")
    );
    println!(
        "hint mesh: {} triangles on the grid's lattice, built in {:.0} ms, within {:.4} mm of \
         F = 0 at the centroids ({} with no wall within two cells)",
        mesh.triangles.len(),
        mesh.build_ms,
        mesh.distance,
        mesh.unmeasured
    );
    println!(
        "load to first frame {first_frame_ms:.0} ms (reading and the field {load_ms:.0} ms, \
         packing, grid, hint mesh and pipelines {renderer_ms:.0} ms, then the frame)"
    );
    Ok(())
}

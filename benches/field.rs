//! F evaluations per second on the committed phantoms, at random points in the bounding box
//! and within 0.5 mm of the wall, on one thread and on all threads, against the same
//! evaluation without the support-box index.

use std::hint::black_box;
use std::path::Path;

use angioscope::field::VesselField;
use angioscope::field::probes::{near_wall_points, uniform_points};
use angioscope::scene::load_scene;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use rayon::prelude::*;

const POINTS: usize = 20_000;

fn field(name: &str) -> VesselField {
    let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    let scene = load_scene(Path::new(&path))
        .unwrap_or_else(|e| panic!("{e}"))
        .scene;
    VesselField::new(&scene).unwrap_or_else(|e| panic!("{e}"))
}

fn evaluations(c: &mut Criterion) {
    for name in ["carotid", "tree"] {
        let f = field(name);
        let sets: [(&str, Vec<DVec3>); 2] = [
            ("near-wall", near_wall_points(&f, POINTS, 0.5, 1)),
            ("uniform", uniform_points(&f.bounds(), POINTS, 2)),
        ];
        report_work(name, &f, &sets[0].1);
        let mut group = c.benchmark_group(format!("F/{name}"));
        for (label, points) in &sets {
            group.throughput(Throughput::Elements(points.len() as u64));
            group.bench_function(format!("{label}/1-thread"), |b| {
                b.iter(|| points.iter().map(|&p| f.value(black_box(p))).sum::<f64>())
            });
            group.bench_function(format!("{label}/all-threads"), |b| {
                b.iter(|| {
                    points
                        .par_iter()
                        .map(|&p| f.value(black_box(p)))
                        .sum::<f64>()
                })
            });
            // The baseline: the definition, every section's box tested, no index.
            group.bench_function(format!("{label}/1-thread/no-index"), |b| {
                b.iter(|| {
                    points
                        .iter()
                        .map(|&p| f.value_brute_force(black_box(p)))
                        .sum::<f64>()
                })
            });
        }
        group.finish();
    }
}

/// Prints the mean work of one evaluation at `points`, with the hand-counted flops.
fn report_work(name: &str, f: &VesselField, points: &[DVec3]) {
    let n = points.len() as f64;
    let mut sum = [0.0; 6];
    for &p in points {
        let w = f.work(p);
        let parts = [
            w.candidates,
            w.active_sections,
            w.section.edges,
            w.section.edges_in_window,
            w.section.quadrature_pieces,
            w.flops(),
        ];
        for (s, v) in sum.iter_mut().zip(parts) {
            *s += v as f64 / n;
        }
    }
    eprintln!(
        "{name} near-wall, per evaluation: {:.1} candidates, {:.2} active sections, {:.1} edges, \
         {:.1} in the kernel window, {:.2} quadrature pieces, about {:.0} flops",
        sum[0], sum[1], sum[2], sum[3], sum[4], sum[5]
    );
}

criterion_group!(benches, evaluations);
criterion_main!(benches);

//! The full area curve of `carotid`: every branch at 0.25 mm steps, on all threads.

use std::path::Path;

use angioscope::analysis::area_curve;
use angioscope::field::VesselField;
use angioscope::scene::load_scene;
use criterion::{Criterion, criterion_group, criterion_main};

fn carotid_area_curve(c: &mut Criterion) {
    let path = format!("{}/scenes/carotid.ron", env!("CARGO_MANIFEST_DIR"));
    let scene = load_scene(Path::new(&path))
        .unwrap_or_else(|e| panic!("{e}"))
        .scene;
    let field = VesselField::new(&scene).unwrap_or_else(|e| panic!("{e}"));
    let mut group = c.benchmark_group("area");
    group.sample_size(20);
    group.bench_function("carotid/all-branches/0.25mm", |b| {
        b.iter(|| {
            (0..scene.branches.len())
                .map(|branch| {
                    area_curve(&field, &scene, branch, 0.25).map_or(0, |c| c.samples.len())
                })
                .sum::<usize>()
        })
    });
    group.finish();
}

criterion_group!(benches, carotid_area_curve);
criterion_main!(benches);

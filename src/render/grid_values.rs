//! F on a mesh's sample grid by the GPU's compute evaluation ([`FieldEvaluator`]), for
//! `export-mesh`: float32 values, those near 0 evaluated again in float64 so that every
//! sample has the float64 sign (the analysis side, [`crate::analysis::mesh::surface`], takes
//! the values whichever evaluation gave them).

use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::{FieldEvaluator, Gpu, GpuError, PackedField};
use crate::analysis::mesh::SampleGrid;
use crate::analysis::mesh::surface::{Evaluation, EvaluationReport, RECHECK, Recheck};
use crate::field::VesselField;

/// Samples per GPU dispatch batch (whole z-slices of them).
const GPU_BATCH: usize = 1 << 20;

/// F at every sample of `grid` on a headless GPU, float32, in batches of whole z-slices,
/// then float64 for those within [`RECHECK`] of 0 (step 2 of
/// [`crate::analysis::mesh::surface`]);
/// `progress(slices done, slices)`. An error when no adapter is usable or the GPU fails.
pub fn evaluate_grid(
    field: &VesselField,
    grid: &SampleGrid,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<Evaluation, GpuError> {
    let t = Instant::now();
    let gpu = Gpu::headless()?;
    let evaluator = gpu.checked("build the field's compute pipeline", || {
        FieldEvaluator::new(&gpu, PackedField::new(field))
    })?;
    let setup = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let [nx, ny, nz] = grid.dims;
    let slice = nx * ny;
    let slices_per_batch = (GPU_BATCH / slice.max(1)).max(1);
    let mut values = Vec::with_capacity(grid.len());
    progress(0, nz);
    for first in (0..nz).step_by(slices_per_batch) {
        let last = (first + slices_per_batch).min(nz);
        let points: Vec<DVec3> = (first * slice..last * slice)
            .map(|n| grid.point_at(n))
            .collect();
        let batch = gpu.checked("evaluate the field", || evaluator.evaluate(&gpu, &points))??;
        if batch.len() != points.len() {
            return Err(GpuError::Lost(format!(
                "{} values for {} points",
                batch.len(),
                points.len()
            )));
        }
        values.extend(batch.iter().map(|&v| v as f64));
        progress(last, nz);
    }
    let seconds = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let rechecked: usize = values
        .par_iter_mut()
        .enumerate()
        .map(|(n, v)| {
            if v.abs() < RECHECK {
                *v = field.value(grid.point_at(n));
                1
            } else {
                0
            }
        })
        .sum();
    Ok(Evaluation {
        values,
        report: EvaluationReport {
            device: format!("GPU, float32: {}", gpu.name()),
            seconds,
            setup: Some(setup),
            recheck: Some(Recheck {
                seconds: t.elapsed().as_secs_f64(),
                samples: rechecked,
            }),
        },
    })
}

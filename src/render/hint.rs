//! The hint mesh: a triangle mesh of F = 0 built when a scene loads, which the views
//! rasterize before they march (`shaders/hint.wgsl`), so that every pixel's ray starts at
//! where the mesh says the wall is and F places the wall from there in one or two
//! evaluations (`march` in `shaders/inside.wgsl`; docs/rendering.md, "The hinted march").
//!
//! The mesh is polygonised on the acceleration grid's own lattice (the corners of its cells)
//! by marching tetrahedra ([`crate::analysis::mesh::polygonise()`]), with F evaluated only
//! at the corners of [`MIXED`] cells: a corner whose cells are all [`INSIDE`] or all
//! [`OUTSIDE`] has the sign its cells are proven to have, and an edge the surface crosses
//! has both ends in a mixed cell (an edge lies in every cell that holds either end). Its
//! vertices are then moved onto F = 0 in float64 as `export-mesh` moves them
//! ([`refined_surface`]): a vertex left where the lattice edge's linear interpolation put it
//! (a few hundredths of a millimetre off where F flattens outside the wall) would put grazing
//! rays' hints outside their window. How far the triangles lie from F = 0 is measured, not assumed:
//! [`HintMesh::distance`] is the largest distance from F = 0 at the triangles' centroids,
//! where a flat triangle over a curved wall is farthest from it: the first-order distance
//! |F| / |grad F| where that is under a quarter cell, else the length of the centroid's
//! projection onto F = 0 ([`project`]), a point of the wall and so an upper bound.
//!
//! What the mesh cannot resolve it cannot hint: a lumen or a wall thinner than the lattice
//! (a slab of any orientation thinner than sqrt(3) cells can fall between its corners) is
//! missing from the mesh, and a ray hinted past it places the wall behind it.

use std::time::Instant;

use glam::{DVec3, IVec3};
use rayon::prelude::*;

use super::PackedField;
use super::accel::{Acceleration, INSIDE, MIXED, OUTSIDE};
use crate::analysis::mesh::SampleGrid;
use crate::analysis::mesh::adapt::project;
use crate::analysis::mesh::surface::{Evaluation, EvaluationReport, refined_surface};
use crate::field::VesselField;

/// The mesh the views rasterize, scene-local (as [`PackedField::local`]) in float32.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HintMesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// The unit outward normal at each vertex, -grad F / |grad F|.
    pub normals: Vec<[f32; 3]>,
    /// Counter-clockwise seen from outside (the side where F < 0).
    pub triangles: Vec<[u32; 3]>,
    /// The largest distance from F = 0 measured at the triangles' centroids, mm.
    pub distance: f64,
    /// Triangles whose centroid has no point of F = 0 within two lattice cells along
    /// grad F (left out of `distance`: folded triangles across a vessel thinner than the
    /// lattice resolves).
    pub unmeasured: usize,
    /// The lattice's spacing, mm: the acceleration grid's cell.
    pub spacing: f64,
    /// The time the build took, ms.
    pub build_ms: f64,
}

/// The sign a lattice corner's cells prove for F there: `Some(1.0)` where all are
/// [`INSIDE`], `Some(-1.0)` where all are [`OUTSIDE`], `None` (evaluate F) otherwise.
fn proven_sign(accel: &Acceleration, corner: IVec3) -> Option<f64> {
    let dims = accel.dims;
    let (mut inside, mut outside) = (false, false);
    for k in (corner.z - 1).max(0)..=corner.z.min(dims.z - 1) {
        for j in (corner.y - 1).max(0)..=corner.y.min(dims.y - 1) {
            for i in (corner.x - 1).max(0)..=corner.x.min(dims.x - 1) {
                let side = accel.cells[(i + dims.x * (j + dims.y * k)) as usize].side;
                inside |= side == INSIDE;
                outside |= side == OUTSIDE;
                if side == MIXED || (inside && outside) {
                    return None;
                }
            }
        }
    }
    match (inside, outside) {
        (true, false) => Some(1.0),
        (false, true) => Some(-1.0),
        _ => None,
    }
}

/// The hint mesh of `field` on the lattice of `accel` (the grid [`super::accel::bake`] made
/// of the same field), in `packed`'s coordinates. Empty for an empty grid.
pub fn hint_mesh(field: &VesselField, accel: &Acceleration, packed: &PackedField) -> HintMesh {
    let started = Instant::now();
    let dims = accel.dims;
    if dims.min_element() <= 0 {
        return HintMesh::default();
    }
    let grid = SampleGrid {
        dims: (dims + IVec3::ONE).to_array().map(|n| n as usize),
        origin: accel.origin,
        spacing: DVec3::splat(accel.cell),
    };
    let [nx, ny, _] = grid.dims;
    let values: Vec<f64> = (0..grid.len())
        .into_par_iter()
        .with_min_len(4096)
        .map(|n| {
            let corner = IVec3::new(
                (n % nx) as i32,
                ((n / nx) % ny) as i32,
                (n / (nx * ny)) as i32,
            );
            proven_sign(accel, corner).unwrap_or_else(|| field.value(grid.point_at(n)))
        })
        .collect();
    let evaluation = Evaluation {
        values,
        report: EvaluationReport {
            device: "CPU, float64, the acceleration grid's lattice".into(),
            seconds: started.elapsed().as_secs_f64(),
            setup: None,
            recheck: None,
        },
    };
    // The values match the grid, which has at most MAX_CELLS cells: polygonising it cannot
    // fail, and an empty mesh (no hints: every ray marched exactly) would be a safe answer.
    let mesh = refined_surface(field, &grid, evaluation, &|_, _| {})
        .map(|surface| surface.mesh)
        .unwrap_or_default();
    let h = accel.cell;
    let distances: Vec<Option<f64>> = mesh
        .triangles
        .par_iter()
        .with_min_len(1024)
        .map(|t| centroid_distance(field, t.map(|i| mesh.vertices[i as usize]), h))
        .collect();
    HintMesh {
        distance: distances.iter().flatten().copied().fold(0.0, f64::max),
        unmeasured: distances.iter().filter(|d| d.is_none()).count(),
        positions: mesh.vertices.iter().map(|&p| packed.local(p)).collect(),
        normals: mesh
            .normals
            .iter()
            .map(|n| n.as_vec3().to_array())
            .collect(),
        triangles: mesh.triangles,
        spacing: accel.cell,
        build_ms: started.elapsed().as_secs_f64() * 1e3,
    }
}

/// The distance from F = 0 of the centroid of the triangle `corners` on a lattice of
/// spacing `h` (see the module documentation); `None` where no point of F = 0 lies within
/// `2 h` of it along grad F.
fn centroid_distance(field: &VesselField, corners: [DVec3; 3], h: f64) -> Option<f64> {
    let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
    let (f, g) = field.value_grad(centroid);
    let first_order = f.abs() / g.length();
    if first_order <= 0.25 * h {
        return Some(first_order);
    }
    project(field, centroid, 2.0 * h).map(|q| q.distance(centroid))
}

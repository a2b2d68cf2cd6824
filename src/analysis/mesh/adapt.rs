//! The default mesh `export-mesh` writes: coarse where the wall is flat, fine where it bends,
//! within a stated distance of F = 0 everywhere (README, "VTK, vmtk and Slicer out").
//!
//! A uniform grid fine enough for the tightest bend (a cap's rim, a junction's crease) is
//! millions of triangles on a whole tree (figures: docs/reconstruction.md, "Surface mesh").
//! So the surface is polygonised on a coarse grid ([`coarse_voxel`]: the smallest section's
//! radius over [`COARSE_DIVISIONS`], at most [`MAX_COARSE_VOXEL`]) and refined onto F = 0 as
//! the fine mesh is ([`super::surface`]), then every triangle whose distance from F = 0
//! exceeds the target is split ([`adapt`]):
//!
//! - a triangle's distance is the largest over its [`SAMPLES`] barycentric points (corners
//!   excluded: they are on F = 0) of the length of the point's projection onto F = 0
//!   ([`project`]): the projection is a point of the surface, so its length bounds the
//!   point's distance from above;
//! - a triangle over the target has its longest edge split at the edge's midpoint projected
//!   onto F = 0, in both triangles that share it (longest-edge bisection, Rivara), so the mesh
//!   stays watertight and keeps its orientation; a round splits each triangle at most once,
//!   and rounds go on until no triangle is over the target (at most [`MAX_ROUNDS`]).
//!
//! Hand-written because no mesh crate refines against an implicit function's distance. The
//! target is [`TARGET_FRACTION`] of the bound asked for, so that the points between the
//! samples (checked densely by the tests) stay within the bound too.

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use super::surface::{REFINE_TOLERANCE, newton, on_edge};
use crate::field::VesselField;
use crate::geometry::TriangleMesh;

/// The default bound on the distance from F = 0 over the triangles, mm.
pub const MAX_DISTANCE: f64 = 0.02;
/// The coarse grid's voxel is the smallest section's radius over this, at most
/// [`MAX_COARSE_VOXEL`]: a vessel is then eight voxels across, enough for the signs at the
/// grid's samples to give its topology. On a coarser grid, triangles across a junction's
/// crease can have their midpoints projected onto another sheet of the wall (figures:
/// docs/reconstruction.md, "Surface mesh").
pub const COARSE_DIVISIONS: f64 = 4.0;
/// The coarse grid's largest voxel, mm.
pub const MAX_COARSE_VOXEL: f64 = 1.0;
/// Triangles are split until they are within this fraction of the bound at their samples.
pub const TARGET_FRACTION: f64 = 0.75;
/// Rounds of splitting at most; each halves the longest edges of the triangles over the
/// target, so their distance falls about fourfold a round.
pub const MAX_ROUNDS: usize = 24;
/// Barycentric sample points per triangle: the centroid, the edges' midpoints and the points
/// halfway from the centroid to each corner.
pub const SAMPLES: [[f64; 3]; 7] = [
    [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.5],
    [0.5, 0.0, 0.5],
    [2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0],
    [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
    [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0],
];

/// The coarse grid's voxel, mm: the smallest section radius 2A/P over [`COARSE_DIVISIONS`],
/// at most [`MAX_COARSE_VOXEL`].
pub fn coarse_voxel(field: &VesselField) -> f64 {
    (0..field.sections().len())
        .map(|id| {
            let polygon = field.polygon(id);
            let area = crate::geometry::polygon::signed_area(polygon).abs();
            2.0 * area / crate::geometry::polygon::perimeter(polygon)
        })
        .filter(|r| r.is_finite() && *r > 0.0)
        .fold(f64::INFINITY, f64::min)
        .min(COARSE_DIVISIONS * MAX_COARSE_VOXEL)
        / COARSE_DIVISIONS
}

/// What [`adapt`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Adapted {
    pub triangles_before: usize,
    pub rounds: usize,
    /// Folded triangles mended by flipping an edge.
    pub unfolded: usize,
    /// The largest distance from F = 0 at a triangle's samples, mm, after the last round.
    pub largest_distance: f64,
    /// The largest |F| at a vertex.
    pub residual: f64,
}

/// `p` moved onto F = 0: by Newton steps along grad F (at most `reach` mm), else by regula
/// falsi between `p` and the point `reach` mm along grad F towards the other sign; `None`
/// where F has no root there (p farther than `reach` from the wall).
pub fn project(field: &VesselField, p: DVec3, reach: f64) -> Option<DVec3> {
    if let Some((q, _, _)) = newton(field, p, reach) {
        return Some(q);
    }
    let (f, g) = field.value_grad(p);
    let n = g.normalize_or_zero();
    if n == DVec3::ZERO || !f.is_finite() {
        return None;
    }
    let (inside, outside) = if f > 0.0 {
        (p, p - n * reach)
    } else {
        (p + n * reach, p)
    };
    (field.value(inside) > 0.0 && field.value(outside) <= 0.0)
        .then(|| on_edge(field, inside, outside))
}

/// The largest distance from F = 0 at the [`SAMPLES`] of the triangle `[a, b, c]` (corners on
/// F = 0), as their projections measure it; infinite where one cannot be projected.
pub fn triangle_distance(field: &VesselField, [a, b, c]: [DVec3; 3]) -> f64 {
    let reach = a
        .distance(b)
        .max(b.distance(c))
        .max(c.distance(a))
        .max(1e-6);
    SAMPLES
        .iter()
        .map(|w| {
            let p = a * w[0] + b * w[1] + c * w[2];
            project(field, p, reach).map_or(f64::INFINITY, |q| q.distance(p))
        })
        .fold(0.0, f64::max)
}

/// An edge by its vertices, smaller first.
fn edge_key(a: u32, b: u32) -> (u32, u32) {
    (a.min(b), a.max(b))
}

/// The triangles of `mesh` on each edge (two on a closed mesh).
fn edge_owners(mesh: &TriangleMesh) -> HashMap<(u32, u32), Vec<usize>> {
    let mut owners: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (i, t) in mesh.triangles.iter().enumerate() {
        for k in 0..3 {
            owners
                .entry(edge_key(t[k], t[(k + 1) % 3]))
                .or_default()
                .push(i);
        }
    }
    owners
}

/// Splits the triangles of `mesh` (closed, oriented, its vertices on F = 0) until every one
/// is within `target` mm of F = 0 at its samples (module documentation). Vertices added lie
/// on F = 0 with the normal -grad F / |grad F|. `progress(round, MAX_ROUNDS)`.
pub fn adapt(
    field: &VesselField,
    mesh: &mut TriangleMesh,
    target: f64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Adapted {
    let triangles_before = mesh.triangles.len();
    let corners = |t: &[u32; 3], mesh: &TriangleMesh| t.map(|i| mesh.vertices[i as usize]);
    let mut rounds = 0;
    // Each triangle's distance, `None` until measured: a round measures the triangles made
    // or changed by the last.
    let mut measured: Vec<Option<f64>> = vec![None; mesh.triangles.len()];
    let mut distances: Vec<f64>;
    loop {
        distances = mesh
            .triangles
            .par_iter()
            .zip(&measured)
            .map(|(t, d)| d.unwrap_or_else(|| triangle_distance(field, corners(t, mesh))))
            .collect();
        measured = distances.iter().copied().map(Some).collect();
        progress(rounds, MAX_ROUNDS);
        if rounds == MAX_ROUNDS || distances.iter().all(|&d| d <= target) {
            break;
        }
        // Each triangle over the target asks for its longest edge; an edge is split when
        // neither of its triangles is split by another edge this round.
        let longest = |t: &[u32; 3]| {
            let p = corners(t, mesh);
            (0..3)
                .max_by(|&i, &j| {
                    let li = p[i].distance_squared(p[(i + 1) % 3]);
                    let lj = p[j].distance_squared(p[(j + 1) % 3]);
                    li.total_cmp(&lj).then(j.cmp(&i))
                })
                .map_or((0, 0), |i| edge_key(t[i], t[(i + 1) % 3]))
        };
        let owners = edge_owners(mesh);
        let mut wanted: Vec<(u32, u32)> = mesh
            .triangles
            .iter()
            .zip(&distances)
            .filter(|(_, d)| **d > target)
            .map(|(t, _)| longest(t))
            .collect();
        wanted.sort_unstable();
        wanted.dedup();
        let mut taken = vec![false; mesh.triangles.len()];
        let splits: Vec<((u32, u32), [usize; 2])> = wanted
            .into_iter()
            .filter_map(|e| match owners.get(&e).map(Vec::as_slice) {
                Some(&[t0, t1]) if !taken[t0] && !taken[t1] => {
                    taken[t0] = true;
                    taken[t1] = true;
                    Some((e, [t0, t1]))
                }
                _ => None,
            })
            .collect();
        if splits.is_empty() {
            break;
        }
        let midpoints: Vec<Option<(DVec3, DVec3)>> = splits
            .par_iter()
            .map(|&((a, b), _)| {
                let (pa, pb) = (mesh.vertices[a as usize], mesh.vertices[b as usize]);
                let m = 0.5 * (pa + pb);
                let q = project(field, m, pa.distance(pb))?;
                let (f, g) = field.value_grad(q);
                (f.abs() <= REFINE_TOLERANCE.max(1e-9)).then_some((q, -g.normalize_or_zero()))
            })
            .collect();
        for (&((a, b), owners), midpoint) in splits.iter().zip(midpoints) {
            let Some((q, normal)) = midpoint else {
                continue;
            };
            let m = mesh.vertices.len() as u32;
            mesh.vertices.push(q);
            mesh.normals.push(normal);
            for t in owners {
                let tri = mesh.triangles[t];
                // The triangle's corners rotated so that the split edge is its first.
                let k = (0..3)
                    .find(|&k| edge_key(tri[k], tri[(k + 1) % 3]) == (a, b))
                    .unwrap_or(0);
                let [p, r, s] = [tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]];
                mesh.triangles[t] = [p, m, s];
                mesh.triangles.push([m, r, s]);
                measured[t] = None;
                measured.push(None);
            }
        }
        rounds += 1;
    }
    let unfolded = unfold(field, mesh, target);
    let residual = mesh
        .vertices
        .par_iter()
        .map(|&p| field.value(p).abs())
        .reduce(|| 0.0, f64::max);
    Adapted {
        triangles_before,
        rounds,
        unfolded,
        largest_distance: distances.iter().copied().fold(0.0, f64::max),
        residual,
    }
}

/// How many triangles of `mesh` (with normals) face against the wall's normals at their
/// corners ([`adapt`] mends what it can by flipping edges).
pub fn folded_triangles(mesh: &TriangleMesh) -> usize {
    if mesh.normals.len() != mesh.vertices.len() {
        return 0;
    }
    mesh.triangles.iter().filter(|t| folded(mesh, **t)).count()
}

/// Whether the triangle `t` of `mesh` faces against the wall's normals at its corners: a
/// sliver whose corners were moved onto F = 0 past each other.
fn folded(mesh: &TriangleMesh, t: [u32; 3]) -> bool {
    let p = t.map(|i| mesh.vertices[i as usize]);
    let corners: DVec3 = t.iter().map(|&i| mesh.normals[i as usize]).sum();
    crate::geometry::mesh::face_normal(p).dot(corners) <= 0.0
}

/// Mends folded triangles by flipping an edge: a folded triangle (a, b, c) and its neighbour
/// (b, a, d) across one of its edges become (a, d, c) and (b, c, d) where neither is folded,
/// the edge c-d is new (the surface stays a manifold) and both are within `target` of F = 0.
/// Returns how many flips were made. Marching tetrahedra leave a few such slivers on the fine
/// mesh too; a coarse grid leaves more (figures: docs/reconstruction.md, "Surface mesh").
fn unfold(field: &VesselField, mesh: &mut TriangleMesh, target: f64) -> usize {
    let mut flips = 0;
    for _ in 0..4 {
        let folds: Vec<usize> = (0..mesh.triangles.len())
            .filter(|&i| folded(mesh, mesh.triangles[i]))
            .collect();
        if folds.is_empty() {
            break;
        }
        let mut owners = edge_owners(mesh);
        let mut changed = false;
        for i in folds {
            let t = mesh.triangles[i];
            if !folded(mesh, t) {
                continue;
            }
            for k in 0..3 {
                let (a, b, c) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let Some(&[t0, t1]) = owners.get(&edge_key(a, b)).map(Vec::as_slice) else {
                    continue;
                };
                let j = if t0 == i { t1 } else { t0 };
                let other = mesh.triangles[j];
                let Some(&d) = other.iter().find(|&&v| v != a && v != b) else {
                    continue;
                };
                if owners.contains_key(&edge_key(c, d)) {
                    continue;
                }
                let (n0, n1) = ([a, d, c], [b, c, d]);
                let corners = |t: [u32; 3]| t.map(|v| mesh.vertices[v as usize]);
                if folded(mesh, n0)
                    || folded(mesh, n1)
                    || triangle_distance(field, corners(n0)) > target
                    || triangle_distance(field, corners(n1)) > target
                {
                    continue;
                }
                mesh.triangles[i] = n0;
                mesh.triangles[j] = n1;
                owners.remove(&edge_key(a, b));
                owners.insert(edge_key(c, d), vec![i, j]);
                for (e, from, to) in [(edge_key(b, c), i, j), (edge_key(a, d), j, i)] {
                    if let Some(list) = owners.get_mut(&e) {
                        for owner in list.iter_mut().filter(|o| **o == from) {
                            *owner = to;
                        }
                    }
                }
                flips += 1;
                changed = true;
                break;
            }
        }
        if !changed {
            break;
        }
    }
    flips
}

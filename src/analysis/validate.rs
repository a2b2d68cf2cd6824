//! Validation of a reconstructed field against a reference, as Hull (*Accurate geometry
//! reconstruction of vascular structures using implicit splines*, section 4.3.5.2 and
//! table 4.1) validates his: the distance from a reference surface's vertices to F = 0, the
//! average unsigned mean curvature (AUMC) of both surfaces, the Dice coefficient against a
//! segmentation volume, and the distance between skeletons.
//!
//! - **Surface distance** ([`surface_distance`]): from a point p0, Newton steps on F,
//!   p <- p - F grad F / |grad F|^2, each at most [`MAX_STEP`] long, until
//!   |F| / |grad F| < [`TOLERANCE`]; then the foot point is made orthogonal (Hartmann's
//!   foot-point iteration: step in the tangent plane towards p0, project again by Newton,
//!   kept only while the distance falls). Where Newton fails (a zero gradient outside every
//!   section's support, no convergence, or a path leaving [`MAX_DISTANCE`]), the field is
//!   *sampled* along the lines through p0 along +-grad F and +-x, +-y, +-z every
//!   [`MARCH_STEP`] out to [`MAX_DISTANCE`]; each first sign change is bisected and refined
//!   as above, and the smallest distance kept. A point where neither finds a zero within
//!   [`MAX_DISTANCE`] is *unprojected*: counted by [`summarise`], never dropped silently.
//! - **Implicit mean curvature** ([`implicit_mean_curvature`]): Goldman (2005, *Curvature
//!   formulas for implicit curves and surfaces*), kappa_H = (g^T H g - |g|^2 tr H) /
//!   (2 |g|^3), g = grad F, with the Hessian H by central differences of the analytic
//!   gradient, step [`HESSIAN_STEP`] mm, symmetrised. Positive on a convex lumen (F > 0
//!   inside); the AUMC takes |kappa_H|.
//! - **Discrete mean curvature** ([`discrete_mean_curvature`]): Meyer, Desbrun, Schröder and
//!   Barr (2003, *Discrete differential-geometry operators for triangulated 2-manifolds*),
//!   K(x_i) = 1 / (2 A_mixed) sum_j (cot alpha_ij + cot beta_ij) (x_i - x_j), |H| = |K| / 2,
//!   with Meyer's mixed (Voronoi, or for obtuse triangles a half or a quarter of the
//!   triangle) areas. Boundary vertices (of an edge with one triangle) have no such estimate
//!   and are left out.
//! - **AUMC**: sum w_i |H_i| / sum w_i, with w_i one third of the area of the triangles around
//!   vertex i for the implicit formula ([`implicit_aumc`]) and A_mixed for the discrete one
//!   ([`discrete_aumc`]).
//!
//! Everything here is plain data and functions; nothing panics on any mesh, volume or scene.

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use super::area::{AreaError, branch_centerline};
use super::mesh::surface::{self, SurfaceError, SurfaceOptions, Voxel};
use crate::field::VesselField;
use crate::geometry::TriangleMesh;
use crate::reconstruct::Segmentation;
use crate::scene::Scene;
use crate::volume::Volume;

/// Newton stops when |F| / |grad F| (the first-order distance to F = 0) is below this, mm.
pub const TOLERANCE: f64 = 1e-6;
/// The longest Newton step, mm.
pub const MAX_STEP: f64 = 1.0;
/// Newton steps at most per projection.
pub const NEWTON_STEPS: usize = 50;
/// Foot-point rounds at most.
pub const FOOT_ROUNDS: usize = 16;
/// A point farther than this from F = 0 (or whose search leaves this radius) is unprojected, mm.
pub const MAX_DISTANCE: f64 = 10.0;
/// The sampling step of the fallback search along lines, mm.
pub const MARCH_STEP: f64 = 0.05;
/// The central-difference step for the Hessian from the analytic gradient, mm: small against
/// vessel radii (the truncation error is O(h^2 |grad^3 F|)), large against the gradient's
/// float64 rounding (relative error about 1e-16 / 1e-4 = 1e-12).
pub const HESSIAN_STEP: f64 = 1e-4;
/// The default voxel of the mesh of F = 0 on which the AUMC is evaluated, mm.
pub const VALIDATION_VOXEL: f64 = 0.3;
/// The most samples of that mesh's grid; a finer voxel is coarsened to fit.
pub const MAX_VALIDATION_SAMPLES: usize = 256 * 256 * 256;
/// The default sampling step of the scene's branch centrelines, mm.
pub const SKELETON_STEP: f64 = 0.1;

/// Why validation could not run.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    #[error(transparent)]
    Skeleton(#[from] AreaError),
}

/// The distance from `p0` to F = 0, mm (module documentation); `None` when no zero is found
/// within [`MAX_DISTANCE`].
pub fn surface_distance(field: &VesselField, p0: DVec3) -> Option<f64> {
    if !p0.is_finite() {
        return None;
    }
    let newton_foot = newton(field, p0).map(|q| foot_point(field, p0, q));
    let foot = newton_foot.or_else(|| sampled_foot(field, p0))?;
    let d = foot.distance(p0);
    (d <= MAX_DISTANCE).then_some(d)
}

/// [`surface_distance`] of every point, in parallel; `tick` is called once per point.
pub fn surface_distances(
    field: &VesselField,
    points: &[DVec3],
    tick: impl Fn() + Sync,
) -> Vec<Option<f64>> {
    points
        .par_iter()
        .with_min_len(256)
        .map(|&p| {
            let d = surface_distance(field, p);
            tick();
            d
        })
        .collect()
}

/// Newton's method on F from `p`: the zero reached, or `None` (module documentation).
fn newton(field: &VesselField, p: DVec3) -> Option<DVec3> {
    let mut q = p;
    for _ in 0..NEWTON_STEPS {
        let (f, g) = field.value_grad(q);
        let g2 = g.length_squared();
        if !(f.is_finite() && g2 > 0.0 && g2.is_finite()) {
            return None;
        }
        if f.abs() < TOLERANCE * g2.sqrt() {
            return Some(q);
        }
        q -= (g * (f / g2)).clamp_length_max(MAX_STEP);
        if q.distance(p) > MAX_DISTANCE {
            return None;
        }
    }
    None
}

/// From a zero `q`, the orthogonal foot point of `p0`: rounds of a tangent-plane step towards
/// `p0` and a Newton projection, each kept only when it brings the zero closer to `p0`.
fn foot_point(field: &VesselField, p0: DVec3, mut q: DVec3) -> DVec3 {
    for _ in 0..FOOT_ROUNDS {
        let n = field.value_grad(q).1.normalize_or_zero();
        let d = p0 - q;
        let tangential = d - n * d.dot(n);
        if n == DVec3::ZERO || tangential.length() < TOLERANCE {
            break;
        }
        match newton(field, q + tangential) {
            Some(next) if next.distance(p0) < q.distance(p0) => q = next,
            _ => break,
        }
    }
    q
}

/// The fallback: the nearest zero found by sampling F along lines through `p0`.
fn sampled_foot(field: &VesselField, p0: DVec3) -> Option<DVec3> {
    let (f0, g) = field.value_grad(p0);
    if !f0.is_finite() {
        return None;
    }
    let n = g.normalize_or_zero();
    let mut directions = vec![
        DVec3::X,
        -DVec3::X,
        DVec3::Y,
        -DVec3::Y,
        DVec3::Z,
        -DVec3::Z,
    ];
    if n != DVec3::ZERO {
        directions.extend([n, -n]);
    }
    let inside = f0 > 0.0;
    let steps = (MAX_DISTANCE / MARCH_STEP).ceil() as usize;
    directions
        .iter()
        .filter_map(|&dir| {
            let mut before = 0.0;
            for i in 1..=steps {
                let t = (i as f64 * MARCH_STEP).min(MAX_DISTANCE);
                let f = field.value(p0 + dir * t);
                if f.is_finite() && (f > 0.0) != inside {
                    let root = bisect(field, p0 + dir * before, p0 + dir * t, inside);
                    let refined = foot_point(field, p0, root);
                    return Some(if refined.distance(p0) < root.distance(p0) {
                        refined
                    } else {
                        root
                    });
                }
                before = t;
            }
            None
        })
        .min_by(|a, b| a.distance(p0).total_cmp(&b.distance(p0)))
}

/// The sign change of F between `a` (inside or not, as `inside`) and `b`, by bisection.
fn bisect(field: &VesselField, mut a: DVec3, mut b: DVec3, inside: bool) -> DVec3 {
    for _ in 0..60 {
        let m = a.lerp(b, 0.5);
        if (field.value(m) > 0.0) == inside {
            a = m;
        } else {
            b = m;
        }
    }
    a.lerp(b, 0.5)
}

/// Distances in mm: mean, median, 95th percentile and max of those measured, with the counts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceSummary {
    pub mean: f64,
    pub median: f64,
    pub p95: f64,
    pub max: f64,
    /// Points with a distance.
    pub measured: usize,
    /// Points without one (no zero within [`MAX_DISTANCE`]).
    pub unprojected: usize,
}

/// The summary of `distances` (`None` for an unprojected point); percentiles interpolate
/// linearly between order statistics (rank q (n - 1)). `None` when nothing was measured.
pub fn summarise(distances: &[Option<f64>]) -> Option<DistanceSummary> {
    let mut sorted: Vec<f64> = distances.iter().flatten().copied().collect();
    if sorted.is_empty() {
        return None;
    }
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    let quantile = |q: f64| {
        let rank = q * (n - 1) as f64;
        let lo = rank.floor() as usize;
        let hi = (lo + 1).min(n - 1);
        sorted[lo] + (sorted[hi] - sorted[lo]) * (rank - lo as f64)
    };
    Some(DistanceSummary {
        mean: sorted.iter().sum::<f64>() / n as f64,
        median: quantile(0.5),
        p95: quantile(0.95),
        max: sorted[n - 1],
        measured: n,
        unprojected: distances.len() - n,
    })
}

/// The mean curvature kappa_H of the level set of F through `p`, 1/mm (Goldman 2005), from
/// the gradient alone: the Hessian by central differences of `gradient`, step
/// [`HESSIAN_STEP`]. Positive where F > 0 is locally convex (a sphere F = R - |x| gives 1/R,
/// a cylinder 1/(2R)). `None` where the gradient vanishes or a value is not finite.
pub fn implicit_mean_curvature(gradient: impl Fn(DVec3) -> DVec3, p: DVec3) -> Option<f64> {
    let g = gradient(p);
    let h = HESSIAN_STEP;
    let columns = [DVec3::X, DVec3::Y, DVec3::Z]
        .map(|e| (gradient(p + e * h) - gradient(p - e * h)) / (2.0 * h));
    let hessian = glam::DMat3::from_cols(columns[0], columns[1], columns[2]);
    let hessian = (hessian + hessian.transpose()) * 0.5;
    let g2 = g.length_squared();
    let trace = hessian.x_axis.x + hessian.y_axis.y + hessian.z_axis.z;
    let kappa = (g.dot(hessian * g) - g2 * trace) / (2.0 * g2 * g2.sqrt());
    (g2 > 0.0 && kappa.is_finite()).then_some(kappa)
}

/// The corners of a triangle of `mesh`, or `None` when an index is out of range.
fn triangle(mesh: &TriangleMesh, t: [u32; 3]) -> Option<[DVec3; 3]> {
    let v = |i: u32| mesh.vertices.get(i as usize).copied();
    Some([v(t[0])?, v(t[1])?, v(t[2])?])
}

/// Per vertex, one third of the area of the triangles around it, mm^2.
pub fn vertex_areas(mesh: &TriangleMesh) -> Vec<f64> {
    let mut areas = vec![0.0; mesh.vertices.len()];
    for &t in &mesh.triangles {
        if let Some([a, b, c]) = triangle(mesh, t) {
            let third = (b - a).cross(c - a).length() / 6.0;
            for i in t {
                areas[i as usize] += third;
            }
        }
    }
    areas
}

/// The weighted average sum w |k| / sum w over the pairs with finite k and w > 0.
fn weighted_mean_abs(pairs: impl Iterator<Item = (f64, f64)>) -> Option<f64> {
    let (sum, weight) = pairs
        .filter(|(k, w)| k.is_finite() && w.is_finite() && *w > 0.0)
        .fold((0.0, 0.0), |(s, sw), (k, w)| (s + w * k.abs(), sw + w));
    (weight > 0.0).then(|| sum / weight)
}

/// The AUMC of the implicit surface whose gradient is `gradient`, at the vertices of `mesh`
/// (a mesh of that surface), weighted by [`vertex_areas`], 1/mm. `None` for a mesh without
/// area or curvature.
pub fn implicit_aumc(gradient: impl Fn(DVec3) -> DVec3 + Sync, mesh: &TriangleMesh) -> Option<f64> {
    implicit_aumc_of(mesh, &implicit_curvatures(gradient, mesh))
}

/// [`implicit_mean_curvature`] at each vertex of `mesh`, NaN where it is undefined.
pub fn implicit_curvatures(
    gradient: impl Fn(DVec3) -> DVec3 + Sync,
    mesh: &TriangleMesh,
) -> Vec<f64> {
    mesh.vertices
        .par_iter()
        .map(|&p| implicit_mean_curvature(&gradient, p).unwrap_or(f64::NAN))
        .collect()
}

/// The AUMC of `mesh` from curvatures at its vertices ([`implicit_curvatures`]), weighted
/// by [`vertex_areas`], 1/mm.
pub fn implicit_aumc_of(mesh: &TriangleMesh, curvatures: &[f64]) -> Option<f64> {
    weighted_mean_abs(curvatures.iter().copied().zip(vertex_areas(mesh)))
}

/// Per vertex, Meyer et al.'s |H| = |K| / 2 and mixed area A_mixed (mm^2), or `None` for a
/// boundary vertex, a vertex in no triangle, or one with no area.
pub fn discrete_mean_curvature(mesh: &TriangleMesh) -> Vec<Option<(f64, f64)>> {
    let n = mesh.vertices.len();
    let mut laplace = vec![DVec3::ZERO; n];
    let mut mixed = vec![0.0; n];
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for &t in &mesh.triangles {
        let Some(x) = triangle(mesh, t) else {
            continue;
        };
        let doubled = (x[1] - x[0]).cross(x[2] - x[0]).length();
        if !(doubled > 0.0 && doubled.is_finite()) {
            continue;
        }
        for c in 0..3 {
            let (a, b) = (t[(c + 1) % 3], t[(c + 2) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
        // cot of the angle at corner c: (u . v) / |u x v|, the same |u x v| for every corner.
        let cot = [0, 1, 2].map(|c| {
            let (u, v) = (x[(c + 1) % 3] - x[c], x[(c + 2) % 3] - x[c]);
            u.dot(v) / doubled
        });
        let obtuse = (0..3).find(|&c| cot[c] < 0.0);
        for c in 0..3 {
            let (j, k) = ((c + 1) % 3, (c + 2) % 3);
            // Edge (j, k) is opposite corner c.
            let along = (x[j] - x[k]) * cot[c];
            laplace[t[j] as usize] += along;
            laplace[t[k] as usize] -= along;
            mixed[t[c] as usize] += match obtuse {
                None => {
                    ((x[c] - x[j]).length_squared() * cot[k]
                        + (x[c] - x[k]).length_squared() * cot[j])
                        / 8.0
                }
                Some(o) if o == c => doubled / 4.0,
                Some(_) => doubled / 8.0,
            };
        }
    }
    let mut boundary = vec![false; n];
    for (&(a, b), &count) in &edges {
        if count == 1 {
            boundary[a as usize] = true;
            boundary[b as usize] = true;
        }
    }
    (0..n)
        .map(|i| {
            let area = mixed[i];
            (!boundary[i] && area > 0.0).then(|| (laplace[i].length() / (4.0 * area), area))
        })
        .collect()
}

/// The AUMC of `mesh` by [`discrete_mean_curvature`], weighted by A_mixed, 1/mm.
pub fn discrete_aumc(mesh: &TriangleMesh) -> Option<f64> {
    discrete_aumc_of(&discrete_mean_curvature(mesh))
}

/// [`discrete_aumc`] from the curvatures [`discrete_mean_curvature`] gave.
pub fn discrete_aumc_of(curvature: &[Option<(f64, f64)>]) -> Option<f64> {
    weighted_mean_abs(curvature.iter().flatten().copied())
}

/// A mesh of F = 0 for validation: [`surface::refined_surface`] of F evaluated on the CPU on
/// a grid of `voxel` mm ([`VALIDATION_VOXEL`] when that is not a positive number), coarsened
/// to at most [`MAX_VALIDATION_SAMPLES`] samples, over the field's bounds plus two voxels:
/// the mesh `angioscope export-mesh --voxel` writes at the voxel used, its vertices on F = 0
/// to [`surface::REFINE_TOLERANCE`]. Returns the mesh and the voxel used.
pub fn surface_mesh(field: &VesselField, voxel: f64) -> Result<(TriangleMesh, f64), ValidateError> {
    let voxel = if voxel > 0.0 && voxel.is_finite() {
        voxel
    } else {
        VALIDATION_VOXEL
    };
    let options = SurfaceOptions {
        voxel: Voxel::OrCoarser(voxel),
        max_samples: MAX_VALIDATION_SAMPLES,
    };
    let grid = surface::choose_grid(field, &options)?.grid;
    let evaluation = surface::evaluate_cpu(field, &grid, &|_, _| {});
    let surface = surface::refined_surface(field, &grid, evaluation, &|_, _| {})?;
    Ok((surface.mesh, grid.spacing.x))
}

/// Voxel counts and the Dice coefficient 2 |A n B| / (|A| + |B|) of A, the voxels inside the
/// segmentation, and B, those whose centre has F > 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlap {
    pub reference: usize,
    pub ours: usize,
    pub both: usize,
    /// `None` when both sets are empty.
    pub dice: Option<f64>,
}

/// The [`Overlap`] of `field` with `segmentation` of `volume`, over the volume's voxels
/// (world positions by [`Volume::world`], LPS like scenes). A reference that segments
/// nothing, everything or most of its grid is refused as `reconstruct` refuses it
/// ([`crate::reconstruct::distance::plausible`]): a Dice of 0 against it says nothing.
pub fn dice(
    field: &VesselField,
    volume: &Volume,
    segmentation: &Segmentation,
) -> Result<Overlap, crate::reconstruct::DistanceError> {
    crate::reconstruct::distance::plausible(volume, segmentation)?;
    let inside = crate::reconstruct::distance::inside(volume, segmentation);
    let [nx, ny, _] = volume.dims;
    let (reference, ours, both) = inside
        .par_iter()
        .enumerate()
        .with_min_len(4096)
        .map(|(n, &a)| {
            let index = DVec3::new(
                (n % nx) as f64,
                ((n / nx) % ny) as f64,
                (n / (nx * ny)) as f64,
            );
            let b = field.value(volume.world(index)) > 0.0;
            (usize::from(a), usize::from(b), usize::from(a && b))
        })
        .reduce(|| (0, 0, 0), |x, y| (x.0 + y.0, x.1 + y.1, x.2 + y.2));
    let total = reference + ours;
    Ok(Overlap {
        reference,
        ours,
        both,
        dice: (total > 0).then(|| 2.0 * both as f64 / total as f64),
    })
}

/// Each branch's C^2 centreline ([`branch_centerline`]) sampled every `step` mm and at its
/// end, as polylines.
pub fn scene_skeleton(scene: &Scene, step: f64) -> Result<Vec<Vec<DVec3>>, ValidateError> {
    (0..scene.branches.len())
        .map(|b| {
            let centerline = branch_centerline(scene, b)?;
            let positions = super::area::sample_positions(centerline.length(), step)?;
            Ok(positions.iter().map(|&s| centerline.point(s)).collect())
        })
        .collect()
}

/// The distance from `p` to the nearest point of `lines` (a one-point line is a point),
/// infinite when there is none.
pub fn polyline_distance(p: DVec3, lines: &[Vec<DVec3>]) -> f64 {
    let segment = |a: DVec3, b: DVec3| {
        let ab = b - a;
        let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        if t.is_finite() {
            p.distance(a + ab * t)
        } else {
            p.distance(a)
        }
    };
    lines
        .iter()
        .flat_map(|line| {
            let single = (line.len() == 1).then(|| p.distance(line[0]));
            line.windows(2)
                .map(move |w| segment(w[0], w[1]))
                .chain(single)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Mean and max of the distances from every point of one set of polylines to the other, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneWay {
    pub mean: f64,
    pub max: f64,
    pub points: usize,
}

/// The distance between skeletons, both ways; `mean` is the mean of the two one-way means and
/// `max` the larger max (the Hausdorff distance of the point sets to the polylines).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkeletonDistance {
    pub reference_to_scene: OneWay,
    pub scene_to_reference: OneWay,
    pub mean: f64,
    pub max: f64,
}

fn one_way(from: &[Vec<DVec3>], to: &[Vec<DVec3>]) -> Option<OneWay> {
    let points: Vec<DVec3> = from.iter().flatten().copied().collect();
    let d: Vec<f64> = points
        .par_iter()
        .map(|&p| polyline_distance(p, to))
        .collect();
    (!d.is_empty() && d.iter().all(|x| x.is_finite())).then(|| OneWay {
        mean: d.iter().sum::<f64>() / d.len() as f64,
        max: d.iter().copied().fold(0.0, f64::max),
        points: d.len(),
    })
}

/// The [`SkeletonDistance`] of `reference` and `scene` polylines (both LPS); `None` when
/// either has no point.
pub fn skeleton_distance(
    reference: &[Vec<DVec3>],
    scene: &[Vec<DVec3>],
) -> Option<SkeletonDistance> {
    let forward = one_way(reference, scene)?;
    let backward = one_way(scene, reference)?;
    Some(SkeletonDistance {
        reference_to_scene: forward,
        scene_to_reference: backward,
        mean: 0.5 * (forward.mean + backward.mean),
        max: forward.max.max(backward.max),
    })
}

//! The adaptive mesh `export-mesh` writes by default (`analysis::mesh::adapt`): on every
//! phantom and on the vmtk aorta it is one closed, consistently oriented sphere-like surface,
//! its vertices on F = 0, every triangle within 0.02 mm of F = 0 by a check apart from the one
//! that built it, few folded slivers, and the aorta within 150k triangles.

use crate::common;

use angioscope::analysis::mesh::adapt::{
    MAX_DISTANCE, TARGET_FRACTION, adapt, coarse_voxel, folded_triangles,
};
use angioscope::analysis::mesh::surface::{
    MAX_GRID_SAMPLES, SurfaceOptions, Voxel, choose_grid, evaluate_cpu, refined_surface,
};
use angioscope::analysis::mesh::{components, edge_report, euler_characteristic, signed_volume};
use angioscope::field::VesselField;
use angioscope::geometry::mesh::{TriangleMesh, face_normal};
use angioscope::scene::load_scene;
use glam::DVec3;
use rayon::prelude::*;

/// Triangles of one mesh the dense check measures at most.
const CHECKED: usize = 25_000;

/// The default mesh of `scene` as `export-mesh` makes it on the CPU.
fn adaptive_mesh(field: &VesselField) -> TriangleMesh {
    let options = SurfaceOptions {
        voxel: Voxel::OrCoarser(coarse_voxel(field)),
        max_samples: MAX_GRID_SAMPLES,
    };
    let grid = choose_grid(field, &options).unwrap().grid;
    let evaluation = evaluate_cpu(field, &grid, &|_, _| {});
    let mut mesh = refined_surface(field, &grid, evaluation, &|_, _| {})
        .unwrap()
        .mesh;
    adapt(field, &mut mesh, TARGET_FRACTION * MAX_DISTANCE, &|_, _| {});
    mesh
}

/// The distance from `p` to F = 0 along the line through `p` in direction `n` (unit): the
/// nearest sign change of F within `reach` on either side, sampled every `reach / 32` and
/// closed by bisection (to 2^-24 of the step). A root at that distance exists, so this bounds the distance to the
/// surface from above; it uses no gradient, unlike the projection that built the mesh.
fn distance_along(field: &VesselField, p: DVec3, n: DVec3, reach: f64) -> f64 {
    let f0 = field.value(p);
    if f0 == 0.0 {
        return 0.0;
    }
    let step = reach / 32.0;
    for k in 1..=32 {
        for sign in [1.0, -1.0] {
            let t = sign * step * k as f64;
            if (field.value(p + n * t) > 0.0) != (f0 > 0.0) {
                let (mut lo, mut hi) = (t - sign * step, t);
                for _ in 0..24 {
                    let mid = 0.5 * (lo + hi);
                    if (field.value(p + n * mid) > 0.0) == (f0 > 0.0) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return hi.abs();
            }
        }
    }
    f64::INFINITY
}

#[test]
fn the_adaptive_mesh_meets_its_bounds_on_every_phantom_and_the_vmtk_aorta() {
    let mut next = common::xorshift(20261221);
    let scenes = [
        "tube",
        "bend",
        "stenosis",
        "aneurysm",
        "ellipse",
        "crescent",
        "carotid",
        "tree",
        "vmtk-aorta",
    ];
    for name in scenes {
        let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
        let scene = load_scene(path.as_ref()).unwrap().scene;
        let field = VesselField::new(&scene).unwrap();
        let mesh = adaptive_mesh(&field);
        let edges = edge_report(&mesh);
        assert!(edges.is_watertight(), "{name}: {edges:?}");
        assert_eq!(components(&mesh).len(), 1, "{name}");
        assert_eq!(euler_characteristic(&mesh), 2, "{name}");
        assert!(signed_volume(&mesh) > 0.0, "{name}");
        if name == "vmtk-aorta" {
            assert!(mesh.triangles.len() <= 150_000, "{}", mesh.triangles.len());
        }
        let vertex = mesh
            .vertices
            .par_iter()
            .map(|&p| field.value(p).abs())
            .reduce(|| 0.0, f64::max);
        // |F| <= 1e-9 at |grad F| near 1 is a nanometre from the wall, far within 0.01 mm.
        assert!(vertex <= 1e-9, "{name}: |F| = {vertex:e} at a vertex");
        // Slivers folded against the wall's normals at their corners are rare (the uniform
        // fine mesh has them too: 21 of the carotid's 619k triangles; measured here at most
        // 0.22%, on the ellipse).
        let folded = folded_triangles(&mesh);
        assert!(
            folded * 1000 <= 3 * mesh.triangles.len(),
            "{name}: {folded} folded triangles"
        );
        // Three random points on each triangle (on 25k random ones of a larger mesh), each
        // measured along the triangle's normal and along the wall's (grad F there).
        let mut picked: Vec<(usize, u64)> =
            (0..mesh.triangles.len()).map(|i| (i, next())).collect();
        if picked.len() > CHECKED {
            picked.sort_unstable_by_key(|&(_, key)| key);
            picked.truncate(CHECKED);
        }
        let worst = picked
            .par_iter()
            .map(|&(i, seed)| {
                let t = &mesh.triangles[i];
                let p = t.map(|i| mesh.vertices[i as usize]);
                let n = face_normal(p).normalize_or(DVec3::Z);
                let reach = p[0]
                    .distance(p[1])
                    .max(p[1].distance(p[2]))
                    .max(p[2].distance(p[0]));
                let mut random = common::xorshift(seed | 1);
                let mut uniform = || (random() >> 11) as f64 / (1u64 << 53) as f64;
                (0..3)
                    .map(|_| {
                        let (mut u, mut v) = (uniform(), uniform());
                        if u + v > 1.0 {
                            (u, v) = (1.0 - u, 1.0 - v);
                        }
                        let q = p[0] + (p[1] - p[0]) * u + (p[2] - p[0]) * v;
                        // Both are roots' distances, so both bound the distance from above.
                        let wall = field.value_grad(q).1.normalize_or(n);
                        distance_along(&field, q, n, reach)
                            .min(distance_along(&field, q, wall, reach))
                    })
                    .fold(0.0, f64::max)
            })
            .reduce(|| 0.0, f64::max);
        eprintln!(
            "{name}: {} triangles, largest distance from F = 0 {worst:.4} mm",
            mesh.triangles.len()
        );
        assert!(
            worst <= MAX_DISTANCE,
            "{name}: a triangle {worst} mm from F = 0"
        );
    }
}

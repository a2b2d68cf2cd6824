//! Curvature maps (`validate --curvature-map`, whose picture tests/validate.rs checks): the
//! view, and the rasteriser's depth order and colours.

use angioscope::analysis::curvature_map::{CurvaturePanel, colour, rasterise, view_of};
use angioscope::geometry::TriangleMesh;
use glam::DVec3;

/// A square of side 2 `half` in the plane z = `z`, facing +z, as two triangles.
fn square(half: f64, z: f64) -> TriangleMesh {
    let corner = |x: f64, y: f64| DVec3::new(x * half, y * half, z);
    TriangleMesh {
        vertices: vec![
            corner(-1.0, -1.0),
            corner(1.0, -1.0),
            corner(1.0, 1.0),
            corner(-1.0, 1.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        normals: Vec::new(),
    }
}

#[test]
fn the_view_looks_across_the_thinnest_axis_with_the_longest_up_unmirrored() {
    let mut mesh = square(1.0, 0.0);
    for p in &mut mesh.vertices {
        *p = DVec3::new(p.x, 0.1 * p.y, 10.0 * p.x + p.y);
    }
    let view = view_of(&[&mesh]).unwrap();
    assert_eq!(view.along, DVec3::Y, "thinnest");
    assert_eq!(view.up, DVec3::Z, "longest");
    assert!(
        (view.right.cross(view.up) + view.along).length() < 1e-12,
        "{view:?}"
    );
    assert!(view_of(&[&TriangleMesh::default()]).is_none());
}

#[test]
fn the_nearest_triangle_is_drawn_in_its_curvatures_colour() {
    // A far square (z = 0, |H| 0.2) half hidden by a near one (z = 5, |H| 0.8) seen from +z
    // looking down: along -z is found as the thinnest axis only up to sign, so the view is
    // given.
    let view = angioscope::analysis::curvature_map::View {
        along: DVec3::NEG_Z,
        right: DVec3::X,
        up: DVec3::Y,
    };
    let far = square(2.0, 0.0);
    let mut near = square(1.0, 5.0);
    for p in &mut near.vertices {
        p.x += 1.0;
    }
    let mut mesh = far.clone();
    mesh.vertices.extend(&near.vertices);
    mesh.triangles
        .extend(near.triangles.iter().map(|t| t.map(|i| i + 4)));
    let curvature = [0.2, 0.2, 0.2, 0.2, 0.8, 0.8, 0.8, 0.8];
    let panel = CurvaturePanel {
        title: String::new(),
        mesh: &mesh,
        curvature: &curvature,
    };
    let (w, h) = (100, 100);
    // 20 pixels per mm about the origin: the far square fills x, y in 10..90.
    let pixels = rasterise(&panel, view, (DVec3::ZERO, 20.0), 1.0, (w, h));
    let at = |x: usize, y: usize| pixels[y * w as usize + x];
    assert_eq!(
        at(30, 50),
        colour(0.2, 1.0),
        "far square, facing the viewer"
    );
    assert_eq!(at(70, 50), colour(0.8, 1.0), "near square in front");
    assert_eq!(at(5, 50), [255, 255, 255], "background");
    assert_ne!(colour(0.2, 1.0), colour(0.8, 1.0));
    assert_eq!(colour(2.0, 1.0), colour(1.0, 1.0), "clamped");
    assert_eq!(colour(f64::NAN, 1.0), [150, 150, 150], "unknown");
}

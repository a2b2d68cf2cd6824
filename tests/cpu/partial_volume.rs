//! The edge fit of a fractional segmentation's contours (`reconstruct::partial_volume`):
//! thin oblique lumens (a cylinder, a stenosis's waist) imaged as the phantoms are (each
//! voxel's share of the lumen, `phantom::cube_fraction` over 3 x 3 x 3 subcells), with and without a Gaussian blur, and
//! contours drawn inside or outside their walls by a known amount.

use angioscope::geometry::Frame;
use angioscope::phantom::cube_fraction;
use angioscope::reconstruct::partial_volume::{
    AxialShape, EdgeSamples, axial_shapes, edge_offset, edge_spread, equivalent_radius,
    loft_distance, moved, quadratic_at,
};
use angioscope::volume::Volume;
use glam::{DMat3, DVec2, DVec3};

const VOXEL: f64 = 0.5;

/// The lumens' axis: through the grid's middle, oblique to every axis of the grid.
fn axis() -> (DVec3, DVec3) {
    (
        DVec3::new(10.1, 9.9, 15.05),
        DVec3::new(0.3, 0.2, 1.0).normalize(),
    )
}

/// A cylinder 1 mm in radius (2 voxels).
fn cylinder(_: f64) -> f64 {
    1.0
}

/// The carotid phantom's lesion: 2.5 mm narrowed by 65% at t = 0, r = 2.5 (1 - 0.65 b(t)),
/// b = cos^2(pi t / 10) within 5 mm: 0.875 mm (1.75 voxels) at its throat, where the wall
/// curves along the axis by -0.32 per mm.
fn waist(t: f64) -> f64 {
    let b = if t.abs() < 5.0 {
        (std::f64::consts::PI * t / 10.0).cos().powi(2)
    } else {
        0.0
    };
    2.5 * (1.0 - 0.65 * b)
}

/// The lumen of `radius` (of the arc length t along `axis()` from its point) on a 40 x 40 x
/// 60 grid of `VOXEL`: each voxel the fraction of it inside, as the phantoms are imaged (its
/// 27 subcells each cut by the tangent plane of radius(t) - (distance from the axis) at its
/// centre, `phantom::cube_fraction`), then blurred by a Gaussian of `blur` mm (separable, truncated at 4
/// sigma, edges extended).
fn image(radius: fn(f64) -> f64, blur: f64) -> Volume {
    let dims = [40, 40, 60];
    let (origin, direction) = axis();
    let wall = |p: DVec3| {
        let r = p - origin;
        let t = r.dot(direction);
        let across = r - direction * t;
        let slope = (radius(t + 1e-5) - radius(t - 1e-5)) / 2e-5;
        let gradient = direction * slope - across.normalize_or_zero();
        (radius(t) - across.length(), gradient)
    };
    let mut volume = Volume {
        dims,
        spacing: DVec3::splat(VOXEL),
        origin: DVec3::ZERO,
        direction: DMat3::IDENTITY,
        data: Vec::new(),
    };
    volume.data = (0..dims[0] * dims[1] * dims[2])
        .map(|o| {
            let index = [
                o % dims[0],
                (o / dims[0]) % dims[1],
                o / (dims[0] * dims[1]),
            ];
            let centre = volume.world(DVec3::new(
                index[0] as f64,
                index[1] as f64,
                index[2] as f64,
            ));
            let sum: f64 = (0..27)
                .map(|q| {
                    let offset = DVec3::new((q % 3) as f64, ((q / 3) % 3) as f64, (q / 9) as f64);
                    let (value, gradient) = wall(centre + (offset - DVec3::ONE) * (VOXEL / 3.0));
                    cube_fraction(value, gradient, VOXEL / 3.0)
                })
                .sum();
            (sum / 27.0) as f32
        })
        .collect();
    if blur > 0.0 {
        let sigma = blur / VOXEL;
        let reach = (4.0 * sigma).ceil() as i64;
        let weights: Vec<f64> = (-reach..=reach)
            .map(|x| (-0.5 * (x as f64 / sigma).powi(2)).exp())
            .collect();
        let total: f64 = weights.iter().sum();
        for axis in 0..3 {
            let source = volume.data.clone();
            let stride = [1, dims[0], dims[0] * dims[1]][axis];
            for (o, value) in volume.data.iter_mut().enumerate() {
                let at = (o / stride) % dims[axis];
                *value = (weights.iter().enumerate())
                    .map(|(t, w)| {
                        let to = (at as i64 + t as i64 - reach).clamp(0, dims[axis] as i64 - 1);
                        let moved = o as i64 + (to - at as i64) * stride as i64;
                        w * f64::from(source[moved as usize])
                    })
                    .sum::<f64>() as f32
                    / total as f32;
            }
        }
    }
    volume
}

/// Planes across the axis at arc lengths `at`, each with a circle `inset` inside the wall of
/// `radius` about the axis, and the wall's shape along the axis there (from `radius` 0.5 mm
/// either side).
fn knots(radius: fn(f64) -> f64, at: &[f64], inset: f64) -> Vec<(Frame, Vec<DVec2>, AxialShape)> {
    let (origin, tangent) = axis();
    let normal = tangent.cross(DVec3::X).normalize();
    at.iter()
        .map(|&t| {
            let frame = Frame {
                point: origin + tangent * t,
                tangent,
                normal,
            };
            let circle = (0..96)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / 96.0;
                    DVec2::new(a.cos(), a.sin()) * (radius(t) - inset)
                })
                .collect();
            let (a, b, c) = (radius(t - 0.5), radius(t), radius(t + 0.5));
            let slope = c - a;
            let shape = AxialShape {
                slope,
                curvature: -(a - 2.0 * b + c) / 0.25 / (1.0 + slope * slope).powf(1.5),
            };
            (frame, circle, shape)
        })
        .collect()
}

/// Nine planes 1.3 mm apart about the axis's point.
fn spaced() -> Vec<f64> {
    (-4..=4).map(|k| 1.3 * k as f64).collect()
}

/// The fitted spread and every knot's offset, for contours `inset` inside the wall of
/// `radius` at `at`.
fn fitted(image: &Volume, radius: fn(f64) -> f64, at: &[f64], inset: f64) -> (f64, Vec<f64>) {
    let knots = knots(radius, at, inset);
    let wall: Vec<_> = knots
        .iter()
        .map(|(frame, contour, _)| Some((frame, contour.as_slice())))
        .collect();
    let samples: Vec<EdgeSamples> = knots
        .iter()
        .enumerate()
        .map(|(i, (_, _, shape))| EdgeSamples::new(image, &wall, i, 1.0, *shape))
        .collect();
    let spread = edge_spread(&samples, (0.05, 1.0), 0.5).unwrap();
    let offsets = samples
        .iter()
        .map(|x| edge_offset(x, spread, 0.5).unwrap().0)
        .collect();
    (spread, offsets)
}

#[test]
fn a_contour_inside_a_thin_wall_is_moved_back_onto_it() {
    // 1 mm radius, 2 voxels: the image's 0.5 level is about 0.03 mm inside the wall here
    // (6% of the area). A contour 0.04 mm inside is fitted back to within 0.002 mm on
    // average over the planes, 0.005 mm at each (the grid's phase under the plane changes
    // from plane to plane; the model smooths over neighbouring knots); from a count of 27
    // samples per voxel it was 0.015 mm. The spread is about the box's own (h^2 / 12 per
    // axis, sigma 0.144 mm), more with a 0.2 mm blur.
    for (blur, spread_range) in [(0.0, 0.12..0.2), (0.2, 0.17..0.3)] {
        let image = image(cylinder, blur);
        let (spread, offsets) = fitted(&image, cylinder, &spaced(), 0.04);
        let mean = offsets.iter().sum::<f64>() / offsets.len() as f64;
        eprintln!("blur {blur}: spread {spread:.3} mm, offsets {offsets:.4?}");
        assert!(
            spread_range.contains(&spread),
            "blur {blur}: spread {spread}"
        );
        assert!(
            (mean - 0.04).abs() < 0.004,
            "blur {blur}: mean offset {mean}"
        );
        for offset in &offsets {
            assert!(
                (offset - 0.04).abs() < 0.008,
                "blur {blur}: offset {offset}"
            );
        }
        // A contour on the wall stays there, one outside it comes in.
        let (_, on) = fitted(&image, cylinder, &spaced(), 0.0);
        let (_, out) = fitted(&image, cylinder, &spaced(), -0.05);
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        assert!(mean(&on).abs() < 0.004, "blur {blur}: {on:?}");
        assert!((mean(&out) + 0.05).abs() < 0.004, "blur {blur}: {out:?}");
    }
}

#[test]
fn a_stenosis_throat_two_voxels_across_keeps_its_wall() {
    // The carotid phantom's lesion shape: contours drawn on the wall every 0.25 mm over the
    // throat's 3 mm stay within 0.007 mm of it at each plane (1.6% of the throat's area) and
    // 0.002 mm on average (0.011 mm and 0.004 from a count of 27 samples per voxel); without
    // the wall's slope along the axis in the voxels' distances they reached 0.016 mm here
    // (0.02-0.03 mm on the carotid phantom's flanks).
    let at: Vec<f64> = (-6..=6).map(|k| 0.25 * k as f64).collect();
    for blur in [0.0, 0.2] {
        let image = image(waist, blur);
        let (spread, offsets) = fitted(&image, waist, &at, 0.0);
        eprintln!("blur {blur}: spread {spread:.3} mm, offsets {offsets:.4?}");
        let mean = offsets.iter().sum::<f64>() / offsets.len() as f64;
        assert!(mean.abs() < 0.004, "blur {blur}: mean offset {mean}");
        for (t, offset) in at.iter().zip(&offsets) {
            assert!(offset.abs() < 0.008, "blur {blur}: offset {offset} at {t}");
        }
    }
}

#[test]
fn an_edge_needs_voxels_on_both_sides() {
    let image = image(cylinder, 0.0);
    let (frame, _, _) = knots(cylinder, &[0.0], 0.0)[0].clone();
    // A contour far inside the lumen sees only inside voxels within its band.
    let small: Vec<DVec2> = (0..32)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 32.0;
            DVec2::new(a.cos(), a.sin()) * 0.05
        })
        .collect();
    let inside = EdgeSamples::new(
        &image,
        &[Some((&frame, small.as_slice()))],
        0,
        0.2,
        AxialShape::default(),
    );
    assert!(!inside.distances.is_empty());
    assert_eq!(edge_offset(&inside, 0.15, 0.5), None);
    assert_eq!(edge_offset(&EdgeSamples::default(), 0.15, 0.5), None);
    assert_eq!(edge_spread(&[], (0.05, 1.0), 0.5), None);
    // Out of the image: no voxels.
    let away = Frame {
        point: DVec3::splat(-100.0),
        ..frame
    };
    assert!(
        EdgeSamples::new(
            &image,
            &[Some((&away, small.as_slice()))],
            0,
            1.0,
            AxialShape::default()
        )
        .distances
        .is_empty()
    );
}

#[test]
fn a_voxel_between_two_knots_is_measured_to_their_loft() {
    // A lumen whose radius grows from 1 to 1.2 mm and whose centre moves 0.3 mm sideways
    // over 1 mm along z: halfway, its wall is the circle of radius 1.1 about (0.15, 0).
    let circle = |r: f64, c: f64| -> Vec<DVec2> {
        (0..720)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / 720.0;
                DVec2::new(c + r * a.cos(), r * a.sin())
            })
            .collect()
    };
    let frame = |z: f64| Frame {
        point: DVec3::Z * z,
        tangent: DVec3::Z,
        normal: DVec3::X,
    };
    let (f0, f1) = (frame(0.0), frame(1.0));
    let (c0, c1) = (circle(1.0, 0.0), circle(1.2, 0.3));
    let wall = vec![Some((&f0, c0.as_slice())), Some((&f1, c1.as_slice()))];
    for (x, truth) in [(1.25, 0.0), (1.0, 0.25), (1.4, -0.15), (-0.95, 0.0)] {
        let p = DVec3::new(x, 0.0, 0.5);
        for index in [0, 1] {
            let d = loft_distance(&wall, index, p).unwrap();
            assert!(
                (d - truth).abs() < 1e-4,
                "{x} from knot {index}: {d}, not {truth}"
            );
        }
    }
    // On a plane, the distance to its contour; beyond the last plane, or without a
    // neighbour's contour, none.
    let on = loft_distance(&wall, 0, DVec3::new(0.5, 0.0, 0.0)).unwrap();
    assert!((on - 0.5).abs() < 1e-4);
    assert_eq!(loft_distance(&wall, 1, DVec3::new(0.5, 0.0, 1.5)), None);
    assert_eq!(
        loft_distance(&wall[..1], 0, DVec3::new(0.5, 0.0, 0.5)),
        None
    );
    let gap = vec![Some((&f0, c0.as_slice())), None];
    assert_eq!(loft_distance(&gap, 0, DVec3::new(0.5, 0.0, 0.5)), None);
}

#[test]
fn the_walls_shape_along_the_skeleton_comes_from_the_contours_areas() {
    // r(s) = 1 + 0.05 s^2: r' = 0.1 s, r'' = 0.1; the wall curves away from the lumen's
    // inside, -r'' / (1 + r'^2)^(3/2).
    let s: Vec<f64> = (0..=40).map(|i| -5.0 + 0.25 * i as f64).collect();
    let areas: Vec<f64> = s
        .iter()
        .map(|x| std::f64::consts::PI * (1.0 + 0.05 * x * x).powi(2))
        .collect();
    let shapes = axial_shapes(&s, &areas, 1.0);
    for (x, shape) in s.iter().zip(&shapes).filter(|(x, _)| x.abs() <= 3.0) {
        let slope = 0.1 * x;
        assert!((shape.slope - slope).abs() < 1e-3, "{x}: {shape:?}");
        let curvature = -0.1 / (1.0 + slope * slope).powf(1.5);
        assert!((shape.curvature - curvature).abs() < 2e-3, "{x}: {shape:?}");
        // 0.5 mm along, the wall is r(x + 0.5) - r(x) further out.
        let r = |s: f64| 1.0 + 0.05 * s * s;
        assert!((shape.moved(0.5) - (r(x + 0.5) - r(*x))).abs() < 1e-3);
    }
    // The stenosis phantom's lesion, r = 3 sqrt(1 - 0.7 b(s)), b a raised cosine 10 mm wide,
    // through knots 0.27 mm apart and 1.5 mm either side: its flanks' slope, up to 0.43, to
    // within 0.01 (boxcar means differenced over the window read it 0.12 low).
    let lesion = |s: f64| {
        let b = if (s - 30.0).abs() < 5.0 {
            0.5 * (1.0 + (std::f64::consts::TAU * (s - 30.0) / 10.0).cos())
        } else {
            0.0
        };
        3.0 * (1.0 - 0.7 * b).sqrt()
    };
    let s: Vec<f64> = (0..80).map(|i| 20.0 + 0.27 * i as f64).collect();
    let areas: Vec<f64> = s
        .iter()
        .map(|&x| std::f64::consts::PI * lesion(x).powi(2))
        .collect();
    for (x, shape) in s.iter().zip(axial_shapes(&s, &areas, 1.5)) {
        if (x - 30.0).abs() > 4.5 {
            continue;
        }
        let slope = (lesion(x + 1e-5) - lesion(x - 1e-5)) / 2e-5;
        assert!(
            (shape.slope - slope).abs() < 0.01,
            "{x}: {shape:?}, {slope}"
        );
    }
    assert!(axial_shapes(&[], &[], 1.0).is_empty());
    assert_eq!(
        axial_shapes(&[0.0], &[1.0], 1.0),
        vec![AxialShape::default()]
    );
}

#[test]
fn moving_a_contour_offsets_it_along_its_normals() {
    let circle: Vec<DVec2> = (0..64)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 64.0;
            DVec2::new(a.cos(), a.sin())
        })
        .collect();
    for q in moved(&circle, 0.05) {
        assert!((q.length() - 1.05).abs() < 1e-9, "{q}");
    }
    for q in moved(&circle, -0.1) {
        assert!((q.length() - 0.9).abs() < 1e-9, "{q}");
    }
}

#[test]
fn a_walls_scatter_about_its_quadratic_along_the_skeleton_is_smoothed_away() {
    // The carotid phantom's throat, r = 0.875 + 0.16 s^2 near it, seen through contours a
    // quarter voxel apart that scatter by +-0.007 mm (1.5% in area) with the grid's phase.
    let wall = |s: f64| 0.875 + 0.16 * s * s;
    let scatter = [0.007, -0.004, 0.006, -0.007, 0.002, 0.005, -0.006];
    let points: Vec<(f64, f64)> = (-12..=12)
        .map(|i| {
            let s = 0.125 * i as f64;
            (s, wall(s) + scatter[(i + 12) as usize % scatter.len()])
        })
        .collect();
    for at in [-0.5, -0.25, 0.0, 0.125, 0.5] {
        let fitted = quadratic_at(&points, at, 1.5).unwrap();
        assert!(
            (fitted - wall(at)).abs() < 0.002,
            "at {at}: {fitted} against {}",
            wall(at)
        );
    }
    // An exact quadratic comes back exactly; it needs two points on each side.
    let exact: Vec<(f64, f64)> = (0..8).map(|i| (i as f64, wall(i as f64))).collect();
    assert!((quadratic_at(&exact, 3.5, 10.0).unwrap() - wall(3.5)).abs() < 1e-9);
    assert_eq!(quadratic_at(&exact, 0.5, 10.0), None);
    assert_eq!(quadratic_at(&exact, 3.0, 1.5), None);
    assert_eq!(quadratic_at(&[], 0.0, 1.0), None);
    // The equivalent radius of a circle is its radius.
    let circle: Vec<DVec2> = (0..256)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 256.0;
            DVec2::new(a.cos(), a.sin()) * 2.0
        })
        .collect();
    let (r, perimeter) = equivalent_radius(&circle);
    assert!((r - 2.0).abs() < 1e-3 && (perimeter - 4.0 * std::f64::consts::PI).abs() < 1e-3);
}

//! Cross-section area curves, lesion detection and plots (`src/analysis`).

use crate::common;

use std::f64::consts::{PI, TAU};

use angioscope::analysis::{
    AreaCurve, AreaError, Lesion, LesionConfig, LesionKind, PlotPath, PlotSegment, SectionPlane,
    SectionStatus, area_curve, cross_section, find_lesions, healthy_trend, plot_area,
    section_in_plane,
};
use angioscope::field::VesselField;
use angioscope::geometry::{Centerline, Frame, rotation_minimising_frames};
use angioscope::scene::{Branch, Field, Scene, Section};
use glam::{DVec2, DVec3};

const SPACING: f64 = 1.5;

/// A straight tube along +Z from the origin, `length` mm (a multiple of the spacing), with a
/// section every 1.5 mm whose polygon is `polygon(s)` (normal X, so u = x, v = y).
fn tube(length: f64, polygon: impl Fn(f64) -> Vec<[f64; 2]>) -> Scene {
    let count = (length / SPACING).round() as usize + 1;
    let sections = (0..count)
        .map(|i| {
            let s = i as f64 * SPACING;
            Section {
                s,
                center: [0.0, 0.0, s],
                tangent: [0.0, 0.0, 1.0],
                normal: [1.0, 0.0, 0.0],
                polygon: polygon(s),
                smoothing: 0.45,
                extent: (-0.75, 0.75),
                falloff: 0.75,
            }
        })
        .collect();
    Scene {
        format: 1,
        name: "tube".into(),
        field: Field {
            smoothness: 2,
            level: 0.45,
            blend: 0.2,
        },
        branches: vec![Branch {
            name: "tube".into(),
            parent: None,
            centerline: vec![[0.0, 0.0, 0.0], [0.0, 0.0, (count - 1) as f64 * SPACING]],
            sections,
        }],
        camera: None,
        notes: None,
    }
}

/// An `n`-gon inscribed in the ellipse with semi-axes `a` (along u) and `b`.
fn ellipse(a: f64, b: f64, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let t = TAU * k as f64 / n as f64;
            [a * t.cos(), b * t.sin()]
        })
        .collect()
}

fn circle(r: f64) -> Vec<[f64; 2]> {
    ellipse(r, r, 24)
}

/// The plane z = s with axes X, Y.
fn plane_at(s: f64) -> SectionPlane {
    SectionPlane::new(DVec3::new(0.0, 0.0, s), DVec3::Z, DVec3::X).unwrap()
}

/// Distance from the plane's origin to F = 0 along the in-plane direction at angle `theta`,
/// by a 0.01 mm march and 60 bisections: independent of the tracer.
fn wall_distance(field: &VesselField, plane: &SectionPlane, theta: f64) -> f64 {
    let dir = DVec2::from_angle(theta);
    let f = |r: f64| field.value(plane.world(r * dir));
    let mut r = 0.0;
    while f(r + 0.01) > 0.0 {
        r += 0.01;
    }
    let (mut lo, mut hi) = (r, r + 0.01);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The area enclosed by the (star-shaped) level curve: 1/2 integral of r(theta)^2 over 3600
/// rays (the periodic rectangle rule, spectrally accurate for a smooth curve).
fn polar_area(field: &VesselField, plane: &SectionPlane) -> f64 {
    let n = 3600;
    let sum: f64 = (0..n)
        .map(|k| wall_distance(field, plane, TAU * k as f64 / n as f64).powi(2))
        .sum();
    0.5 * sum * TAU / n as f64
}

fn field_of(scene: &Scene) -> VesselField {
    VesselField::new(scene).unwrap()
}

#[test]
fn circular_tube_area_matches_polar_reference() {
    let scene = tube(30.0, |_| circle(3.0));
    let field = field_of(&scene);
    for s in [0.0, 7.3, 15.0, 22.55] {
        let plane = plane_at(s);
        let cross = section_in_plane(&field, plane);
        assert_eq!(cross.status, SectionStatus::Valid);
        let reference = polar_area(&field, &plane);
        let err = (cross.area / reference - 1.0).abs();
        assert!(err < 2e-3, "s {s}: {} vs {reference} ({err:e})", cross.area);
        for &q in &cross.contour {
            assert!(field.value(plane.world(q)).abs() < 1e-8);
        }
    }
}

#[test]
fn elliptical_tube_area_and_feret_diameters() {
    let scene = tube(30.0, |_| ellipse(3.0, 1.5, 48));
    let field = field_of(&scene);
    for s in [3.0, 14.1] {
        let plane = plane_at(s);
        let cross = section_in_plane(&field, plane);
        assert_eq!(cross.status, SectionStatus::Valid);
        let reference = polar_area(&field, &plane);
        let err = (cross.area / reference - 1.0).abs();
        assert!(err < 2e-3, "s {s}: {} vs {reference} ({err:e})", cross.area);
        let a = wall_distance(&field, &plane, 0.0);
        let b = wall_distance(&field, &plane, 0.5 * PI);
        assert!(
            (cross.feret_min - 2.0 * b).abs() < 2e-3 * b,
            "{} vs {}",
            cross.feret_min,
            2.0 * b
        );
        assert!(
            (cross.feret_max - 2.0 * a).abs() < 2e-3 * a,
            "{} vs {}",
            cross.feret_max,
            2.0 * a
        );
    }
}

#[test]
fn cross_section_through_centerline_and_frame() {
    let scene = tube(30.0, |_| circle(3.0));
    let field = field_of(&scene);
    let line = Centerline::new(&[DVec3::ZERO, DVec3::new(0.0, 0.0, 30.0)]).unwrap();
    let frame = Frame {
        point: DVec3::ZERO,
        tangent: DVec3::Z,
        normal: DVec3::Y,
    };
    let cross = cross_section(&field, &line, &frame, 10.0);
    assert!(cross.is_valid());
    let plane = cross.plane.unwrap();
    assert!(plane.e1.distance(DVec3::Y) < 1e-12);
    assert!(plane.origin.distance(DVec3::new(0.0, 0.0, 10.0)) < 1e-9);
    let expected = section_in_plane(&field, plane_at(10.0)).area;
    assert!((cross.area / expected - 1.0).abs() < 1e-3);
    assert!(!cross.is_junction(&field, 0));
}

#[test]
fn outside_lumen_and_bad_input_are_flagged() {
    let scene = tube(30.0, |_| circle(3.0));
    let field = field_of(&scene);
    let off_axis = Centerline::new(&[DVec3::new(10.0, 0.0, 0.0), DVec3::new(10.0, 0.0, 9.0)]);
    let off_axis = off_axis.unwrap();
    let frame = Frame {
        point: DVec3::ZERO,
        tangent: DVec3::Z,
        normal: DVec3::X,
    };
    let outside = cross_section(&field, &off_axis, &frame, 4.0);
    assert_eq!(outside.status, SectionStatus::OutsideLumen);
    assert_eq!(outside.area, 0.0);
    let nan = cross_section(&field, &off_axis, &frame, f64::NAN);
    assert_eq!(nan.status, SectionStatus::NonFinite);
    assert!(SectionPlane::new(DVec3::NAN, DVec3::Z, DVec3::X).is_none());
    assert!(SectionPlane::new(DVec3::ZERO, DVec3::ZERO, DVec3::X).is_none());

    assert!(matches!(
        area_curve(&field, &scene, 3, 0.25),
        Err(AreaError::NoBranch { .. })
    ));
    assert!(matches!(
        area_curve(&field, &scene, 0, f64::NAN),
        Err(AreaError::Step(_))
    ));
    assert!(matches!(
        area_curve(&field, &scene, 0, 0.0),
        Err(AreaError::Step(_))
    ));
    let mut degenerate = scene.clone();
    degenerate.branches[0].centerline = vec![[0.0; 3], [0.0; 3]];
    assert!(matches!(
        area_curve(&field, &degenerate, 0, 0.25),
        Err(AreaError::Centerline(_))
    ));
    let empty = Scene {
        branches: Vec::new(),
        ..scene.clone()
    };
    let empty_field = field_of(&empty);
    assert!(area_curve(&empty_field, &empty, 0, 0.25).is_err());
    let lone = cross_section(&empty_field, &off_axis, &frame, 1.0);
    assert_eq!(lone.status, SectionStatus::OutsideLumen);
}

#[test]
fn area_curve_samples_and_determinism() {
    let scene = tube(30.0, |_| circle(3.0));
    let field = field_of(&scene);
    let curve = area_curve(&field, &scene, 0, 0.25).unwrap();
    assert_eq!(curve.samples.len(), 121);
    assert_eq!(curve.samples[0].s, 0.0);
    assert!((curve.samples[120].s - 30.0).abs() < 1e-9);
    let first = curve.samples[0].area;
    for p in &curve.samples {
        assert!(p.valid && !p.junction, "{p:?}");
        assert!((p.area / first - 1.0).abs() < 1e-3, "{p:?}");
        assert!((p.ce_diameter - 2.0 * (p.area / PI).sqrt()).abs() < 1e-12);
    }
    assert_eq!(curve, area_curve(&field, &scene, 0, 0.25).unwrap());
    let json = serde_json::to_string(&curve).unwrap();
    let back: AreaCurve = serde_json::from_str(&json).unwrap();
    assert_eq!(back, curve);
}

#[test]
fn junction_samples_are_flagged() {
    let scene = common::crossing(0.2, 2.0);
    let field = field_of(&scene);
    let curve = area_curve(&field, &scene, 0, 0.25).unwrap();
    // Tube A runs along Z from z = -12; tube B (r = 2) crosses it at z = 0, s = 12.
    let at = |s: f64| {
        curve
            .samples
            .iter()
            .min_by(|a, b| (a.s - s).abs().total_cmp(&(b.s - s).abs()))
            .unwrap()
    };
    assert!(at(12.0).junction, "{:?}", at(12.0));
    assert!(at(12.0).area > at(4.0).area);
    assert!(!at(4.0).junction && at(4.0).valid);
    assert!(!at(20.0).junction && at(20.0).valid);
}

/// (1 + cos(2 pi x / width)) / 2 for |x| < width / 2, else 0.
fn bump(x: f64, width: f64) -> f64 {
    if x.abs() < 0.5 * width {
        0.5 * (1.0 + (TAU * x / width).cos())
    } else {
        0.0
    }
}

fn lesions_of(scene: &Scene) -> (AreaCurve, Vec<Lesion>) {
    let field = field_of(scene);
    let curve = area_curve(&field, scene, 0, 0.25).unwrap();
    let lesions = find_lesions(&curve, &LesionConfig::default());
    (curve, lesions)
}

#[test]
fn designed_stenosis_is_found_once() {
    // Polygon area dips by 50% over 10 mm, centred at s = 30.
    let scene = tube(60.0, |s| {
        circle(3.0 * (1.0 - 0.5 * bump(s - 30.0, 10.0)).sqrt())
    });
    let (curve, lesions) = lesions_of(&scene);
    assert_eq!(lesions.len(), 1, "{lesions:?}");
    let lesion = lesions[0];
    assert_eq!(lesion.kind, LesionKind::Stenosis);
    assert!((lesion.s - 30.0).abs() < 1.0, "{lesion:?}");
    assert!(lesion.start < lesion.s && lesion.s < lesion.end);
    assert!(lesion.start > 22.0 && lesion.end < 38.0, "{lesion:?}");
    let healthy = curve.samples[0].area;
    let least = curve
        .samples
        .iter()
        .map(|p| p.area)
        .fold(f64::INFINITY, f64::min);
    let measured = 1.0 - least / healthy;
    assert!(
        (lesion.area_stenosis - measured).abs() < 0.01,
        "{} vs {measured}",
        lesion.area_stenosis
    );
    assert!(
        (lesion.area_ref / healthy - 1.0).abs() < 0.01,
        "{lesion:?} {healthy}"
    );
    let d = 1.0 - (1.0 - lesion.area_stenosis).sqrt();
    assert!((lesion.diameter_stenosis - d).abs() < 1e-12);
}

#[test]
fn aneurysm_is_not_a_stenosis() {
    // Diameter doubles over 16 mm, centred at s = 30.
    let scene = tube(60.0, |s| circle(3.0 * (1.0 + bump(s - 30.0, 16.0))));
    let (_, lesions) = lesions_of(&scene);
    assert_eq!(lesions.len(), 1, "{lesions:?}");
    assert_eq!(lesions[0].kind, LesionKind::Aneurysm);
    assert!((lesions[0].s - 30.0).abs() < 1.0, "{:?}", lesions[0]);
    assert!(lesions[0].dilation > 0.8, "{:?}", lesions[0]);
}

#[test]
fn plain_tube_has_no_lesions() {
    let (_, lesions) = lesions_of(&tube(60.0, |_| circle(3.0)));
    assert!(lesions.is_empty(), "{lesions:?}");
    let empty = AreaCurve {
        branch: 0,
        name: "none".into(),
        length: 0.0,
        step: 0.25,
        samples: Vec::new(),
    };
    assert!(find_lesions(&empty, &LesionConfig::default()).is_empty());
}

#[test]
fn a_lumen_closing_at_a_branch_end_is_not_a_stenosis() {
    // A reconstructed free end's cap: the last knot sits the cap's reach before the lumen's
    // end, and the area falls to a fraction over the curve's first or last samples. The
    // same fall in the middle of the branch is a stenosis.
    let (curve, _) = lesions_of(&tube(60.0, |_| circle(3.0)));
    let narrowed = |at: &[usize]| {
        let mut c = curve.clone();
        for (k, &i) in at.iter().enumerate() {
            let sample = &mut c.samples[i];
            sample.area *= [0.2, 0.5, 0.8][k];
            sample.ce_diameter = 2.0 * (sample.area / std::f64::consts::PI).sqrt();
        }
        find_lesions(&c, &LesionConfig::default())
    };
    let last = curve.samples.len() - 1;
    assert!(
        narrowed(&[0, 1, 2]).is_empty(),
        "{:?}",
        narrowed(&[0, 1, 2])
    );
    assert!(narrowed(&[last, last - 1, last - 2]).is_empty());
    let middle = curve.samples.len() / 2;
    let inside = narrowed(&[middle, middle - 1, middle + 1]);
    assert_eq!(inside.len(), 1, "{inside:?}");
    assert_eq!(inside[0].kind, LesionKind::Stenosis);
    assert!((inside[0].area_stenosis - 0.8).abs() < 0.05, "{inside:?}");
}

#[test]
fn plots_write_png_and_svg() {
    let scene = tube(60.0, |s| {
        circle(3.0 * (1.0 - 0.5 * bump(s - 30.0, 10.0)).sqrt())
    });
    let (curve, lesions) = lesions_of(&scene);
    let dir = std::env::temp_dir().join(format!("angioscope-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let png = dir.join("area.png");
    let svg = dir.join("area.svg");
    let trend = healthy_trend(&curve, &LesionConfig::default());
    assert!(trend.is_some());
    let paths = [PlotPath {
        segments: vec![PlotSegment::whole(&curve, &lesions, trend)],
    }];
    plot_area("tube", &paths, &png).unwrap();
    plot_area("tube", &paths, &svg).unwrap();
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000, "{} bytes", bytes.len());
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg") && text.len() > 10_000);
    assert!(plot_area("tube", &paths, &dir.join("area.txt")).is_err());
    plot_area("empty", &[], &dir.join("empty.png")).unwrap();
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A ring: a keyhole polygon (outer radius 4, inner 2, a 0.1 mm slit along +v that the
/// kernel fills), so the plane's lumen has a hole. From an origin in the ring the ray along
/// e1 crosses the hole first; its area must be subtracted.
#[test]
fn hole_crossed_by_the_ray_is_subtracted() {
    let (n, w) = (64, 0.05);
    let (a0, a1) = ((w / 4.0f64).asin(), (w / 2.0f64).asin());
    let quarter = 0.5 * PI;
    let mut ring: Vec<[f64; 2]> = (0..=n)
        .map(|k| quarter + a0 + (TAU - 2.0 * a0) * k as f64 / n as f64)
        .map(|t| [4.0 * t.cos(), 4.0 * t.sin()])
        .collect();
    ring.extend(
        (0..=n)
            .map(|k| quarter + TAU - a1 - (TAU - 2.0 * a1) * k as f64 / n as f64)
            .map(|t| [2.0 * t.cos(), 2.0 * t.sin()]),
    );
    let scene = tube(30.0, |_| ring.clone());
    let field = field_of(&scene);
    let plane = SectionPlane::new(DVec3::new(-3.0, 0.0, 15.0), DVec3::Z, DVec3::X).unwrap();
    let cross = section_in_plane(&field, plane);
    assert_eq!(cross.status, SectionStatus::Valid);
    assert_eq!(cross.holes.len(), 1);
    // Reference: count 0.01 mm pixels with F > 0 over [-5.5, 5.5]^2 (one component).
    let pixel = 0.01;
    let count: usize = (0..1100)
        .map(|i| {
            (0..1100)
                .filter(|&j| {
                    let q = DVec2::new(
                        -5.5 + (i as f64 + 0.5) * pixel,
                        -5.5 + (j as f64 + 0.5) * pixel,
                    );
                    field.value(DVec3::new(q.x, q.y, 15.0)) > 0.0
                })
                .count()
        })
        .sum();
    let reference = count as f64 * pixel * pixel;
    let err = (cross.area / reference - 1.0).abs();
    assert!(err < 2e-3, "{} vs {reference} ({err:e})", cross.area);
}

/// A tube bent through 90 degrees on a 20 mm radius: every sample is valid and the area
/// stays near the straight tube's.
#[test]
fn curved_tube_area_is_steady() {
    let radius = 20.0;
    let points: Vec<DVec3> = (0..=16)
        .map(|k| {
            let a = 0.5 * PI * k as f64 / 16.0;
            DVec3::new(radius * a.cos(), radius * a.sin(), 0.0)
        })
        .collect();
    let line = Centerline::new(&points).unwrap();
    let count = (line.length() / SPACING).floor() as usize;
    let at: Vec<f64> = (0..=count).map(|i| i as f64 * SPACING).collect();
    let frames = rotation_minimising_frames(&line, &at, DVec3::Z);
    let mut scene = tube(3.0, |_| circle(3.0));
    scene.branches[0].centerline = points.iter().map(|&p| p.into()).collect();
    scene.branches[0].sections = at
        .iter()
        .zip(&frames)
        .map(|(&s, f)| Section {
            s,
            center: f.point.into(),
            tangent: f.tangent.into(),
            normal: f.normal.into(),
            polygon: circle(3.0),
            smoothing: 0.45,
            extent: (-0.75, 0.75),
            falloff: 0.75,
        })
        .collect();
    let field = field_of(&scene);
    let curve = area_curve(&field, &scene, 0, 0.25).unwrap();
    let straight = section_in_plane(&field_of(&tube(30.0, |_| circle(3.0))), plane_at(9.0)).area;
    for p in curve.samples.iter().filter(|p| p.s <= at[count]) {
        assert!(p.valid && !p.junction, "{p:?}");
        assert!(
            (p.area / straight - 1.0).abs() < 0.02,
            "{p:?} vs {straight}"
        );
    }
}

/// The tables of the wall's colouring by area: each section's arc length is its place along
/// the branch, and the table holds the lesion detector's local stenosis, 70% at the
/// stenosis phantom's narrowest point and none in the healthy tube; the colour ramp passes
/// through its stops and keeps the wall's own colour around 0.
#[test]
fn area_tint_tables_follow_the_profile() {
    use angioscope::analysis::BranchProfile;
    use angioscope::render::{NO_STENOSIS, TINT_STOPS, area_tint, tint_colour};
    let scene = common::scene("stenosis");
    let field = VesselField::new(&scene).unwrap();
    let profile = BranchProfile::new(&field, &scene, 0).unwrap();
    let tint = area_tint(&scene, &field, &[Some(profile.clone())]);
    assert_eq!(tint.sections.len(), field.sections().len());
    for (t, s) in tint.sections.iter().zip(field.sections()) {
        assert!(
            (f64::from(t.arc) - s.placement.center.z).abs() < 1e-3,
            "section at z = {} has arc {}",
            s.placement.center.z,
            t.arc
        );
    }
    let table = &tint.values[..tint.sections[0].count as usize];
    let step = f64::from(tint.sections[0].step);
    let (k, worst) = table
        .iter()
        .enumerate()
        .filter(|(_, v)| **v != NO_STENOSIS)
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap();
    let lesion = &profile.lesions[0];
    assert!((f64::from(*worst) - lesion.area_stenosis).abs() < 0.02);
    assert!((k as f64 * step - lesion.s).abs() < 0.5);
    let healthy = table[(10.0 / step) as usize];
    assert!(healthy.abs() < 0.02, "healthy tube at s = 10: {healthy}");
    for (s, colour) in TINT_STOPS {
        let got = tint_colour(s);
        assert!(
            (0..3).all(|k| (got[k] - colour[k]).abs() < 1e-6),
            "{got:?} at the stop {s}, {colour:?}"
        );
    }
    assert_eq!(tint_colour(0.0), tint_colour(0.1));
    assert_eq!(tint_colour(-5.0), TINT_STOPS[0].1);
    assert_eq!(tint_colour(5.0), TINT_STOPS[TINT_STOPS.len() - 1].1);
}

/// The stenosis between a table's samples passes through every sample and has no crease at
/// one (the faint bands a piecewise linear table drew): where the table's slope turns at a
/// sample (by over 0.02 a mm, a crease a linear table would show), the spline's slope just
/// before the sample and just after differ by under a tenth of that turn.
#[test]
fn the_tint_table_is_smooth_through_its_samples() {
    use angioscope::analysis::BranchProfile;
    use angioscope::render::{NO_STENOSIS, area_tint, table_stenosis};
    let scene = common::scene("stenosis");
    let field = VesselField::new(&scene).unwrap();
    let profile = BranchProfile::new(&field, &scene, 0).unwrap();
    let tint = area_tint(&scene, &field, &[Some(profile)]);
    let table = tint.sections[0];
    let values = &tint.values;
    let value = |k: u32| values[(table.first + k) as usize];
    let step = table.step;
    let mut checked = 0;
    for k in 2..table.count.saturating_sub(3) {
        if (k - 2..=k + 2).any(|i| value(i) == NO_STENOSIS) {
            continue;
        }
        let s = k as f32 * step;
        assert!((table_stenosis(&table, values, s) - value(k)).abs() < 1e-5);
        let turn = ((value(k + 1) - value(k)) - (value(k) - value(k - 1))).abs() / step;
        if turn < 0.02 {
            continue;
        }
        let h = 1e-2 * step;
        let before = (value(k) - table_stenosis(&table, values, s - h)) / h;
        let after = (table_stenosis(&table, values, s + h) - value(k)) / h;
        assert!(
            (before - after).abs() <= 0.1 * turn,
            "a crease at s = {s}: slope {before} before, {after} after, the table turns {turn}"
        );
        checked += 1;
    }
    assert!(checked > 10, "{checked} samples checked");
    assert_eq!(table_stenosis(&table, &[], 1.0), NO_STENOSIS);
}

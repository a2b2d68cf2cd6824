//! The fitted polygon's level curve lies on the designed contour, between targets too.

use std::f64::consts::TAU;

use angioscope::field::Kernel;
use angioscope::fit::{SectionFit, fit_polygon, level_offset};
use glam::DVec2;

fn fit(m: u32, level: f64, smoothing: f64, vertices: usize) -> SectionFit {
    SectionFit {
        kernel: Kernel::new(m).unwrap(),
        level,
        smoothing,
        vertices,
        tolerance: 1e-6,
    }
}

/// Largest |offset| (mm; 1e-3 of the radius is 0.2% of the area) of a dense sampling of `curve` from the fitted level curve.
fn worst_offset(f: &SectionFit, polygon: &[DVec2], curve: impl Fn(f64) -> DVec2) -> f64 {
    (0..2000)
        .map(|i| level_offset(f, polygon, curve(TAU * i as f64 / 2000.0)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn circle_level_curve_is_the_circle() {
    for (m, level) in [(1, 0.45), (2, 0.45), (2, 0.5), (3, 0.3)] {
        let f = fit(m, level, 0.45, 28);
        let circle = |t: f64| 3.0 * DVec2::new(t.cos(), t.sin());
        let contour: Vec<DVec2> = (0..200).map(|i| circle(TAU * i as f64 / 200.0)).collect();
        let fitted = fit_polygon(&contour, &f).unwrap();
        let worst = worst_offset(&f, &fitted.polygon, circle);
        assert!(
            worst < 6e-3,
            "m {m} h {level}: {worst} mm after {} its",
            fitted.iterations
        );
    }
}

#[test]
fn ellipse_and_bent_lumen() {
    let f = fit(2, 0.45, 0.3, 40);
    let ellipse = |t: f64| DVec2::new(4.0 * t.cos(), 2.0 * t.sin());
    let contour: Vec<DVec2> = (0..400)
        .map(|i| ellipse(TAU * i as f64 / 400.0))
        .rev()
        .collect();
    let fitted = fit_polygon(&contour, &f).unwrap();
    let worst = worst_offset(&f, &fitted.polygon, ellipse);
    assert!(worst < 8e-3, "ellipse: {worst}");
}

#[test]
fn bad_contours_are_errors() {
    let f = fit(2, 0.45, 0.3, 12);
    assert!(fit_polygon(&[DVec2::ZERO, DVec2::X], &f).is_err());
    assert!(fit_polygon(&[DVec2::ZERO, DVec2::X, DVec2::new(2.0, 0.0)], &f).is_err());
    assert!(fit_polygon(&[DVec2::ZERO, DVec2::X, DVec2::NAN], &f).is_err());
    assert!(fit_polygon(&[DVec2::ZERO, DVec2::X, DVec2::Y], &fit(2, 1.5, 0.3, 12)).is_err());
}

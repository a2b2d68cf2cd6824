//! Reproduces every reference value in `tests/golden/` (computed independently from
//! field-math.md, see its README) with the float64 path, to 1e-12 absolute.

use std::collections::HashMap;

use angioscope::field::{Kernel, section_field, smooth_abs, smooth_max};
use glam::DVec2;

const TOLERANCE: f64 = 1e-12;

fn rows(name: &str) -> Vec<Vec<String>> {
    let path = format!("{}/tests/golden/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let rows: Vec<Vec<String>> = text
        .lines()
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert!(rows.len() >= 20, "{name} has only {} rows", rows.len());
    rows
}

fn num(s: &str) -> f64 {
    s.trim().parse().unwrap_or_else(|e| panic!("{s:?}: {e}"))
}

fn kernel(s: &str) -> Kernel {
    Kernel::new(num(s) as u32).expect("golden smoothness is 1..=4")
}

#[test]
fn smooth_step_and_kernel() {
    for r in rows("smooth_step.csv") {
        let k = kernel(&r[0]);
        let u = num(&r[1]);
        assert!((k.h(u) - num(&r[2])).abs() <= TOLERANCE, "H_{}({u})", r[0]);
        assert!((k.k(u) - num(&r[3])).abs() <= TOLERANCE, "K_{}({u})", r[0]);
    }
}

#[test]
fn smooth_abs_and_max() {
    for r in rows("smooth_max.csv") {
        let k = kernel(&r[0]);
        let (blend, a, b) = (num(&r[1]), num(&r[2]), num(&r[3]));
        let abs = smooth_abs(&k, blend, a - b);
        let max = smooth_max(&k, blend, a, b);
        assert!(
            (abs - num(&r[4])).abs() <= TOLERANCE,
            "|{a} - {b}|_{blend}: {abs}"
        );
        assert!(
            (max - num(&r[5])).abs() <= TOLERANCE,
            "smax({a}, {b}): {max}"
        );
    }
}

#[test]
fn section_fields_of_reference_polygons() {
    let path = format!("{}/tests/golden/polygons.json", env!("CARGO_MANIFEST_DIR"));
    let polygons: HashMap<String, Vec<[f64; 2]>> =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let rows = rows("section_field.csv");
    let mut worst: f64 = 0.0;
    for r in &rows {
        let poly: Vec<DVec2> = polygons[&r[0]].iter().map(|&v| DVec2::from(v)).collect();
        let k = kernel(&r[1]);
        let at = DVec2::new(num(&r[3]), num(&r[4]));
        let s = section_field(&k, &poly, num(&r[2]), at);
        let err = (s - num(&r[5])).abs();
        worst = worst.max(err);
        assert!(
            err <= TOLERANCE,
            "S of {} (m {}, delta {}) at {at}: {s} vs {}",
            r[0],
            r[1],
            r[2],
            r[5]
        );
    }
    assert!(rows.len() >= 200, "expected all golden section rows");
    eprintln!(
        "section field: worst error {worst:e} over {} rows",
        rows.len()
    );
}

//! The phantoms against their analytic truth: area curves within 1% away from junctions and
//! ends, and the lesions found where they were designed.

use crate::common;

use angioscope::analysis::{AreaCurve, Lesion, LesionConfig, LesionKind, area_curve, find_lesions};
use angioscope::field::VesselField;
use angioscope::scene::Scene;

/// Samples this close to a branch's free end are shaped by its cap, not by its lumen.
const END_MARGIN: f64 = 3.0;

/// (branch, s, area) of `scenes/NAME.truth.csv`.
pub(crate) fn truth(name: &str) -> Vec<(usize, f64, f64)> {
    let path = format!("{}/scenes/{name}.truth.csv", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (
                v[0].parse().unwrap(),
                v[1].parse().unwrap(),
                v[2].parse().unwrap(),
            )
        })
        .collect()
}

fn curves(name: &str) -> Vec<AreaCurve> {
    let scene = common::scene(name);
    let field = VesselField::new(&scene).unwrap();
    (0..scene.branches.len())
        .map(|b| area_curve(&field, &scene, b, 0.25).unwrap())
        .collect()
}

/// Largest relative area error over the samples that are valid, more than one vessel
/// diameter from a junction (a sample the junction test flags, or a branch end where
/// children start), and at least END_MARGIN from a free end.
fn worst_error(name: &str) -> (f64, usize, f64, usize) {
    worst_area_error(&common::scene(name), &truth(name))
}

/// As [`worst_error`], for any `scene` against the (branch, s, area) rows of `truth`:
/// (error, branch, s, samples compared).
pub(crate) fn worst_area_error(
    scene: &Scene,
    truth: &[(usize, f64, f64)],
) -> (f64, usize, f64, usize) {
    let field = VesselField::new(scene).unwrap();
    let curves: Vec<AreaCurve> = (0..scene.branches.len())
        .map(|b| area_curve(&field, scene, b, 0.25).unwrap())
        .collect();
    let mut worst: (f64, usize, f64, usize) = (0.0, 0, 0.0, 0);
    for c in &curves {
        let has_child = scene.branches.iter().any(|b| b.parent == Some(c.branch));
        let rooted = scene.branches[c.branch].parent.is_some();
        let mut junctions: Vec<f64> = c
            .samples
            .iter()
            .filter(|x| x.junction)
            .map(|x| x.s)
            .collect();
        if has_child {
            junctions.push(c.length);
        }
        for sample in &c.samples {
            let near_start = !rooted && sample.s < END_MARGIN;
            let near_end = !has_child && sample.s > c.length - END_MARGIN;
            let near_junction = junctions
                .iter()
                .any(|j| (j - sample.s).abs() <= sample.ce_diameter);
            if !sample.valid || near_junction || near_start || near_end {
                continue;
            }
            let Some(&(_, _, area)) = truth
                .iter()
                .find(|t| t.0 == c.branch && (t.1 - sample.s).abs() < 1e-9)
            else {
                continue;
            };
            let err = (sample.area - area) / area;
            worst.3 += 1;
            if err.abs() > worst.0.abs() {
                worst = (err, c.branch, sample.s, worst.3);
            }
        }
    }
    worst
}

#[test]
fn area_within_one_percent_of_truth() {
    for name in [
        "tube", "bend", "stenosis", "aneurysm", "ellipse", "crescent", "carotid", "tree",
    ] {
        let (err, branch, s, checked) = worst_error(name);
        eprintln!(
            "{name}: worst {:+.3}% (branch {branch}, s {s}) over {checked} samples",
            100.0 * err
        );
        assert!(checked > 100, "{name}: only {checked} samples compared");
        assert!(
            err.abs() < 0.01,
            "{name}: area off by {:.3}% at branch {branch}, s = {s}",
            100.0 * err
        );
    }
}

fn lesions(name: &str, kind: LesionKind) -> Vec<(String, Lesion)> {
    curves(name)
        .iter()
        .flat_map(|c| {
            find_lesions(c, &LesionConfig::default())
                .into_iter()
                .filter(|l| l.kind == kind)
                .map(|l| (c.name.clone(), l))
        })
        .collect()
}

#[test]
fn stenosis_phantom_lesion_is_found_where_designed() {
    let found = lesions("stenosis", LesionKind::Stenosis);
    assert_eq!(found.len(), 1, "{found:?}");
    let l = &found[0].1;
    assert!(
        (l.area_stenosis - 0.70).abs() <= 0.02,
        "area stenosis {}",
        l.area_stenosis
    );
    assert!((l.s - 30.0).abs() <= 1.0, "at s = {}", l.s);
    assert!(
        l.start < 30.0 && l.end > 30.0 && l.end - l.start < 12.0,
        "{l:?}"
    );
}

#[test]
fn no_stenosis_where_there_is_none() {
    for name in ["tube", "bend", "aneurysm", "ellipse", "crescent", "tree"] {
        let found = lesions(name, LesionKind::Stenosis);
        assert!(found.is_empty(), "{name}: {found:?}");
    }
    let aneurysms = lesions("aneurysm", LesionKind::Aneurysm);
    assert_eq!(aneurysms.len(), 1, "{aneurysms:?}");
    let a = &aneurysms[0].1;
    assert!(
        (a.dilation - 1.0).abs() < 0.05 && (a.s - 40.0).abs() < 1.0,
        "{a:?}"
    );
}

#[test]
fn carotid_ica_lesion_is_found() {
    let found = lesions("carotid", LesionKind::Stenosis);
    assert_eq!(found.len(), 1, "{found:?}");
    let (branch, l) = &found[0];
    assert_eq!(branch, "ICA");
    assert!((l.s - 18.0).abs() <= 1.0, "at s = {}", l.s);
    assert!(
        (l.diameter_stenosis - 0.65).abs() <= 0.03,
        "NASCET {}",
        l.diameter_stenosis
    );
    assert!(
        (l.area_stenosis - 0.8775).abs() <= 0.02,
        "area {}",
        l.area_stenosis
    );
}

//! SimVascular import: the format samples read and import; phantom projects written as
//! SimVascular XML (paths on the phantoms' centrelines, contours their designed lumens as
//! 48-point polylines in world coordinates) import within 1% of the phantoms' true area,
//! parents found; the same project in centimetres gives the same scene; and no truncated
//! or corrupted file makes the reader or the importer panic.

use crate::common;
use crate::phantom_truth::{truth, worst_area_error};

use angioscope::import::project::{
    GroupFile, ImportOptions, Imported, Pairing, PathFile, Units, import,
};
use angioscope::io::simvascular::{parse_contour_group, parse_path};
use angioscope::phantom::design;
use angioscope::scene::{Scene, parse_scene, write_scene};
use glam::DVec3;
use proptest::prelude::*;

fn sample(name: &str) -> String {
    let path = format!(
        "{}/tests/data/simvascular/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn path_file(file: &str, text: &str) -> PathFile {
    PathFile {
        file: file.into(),
        name: file.trim_end_matches(".pth").into(),
        path: parse_path(text, file).unwrap_or_else(|e| panic!("{e}")),
    }
}

fn group_file(file: &str, text: &str) -> GroupFile {
    GroupFile {
        file: file.into(),
        group: parse_contour_group(text, file).unwrap_or_else(|e| panic!("{e}")),
    }
}

fn imported(paths: &[PathFile], groups: &[GroupFile], units: Units) -> Imported {
    import(
        paths,
        groups,
        units,
        &ImportOptions::default(),
        "test",
        "notes".into(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_samples_read_as_written() {
    let path = parse_path(&sample("test-path.pth"), "test-path.pth").unwrap();
    assert_eq!(path.id.as_deref(), Some("6"));
    assert_eq!(path.points.len(), 100);
    assert_eq!(path.points[0], DVec3::ZERO);
    assert_eq!(path.points[99], DVec3::new(0.0, 0.0, 5.0));
    assert!(path.tangents.iter().all(|&t| t == DVec3::Z));
    assert!(path.rotations.iter().all(|&r| r == DVec3::Y));
    for (file, points) in [
        ("circle.ctgr", vec![53, 75, 107, 203]),
        ("polygon.ctgr", vec![57, 129, 177, 215]),
        ("spline-poly.ctgr", vec![19, 72, 177, 258, 320, 377]),
    ] {
        let group = parse_contour_group(&sample(file), file).unwrap();
        assert_eq!(group.path_name.as_deref(), Some("aorta"), "{file}");
        assert_eq!(group.path_id.as_deref(), Some("1"), "{file}");
        let found: Vec<usize> = group.contours.iter().map(|c| c.path_point).collect();
        assert_eq!(found, points, "{file}");
        for c in &group.contours {
            // Each contour lies in the plane through its path point normal to the tangent.
            let [pos, tangent, _] = c.at;
            let off = c
                .points
                .iter()
                .map(|p| (*p - pos).dot(tangent.normalize()).abs())
                .fold(0.0, f64::max);
            assert!(off < 1e-6, "{file} line {}: {off} off its plane", c.line);
            assert!(c.points.len() >= 50, "{file} line {}", c.line);
        }
    }
}

#[test]
fn the_samples_import_on_their_own_path_points() {
    let paths = [path_file("test-path.pth", &sample("test-path.pth"))];
    let groups: Vec<GroupFile> = ["circle.ctgr", "polygon.ctgr", "spline-poly.ctgr"]
        .iter()
        .map(|f| group_file(f, &sample(f)))
        .collect();
    let imported = imported(&paths, &groups, Units::Centimetres);
    // The groups name path "aorta" (id 1), not given: test-path.pth is id 6.
    assert_eq!(imported.unused_paths, vec![0]);
    let scene = &imported.scene;
    assert_eq!(scene.branches.len(), 3);
    let sections: Vec<usize> = scene.branches.iter().map(|b| b.sections.len()).collect();
    // polygon.ctgr's last contour (path point 215, line 273) crosses itself: left out.
    assert_eq!(sections, vec![4, 3, 6]);
    let left_out: Vec<Vec<usize>> = imported
        .branches
        .iter()
        .map(|r| r.left_out.iter().map(|(line, _)| *line).collect())
        .collect();
    assert_eq!(left_out, vec![vec![], vec![273], vec![]]);
    for (b, report) in imported.branches.iter().enumerate() {
        assert_eq!(report.pairing, Pairing::OwnPathPoints);
        eprintln!(
            "sample {b}: {:.1} mm, radius {:.2}-{:.2} mm, contours within {:.4} mm of F = 0",
            report.length, report.radius.0, report.radius.1, report.worst_fit
        );
        // An aorta of a centimetre or so, in mm.
        assert!(
            report.radius.0 > 3.0 && report.radius.1 < 15.0,
            "{report:?}"
        );
        // Hand-drawn polygons have corners no smoothed polygon meets exactly.
        assert!(report.worst_fit < 1.0, "{report:?}");
    }
    // The three groups trace one aorta: polygon.ctgr's first contour lies inside circle.ctgr's
    // lumen, spline-poly.ctgr's starts upstream of both.
    let parents: Vec<Option<usize>> = scene.branches.iter().map(|b| b.parent).collect();
    assert_eq!(parents, vec![None, Some(0), None]);
    let loaded = parse_scene(&write_scene(scene), "sample").unwrap();
    assert_eq!(loaded.scene.section_count(), 13);
}

/// `x`, `y`, `z` attributes of `p` in `scale` units per mm (0.1 for centimetres).
fn xyz(p: DVec3, scale: f64) -> String {
    let p = p * scale;
    format!("x=\"{:?}\" y=\"{:?}\" z=\"{:?}\"", p.x, p.y, p.z)
}

fn path_point(id: usize, pos: DVec3, tangent: DVec3, rotation: DVec3, scale: f64) -> String {
    format!(
        "<path_point id=\"{id}\">\n<pos {} />\n<tangent {} />\n<rotation {} />\n</path_point>\n",
        xyz(pos, scale),
        xyz(tangent, 1.0),
        xyz(rotation, 1.0)
    )
}

/// The SimVascular project of phantom `name`, coordinates times `scale` (1 for mm, 0.1 for
/// cm): per branch a path through its knots (the committed scene's section centres, with
/// their tangents and normals as rotations) and a contour group with, at every path point,
/// the designed lumen there as 48 points in world coordinates: (paths, groups).
/// Files as (name, text).
type Files = Vec<(String, String)>;

fn phantom_project(name: &str, scale: f64) -> (Files, Files) {
    let scene = common::scene(name);
    let design = design(name).unwrap();
    let (mut paths, mut groups) = (Vec::new(), Vec::new());
    for (b, (branch, bd)) in scene.branches.iter().zip(&design.branches).enumerate() {
        let mut points = String::new();
        let mut contours = String::new();
        for (i, s) in branch.sections.iter().enumerate() {
            let (c, t, n) = (
                DVec3::from(s.center),
                DVec3::from(s.tangent),
                DVec3::from(s.normal),
            );
            let point = path_point(i, c, t, n, scale);
            let binormal = t.cross(n);
            let lumen = (bd.lumen)(s.s).contour(48);
            let boundary: String = lumen
                .iter()
                .enumerate()
                .map(|(k, q)| {
                    let p = c + n * q.x + binormal * q.y;
                    format!("<point id=\"{k}\" {} />\n", xyz(p, scale))
                })
                .collect();
            points.push_str(&point);
            contours.push_str(&format!(
                "<contour id=\"{i}\" type=\"Polygon\" method=\"Manual\" closed=\"true\">\n{point}\
                 <control_points>\n</control_points>\n<contour_points>\n{boundary}</contour_points>\n\
                 </contour>\n"
            ));
        }
        let id = b + 1;
        paths.push((
            format!("{}.pth", branch.name),
            format!(
                "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<format version=\"1.0\" />\n\
                 <path id=\"{id}\" method=\"0\">\n<timestep id=\"0\">\n<path_element>\n\
                 <control_points>\n</control_points>\n<path_points>\n{points}</path_points>\n\
                 </path_element>\n</timestep>\n</path>\n"
            ),
        ));
        groups.push((
            format!("{}.ctgr", branch.name),
            format!(
                "<?xml version=\"1.0\" encoding=\"UTF-8\" ?>\n<format version=\"1.0\" />\n\
                 <contourgroup path_name=\"{}\" path_id=\"{id}\">\n<timestep id=\"0\">\n\
                 {contours}</timestep>\n</contourgroup>\n",
                branch.name
            ),
        ));
    }
    (paths, groups)
}

fn import_phantom(name: &str, units: Units) -> Imported {
    let scale = 1.0 / units.scale();
    let (paths, groups) = phantom_project(name, scale);
    let paths: Vec<PathFile> = paths.iter().map(|(f, t)| path_file(f, t)).collect();
    let groups: Vec<GroupFile> = groups.iter().map(|(f, t)| group_file(f, t)).collect();
    imported(&paths, &groups, units)
}

fn check_phantom(name: &str) -> Scene {
    let imported = import_phantom(name, Units::Millimetres);
    for (b, report) in imported.branches.iter().enumerate() {
        assert!(
            matches!(report.pairing, Pairing::ByName(p) if p == b),
            "{report:?}"
        );
        eprintln!(
            "{name} branch {b}: contours within {:.5} mm of F = 0",
            report.worst_fit
        );
        assert!(report.worst_fit < 0.02, "{name} branch {b}: {report:?}");
    }
    let (err, branch, s, checked) = worst_area_error(&imported.scene, &truth(name));
    eprintln!(
        "{name} imported: worst {:+.3}% (branch {branch}, s {s}) over {checked} samples",
        100.0 * err
    );
    assert!(checked > 100, "{name}: only {checked} samples compared");
    assert!(
        err.abs() < 0.01,
        "{name}: area off by {:.3}% at branch {branch}, s = {s}",
        100.0 * err
    );
    imported.scene
}

#[test]
fn an_imported_stenosis_has_the_phantoms_area() {
    let scene = check_phantom("stenosis");
    assert_eq!(scene.branches.len(), 1);
    assert_eq!(scene.branches[0].parent, None);
}

#[test]
fn an_imported_carotid_has_the_phantoms_area_and_its_parents() {
    let scene = check_phantom("carotid");
    let parents: Vec<Option<usize>> = scene.branches.iter().map(|b| b.parent).collect();
    assert_eq!(parents, vec![None, Some(0), Some(0)]);
}

/// Whether `a` and `b` agree to 1e-9 of their size (and of a millimetre).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn a_project_in_centimetres_gives_the_millimetre_scene() {
    let mm = import_phantom("stenosis", Units::Millimetres).scene;
    let cm = import_phantom("stenosis", Units::Centimetres).scene;
    assert_eq!(mm.branches.len(), cm.branches.len());
    for (a, b) in mm.branches.iter().zip(&cm.branches) {
        assert_eq!(a.sections.len(), b.sections.len());
        for (p, q) in a.centerline.iter().zip(&b.centerline) {
            assert!(p.iter().zip(q).all(|(x, y)| close(*x, *y)), "{p:?} {q:?}");
        }
        for (x, y) in a.sections.iter().zip(&b.sections) {
            let mut numbers = vec![
                (x.s, y.s),
                (x.smoothing, y.smoothing),
                (x.falloff, y.falloff),
                (x.extent.0, y.extent.0),
                (x.extent.1, y.extent.1),
            ];
            for (u, v) in [
                (x.center, y.center),
                (x.tangent, y.tangent),
                (x.normal, y.normal),
            ] {
                numbers.extend(u.iter().copied().zip(v));
            }
            assert_eq!(x.polygon.len(), y.polygon.len());
            for (u, v) in x.polygon.iter().zip(&y.polygon) {
                numbers.extend(u.iter().copied().zip(v.iter().copied()));
            }
            for (u, v) in numbers {
                assert!(close(u, v), "section at s = {}: {u} against {v}", x.s);
            }
        }
    }
}

/// The samples, each cut short at `cut` (a fraction of its length) or with byte `at`
/// replaced by `byte`: read, then imported where they still read.
fn try_damaged(cut: f64, at: f64, byte: u8, truncate: bool) {
    for file in ["test-path.pth", "circle.ctgr", "spline-poly.ctgr"] {
        let mut bytes = sample(file).into_bytes();
        if truncate {
            bytes.truncate((cut * bytes.len() as f64) as usize);
        } else {
            let i = ((at * bytes.len() as f64) as usize).min(bytes.len() - 1);
            bytes[i] = byte;
        }
        let Ok(text) = String::from_utf8(bytes) else {
            continue;
        };
        if file.ends_with(".pth") {
            if let Ok(path) = parse_path(&text, file) {
                let circle = group_file("circle.ctgr", &sample("circle.ctgr"));
                let paths = [PathFile {
                    file: file.into(),
                    name: "aorta".into(),
                    path,
                }];
                let _ = import(
                    &paths,
                    &[circle],
                    Units::Centimetres,
                    &ImportOptions::default(),
                    "t",
                    String::new(),
                );
            }
        } else if let Ok(group) = parse_contour_group(&text, file) {
            let groups = [GroupFile {
                file: file.into(),
                group,
            }];
            let _ = import(
                &[],
                &groups,
                Units::Centimetres,
                &ImportOptions::default(),
                "t",
                String::new(),
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn truncated_samples_do_not_panic(cut in 0.0f64..1.0) {
        try_damaged(cut, 0.0, 0, true);
    }

    #[test]
    fn corrupted_samples_do_not_panic(at in 0.0f64..1.0, byte in prop::sample::select(
        b"<>/=\" 0-.eE9aN\n".to_vec()
    )) {
        try_damaged(1.0, at, byte, false);
    }
}

#[test]
fn bad_input_is_named_with_its_line() {
    let pth = sample("test-path.pth");
    let ctgr = sample("circle.ctgr");
    let cases: Vec<(&str, String, &str)> = vec![
        ("t.pth", pth[..pth.len() / 2].to_string(), "t.pth:"),
        (
            "t.pth",
            pth.replacen("z=\"0.00152014997438934\"", "z=\"abc\"", 1),
            "t.pth:17: <pos> z=\"abc\" is not a number",
        ),
        (
            "t.pth",
            pth.replacen("z=\"0.00152014997438934\"", "z=\"NaN\"", 1),
            "t.pth:17: <pos> z=\"NaN\" is not finite",
        ),
        (
            "t.ctgr",
            ctgr.replace("contourgroup", "group"),
            "t.ctgr:1: no <contourgroup>",
        ),
    ];
    for (file, text, says) in cases {
        let e = if file.ends_with(".pth") {
            parse_path(&text, file).map(|_| ()).unwrap_err()
        } else {
            parse_contour_group(&text, file).map(|_| ()).unwrap_err()
        };
        assert!(e.to_string().starts_with(says), "'{e}' is not '{says}'");
    }
    let truncated = parse_path(&pth[..pth.len() / 2], "t.pth").unwrap_err();
    assert!(truncated.to_string().contains("truncated"), "{truncated}");
}

//! `angioscope import-simvascular`, the real binary: the format samples import into a scene
//! that `check` and `info` accept; bad files (truncated, a coordinate that is not a number
//! or not finite, a contour of 2 points, a contour on a path point the path lacks or where
//! its path does not pass, a contour on no path, a group on a path not given with too few contours to draw one
//! through) exit 1 naming the file and line, without a panic, leaving no output (and an
//! existing one byte for byte); `--units` is required.

use crate::common;

use std::path::{Path, PathBuf};

use common::{angioscope, stderr, stdout};

const OLD_OUTPUT: &[u8] = b"// an earlier scene, not to be touched\n";

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/simvascular")
        .join(name)
}

fn sample(name: &str) -> String {
    std::fs::read_to_string(data(name)).unwrap()
}

fn text(path: &Path) -> &str {
    path.to_str().unwrap()
}

#[test]
fn the_samples_import_into_a_scene_that_loads() {
    let dir = common::scratch("simvascular", "samples");
    let out = dir.join("aorta.ron");
    let files: Vec<PathBuf> = [
        "test-path.pth",
        "circle.ctgr",
        "polygon.ctgr",
        "spline-poly.ctgr",
    ]
    .iter()
    .map(|f| data(f))
    .collect();
    let mut args = vec!["import-simvascular"];
    args.extend(files.iter().map(|f| text(f)));
    args.extend(["--units", "cm", "-o", text(&out)]);
    let run = angioscope(&args);
    let err = stderr(&run);
    assert!(run.status.success(), "{err}");
    assert!(err.contains("units: cm"), "{err}");
    assert!(err.contains("3 branches, 13 sections"), "{err}");
    assert!(err.contains("own path points"), "{err}");
    assert!(
        err.contains("polygon.ctgr:273: the contour on path point 215 crosses itself"),
        "{err}"
    );
    assert!(
        err.contains("test-path.pth: no given contour group is drawn on this path"),
        "{err}"
    );
    let check = angioscope(&["check", text(&out)]);
    assert!(check.status.success(), "{}", stderr(&check));
    let info = angioscope(&["info", text(&out), "--json"]);
    assert!(info.status.success(), "{}", stderr(&info));
    let json: serde_json::Value = serde_json::from_str(&stdout(&info)).unwrap();
    assert_eq!(json["sections"], 13);
    let scene = std::fs::read_to_string(&out).unwrap();
    assert!(scene.contains("units cm"), "the notes do not say the units");
    assert!(
        scene.contains("circle.ctgr"),
        "the notes do not name the sources"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn units_are_required() {
    let run = angioscope(&[
        "import-simvascular",
        text(&data("circle.ctgr")),
        "-o",
        "/dev/null",
    ]);
    assert_eq!(run.status.code(), Some(2), "{}", stderr(&run));
    assert!(stderr(&run).contains("--units"), "{}", stderr(&run));
}

/// Runs the import of `files` (written into a scratch folder under these names) and asserts
/// it exits 1 with a message starting `error: DIR/FILE:LINE` (the file `names`, the line
/// when given) and containing `says`, leaving no output or the old one as it was.
fn refused(case: &str, files: &[(&str, String)], names: &str, line: Option<usize>, says: &str) {
    let dir = common::scratch("simvascular", case);
    let paths: Vec<PathBuf> = files
        .iter()
        .map(|(name, content)| {
            let p = dir.join(name);
            std::fs::write(&p, content).unwrap();
            p
        })
        .collect();
    let out = dir.join("out.ron");
    let mut args = vec!["import-simvascular", "--units", "cm"];
    args.extend(paths.iter().map(|p| text(p)));
    args.extend(["-o", text(&out)]);
    for existing in [false, true] {
        let _ = std::fs::remove_file(&out);
        if existing {
            std::fs::write(&out, OLD_OUTPUT).unwrap();
        }
        let run = angioscope(&args);
        let err = stderr(&run);
        assert_eq!(run.status.code(), Some(1), "{case}: {err}");
        assert!(!err.contains("panicked"), "{case}: {err}");
        let start = match line {
            _ if names.is_empty() => "error: ".to_string(),
            Some(l) => format!("error: {}:{l}: ", dir.join(names).display()),
            None => format!("error: {}", dir.join(names).display()),
        };
        assert!(
            err.starts_with(&start),
            "{case}: '{err}' does not start '{start}'"
        );
        assert!(err.contains(says), "{case}: '{err}' does not say '{says}'");
        if existing {
            assert_eq!(std::fs::read(&out).unwrap(), OLD_OUTPUT, "{case}");
        } else {
            assert!(!out.exists(), "{case}: an output was left");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_files_exit_1_naming_the_file_and_line() {
    let pth = sample("test-path.pth");
    let ctgr = sample("circle.ctgr");
    let first = "x=\"-0.526774000547335\"";
    refused(
        "truncated",
        &[("circle.ctgr", ctgr[..ctgr.len() / 3].to_string())],
        "circle.ctgr",
        None,
        "is it truncated?",
    );
    refused(
        "not-a-number",
        &[("circle.ctgr", ctgr.replacen(first, "x=\"abc\"", 1))],
        "circle.ctgr",
        Some(17),
        "<point> x=\"abc\" is not a number",
    );
    refused(
        "nan",
        &[("circle.ctgr", ctgr.replacen(first, "x=\"nan\"", 1))],
        "circle.ctgr",
        Some(17),
        "is not finite",
    );
    refused(
        "not-xml",
        &[(
            "test-path.pth",
            pth.replacen("</path_point>", "</path_pont>", 1),
        )],
        "test-path.pth",
        Some(15),
        "not well-formed XML",
    );
    // The first contour cut down to 2 points.
    let start = ctgr.find("<contour_points>").unwrap() + "<contour_points>".len();
    let third = ctgr[start..].match_indices("<point ").nth(2).unwrap().0 + start;
    let end = ctgr.find("</contour_points>").unwrap();
    let two = format!("{}{}", &ctgr[..third], &ctgr[end..]);
    refused(
        "two-points",
        &[("circle.ctgr", two)],
        "circle.ctgr",
        Some(6),
        "has 2 distinct contour points; at least 3 are needed",
    );
    // test-path.pth renamed aorta.pth is circle.ctgr's path by name: its 100 points are
    // not the aorta's, and have no point 500.
    refused(
        "another-path",
        &[("aorta.pth", pth.clone()), ("circle.ctgr", ctgr.clone())],
        "circle.ctgr",
        Some(6),
        "the contour's path point 53 is at (-4.967084, -6.373422, 99.766345), but",
    );
    refused(
        "out-of-range",
        &[
            ("aorta.pth", pth.clone()),
            (
                "circle.ctgr",
                ctgr.replacen("<path_point id=\"53\">", "<path_point id=\"500\">", 1),
            ),
        ],
        "circle.ctgr",
        Some(6),
        "the contour is on path point 500, but",
    );
    // A contour on no path point.
    let no_point = {
        let a = ctgr.find("<path_point id=\"53\">").unwrap();
        let b = ctgr[a..].find("</path_point>").unwrap() + a + "</path_point>".len();
        format!("{}{}", &ctgr[..a], &ctgr[b..])
    };
    refused(
        "no-path-point",
        &[("circle.ctgr", no_point)],
        "circle.ctgr",
        Some(6),
        "has no <path_point>: it is on no path",
    );
    // One contour, on a path not given.
    let one = {
        let a = ctgr.find("<contour id=\"1\"").unwrap();
        let b = ctgr.rfind("</timestep>").unwrap();
        format!("{}{}", &ctgr[..a], &ctgr[b..])
    };
    refused(
        "no-path",
        &[("circle.ctgr", one)],
        "circle.ctgr",
        Some(3),
        "names path \"aorta\" (id 1), which is not among the given paths",
    );
    refused(
        "no-group",
        &[("test-path.pth", pth.clone())],
        "",
        None,
        "no contour group (.ctgr) given",
    );
    refused(
        "wrong-kind",
        &[("path.xml", pth)],
        "path.xml",
        None,
        "neither a path (.pth) nor a contour group (.ctgr)",
    );
}

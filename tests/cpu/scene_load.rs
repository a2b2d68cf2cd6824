//! Reading, checking and writing scene files (`docs/scene-format.md`).

use std::panic::{AssertUnwindSafe, catch_unwind};

use angioscope::field::{Aabb, VesselField};
use angioscope::scene::{SceneError, load_scene, parse_scene, save_scene, write_scene};
use glam::DVec3;
use proptest::prelude::*;

const FILE: &str = "scenes/test.ron";

/// A valid two-branch scene, written by hand. Each section has a marker comment so that tests
/// can edit one value of one section. `s: 10` checks that an integer parses as f64.
const VALID: &str = r#"// A straight parent and one child leaving it.
Scene(
    format: 1,
    name: "Test bifurcation",
    field: Field(
        smoothness: 2,
        level: 0.45,
        blend: 0.2,
    ),
    branches: [
        Branch(
            name: "CCA",
            parent: None,
            centerline: [(0.0, 0.0, 0.0), (0.0, 0.0, 5.0), (0.0, 0.0, 10.0)],
            sections: [
                Section( // CCA 0
                    s: 0.0,
                    center: (0.0, 0.0, 0.0),
                    tangent: (0.0, 0.0, 1.0),
                    normal: (1.0, 0.0, 0.0),
                    polygon: [(3.0, 0.0), (0.0, 3.0), (-3.0, 0.0), (0.0, -3.0)],
                    smoothing: 0.4,
                    extent: (-2.5, 2.5),
                    falloff: 0.5,
                ),
                Section( // CCA 1
                    s: 10,
                    center: (0.0, 0.0, 10.0),
                    tangent: (0.0, 0.0, 1.0),
                    normal: (1.0, 0.0, 0.0),
                    polygon: [(3.0, 0.0), (2.1, 2.1), (0.0, 3.0), (-2.1, 2.1), (-3.0, 0.0), (0.0, -3.0)],
                    smoothing: 0.4,
                    extent: (-2.5, 2.5),
                    falloff: 0.5,
                ),
            ],
        ),
        Branch(
            name: "ICA",
            parent: Some(0),
            centerline: [(0.0, 0.0, 10.0), (0.0, 2.0, 15.0), /* bend */ (0.0, 4.0, 20.0)],
            sections: [
                Section( // ICA 0
                    s: 0.5,
                    center: (0.0, 0.2, 10.5),
                    tangent: (0.0, 0.6, 0.8),
                    normal: (1.0, 0.0, 0.0),
                    polygon: [(2.0, 0.0), (0.0, 2.0), (-2.0, 0.0), (0.0, -2.0)],
                    smoothing: 0.3,
                    extent: (-2.0, 2.0),
                    falloff: 0.4,
                ),
                Section( // ICA 1
                    s: 12.5,
                    center: (0.0, 4.0, 20.0),
                    tangent: (0.0, 0.6, 0.8),
                    normal: (1.0, 0.0, 0.0),
                    polygon: [(1.5, 0.0), (0.0, 1.5), (-1.5, 0.0), (0.0, -1.5)],
                    smoothing: 0.3,
                    extent: (-2.0, 2.0),
                    falloff: 0.4,
                ),
            ],
        ),
    ],
    camera: Some(CameraStart(position: (0.0, 0.0, 1.0), look_at: (0.0, 0.0, 10.0))),
    notes: Some("hand-written for tests"),
)
"#;

/// 1-based line and column (in chars) of byte offset `at` in `text`.
fn line_col(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
    (line, col)
}

/// Replaces the first `old` after the unique `context` with `new`. Returns the new text and
/// the position of the edited value: just after `name: ` if `old` has one, else `old` itself.
fn edit(text: &str, context: &str, old: &str, new: &str) -> (String, (usize, usize)) {
    assert_eq!(text.matches(context).count(), 1, "context {context:?}");
    let from = text.find(context).unwrap();
    let at = from + text[from..].find(old).unwrap_or_else(|| panic!("{old:?}"));
    let value = old.find(": ").map_or(0, |k| k + 2);
    let edited = format!("{}{}{}", &text[..at], new, &text[at + old.len()..]);
    (edited, line_col(text, at + value))
}

/// Parses `text`, expects an error, and checks that its message starts with `file:line:col: `
/// and contains every one of `parts`. Returns the message.
fn expect_error(text: &str, at: (usize, usize), parts: &[&str]) -> String {
    let message = parse_scene(text, FILE)
        .expect_err("should be rejected")
        .to_string();
    let prefix = format!("{FILE}:{}:{}: ", at.0, at.1);
    assert!(
        message.starts_with(&prefix),
        "{message:?} should start with {prefix:?}"
    );
    for part in parts {
        assert!(
            message.contains(part),
            "{message:?} should contain {part:?}"
        );
    }
    message
}

/// Edits one value and expects the error to point at it.
fn rejects(context: &str, old: &str, new: &str, parts: &[&str]) -> String {
    let (text, at) = edit(VALID, context, old, new);
    expect_error(&text, at, parts)
}

const ICA_1: &[&str] = &[r#"branch 1 "ICA", section 1 (s = 12.5): "#];
fn ica_1_and(extra: &str) -> Vec<&str> {
    let mut parts = ICA_1.to_vec();
    parts.push(extra);
    parts
}

#[test]
fn valid_scene_parses() {
    let loaded = parse_scene(VALID, FILE).unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    let scene = loaded.scene;
    assert_eq!(scene.format, 1);
    assert_eq!(scene.name, "Test bifurcation");
    assert_eq!(scene.field.smoothness, 2);
    assert_eq!(scene.branches.len(), 2);
    assert_eq!(scene.branches[1].parent, Some(0));
    assert_eq!(scene.branches[0].sections[1].s, 10.0);
    assert_eq!(scene.branches[1].sections[1].polygon.len(), 4);
    assert_eq!(scene.camera.unwrap().look_at, [0.0, 0.0, 10.0]);
    assert_eq!(scene.notes.as_deref(), Some("hand-written for tests"));
}

#[test]
fn unsupported_format_is_rejected() {
    rejects(
        "Scene(",
        "format: 1",
        "format: 2",
        &["scene: format 2 is not supported; this reader supports format 1"],
    );
}

#[test]
fn unsupported_format_is_named_even_with_unknown_fields() {
    let (text, at) = edit(VALID, "Scene(", "format: 1", "format: 7");
    let text = text.replace("    name:", "    shiny_new_field: true,\n    name:");
    expect_error(&text, at, &["format 7 is not supported"]);
}

#[test]
fn unknown_field_is_a_syntax_error_at_its_line() {
    let text = VALID.replace(
        "                    falloff: 0.4,\n                ),\n            ],",
        "                    falloff: 0.4,\n                    color: 3,\n                ),\n            ],",
    );
    let at = text.find("color").unwrap();
    let (line, _) = line_col(&text, at);
    let message = parse_scene(&text, FILE).unwrap_err().to_string();
    assert!(
        message.starts_with(&format!("{FILE}:{line}:")),
        "{message:?} should be on line {line}"
    );
    assert!(message.contains("color"), "{message:?}");
}

#[test]
fn missing_field_is_a_syntax_error() {
    let (text, _) = edit(VALID, "// ICA 1", "smoothing: 0.3,", "");
    let error = parse_scene(&text, FILE).unwrap_err();
    assert!(matches!(error, SceneError::Syntax { .. }), "{error:?}");
    let message = error.to_string();
    assert!(message.starts_with(&format!("{FILE}:")), "{message:?}");
    assert!(message.contains("smoothing"), "{message:?}");
}

#[test]
fn non_finite_numbers_are_rejected_everywhere() {
    rejects(
        "Field(",
        "level: 0.45",
        "level: NaN",
        &["field: level is NaN, must be a finite number"],
    );
    rejects(
        "Field(",
        "blend: 0.2",
        "blend: inf",
        &["field: blend is inf"],
    );
    rejects(
        "/* bend */ ",
        "4.0",
        "-1e309",
        &[
            r#"branch 1 "ICA": "#,
            "centerline[2][1] is -inf, must be a finite number",
        ],
    );
    rejects(
        "// ICA 1",
        "1.5, 0.0), (0.0, 1.5)",
        "NaN, 0.0), (0.0, 1.5)",
        &ica_1_and("polygon[0][0] is NaN"),
    );
    rejects("// ICA 1", "2.0)", "inf)", &ica_1_and("extent[1] is inf"));
    rejects(
        "// CCA 0",
        "s: 0.0",
        "s: NaN",
        &["section 0 (s = NaN): s is NaN"],
    );
    rejects(
        "// ICA 0",
        "10.5",
        "-inf",
        &["section 0 (s = 0.5): center[2] is -inf"],
    );
    rejects("// ICA 1", "0.8)", "NaN)", &ica_1_and("tangent[2] is NaN"));
    rejects(
        "// ICA 1",
        "1.0, 0.0",
        "inf, 0.0",
        &ica_1_and("normal[0] is inf"),
    );
    rejects(
        "// ICA 1",
        "smoothing: 0.3",
        "smoothing: NaN",
        &ica_1_and("smoothing is NaN"),
    );
    rejects(
        "// ICA 1",
        "falloff: 0.4",
        "falloff: inf",
        &ica_1_and("falloff is inf"),
    );
    rejects(
        "CameraStart(",
        "10.0)",
        "1e999)",
        &["camera: look_at[2] is inf"],
    );
}

#[test]
fn smoothness_must_be_1_to_4() {
    for bad in ["0", "5", "99999"] {
        rejects(
            "Field(",
            "smoothness: 2",
            &format!("smoothness: {bad}"),
            &[&format!("field: smoothness is {bad}, must be 1..=4")],
        );
    }
}

#[test]
fn level_must_be_in_open_unit_interval() {
    for bad in ["0.0", "1.0", "-0.5", "1e300"] {
        rejects(
            "Field(",
            "level: 0.45",
            &format!("level: {bad}"),
            &["field: level is", "must be in (0, 1)"],
        );
    }
}

#[test]
fn blend_must_be_between_0_and_level() {
    for bad in ["-0.01", "0.46"] {
        rejects(
            "Field(",
            "blend: 0.2",
            &format!("blend: {bad}"),
            &["field: blend is", "must be in [0, level] = [0, 0.45]"],
        );
    }
    let (text, _) = edit(VALID, "Field(", "blend: 0.2", "blend: 0.45");
    assert!(parse_scene(&text, FILE).is_ok());
}

#[test]
fn at_least_one_branch() {
    let mut scene = parse_scene(VALID, FILE).unwrap().scene;
    scene.branches.clear();
    let text = write_scene(&scene);
    let at = line_col(&text, text.find("branches: ").unwrap() + "branches: ".len());
    expect_error(
        &text,
        at,
        &["scene: has no branches; a scene needs at least 1"],
    );
}

#[test]
fn parent_must_exist() {
    rejects(
        "\"ICA\"",
        "parent: Some(0)",
        "parent: Some(2)",
        &[r#"branch 1 "ICA": parent 2 does not exist; the scene has 2 branches"#],
    );
    rejects(
        "\"ICA\"",
        "parent: Some(0)",
        "parent: Some(18446744073709551615)",
        &["parent 18446744073709551615 does not exist"],
    );
}

#[test]
fn parent_must_not_be_the_branch_itself() {
    rejects(
        "\"ICA\"",
        "parent: Some(0)",
        "parent: Some(1)",
        &[r#"branch 1 "ICA": parent 1 is the branch itself"#],
    );
}

#[test]
fn parent_must_not_be_a_descendant() {
    rejects(
        "\"CCA\"",
        "parent: None",
        "parent: Some(1)",
        &[r#"branch 0 "CCA": parent 1 is a descendant of this branch (cycle 0 -> 1 -> 0)"#],
    );
}

#[test]
fn centerline_needs_two_points() {
    rejects(
        "\"ICA\"",
        "centerline: [(0.0, 0.0, 10.0), (0.0, 2.0, 15.0), /* bend */ (0.0, 4.0, 20.0)]",
        "centerline: [(0.0, 0.0, 10.0)]",
        &[r#"branch 1 "ICA": centerline has 1 point(s), needs at least 2 distinct points"#],
    );
}

#[test]
fn consecutive_centerline_points_must_differ() {
    rejects(
        "/* bend */",
        "(0.0, 4.0, 20.0)",
        "(0.0, 2.0, 15.0)",
        &[r#"branch 1 "ICA": centerline points 1 and 2 are 0 mm apart"#],
    );
    rejects(
        "/* bend */",
        "(0.0, 4.0, 20.0)",
        "(0.0, 2.0, 15.0000000000001)",
        &[
            "centerline points 1 and 2 are 9.95e-14 mm apart",
            "at least 1e-6 mm apart",
        ],
    );
}

#[test]
fn lengths_beyond_a_kilometre_are_refused_where_the_field_would_overflow() {
    // Finite, but F's sums of squares and support boxes would not be: check refuses them with
    // their place, as every command that reads the scene does.
    rejects(
        "/* bend */ ",
        "4.0",
        "1e308",
        &["centerline[2][1] is 1e308, larger than 1e6 mm"],
    );
    rejects(
        "// ICA 1",
        "2.0)",
        "1e300)",
        &ica_1_and("extent[1] is 1e300"),
    );
    rejects(
        "// ICA 1",
        "smoothing: 0.3,",
        "smoothing: 2e6,",
        &ica_1_and("smoothing is 2e6, larger than 1e6 mm"),
    );
    rejects(
        "// ICA 1",
        "smoothing: 0.3,",
        "smoothing: 1e-300,",
        &ica_1_and("smoothing is 1e-300, must be at least 1e-6 mm"),
    );
}

#[test]
fn every_branch_needs_a_section() {
    let mut scene = parse_scene(VALID, FILE).unwrap().scene;
    scene.branches[1].sections.clear();
    let text = write_scene(&scene);
    let key = "sections: ";
    let at = line_col(&text, text.rfind(key).unwrap() + key.len());
    expect_error(
        &text,
        at,
        &[r#"branch 1 "ICA": has no sections; a branch needs at least 1"#],
    );
}

#[test]
fn tangent_must_be_unit() {
    rejects(
        "// ICA 1",
        "tangent: (0.0, 0.6, 0.8)",
        "tangent: (0.0, 0.612, 0.816)",
        &ica_1_and("tangent has length 1.0200, must be 1 +- 1e-3"),
    );
}

#[test]
fn normal_must_be_unit() {
    rejects(
        "// ICA 1",
        "normal: (1.0, 0.0, 0.0)",
        "normal: (0.99, 0.0, 0.0)",
        &ica_1_and("normal has length 0.9900, must be 1 +- 1e-3"),
    );
}

#[test]
fn tangent_and_normal_must_be_orthogonal() {
    rejects(
        "// ICA 1",
        "normal: (1.0, 0.0, 0.0)",
        "normal: (0.99955, 0.03, 0.0)",
        &ica_1_and("normal is not orthogonal to tangent: tangent . normal = 0.0180"),
    );
}

#[test]
fn polygon_needs_three_vertices() {
    rejects(
        "// ICA 1",
        "polygon: [(1.5, 0.0), (0.0, 1.5), (-1.5, 0.0), (0.0, -1.5)]",
        "polygon: [(1.5, 0.0), (0.0, 1.5)]",
        &ica_1_and("polygon has 2 vertices, needs at least 3"),
    );
}

#[test]
fn polygon_must_be_simple() {
    // A bow-tie: edges 0 and 2 cross; the error points at vertex 2.
    let (text, _) = edit(
        VALID,
        "// ICA 1",
        "(1.5, 0.0), (0.0, 1.5), (-1.5, 0.0), (0.0, -1.5)",
        "(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)",
    );
    let from = text.find("// ICA 1").unwrap();
    let at = line_col(&text, from + text[from..].find("(1.0, 0.0)").unwrap());
    expect_error(
        &text,
        at,
        &ica_1_and(
            "polygon is not simple: edge 0 (from vertex 0) and edge 2 (from vertex 2) intersect",
        ),
    );
}

#[test]
fn polygon_must_not_repeat_a_vertex() {
    let (text, _) = edit(VALID, "// ICA 1", "(0.0, -1.5)]", "(0.0, 1.5)]");
    let from = text.find("// ICA 1").unwrap();
    let at = line_col(&text, from + text[from..].find("(0.0, 1.5)]").unwrap());
    expect_error(
        &text,
        at,
        &ica_1_and("polygon is not simple: vertices 1 and 3 are equal"),
    );
}

#[test]
fn polygon_must_have_area() {
    // A polygon of zero area is never simple: its edges fold back over each other, which the
    // simplicity check names first (here the closing edge 2 runs back over edge 0).
    let (text, _) = edit(
        VALID,
        "// ICA 1",
        "(1.5, 0.0), (0.0, 1.5), (-1.5, 0.0), (0.0, -1.5)",
        "(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)",
    );
    let from = text.find("// ICA 1").unwrap();
    let at = line_col(&text, from + text[from..].find("(2.0, 0.0)").unwrap());
    expect_error(
        &text,
        at,
        &ica_1_and("polygon is not simple: edge 0 (from vertex 0) and edge 2"),
    );
}

#[test]
fn smoothing_must_be_positive() {
    rejects(
        "// ICA 1",
        "smoothing: 0.3",
        "smoothing: 0",
        &ica_1_and("smoothing is 0, must be at least 1e-6 mm"),
    );
}

#[test]
fn falloff_must_be_positive() {
    rejects(
        "// ICA 1",
        "falloff: 0.4",
        "falloff: -1.0",
        &ica_1_and("falloff is -1, must be at least 1e-6 mm"),
    );
}

#[test]
fn extent_must_be_increasing() {
    rejects(
        "// ICA 1",
        "extent: (-2.0, 2.0)",
        "extent: (2.0, 2.0)",
        &ica_1_and("extent is (2, 2), must have a < b"),
    );
}

#[test]
fn sections_must_be_in_strictly_increasing_order_of_s() {
    for bad in ["0.5", "0.25"] {
        let (text, at) = edit(VALID, "// ICA 1", "s: 12.5", &format!("s: {bad}"));
        expect_error(
            &text,
            at,
            &[
                &format!(r#"branch 1 "ICA", section 1 (s = {bad}): s = {bad} is not greater"#),
                "strictly increasing order of s",
            ],
        );
    }
}

#[test]
fn clockwise_polygon_is_reversed_with_a_warning() {
    let (text, at) = edit(
        VALID,
        "// ICA 1",
        "polygon: [(1.5, 0.0), (0.0, 1.5), (-1.5, 0.0), (0.0, -1.5)]",
        "polygon: [(0.0, -1.5), (-1.5, 0.0), (0.0, 1.5), (1.5, 0.0)]",
    );
    let loaded = parse_scene(&text, FILE).unwrap();
    assert_eq!(loaded.warnings.len(), 1);
    let warning = &loaded.warnings[0];
    assert!(
        warning.starts_with(&format!("{FILE}:{}:{}: ", at.0, at.1)),
        "{warning:?}"
    );
    assert!(warning.contains(ICA_1[0]), "{warning:?}");
    assert!(warning.contains("clockwise"), "{warning:?}");
    let polygon = &loaded.scene.branches[1].sections[1].polygon;
    assert_eq!(
        polygon,
        &vec![[1.5, 0.0], [0.0, 1.5], [-1.5, 0.0], [0.0, -1.5]]
    );
}

#[test]
fn write_then_parse_round_trips() {
    let scene = parse_scene(VALID, FILE).unwrap().scene;
    let text = write_scene(&scene);
    assert!(text.starts_with("Scene("), "{text}");
    assert!(text.contains("Section("), "{text}");
    assert!(text.contains("camera: Some(CameraStart("), "{text}");
    let again = parse_scene(&text, "written.ron").unwrap();
    assert!(again.warnings.is_empty());
    assert_eq!(again.scene, scene);
}

#[test]
fn save_then_load_round_trips_and_leaves_no_temporary_file() {
    let dir = std::env::temp_dir().join(format!("angioscope-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("saved.ron");
    let scene = parse_scene(VALID, FILE).unwrap().scene;
    save_scene(&scene, &path).unwrap();
    save_scene(&scene, &path).unwrap(); // replacing an existing file
    assert_eq!(load_scene(&path).unwrap().scene, scene);
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|entry| entry.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("saved.ron")]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn missing_file_names_the_file() {
    let path = std::path::Path::new("no/such/dir/scene.ron");
    let message = load_scene(path).unwrap_err().to_string();
    assert!(
        message.starts_with("no/such/dir/scene.ron: cannot read"),
        "{message}"
    );
    let error = save_scene(&parse_scene(VALID, FILE).unwrap().scene, path).unwrap_err();
    assert!(
        error
            .to_string()
            .starts_with("no/such/dir/scene.ron: cannot write")
    );
}

/// One random change to a scene text.
#[derive(Clone, Debug)]
enum Mutation {
    Truncate(usize),
    Flip(usize, u8),
    Delete(usize, usize),
    Insert(usize, &'static str),
    /// Replaces the k-th run of digits and dots, so that most results still parse and reach
    /// the semantic checks and the locator.
    ReplaceNumber(usize, &'static str),
}

const TOKENS: &[&str] = &[
    "NaN",
    "inf",
    "-inf",
    "-1e309",
    "1e309",
    "(",
    ")",
    "[",
    "]",
    "\"",
    "/*",
    "*/",
    "//",
    ",",
    ":",
    "r#\"",
    "99999999999999999999999",
    "18446744073709551615",
    "Some(99999999999)",
    "Some(",
    "None",
    "-0.0",
    "0",
    "1",
    "'",
    "\\",
    "é",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        1 => any::<usize>().prop_map(Mutation::Truncate),
        3 => (any::<usize>(), any::<u8>()).prop_map(|(at, b)| Mutation::Flip(at, b)),
        3 => (any::<usize>(), 1usize..20).prop_map(|(at, n)| Mutation::Delete(at, n)),
        5 => (any::<usize>(), prop::sample::select(TOKENS)).prop_map(|(at, t)| Mutation::Insert(at, t)),
        5 => (any::<usize>(), prop::sample::select(TOKENS)).prop_map(|(k, t)| Mutation::ReplaceNumber(k, t)),
    ]
}

fn apply(bytes: &mut Vec<u8>, mutation: &Mutation) {
    let len = bytes.len().max(1);
    match *mutation {
        Mutation::Truncate(at) => bytes.truncate(at % len),
        Mutation::Flip(at, b) => {
            if let Some(byte) = bytes.get_mut(at % len) {
                *byte ^= b;
            }
        }
        Mutation::Delete(at, n) => {
            let start = (at % len).min(bytes.len());
            let end = (start + n).min(bytes.len());
            bytes.drain(start..end);
        }
        Mutation::Insert(at, token) => {
            let at = (at % len).min(bytes.len());
            bytes.splice(at..at, token.bytes());
        }
        Mutation::ReplaceNumber(k, token) => {
            let numeric = |b: &u8| b.is_ascii_digit() || *b == b'.';
            let runs: Vec<(usize, usize)> = (0..bytes.len())
                .filter(|&i| numeric(&bytes[i]) && (i == 0 || !numeric(&bytes[i - 1])))
                .map(|i| (i, i + bytes[i..].iter().take_while(|b| numeric(b)).count()))
                .collect();
            if !runs.is_empty() {
                let (start, end) = runs[k % runs.len()];
                bytes.splice(start..end, token.bytes());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_scenes_never_panic(mutations in prop::collection::vec(mutation(), 1..6)) {
        let mut bytes = VALID.as_bytes().to_vec();
        for m in &mutations {
            apply(&mut bytes, m);
        }
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            // A scene that passes the checks must also make a field that evaluates anywhere.
            if let Ok(loaded) = parse_scene(&text, FILE) {
                let field = VesselField::new(&loaded.scene).expect("a checked scene makes a field");
                let b = field.bounds();
                for p in [b.min, b.max, b.center(), DVec3::NAN, DVec3::splat(1e300)] {
                    let _ = field.value_grad(p);
                    let _ = field.lipschitz(&Aabb { min: p, max: p + 1.0 });
                }
            }
        }));
        prop_assert!(outcome.is_ok(), "parse_scene or the field panicked on:\n{}", text);
    }
}

//! The real binary: exit codes, messages, output formats.

use crate::common;

use std::path::PathBuf;
use std::process::Command;

use common::{angioscope, stderr, stdout};

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("cli", name)
}

#[test]
fn check_accepts_phantoms_and_rejects_bad_files_with_their_place() {
    let ok = angioscope(&["check", "scenes/tube.ron", "scenes/carotid.ron"]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    assert!(stdout(&ok).contains("ok: scenes/carotid.ron (3 branches"));

    let dir = scratch("check");
    let bad = dir.join("bad.ron");
    let text = std::fs::read_to_string("scenes/tube.ron").unwrap();
    let broken = text.replacen("smoothing: ", "smoothing: -", 3);
    std::fs::write(&bad, broken).unwrap();
    let out = angioscope(&["check", "scenes/tube.ron", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = stderr(&out);
    assert!(err.contains(&format!("{}:", bad.display())), "{err}");
    assert!(err.contains("branch 0 \"tube\", section 0"), "{err}");
    assert!(err.contains("smoothing"), "{err}");

    let missing = angioscope(&["check", "scenes/no-such-file.ron"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(stderr(&missing).contains("no-such-file.ron"));
}

#[test]
fn field_prints_value_and_gradient_with_negative_coordinates() {
    let out = angioscope(&["field", "scenes/tube.ron", "-2.7", "0.5", "20", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let f = v["F"].as_f64().unwrap();
    assert!(f > 0.0 && f < 0.55, "inside the tube: {f}");
    let grad: Vec<f64> = v["grad"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(grad.len(), 3);
    assert!(
        grad[0] > 0.0,
        "F grows towards the axis from x = -2.7: {grad:?}"
    );

    let outside = angioscope(&["field", "scenes/tube.ron", "-10", "0", "20", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&outside)).unwrap();
    assert_eq!(v["F"].as_f64(), Some(-0.45));

    let nan = angioscope(&["field", "scenes/tube.ron", "NaN", "0", "0"]);
    assert_eq!(nan.status.code(), Some(1), "{}", stderr(&nan));
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(
        angioscope(&["field", "scenes/tube.ron", "1"]).status.code(),
        Some(2)
    );
    assert_eq!(angioscope(&["no-such-command"]).status.code(), Some(2));
    assert_eq!(angioscope(&["generate", "tube"]).status.code(), Some(2));
}

#[test]
fn generate_writes_scene_and_truth() {
    let dir = scratch("generate");
    let out_path = dir.join("bend.ron");
    let out = angioscope(&["generate", "bend", "-o", out_path.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        std::fs::read_to_string(&out_path).unwrap(),
        std::fs::read_to_string("scenes/bend.ron").unwrap()
    );
    let truth = std::fs::read_to_string(dir.join("bend.truth.csv")).unwrap();
    assert!(truth.starts_with("branch,s,area\n"));
    assert!(truth.lines().count() > 100);

    let unknown = angioscope(&["generate", "blob", "-o", out_path.to_str().unwrap()]);
    assert_eq!(unknown.status.code(), Some(1));
    assert!(stderr(&unknown).contains("known: tube, bend"));
}

#[test]
fn info_reports_branches_as_json() {
    let out = angioscope(&["info", "scenes/tree.ron", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["branches"].as_array().unwrap().len(), 7);
    assert!(v["branches"][0]["length"].as_f64().unwrap() > 49.0);
}

#[test]
fn area_writes_csv_json_and_plots() {
    let dir = scratch("area");
    let csv = dir.join("stenosis.csv");
    let png = dir.join("stenosis.png");
    let svg = dir.join("stenosis.svg");
    let out = angioscope(&[
        "area",
        "scenes/stenosis.ron",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).is_empty(),
        "the plot is the answer; no table as well: {}",
        stdout(&out)
    );
    let table = angioscope(&["area", "scenes/stenosis.ron"]);
    assert!(
        stdout(&table).contains("STENOSIS at s = 30.0"),
        "{}",
        stdout(&table)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "branch,name,s,x,y,z,area,ce_diameter,feret_min,feret_max,area_stenosis,\
             ce_diameter_stenosis,junction"
        )
    );
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    let number = |row: &[String], column: usize| row[column].parse::<f64>().unwrap();
    assert!(
        rows.len() > 240,
        "{} rows at 0.25 mm over 60 mm",
        rows.len()
    );
    assert!(rows.windows(2).all(|w| {
        let (a, b) = (number(&w[0], 2), number(&w[1], 2));
        (b - a - 0.25).abs() < 1e-9 || b == 60.0
    }));
    // Each sample's world point is the centreline's at its s, and the stenosis columns read
    // the designed 70% at the narrowest sample.
    let scene = angioscope::scene::load_scene("scenes/stenosis.ron".as_ref())
        .unwrap()
        .scene;
    let line = angioscope::analysis::branch_centerline(&scene, 0).unwrap();
    for row in &rows {
        assert_eq!(row[1], "\"stenosis\"");
        let p = glam::DVec3::new(number(row, 3), number(row, 4), number(row, 5));
        assert!(p.distance(line.point(number(row, 2))) < 1e-9, "{row:?}");
    }
    let narrowest = rows
        .iter()
        .min_by(|a, b| number(a, 6).total_cmp(&number(b, 6)))
        .unwrap();
    assert!((number(narrowest, 2) - 30.0).abs() < 0.5, "{narrowest:?}");
    assert!((number(narrowest, 10) - 0.7).abs() < 0.02, "{narrowest:?}");
    let by_diameter = number(narrowest, 11);
    assert!(
        (by_diameter - (1.0 - (0.3f64).sqrt())).abs() < 0.02,
        "{narrowest:?}"
    );
    let png_bytes = std::fs::read(&png).unwrap();
    assert!(png_bytes.starts_with(b"\x89PNG\r\n\x1a\n") && png_bytes.len() > 10_000);

    let out = angioscope(&[
        "area",
        "scenes/stenosis.ron",
        "--json",
        "--step",
        "0.5",
        "--plot",
        svg.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let lesion = &v["branches"][0]["lesions"][0];
    assert_eq!(lesion["kind"], "Stenosis");
    let pct = lesion["area_stenosis"].as_f64().unwrap();
    assert!((pct - 0.7).abs() < 0.02, "{pct}");
    assert!(lesion["start"].as_f64().unwrap() < 30.0 && lesion["end"].as_f64().unwrap() > 30.0);
    assert_eq!(lesion["branch"], 0);
    assert_eq!(lesion["branch_name"], "stenosis");
    let at: Vec<f64> = lesion["point"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let s = lesion["s"].as_f64().unwrap();
    assert!(glam::DVec3::from_slice(&at).distance(line.point(s)) < 1e-9);
    let trend = &v["branches"][0]["trend"];
    assert!(trend["intercept"].as_f64().unwrap() > 0.0, "{trend}");
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));

    let stdout_csv = angioscope(&["area", "scenes/tube.ron", "--csv", "-", "--step", "1"]);
    assert!(
        stdout(&stdout_csv).starts_with("branch,name,s,x,y,z,area,"),
        "CSV only on stdout"
    );
}

#[test]
fn area_refuses_bad_branch_and_step() {
    let out = angioscope(&["area", "scenes/carotid.ron", "--branch", "3"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("the scene has 3 branches"),
        "{}",
        stderr(&out)
    );
    let out = angioscope(&["area", "scenes/carotid.ron", "--branch", "VA"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains(
            "--branch \"VA\": no branch has that name; the scene's branches: 0 \"CCA\", 1 \"ICA\", 2 \"ECA\""
        ),
        "{}",
        stderr(&out)
    );
    let out = angioscope(&["area", "scenes/carotid.ron", "--branch", "ICA", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["branches"].as_array().unwrap().len(), 1);
    assert_eq!(v["branches"][0]["branch"], 1);
    let out = angioscope(&["area", "scenes/tube.ron", "--step", "-1"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let out = angioscope(&["area", "scenes/tube.ron", "--plot", "/tmp/plot.gif"]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
}

#[test]
fn area_plots_a_path_and_refuses_one_that_is_not_parent_to_child() {
    let dir = scratch("area-path");
    let png = dir.join("cca-ica.png");
    let out = angioscope(&[
        "area",
        "scenes/carotid.ron",
        "--path",
        "CCA,ICA",
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let out = angioscope(&["area", "scenes/carotid.ron", "--path", "0,1", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["branches"].as_array().unwrap().len(), 2);
    let out = angioscope(&["area", "scenes/carotid.ron", "--path", "ICA,ECA"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains(
            "--path ICA,ECA: ECA (branch 2) is not a child of ICA (branch 1); its parent is CCA \
             (branch 0)"
        ),
        "{}",
        stderr(&out)
    );
    let out = angioscope(&["area", "scenes/carotid.ron", "--path", "CCA,VA"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("--path \"VA\": no branch"),
        "{}",
        stderr(&out)
    );
    let out = angioscope(&[
        "area",
        "scenes/carotid.ron",
        "--path",
        "CCA",
        "--branch",
        "ICA",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

#[test]
fn without_a_display_the_explorer_says_what_it_needs() {
    for args in [&[][..], &["view", "scenes/tube.ron"][..]] {
        let out = Command::new(env!("CARGO_BIN_EXE_angioscope"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .env_remove("DISPLAY")
            .env_remove("WAYLAND_DISPLAY")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let text = stderr(&out);
        assert!(
            text.contains("needs a display") && text.contains("Xvfb"),
            "{text}"
        );
        assert!(
            !text.contains(".rs:"),
            "a source path in the message: {text}"
        );
    }
}

#[test]
fn negative_option_values_reach_their_own_checks() {
    let dir = scratch("negative");
    let video = dir.join("v.mp4");
    let out = angioscope(&[
        "record",
        "scenes/tube.ron",
        "--speed",
        "-1",
        "-o",
        video.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("speed"), "{}", stderr(&out));
    assert!(!video.exists());
    let scene = dir.join("t.ron");
    let volume = dir.join("t.mha");
    let out = angioscope(&[
        "generate",
        "tube",
        "-o",
        scene.to_str().unwrap(),
        "--volume",
        volume.to_str().unwrap(),
        "--dims",
        "-1x5x5",
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("is not NXxNYxNZ"), "{}", stderr(&out));
    assert!(!scene.exists() && !volume.exists());
}

#[test]
fn a_headless_render_without_a_runtime_directory_prints_nothing_alarming() {
    let dir = scratch("runtime");
    let png = dir.join("tube.png");
    let out = Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .args(["render", "scenes/tube.ron", "--size", "16x16", "-o"])
        .arg(&png)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        !stderr(&out).contains("XDG_RUNTIME_DIR"),
        "{}",
        stderr(&out)
    );
    assert!(png.exists());
}

#[test]
fn view_rejects_a_bad_script_before_opening_a_window() {
    let dir = scratch("script");
    let script = dir.join("bad.script");
    std::fs::write(&script, "0 key_down W\n0.5 key_down Z\n").unwrap();
    let out = angioscope(&[
        "view",
        "scenes/tube.ron",
        "--script",
        script.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let text = stderr(&out);
    assert!(text.contains("bad.script:2:14: unknown key `Z`"), "{text}");
}

#[test]
fn render_writes_png_of_the_size_asked() {
    let dir = scratch("render");
    for view in ["inside", "overview"] {
        let out_file = dir.join(format!("{view}.png"));
        let out = angioscope(&[
            "render",
            "scenes/tube.ron",
            "--view",
            view,
            "--camera",
            "0,0,5:0,-1,15",
            "--size",
            "48x32",
            "-o",
            out_file.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let bytes = std::fs::read(&out_file).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((width, height), (48, 32));
        assert!(stderr(&out).contains("rays hit a wall"), "{}", stderr(&out));
    }
    let outside = angioscope(&[
        "render",
        "scenes/tube.ron",
        "--camera",
        "10,0,5:0,0,5",
        "--size",
        "16x16",
        "-o",
        dir.join("outside.png").to_str().unwrap(),
    ]);
    assert!(outside.status.success(), "{}", stderr(&outside));
    assert!(
        stderr(&outside).contains("outside the lumen"),
        "{}",
        stderr(&outside)
    );
}

#[test]
fn render_refuses_bad_cameras_and_sizes() {
    for (flag, value, expect) in [
        ("--camera", "1,2,3:1,2,3", "coincide"),
        ("--camera", "1,2:3,4,5", "2 coordinates"),
        ("--camera", "1,2,nan:3,4,5", "not a finite point"),
        ("--size", "0x10", "outside 1..=8192"),
        ("--size", "640", "expected WxH"),
    ] {
        let out = angioscope(&["render", "scenes/tube.ron", flag, value, "-o", "x.png"]);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}");
        assert!(
            stderr(&out).contains(expect),
            "{flag} {value}: {}",
            stderr(&out)
        );
    }
}

#[test]
fn bench_reports_json_with_every_field() {
    let out = angioscope(&[
        "bench",
        "scenes/tube.ron",
        "--size",
        "32x18",
        "--frames",
        "2",
        "--naive-frames",
        "1",
        "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_str(stdout(&out).trim()).unwrap();
    for key in [
        "adapter",
        "size",
        "frames",
        "first_frame_ms",
        "evals_per_pixel",
    ] {
        assert!(!v[key].is_null(), "no {key} in {v}");
    }
    for key in ["accelerated_ms", "exact_ms", "naive_ms"] {
        for stat in ["median", "min", "max"] {
            assert!(v[key][stat].as_f64().unwrap() > 0.0, "{key}.{stat} in {v}");
        }
    }
    assert_eq!(v["size"], serde_json::json!([32, 18]));
    assert_eq!(v["march"], "hinted");
    // Every pixel has one outcome; the hinted frames are the exact ones, pixel for pixel,
    // on the tube; the hint mesh was built and measured.
    let outcomes: f64 = v["outcomes"]
        .as_object()
        .unwrap()
        .values()
        .map(|x| x.as_f64().unwrap())
        .sum();
    assert!((outcomes - 1.0).abs() < 1e-9, "{v}");
    assert_eq!(v["parity"]["agreeing_fraction"], 1.0, "{v}");
    assert!(v["hint"]["triangles"].as_u64().unwrap() > 0, "{v}");
    assert!(v["hint"]["distance_mm"].as_f64().unwrap() < 0.2, "{v}");
    assert!(v["work_at_hits"]["flops"].as_f64().unwrap() > 100.0, "{v}");
    assert!(v["speedup_over_exact"].as_f64().unwrap() > 0.0, "{v}");
    let mean = v["evals_per_pixel"].as_f64().unwrap();
    assert!(mean >= 1.0);
    // The spread is of the same pixels: the poses' mean is the frames' mean (2 frames, the
    // first two poses), within two is a fraction, p99 at least the mean's floor.
    let spread = &v["evals_spread"];
    assert!(
        (spread["mean"].as_f64().unwrap() - mean).abs() < 1e-9 * mean,
        "{v}"
    );
    let within_two = spread["within_two"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&within_two), "{v}");
    assert!(spread["p99"].as_f64().unwrap() >= mean.floor(), "{v}");
    assert_eq!(v["evals_per_pose"].as_array().unwrap().len(), 2, "{v}");
}

#[test]
fn check_accepts_exactly_what_info_accepts_on_truncated_and_flipped_scenes() {
    let dir = scratch("scene-corpus");
    let valid = std::fs::read("scenes/tube.ron").unwrap();
    let mut next = common::xorshift(0x9e37_79b9_7f4a_7c15u64);
    let mut cases: Vec<(String, Vec<u8>)> = [0, 1, 100, valid.len() / 3, valid.len() - 2]
        .into_iter()
        .map(|n| (format!("cut at {n}"), valid[..n].to_vec()))
        .collect();
    // A UTF-8 byte-order mark, as Windows editors write, is not an error.
    cases.push(("with a BOM".into(), [&b"\xef\xbb\xbf"[..], &valid].concat()));
    for k in 0..30 {
        let mut bytes = valid.clone();
        let at = (next() as usize) % bytes.len();
        bytes[at] = match next() % 3 {
            0 => bytes[at] ^ (1 << (next() % 8)),
            1 => b"0123456789-.e"[(next() % 13) as usize],
            _ => b"9"[0],
        };
        cases.push((format!("change {k} at byte {at}"), bytes));
    }
    let mut accepted = 0;
    for (name, bytes) in &cases {
        let path = dir.join("case.ron");
        std::fs::write(&path, bytes).unwrap();
        let check = angioscope(&["check", path.to_str().unwrap()]);
        let info = angioscope(&["info", path.to_str().unwrap()]);
        for (what, out) in [("check", &check), ("info", &info)] {
            assert!(
                matches!(out.status.code(), Some(0 | 1)),
                "{name}: {what} exited {:?}: {}",
                out.status.code(),
                stderr(out)
            );
        }
        assert_eq!(
            check.status.code(),
            info.status.code(),
            "{name}: check and info disagree:\ncheck: {}\ninfo: {}",
            stderr(&check),
            stderr(&info)
        );
        if check.status.success() {
            accepted += 1;
        } else {
            assert!(
                stderr(&check).contains("case.ron:"),
                "{name}: the message does not name the file: {}",
                stderr(&check)
            );
        }
        assert_eq!(
            &std::fs::read(&path).unwrap(),
            bytes,
            "{name}: input changed"
        );
    }
    assert!(
        accepted > 1,
        "only {accepted} cases accepted: the corpus tells little"
    );
}

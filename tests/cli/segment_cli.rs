//! `angioscope segment`: the raw MR angiogram of the aorta to a level set, its summary and
//! its preview, and every refusal leaving nothing behind.

use std::path::PathBuf;

use crate::common::{angioscope, stderr, stdout};

const IMAGE: &str = "tests/data/vmtk-aorta/aorta.mha";
const SEEDS: [&str; 3] = [
    "--seed=-221.545,-162.386,22.504",
    "--seed=-214.600,-122.191,26.928",
    "--seed=-229.355,-122.355,24.654",
];

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("segment", name)
}

fn run(extra: &[&str]) -> std::process::Output {
    command("segment", extra)
}

/// `angioscope SUBCOMMAND IMAGE --segment? SEEDS EXTRA`.
fn command(subcommand: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![subcommand, IMAGE];
    if subcommand == "reconstruct" {
        args.push("--segment");
    }
    args.extend(SEEDS);
    args.extend(extra);
    angioscope(&args)
}

#[test]
fn segment_writes_the_level_set_its_summary_and_a_preview() {
    let dir = scratch("writes");
    let out = dir.join("aorta-seg.mha");
    let preview = dir.join("preview.png");
    let o = run(&[
        "-o",
        out.to_str().unwrap(),
        "--preview",
        preview.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(summary["converged"], true);
    assert_eq!(summary["components_kept"], 1);
    assert!(
        summary["volume_mm3"].as_f64().unwrap() > 10_000.0,
        "{summary}"
    );
    assert!(
        stderr(&o).contains("reconstruct --inside positive"),
        "{}",
        stderr(&o)
    );
    let level = angioscope::io::volume::read_volume(&out).unwrap();
    assert_eq!(level.dims, [157, 393, 34]);
    assert!(level.data.iter().any(|&v| v > 0.0) && level.data.iter().any(|&v| v < 0.0));
    assert!(std::fs::metadata(&preview).unwrap().len() > 1000);
    let mask = dir.join("mask.mha");
    let o = run(&["-o", mask.to_str().unwrap(), "--mask"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mask = angioscope::io::volume::read_volume(&mask).unwrap();
    assert!(mask.data.iter().all(|&v| v == 0.0 || v == 1.0));
    let inside = mask.data.iter().filter(|&&v| v == 1.0).count();
    assert_eq!(inside, level.data.iter().filter(|&&v| v > 0.0).count());
}

#[test]
fn segment_refusals_leave_nothing_written() {
    let dir = scratch("refusals");
    let out = dir.join("seg.mha");
    let o_path = out.to_str().unwrap();
    let cases: [(Vec<&str>, &str); 4] = [
        (
            vec!["--iterations", "1"],
            "did not converge in 1 iterations",
        ),
        (
            vec!["--seed=0,0,500"],
            "seed 4 at (0.00, 0.00, 500.00) mm lies outside the image",
        ),
        (
            vec!["--max-memory", "20M"],
            "segmenting a 157x393x34 image needs",
        ),
        (vec!["--roi=-250,-200,0:-230,-180,10"], "seed 1"),
    ];
    for (extra, message) in cases {
        let mut args = vec!["-o", o_path];
        args.extend(extra.iter().copied());
        let o = run(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    let o = angioscope(&["segment", IMAGE, "-o", o_path]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("give at least one --seed"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn reconstruct_segment_goes_from_the_raw_image_to_a_scene_of_its_three_branches() {
    let dir = scratch("reconstruct");
    let scene = dir.join("aorta.ron");
    // vmtk's segmented box (the centres of its first and last voxels along each axis).
    let o = command(
        "reconstruct",
        &[
            "--roi=-239.2,-181.2,13.4:-205.6,-98.3,34.6",
            "-o",
            scene.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&scene).unwrap();
    assert!(
        text.contains("Segmented by `angioscope segment`"),
        "no segmentation notes"
    );
    let loaded = angioscope::scene::load_scene(&scene).unwrap();
    assert_eq!(loaded.scene.branches.len(), 3, "{}", stderr(&o));
    let o = angioscope(&[
        "validate",
        scene.to_str().unwrap(),
        "--against",
        "tests/data/vmtk-aorta/aorta-final-levelset.mha",
        "--inside",
        "negative",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let dice = summary["dice"].as_f64().unwrap();
    eprintln!("reconstruct --segment --roi: Dice {dice:.4} against vmtk's level set");
    assert!(dice >= 0.93, "{summary}");
}

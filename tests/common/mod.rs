//! Scenes built in code for tests that must not depend on the generator, and running the
//! real binary.

#![allow(dead_code)]

pub mod dicom;

use angioscope::scene::{Branch, Field, Scene, Section, load_scene};
use glam::{DVec2, DVec3};

/// A straight tube of `sections` circular sections of radius `r`, spaced `d`, from `start`
/// along `dir`, with abutting extents and falloff d / 2.
pub fn tube(name: &str, start: DVec3, dir: DVec3, r: f64, d: f64, sections: usize) -> Branch {
    let t = dir.normalize();
    let n = t.any_orthonormal_vector();
    let circle: Vec<[f64; 2]> = (0..24)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 24.0;
            (r * DVec2::new(a.cos(), a.sin())).into()
        })
        .collect();
    Branch {
        name: name.into(),
        parent: None,
        centerline: vec![start.into(), (start + t * d * (sections - 1) as f64).into()],
        sections: (0..sections)
            .map(|i| Section {
                s: d * i as f64,
                center: (start + t * d * i as f64).into(),
                tangent: t.into(),
                normal: n.into(),
                polygon: circle.clone(),
                smoothing: 0.15 * r,
                extent: (-0.5 * d, 0.5 * d),
                falloff: 0.5 * d,
            })
            .collect(),
    }
}

/// Two tubes that cross at right angles, plus a third running parallel to the first with
/// a wall of `gap` mm between them: junctions and thin walls.
pub fn crossing(blend: f64, gap: f64) -> Scene {
    let a = tube("A", DVec3::new(0.0, 0.0, -12.0), DVec3::Z, 3.0, 1.5, 17);
    let mut b = tube("B", DVec3::new(-12.0, 0.0, 0.0), DVec3::X, 2.0, 1.0, 25);
    b.parent = Some(0);
    let c = tube(
        "C",
        DVec3::new(6.0 + gap, 0.0, -12.0),
        DVec3::Z,
        3.0,
        1.5,
        17,
    );
    Scene {
        format: 1,
        name: "crossing".into(),
        field: Field {
            smoothness: 2,
            level: 0.45,
            blend,
        },
        branches: vec![a, b, c],
        camera: None,
        notes: None,
    }
}

/// The committed scene `scenes/NAME.ron`.
pub fn scene(name: &str) -> Scene {
    let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    load_scene(std::path::Path::new(&path))
        .unwrap_or_else(|e| panic!("{e}"))
        .scene
}

/// Runs the real binary with `args` in the project's root.
pub fn angioscope(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

pub fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A xorshift64 generator from `seed` (not 0): reproducible corruptions for the bad-input
/// tests, the same on every machine.
pub fn xorshift(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    }
}

/// An empty folder for test outputs, `angioscope-PREFIX-PID-NAME` in the temporary folder.
pub fn scratch(prefix: &str, name: &str) -> std::path::PathBuf {
    let dir =
        std::env::temp_dir().join(format!("angioscope-{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

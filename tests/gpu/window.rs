//! The real program: `angioscope view` in a window under Xvfb, on CPU Vulkan, replaying a
//! scripted flight, then checking its screenshot and that the camera ended inside the lumen.
//! Needs Xvfb (./setup.sh installs it): without it this test fails, it does not skip.

use crate::common;

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use angioscope::field::VesselField;
use glam::DVec3;

/// An X server on a display of its own, killed on drop.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Xvfb {
        for n in 90..140u32 {
            let lock = PathBuf::from(format!("/tmp/.X{n}-lock"));
            if lock.exists() {
                continue;
            }
            let child = Command::new("Xvfb")
                .args([
                    format!(":{n}"),
                    "-screen".into(),
                    "0".into(),
                    "1024x768x24".into(),
                    "-nolisten".into(),
                    "tcp".into(),
                ])
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("cannot start Xvfb: install it (./setup.sh, or apt-get install xvfb)");
            let socket = PathBuf::from(format!("/tmp/.X11-unix/X{n}"));
            let started = Instant::now();
            while !socket.exists() && started.elapsed() < Duration::from_secs(10) {
                std::thread::sleep(Duration::from_millis(50));
            }
            let mut x = Xvfb {
                child,
                display: format!(":{n}"),
            };
            if socket.exists() && x.child.try_wait().ok().flatten().is_none() {
                return x;
            }
            let _ = x.child.kill();
        }
        panic!("no free X display for Xvfb in :90..:140");
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[test]
fn scripted_flight_under_xvfb_ends_inside_with_a_screenshot() {
    let x = Xvfb::start();
    let dir = std::env::temp_dir().join(format!("angioscope-window-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("shot.png");
    let root = env!("CARGO_MANIFEST_DIR");
    let runtime = dir.join("xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .current_dir(root)
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", &runtime)
        .args([
            "view",
            "scenes/carotid.ron",
            "--size",
            "800x500",
            // The smallest inside view from the first frame, and small recordings at a low
            // rate: lavapipe's time goes with pixels, and what is checked here needs few.
            "--render-scale",
            "0.25",
            "--script",
            "tests/data/fly.script",
        ])
        .args(["--exit-after", "36", "--screenshot", shot.to_str().unwrap()])
        .args([
            "--record-to",
            dir.to_str().unwrap(),
            "--record-format",
            "png",
        ])
        .args(["--record-size", "32x18", "--record-fps", "4"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "view failed:\n{stderr}");
    let ending: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(ending["frames"], 36);
    let median_ms = ending["median_frame_ms"].as_f64().unwrap();
    assert!(median_ms > 0.0, "median frame {median_ms} ms");
    let inside = &ending["inside_size"];
    // The floor is a quarter of the view's rectangle each way: the 800x500 window less the
    // panels leaves about 524x312, so 131x78; the old floor of 0.05 gave 26x16.
    assert!(
        inside[0].as_u64().unwrap() >= 120 && inside[1].as_u64().unwrap() >= 70,
        "inside view {inside}, under the render scale's floor"
    );
    let exact = ending["exact_fraction"].as_f64().unwrap();
    assert!(exact >= 0.99, "{exact} of the inside view on F = 0");
    let p = &ending["position"];
    let position = DVec3::new(
        p[0].as_f64().unwrap(),
        p[1].as_f64().unwrap(),
        p[2].as_f64().unwrap(),
    );
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let f = field.value(position);
    assert!(
        f > 0.0,
        "the camera ended outside the lumen: F = {f} at {position}"
    );
    let start = DVec3::from(scene.camera.unwrap().position);
    assert!(
        position.distance(start) > 3.0,
        "the scripted flight did not move the camera: {position}"
    );
    assert_eq!(
        ending["mode"], "autopilot",
        "gamepad A switched the autopilot on"
    );

    // F9 to F9 recorded 0.75 s of the flight; F8 the autopilot's route from its start.
    let recordings: Vec<PathBuf> = ending["recordings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| PathBuf::from(r.as_str().unwrap()))
        .collect();
    assert_eq!(
        recordings,
        [
            dir.join("carotid-recording-1"),
            dir.join("carotid-recording-2")
        ]
    );
    for (recording, least) in recordings.iter().zip([3, 20]) {
        let csv = std::fs::read_to_string(recording.join("path.csv")).unwrap();
        let rows = csv.lines().count() - 1;
        let frames = (0..)
            .take_while(|k| recording.join(format!("frame-{k:05}.png")).exists())
            .count();
        assert_eq!(frames, rows, "{}", recording.display());
        assert!(rows >= least, "{}: {rows} frames", recording.display());
    }

    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).unwrap();
    assert_eq!((info.width, info.height), (800, 500));
    let mut colours: Vec<[u8; 3]> = pixels.chunks(4).map(|p| [p[0], p[1], p[2]]).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 200,
        "the screenshot is nearly blank: {} colours",
        colours.len()
    );
    // The wall's pinks fill the inside view (right of the panels, above the plot).
    let wall = pixels
        .chunks(4)
        .filter(|p| p[0] > 100 && p[0] > p[2] + 20 && p[0] > p[1] + 10)
        .count();
    assert!(
        wall > 800 * 500 / 10,
        "little of the vessel wall is shown: {wall} pixels"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

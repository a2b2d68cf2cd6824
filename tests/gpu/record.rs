//! Recordings (`src/record`, `angioscope record`): flights stay in the lumen and repeat
//! exactly, camera paths round-trip through CSV and resample, bad inputs say where; on
//! lavapipe, a short recording of `carotid` gives its frames and path, twice byte for byte,
//! a replay of its path gives the same frames, and MP4/WebM come out with the right frame
//! count and size (ffprobe; ffmpeg is part of the test set-up, so these fail without it).

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;

use angioscope::analysis::{BranchProfile, LesionKind};
use angioscope::field::VesselField;
use angioscope::navigation::{MARGIN, Pose, Skeleton};
use angioscope::record::{
    FlightOptions, OutputKind, PathSample, RouteSpec, flight, parse_path, path_csv, resample,
};
use common::{angioscope, stderr};
use glam::DVec3;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("angioscope-record-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn options(fps: f64, duration: Option<f64>) -> FlightOptions {
    FlightOptions {
        speed: 10.0,
        fps,
        duration,
    }
}

#[test]
fn tours_of_every_phantom_stay_in_the_lumen_and_repeat_exactly() {
    for name in [
        "tube", "bend", "stenosis", "ellipse", "crescent", "aneurysm", "tree", "carotid",
    ] {
        let scene = common::scene(name);
        let field = VesselField::new(&scene).unwrap();
        let skeleton = Skeleton::new(&scene);
        let route = RouteSpec::Tour.route(&skeleton).unwrap();
        let end = route.points.last().unwrap().position;
        let samples = flight(&field, &skeleton, route.clone(), &options(30.0, None)).unwrap();
        assert!(samples.len() > 30, "{name}: {} frames", samples.len());
        for (k, s) in samples.iter().enumerate() {
            assert_eq!(s.frame, k as u64);
            assert_eq!(s.time, k as f64 / 30.0);
            let f = field.value(s.pose.position);
            assert!(f > MARGIN, "{name}: frame {k} at F = {f}");
            assert!(s.place.is_some(), "{name}: frame {k} has no place");
        }
        for w in samples.windows(2) {
            let step = w[0].pose.position.distance(w[1].pose.position);
            assert!(
                step <= 2.0 * 10.0 / 30.0 + 1e-9,
                "{name}: a step of {step} mm"
            );
            let turn = w[0]
                .pose
                .forward
                .angle_between(w[1].pose.forward)
                .to_degrees();
            assert!(
                turn <= 90.0 / 30.0 + 1e-6,
                "{name}: a turn of {turn} degrees"
            );
        }
        let last = samples.last().unwrap().pose.position;
        assert!(
            last.distance(end) < 1.0,
            "{name}: ends {} mm from the route's end",
            last.distance(end)
        );
        let again = flight(&field, &skeleton, route, &options(30.0, None)).unwrap();
        assert_eq!(samples, again, "{name}: the same flight twice");
    }
}

#[test]
fn a_route_from_a_later_point_keeps_its_shape() {
    let scene = common::scene("tree");
    let skeleton = Skeleton::new(&scene);
    let route = RouteSpec::Tour.route(&skeleton).unwrap();
    assert!(!route.stops.is_empty());
    let k = route.points.len() / 3;
    let later = route.from_point(k);
    let d0 = route.distance[k];
    assert_eq!(later.points[..], route.points[k..]);
    assert_eq!(later.distance[0], 0.0);
    assert!((later.length() - (route.length() - d0)).abs() < 1e-9);
    let stops: Vec<f64> = route
        .stops
        .iter()
        .filter(|&&d| d > d0)
        .map(|d| d - d0)
        .collect();
    assert_eq!(later.stops, stops);
    assert!(route.from_point(route.points.len()).is_empty());
}

#[test]
fn a_duration_cuts_the_flight_and_bad_options_are_refused() {
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let route = RouteSpec::Tour.route(&skeleton).unwrap();
    let samples = flight(&field, &skeleton, route.clone(), &options(10.0, Some(2.0))).unwrap();
    assert_eq!(samples.len(), 20);
    assert!(samples[19].pose.position.distance(samples[0].pose.position) > 15.0);
    for w in samples.windows(2) {
        assert_ne!(w[0].pose, w[1].pose, "the camera moves every frame");
    }
    for (bad, says) in [
        (
            FlightOptions {
                speed: 0.0,
                ..options(10.0, None)
            },
            "speed",
        ),
        (
            FlightOptions {
                speed: f64::NAN,
                ..options(10.0, None)
            },
            "speed",
        ),
        (options(0.0, None), "frame rate"),
        (options(1000.0, None), "frame rate"),
        (options(10.0, Some(-1.0)), "duration"),
        (
            FlightOptions {
                speed: 1e-6,
                ..options(240.0, None)
            },
            "more than",
        ),
    ] {
        let e = flight(&field, &skeleton, route.clone(), &bad).unwrap_err();
        assert!(e.contains(says), "{bad:?}: {e}");
    }
}

#[test]
fn routes_are_parsed_and_bad_ones_say_what_exists() {
    let scene = common::scene("carotid");
    let skeleton = Skeleton::new(&scene);
    let ica = skeleton.branch(1).unwrap();
    assert_eq!(ica.name, "ICA");
    let route = "branch:ICA"
        .parse::<RouteSpec>()
        .unwrap()
        .route(&skeleton)
        .unwrap();
    assert!((route.length() - ica.centerline.length()).abs() < 0.3);
    assert_eq!(route.points[0].place.branch, 1);
    let by_index = "branch:1"
        .parse::<RouteSpec>()
        .unwrap()
        .route(&skeleton)
        .unwrap();
    assert_eq!(by_index.points, route.points);
    let between = "from:CCA@5,to:ECA@10"
        .parse::<RouteSpec>()
        .unwrap()
        .route(&skeleton)
        .unwrap();
    let first = between.points[0].place;
    let last = between.points.last().unwrap().place;
    assert_eq!((first.branch, last.branch), (0, 2));
    assert!((first.s - 5.0).abs() < 1e-9 && (last.s - 10.0).abs() < 1e-9);

    assert!(
        "loop"
            .parse::<RouteSpec>()
            .unwrap_err()
            .contains("tour, branch:N")
    );
    let e = "branch:VA"
        .parse::<RouteSpec>()
        .unwrap()
        .route(&skeleton)
        .unwrap_err();
    assert!(
        e.contains("'VA'") && e.contains("0 CCA, 1 ICA, 2 ECA"),
        "{e}"
    );
    let e = "from:CCA@500,to:ICA"
        .parse::<RouteSpec>()
        .unwrap()
        .route(&skeleton)
        .unwrap_err();
    assert!(e.contains("outside branch 'CCA'"), "{e}");
    let e = "from:CCA@x,to:ICA"
        .parse::<RouteSpec>()
        .unwrap()
        .route(&skeleton)
        .unwrap_err();
    assert!(e.contains("not an arc length"), "{e}");
}

fn carotid_path(fps: f64) -> (Skeleton, Vec<PathSample>) {
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let route = RouteSpec::Tour.route(&skeleton).unwrap();
    let samples = flight(&field, &skeleton, route, &options(fps, Some(3.0))).unwrap();
    (skeleton, samples)
}

#[test]
fn camera_paths_round_trip_through_csv_bit_for_bit_and_resample() {
    let (skeleton, samples) = carotid_path(30.0);
    let text = path_csv(&samples, &skeleton);
    assert!(
        text.starts_with(
            "frame,time,branch,s,x,y,z,forward_x,forward_y,forward_z,up_x,up_y,up_z\n"
        )
    );
    assert_eq!(text.lines().count(), samples.len() + 1);
    let read = parse_path(&text, "path.csv", &skeleton).unwrap();
    assert_eq!(read, samples, "read back exactly");
    assert_eq!(resample(&read, 30.0), samples, "resampled at its own rate");

    // At half the rate: every other sample. At double: the midpoints between samples.
    let half = resample(&samples, 15.0);
    assert_eq!(half.len(), samples.len().div_ceil(2));
    for (k, h) in half.iter().enumerate() {
        assert_eq!(h.pose, samples[2 * k].pose);
        assert_eq!(h.frame, k as u64);
    }
    let double = resample(&samples, 60.0);
    assert_eq!(double.len(), 2 * samples.len() - 1);
    for (k, d) in double.iter().enumerate().filter(|(k, _)| k % 2 == 1) {
        let (a, b) = (&samples[k / 2], &samples[k / 2 + 1]);
        let mid = (a.pose.position + b.pose.position) / 2.0;
        assert!(d.pose.position.distance(mid) < 1e-9);
        assert!((d.pose.forward.length() - 1.0).abs() < 1e-12);
        assert!(d.pose.forward.dot(d.pose.up).abs() < 1e-12);
        let half_turn = a.pose.forward.angle_between(b.pose.forward) / 2.0;
        assert!((a.pose.forward.angle_between(d.pose.forward) - half_turn).abs() < 1e-6);
        if let (Some(pa), Some(pb), Some(pd)) = (a.place, b.place, d.place)
            && pa.branch == pb.branch
        {
            assert!((pd.s - (pa.s + pb.s) / 2.0).abs() < 1e-9);
        }
    }
}

#[test]
fn bad_path_files_say_line_and_column() {
    let (skeleton, samples) = carotid_path(10.0);
    let text = path_csv(&samples[..4], &skeleton);
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    type Edit = Box<dyn Fn(&str) -> String>;
    let cases: [(usize, Edit, &str); 5] = [
        (
            2,
            Box::new(|l: &str| l.replacen(",CCA,", ",VA,", 1)),
            "no branch 'VA'",
        ),
        (
            2,
            Box::new(|l: &str| l.replacen("0.1", "zero", 1)),
            "time 'zero' is not a number",
        ),
        (
            2,
            Box::new(|l: &str| l.replacen("0.1", "0", 1)),
            "times must increase",
        ),
        (
            1,
            Box::new(|l: &str| {
                let mut f: Vec<&str> = l.split(',').collect();
                for c in &mut f[7..10] {
                    *c = "0";
                }
                f.join(",")
            }),
            "forward vector is zero",
        ),
        (
            2,
            Box::new(|l: &str| l.replacen("1,", "-1,", 1)),
            "whole number",
        ),
    ];
    for (line, edit, says) in cases {
        let original = lines[line].clone();
        lines[line] = edit(&original);
        let e = match parse_path(&lines.join("\n"), "path.csv", &skeleton) {
            Ok(_) => panic!("line {line} accepted: {}", lines[line]),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(says), "line {line}: {e}");
        assert!(e.starts_with(&format!("path.csv:{}:", line + 1)), "{e}");
        lines[line] = original;
    }
    let e = parse_path("frame,time\n0,0\n", "p.csv", &skeleton)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("p.csv:1:1:") && e.contains("no 'branch' column"),
        "{e}"
    );
    let header = text.lines().next().unwrap();
    let e = parse_path(header, "p.csv", &skeleton)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no samples"), "{e}");
    // A path without places (written by hand) is fine, and a frame not quite orthonormal is
    // made so.
    let hand = format!("{header}\n0,0,,,0,0,0,0,0,2,1,0,0.1\n");
    let read = parse_path(&hand, "p.csv", &skeleton).unwrap();
    assert_eq!(read[0].place, None);
    assert_eq!(
        read[0].pose,
        Pose::new(DVec3::ZERO, DVec3::Z, DVec3::X).unwrap()
    );
}

#[test]
fn local_stenosis_at_the_lesion_is_the_lesions_figure() {
    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let profile = BranchProfile::new(&field, &scene, 1).unwrap();
    let lesion = profile
        .lesions
        .iter()
        .find(|l| l.kind == LesionKind::Stenosis)
        .unwrap();
    let at = profile.local_stenosis(lesion.s).unwrap();
    // A(s) at the refined s_min interpolates between samples: within 1% of the lesion's.
    assert!(
        (at - lesion.area_stenosis).abs() < 0.01,
        "{at} vs {}",
        lesion.area_stenosis
    );
    // Away from it, on the healthy distal ICA: near the trend. At the bifurcation, where the
    // section holds both branches: no figure.
    let distal = lesion.end + 10.0;
    let healthy = profile.local_stenosis(distal).unwrap();
    assert!(healthy.abs() < 0.1, "{healthy} at s = {distal}");
    let junction = profile.curve.samples.iter().find(|p| p.junction).unwrap();
    assert_eq!(profile.local_stenosis(junction.s), None);
    assert_eq!(profile.area_at(-1.0), None);
    assert_eq!(profile.area_at(1e6), None);
}

#[test]
fn output_kinds_and_refusals() {
    assert_eq!(OutputKind::of(Path::new("a.mp4")).unwrap(), OutputKind::Mp4);
    assert_eq!(
        OutputKind::of(Path::new("a.WebM")).unwrap(),
        OutputKind::Webm
    );
    assert_eq!(
        OutputKind::of(Path::new("frames")).unwrap(),
        OutputKind::Frames
    );
    assert!(
        OutputKind::of(Path::new("a.avi"))
            .unwrap_err()
            .to_string()
            .contains(".avi")
    );

    let dir = scratch("refusals");
    let notes = dir.join("notes");
    std::fs::create_dir_all(&notes).unwrap();
    std::fs::write(notes.join("todo.txt"), "keep me").unwrap();
    let out = angioscope(&[
        "record",
        "scenes/carotid.ron",
        "--duration",
        "0.2",
        "--fps",
        "10",
        "--size",
        "32x18",
        "-o",
        notes.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("'todo.txt', which is not a frame"),
        "{}",
        stderr(&out)
    );
    assert_eq!(
        std::fs::read_dir(&notes).unwrap().count(),
        1,
        "nothing added"
    );

    let odd = dir.join("odd.mp4");
    let out = angioscope(&[
        "record",
        "scenes/carotid.ron",
        "--duration",
        "0.2",
        "--size",
        "65x36",
        "-o",
        odd.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("even width and height"),
        "{}",
        stderr(&out)
    );
    assert!(!odd.exists());

    // Without ffmpeg on the PATH: a clear error naming it, nothing written.
    let video = dir.join("v.mp4");
    let out = Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .args([
            "record",
            "scenes/carotid.ron",
            "--duration",
            "0.2",
            "--size",
            "32x18",
            "-o",
        ])
        .arg(&video)
        .env("PATH", dir.join("empty"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).contains("ffmpeg is not on the PATH"),
        "{}",
        stderr(&out)
    );
    assert!(!video.exists() && !video.with_extension("csv").exists());

    let out = angioscope(&[
        "record",
        "scenes/carotid.ron",
        "--route",
        "branch:VA",
        "-o",
        "x.mp4",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr(&out).contains("no branch 'VA'"), "{}", stderr(&out));
}

fn frames_in(dir: &Path) -> Vec<Vec<u8>> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".png"))
        .collect();
    names.sort();
    for (k, n) in names.iter().enumerate() {
        assert_eq!(n, &format!("frame-{k:05}.png"));
    }
    names
        .iter()
        .map(|n| std::fs::read(dir.join(n)).unwrap())
        .collect()
}

fn png_size(bytes: &[u8]) -> (u32, u32) {
    let header = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let info = header.info();
    (info.width, info.height)
}

/// Six frames, small: lavapipe draws each in about a sixth of a second; the properties below
/// (determinism, replay, motion) need no more.
const SHORT: [&str; 9] = [
    "record",
    "scenes/carotid.ron",
    "--duration",
    "0.6",
    "--fps",
    "10",
    "--size",
    "32x18",
    "--overlay",
];

#[test]
fn a_carotid_recording_is_deterministic_and_its_path_replays_to_the_same_frames() {
    let dir = scratch("frames");
    let (a, b, c) = (dir.join("a"), dir.join("b"), dir.join("c"));
    for out in [&a, &b] {
        let o = angioscope(&[&SHORT[..], &["-o", out.to_str().unwrap()]].concat());
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("6 frames"), "{}", stderr(&o));
    }
    let frames = frames_in(&a);
    assert_eq!(frames.len(), 6);
    assert_eq!(png_size(&frames[0]), (32, 18));
    assert_eq!(
        frames,
        frames_in(&b),
        "the same recording twice, byte for byte"
    );
    for w in frames.windows(2) {
        assert_ne!(w[0], w[1], "consecutive frames differ: the camera moves");
    }

    let scene = common::scene("carotid");
    let field = VesselField::new(&scene).unwrap();
    let skeleton = Skeleton::new(&scene);
    let csv = std::fs::read_to_string(a.join("path.csv")).unwrap();
    let path = parse_path(&csv, "path.csv", &skeleton).unwrap();
    assert_eq!(path.len(), 6);
    for s in &path {
        assert!(
            field.value(s.pose.position) > 0.0,
            "frame {} outside",
            s.frame
        );
    }
    // At the default 10 mm/s, half a second between the first frame and the last.
    let flown = path[5].place.unwrap().s - path[0].place.unwrap().s;
    assert!((2.5..=5.5).contains(&flown), "flew {flown} mm in 0.5 s");

    // Replaying the path at the same rate and size draws the same frames; a recording into
    // a directory of an earlier, longer one replaces its frames.
    let csv_path = a.join("path.csv");
    let replay = [
        "record",
        "scenes/carotid.ron",
        "--path-in",
        csv_path.to_str().unwrap(),
        "--fps",
        "10",
        "--size",
        "32x18",
        "--overlay",
        "-o",
        c.to_str().unwrap(),
    ];
    std::fs::create_dir_all(&c).unwrap();
    std::fs::write(c.join("frame-00031.png"), b"stale").unwrap();
    let o = angioscope(&replay);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        frames_in(&c),
        frames,
        "the replayed path draws the recording's frames"
    );
    assert_eq!(std::fs::read_to_string(c.join("path.csv")).unwrap(), csv);
    let hidden: Vec<_> = std::fs::read_dir(&c)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with('.')
        })
        .collect();
    assert!(hidden.is_empty(), "no staging left behind");
}

fn probe(video: &Path) -> (u32, u32, u64) {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_frames"])
        .args([
            "-show_entries",
            "stream=width,height,nb_read_frames",
            "-of",
            "csv=p=0",
        ])
        .arg(video)
        .output()
        .expect("ffprobe runs: ffmpeg is part of the test set-up (setup.sh)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Vec<u64> = text.trim().split(',').map(|x| x.parse().unwrap()).collect();
    (v[0] as u32, v[1] as u32, v[2])
}

#[test]
fn mp4_and_webm_have_the_frames_and_size() {
    let dir = scratch("video");
    for (name, duration, frames) in [("fly.mp4", "0.4", 4), ("fly.webm", "0.3", 3)] {
        let video = dir.join(name);
        let o = angioscope(&[
            "record",
            "scenes/carotid.ron",
            "--route",
            "branch:ICA",
            "--duration",
            duration,
            "--fps",
            "10",
            "--size",
            "32x18",
            "-o",
            video.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(probe(&video), (32, 18, frames), "{name}");
        let csv = std::fs::read_to_string(video.with_extension("csv")).unwrap();
        assert_eq!(csv.lines().count() as u64, frames + 1);
        assert!(csv.lines().nth(1).unwrap().contains(",ICA,"));
    }
}

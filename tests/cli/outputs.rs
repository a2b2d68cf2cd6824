//! No command replaces its input, writes two outputs onto one file, writes a format into a
//! file named for another, replaces a device node with a regular file, or hides a write error
//! (src/io/files.rs).

use crate::common;

use std::path::{Path, PathBuf};

use angioscope::io::files::{Output, OutputError, check_outputs, write_atomically};
use common::{angioscope, stderr};

fn scratch(name: &str) -> PathBuf {
    crate::common::scratch("outputs", name)
}

/// The names in `dir`, sorted: what a refused command must leave as it was.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

fn copy_of_tube(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/tube.ron"),
        &path,
    )
    .unwrap();
    path
}

/// Runs `args` and asserts it exits 1 saying `says`, leaving `dir` exactly as it was.
fn refused(dir: &Path, args: &[&str], says: &str) {
    let before: Vec<(String, Vec<u8>)> = listing(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap_or_default();
            (n, bytes)
        })
        .collect();
    let out = angioscope(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(err.contains(says), "{args:?}: expected '{says}' in: {err}");
    let after: Vec<(String, Vec<u8>)> = listing(dir)
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(dir.join(&n)).unwrap_or_default();
            (n, bytes)
        })
        .collect();
    assert!(before == after, "{args:?} changed {}", dir.display());
}

#[test]
fn an_output_that_is_the_input_is_refused_however_it_is_spelled() {
    let dir = scratch("input");
    let scene = copy_of_tube(&dir, "t.ron");
    let scene_text = scene.to_str().unwrap();
    let as_stl = copy_of_tube(&dir, "t.stl");
    let roundabout = dir.join("../").join(dir.file_name().unwrap()).join("t.ron");
    std::fs::hard_link(&scene, dir.join("hard.csv")).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(&scene, dir.join("soft.csv")).unwrap();
    let hard = dir.join("hard.csv");
    let soft = dir.join("soft.csv");

    refused(
        &dir,
        &[
            "export-mesh",
            as_stl.to_str().unwrap(),
            "-o",
            as_stl.to_str().unwrap(),
        ],
        "this is the input",
    );
    for other in [&hard, &soft] {
        refused(
            &dir,
            &["area", scene_text, "--csv", other.to_str().unwrap()],
            "this is the input",
        );
    }
    refused(
        &dir,
        &[
            "area",
            roundabout.to_str().unwrap(),
            "--csv",
            hard.to_str().unwrap(),
        ],
        "this is the input",
    );
    refused(
        &dir,
        &["area", scene_text, "--csv", scene_text],
        "name it .csv",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_output_must_be_named_for_what_is_written_into_it() {
    let dir = scratch("extension");
    let scene = copy_of_tube(&dir, "t.ron");
    let scene = scene.to_str().unwrap();
    let at = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let same = at("same.mha");
    refused(
        &dir,
        &["generate", "tube", "-o", &same, "--volume", &same],
        "-o",
    );
    refused(
        &dir,
        &[
            "generate",
            "tube",
            "-o",
            &at("x.ron"),
            "--volume",
            &at("x.ron"),
        ],
        "name it .mha",
    );
    refused(
        &dir,
        &["area", scene, "--plot", &at("plot.pdf")],
        "name it .png or .svg",
    );
    refused(
        &dir,
        &["render", scene, "-o", &at("view.jpg")],
        "name it .png",
    );
    refused(
        &dir,
        &["export-mesh", scene, "-o", &at("mesh.vtk")],
        "name it .stl, .ply, .obj or .vtp",
    );
    refused(
        &dir,
        &["export-skeleton", scene, "-o", &at("centreline.json")],
        "name it .vtp or .mrk.json",
    );
    refused(
        &dir,
        &["reconstruct", scene, "-o", &at("x.stl")],
        "name it .ron",
    );
    refused(
        &dir,
        &[
            "validate",
            scene,
            "--against",
            scene,
            "--curvature-map",
            &at("map.svg"),
        ],
        "name it .png",
    );
    refused(
        &dir,
        &["area", scene, "--csv", &at("missing/a.csv")],
        "does not exist",
    );
    refused(
        &dir,
        &["area", scene, "--csv", dir.to_str().unwrap()],
        "is a directory",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(target_os = "linux")]
#[test]
fn devices_are_written_in_place_and_their_errors_reported() {
    let full = angioscope(&["area", "scenes/tube.ron", "--csv", "/dev/full"]);
    assert_eq!(full.status.code(), Some(1), "{}", stderr(&full));
    assert!(stderr(&full).contains("/dev/full"), "{}", stderr(&full));
    assert!(
        stderr(&full).to_lowercase().contains("no space"),
        "{}",
        stderr(&full)
    );
    use std::os::unix::fs::FileTypeExt;
    for device in ["/dev/full", "/dev/null"] {
        let kind = std::fs::metadata(device).unwrap().file_type();
        assert!(kind.is_char_device(), "{device} is still a device");
    }
    let null = angioscope(&["area", "scenes/tube.ron", "--csv", "/dev/null"]);
    assert!(null.status.success(), "{}", stderr(&null));
    assert!(
        std::fs::metadata("/dev/null")
            .unwrap()
            .file_type()
            .is_char_device()
    );
}

#[test]
fn two_outputs_on_one_file_are_refused_and_writes_keep_links_and_permissions() {
    let dir = scratch("api");
    let a = dir.join("a.csv");
    std::fs::write(&a, "old").unwrap();
    std::fs::hard_link(&a, dir.join("b.csv")).unwrap();
    let outputs = [
        Output {
            flag: "--one",
            path: &a,
            extensions: &["csv"],
        },
        Output {
            flag: "--two",
            path: &dir.join("b.csv"),
            extensions: &["csv"],
        },
    ];
    assert!(matches!(
        check_outputs(&[], &outputs),
        Err(OutputError::SameFile { .. })
    ));
    let new = dir.join("new.csv");
    let spelled = dir.join(".").join("new.csv");
    let fresh = [
        Output {
            flag: "--one",
            path: &new,
            extensions: &["csv"],
        },
        Output {
            flag: "--two",
            path: &spelled,
            extensions: &["csv"],
        },
    ];
    assert!(matches!(
        check_outputs(&[], &fresh),
        Err(OutputError::SameFile { .. })
    ));
    assert!(check_outputs(&[], &fresh[..1]).is_ok());

    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let link = dir.join("link.csv");
        std::os::unix::fs::symlink(&a, &link).unwrap();
        std::fs::set_permissions(&a, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomically(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read(&a).unwrap(), b"new");
        let mode = std::fs::metadata(&a).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
    }
    assert!(
        write_atomically(&dir, b"x").is_err(),
        "a directory is refused"
    );
    assert_eq!(
        listing(&dir).iter().filter(|n| n.starts_with('.')).count(),
        0,
        "no temporary file is left"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! DICOM directories through the binary: the same scene from a series as from a MetaImage of
//! the same values, a directory of two series refused with their list, nothing written, and
//! a series given as its files (any other file among them refused).

use angioscope::io::volume::read_volume;
use angioscope::io::volume::write_metaimage;

use crate::common::dicom::{SeriesOptions, write_series};
use crate::common::{angioscope, scratch, stderr};

const LEVEL_SET: &str = "tests/data/vmtk-aorta/aorta-final-levelset.mha";

#[test]
fn a_series_reconstructs_to_the_scene_its_metaimage_gives() {
    let dir = scratch("dicom", "scene");
    let level_set = read_volume(LEVEL_SET.as_ref()).unwrap();
    let options = SeriesOptions::covering(&level_set, "1.2.826.0.1.3680043.10.20");
    // Both inputs hold the series' quantised values, so the two scenes must be the same.
    let quantised = options.quantised(&level_set);
    let mha = dir.join("levelset.mha");
    write_metaimage(&quantised, &mha).unwrap();
    let series = dir.join("series");
    write_series(&level_set, &series, &options);
    let mut scenes = Vec::new();
    for input in [&mha, &series] {
        let scene = dir.join(format!(
            "{}.ron",
            input.file_stem().unwrap().to_string_lossy()
        ));
        let o = angioscope(&[
            "reconstruct",
            input.to_str().unwrap(),
            "--inside",
            "negative",
            "-o",
            scene.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        scenes.push(angioscope::scene::load_scene(&scene).unwrap().scene);
    }
    let (a, b) = (&scenes[0], &scenes[1]);
    assert_eq!(a.branches.len(), b.branches.len());
    let close = |p: [f64; 3], q: [f64; 3]| (0..3).all(|i| (p[i] - q[i]).abs() < 1e-6);
    for (x, y) in a.branches.iter().zip(&b.branches) {
        assert_eq!(x.parent, y.parent);
        assert_eq!(x.sections.len(), y.sections.len(), "{}", x.name);
        for (s, t) in x.sections.iter().zip(&y.sections) {
            assert!(close(s.center, t.center), "{:?} {:?}", s.center, t.center);
            assert_eq!(s.polygon.len(), t.polygon.len());
            for (p, q) in s.polygon.iter().zip(&t.polygon) {
                assert!((p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn two_series_in_one_directory_are_listed_and_nothing_is_written() {
    let dir = scratch("dicom", "two");
    let image = read_volume("tests/data/vmtk-aorta/aorta.mha".as_ref()).unwrap();
    let a = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.21");
    let b = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.22");
    write_series(&image, &dir.join("in/a"), &a);
    write_series(&image, &dir.join("in/b"), &b);
    let out = dir.join("seg.mha");
    let input = dir.join("in");
    let o = angioscope(&[
        "segment",
        input.to_str().unwrap(),
        "--seed=-221.545,-162.386,22.504",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let message = stderr(&o);
    assert!(
        message.contains("holds 2 series; choose one with --series UID"),
        "{message}"
    );
    assert!(message.contains("1.2.826.0.1.3680043.10.22"), "{message}");
    assert!(!out.exists());
    let o = angioscope(&[
        "segment",
        input.to_str().unwrap(),
        "--series",
        "1.2.826.0.1.3680043.10.22",
        "--seed=-221.545,-162.386,22.504",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.exists());
}

#[test]
fn a_list_of_files_is_one_series_and_any_other_file_is_refused() {
    let dir = scratch("dicom", "list");
    let image = read_volume("tests/data/vmtk-aorta/aorta.mha".as_ref()).unwrap();
    let options = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.23");
    let files = write_series(&image, &dir.join("slices"), &options);
    let notes = dir.join("slices/notes.txt");
    std::fs::write(&notes, "not DICOM").unwrap();
    let out = dir.join("seg.mha");
    let run = |inputs: &[&std::path::Path]| {
        let mut args = vec!["segment".to_string()];
        args.extend(inputs.iter().map(|p| p.to_str().unwrap().to_string()));
        args.extend(["--seed=-221.545,-162.386,22.504", "-o"].map(String::from));
        args.push(out.to_str().unwrap().into());
        angioscope(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let mut listed: Vec<&std::path::Path> = files.iter().map(|f| f.as_path()).collect();
    listed.push(&notes);
    let o = run(&listed);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let message = stderr(&o);
    assert!(
        message.contains(&format!("{}: is not a DICOM file", notes.display())),
        "{message}"
    );
    assert!(!out.exists());
    listed.pop();
    let o = run(&listed);
    assert!(o.status.success(), "{}", stderr(&o));
    let from_files = read_volume(&out).unwrap();
    assert_eq!(from_files.dims, image.dims);
}

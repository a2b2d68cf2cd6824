//! DICOM series in: the real MR angiogram of the aorta written as a series by dicom-rs (one
//! file a slice, shuffled; implicit, explicit and deflated little endian; one enhanced
//! multi-frame file) reads back to the same grid, frame and values, and the series that are
//! not one volume are refused with what is wrong.

use std::path::PathBuf;

use angioscope::reconstruct::{Volume, VolumeError, read_volume, read_volume_series};
use dicom_dictionary_std::uids;

use crate::common::dicom::{SeriesOptions, write_multiframe, write_series};

const AORTA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/tests/data/vmtk-aorta/aorta.mha"
);

fn scratch(name: &str) -> PathBuf {
    let dir = crate::common::scratch("dicom", name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn aorta() -> Volume {
    read_volume(AORTA.as_ref()).unwrap()
}

/// The first `n` slices of `volume`.
fn slab(volume: &Volume, n: usize) -> Volume {
    let plane = volume.dims[0] * volume.dims[1];
    Volume {
        dims: [volume.dims[0], volume.dims[1], n],
        data: volume.data[..n * plane].to_vec(),
        ..volume.clone()
    }
}

fn assert_same(read: &Volume, expected: &Volume, slope: f64) {
    assert_eq!(read.dims, expected.dims);
    assert!(
        read.spacing.abs_diff_eq(expected.spacing, 1e-6),
        "{} {}",
        read.spacing,
        expected.spacing
    );
    assert!(
        read.origin.abs_diff_eq(expected.origin, 1e-6),
        "{} {}",
        read.origin,
        expected.origin
    );
    assert!(
        read.direction.abs_diff_eq(expected.direction, 1e-9),
        "{:?}",
        read.direction
    );
    let worst = read
        .data
        .iter()
        .zip(&expected.data)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(
        f64::from(worst) <= 1e-3 * slope + 1e-4,
        "worst value difference {worst}"
    );
}

#[test]
fn a_shuffled_series_reads_back_to_the_image() {
    let image = aorta();
    let options = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.2");
    let dir = scratch("shuffled");
    let files = write_series(&image, &dir, &options);
    assert_eq!(files.len(), image.dims[2]);
    let read = read_volume(&dir).unwrap();
    assert_same(&read, &options.quantised(&image), options.slope);
    // Quantised to 16 bits over the image's range: within half a step of the original.
    let worst = read
        .data
        .iter()
        .zip(&image.data)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(f64::from(worst) <= 0.5 * options.slope + 1e-3, "{worst}");
}

#[test]
fn every_little_endian_transfer_syntax_and_a_multiframe_file_read_the_same() {
    let image = slab(&aorta(), 4);
    for (name, syntax) in [
        ("implicit", uids::IMPLICIT_VR_LITTLE_ENDIAN),
        ("deflated", uids::DEFLATED_EXPLICIT_VR_LITTLE_ENDIAN),
    ] {
        let options = SeriesOptions {
            transfer_syntax: syntax,
            ..SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.3")
        };
        let dir = scratch(name);
        write_series(&image, &dir, &options);
        let read = read_volume(&dir).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_same(&read, &options.quantised(&image), options.slope);
    }
    let options = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.4");
    let file = scratch("multiframe").join("enhanced.dcm");
    write_multiframe(&image, &file, &options);
    let read = read_volume(&file).unwrap();
    assert_same(&read, &options.quantised(&image), options.slope);
}

fn refusal(result: Result<Volume, VolumeError>) -> String {
    match result {
        Ok(v) => panic!("read a {:?} volume", v.dims),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_directory_of_two_series_lists_them_until_one_is_chosen() {
    let image = slab(&aorta(), 5);
    let dir = scratch("mixed");
    let a = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.5");
    let b = SeriesOptions {
        description: "second echo".into(),
        ..SeriesOptions::covering(&slab(&image, 3), "1.2.826.0.1.3680043.10.6")
    };
    write_series(&image, &dir.join("a"), &a);
    write_series(&slab(&image, 3), &dir.join("b"), &b);
    std::fs::write(dir.join("README.txt"), "not DICOM").unwrap();
    let message = refusal(read_volume(&dir));
    assert!(
        message.contains("holds 2 series; choose one with --series UID"),
        "{message}"
    );
    assert!(
        message.contains("1.2.826.0.1.3680043.10.5 \"series 1.2.826.0.1.3680043.10.5\", 5 files"),
        "{message}"
    );
    assert!(
        message.contains("1.2.826.0.1.3680043.10.6 \"second echo\", 3 files"),
        "{message}"
    );
    let read = read_volume_series(&dir, Some("1.2.826.0.1.3680043.10.6")).unwrap();
    assert_eq!(read.dims[2], 3);
    let message = refusal(read_volume_series(&dir, Some("9.9")));
    assert!(message.contains("holds no series 9.9"), "{message}");
}

#[test]
fn a_missing_slice_a_tilt_and_no_image_are_refused() {
    let image = slab(&aorta(), 6);
    let dir = scratch("missing");
    let options = SeriesOptions {
        skip: Some(3),
        ..SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.7")
    };
    write_series(&image, &dir, &options);
    let message = refusal(read_volume(&dir));
    assert!(
        message.contains("a slice is missing: 3.000 mm between"),
        "{message}"
    );
    assert!(message.contains("slices are 1.500 mm apart"), "{message}");

    let dir = scratch("tilted");
    let options = SeriesOptions {
        shear: 0.3,
        ..SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.8")
    };
    write_series(&image, &dir, &options);
    let message = refusal(read_volume(&dir));
    assert!(message.contains("drift 1.50 mm sideways"), "{message}");
    assert!(message.contains("11.3 degree tilt"), "{message}");

    let dir = scratch("empty");
    std::fs::write(dir.join("notes.txt"), "nothing here").unwrap();
    let message = refusal(read_volume(&dir));
    assert!(
        message.contains("holds no DICOM image (1 other files)"),
        "{message}"
    );

    let file = scratch("truncated").join("cut.dcm");
    let full = scratch("whole");
    let written = write_series(
        &slab(&image, 1),
        &full,
        &SeriesOptions::covering(&image, "1.2.3"),
    );
    let bytes = std::fs::read(&written[0]).unwrap();
    for cut in [0, 100, 140, 400, bytes.len() / 2, bytes.len() - 1] {
        std::fs::write(&file, &bytes[..cut]).unwrap();
        let message = refusal(read_volume(&file));
        assert!(
            message.starts_with(&file.display().to_string()),
            "{message}"
        );
    }
}

/// Bytes of a two-slice series overwritten at random (header, attributes, pixel data), 400
/// times: every one reads or is refused, none panics, and none makes dicom-rs allocate a
/// corrupted length (each read takes milliseconds; an unchecked one took a second).
#[test]
fn corrupted_files_are_refused_without_a_panic() {
    let image = slab(&aorta(), 2);
    let dir = scratch("corrupt");
    let files = write_series(
        &image,
        &dir,
        &SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.9"),
    );
    let originals: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let mut next = crate::common::xorshift(0x5DEE_CE66_D1CE_4E5B);
    let (mut read, mut refused) = (0, 0);
    for _ in 0..400 {
        let which = (next() % 2) as usize;
        let mut bytes = originals[which].clone();
        // Mostly the first kilobyte, where the attributes are.
        for _ in 0..1 + next() % 8 {
            let at = if next().is_multiple_of(4) {
                next() as usize % bytes.len()
            } else {
                next() as usize % 1024
            };
            bytes[at] = next() as u8;
        }
        std::fs::write(&files[which], &bytes).unwrap();
        match std::panic::catch_unwind(|| read_volume(&dir)) {
            Ok(Ok(_)) => read += 1,
            Ok(Err(_)) => refused += 1,
            Err(_) => panic!("a corrupted file panicked the reader"),
        }
        std::fs::write(&files[which], &originals[which]).unwrap();
    }
    eprintln!("corrupted series: {read} read, {refused} refused");
    assert!(refused > 100, "{refused} refused");
}

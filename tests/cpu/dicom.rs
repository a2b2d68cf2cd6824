//! DICOM series in: the real MR angiogram of the aorta written as a series by dicom-rs (one
//! file a slice, shuffled; implicit, explicit and deflated little endian; RLE Lossless, JPEG
//! Lossless and JPEG baseline; one enhanced multi-frame file; a directory or a list of files)
//! reads back to the same grid, frame and values, and the series that are not one volume, or
//! not decodable, are refused with what is wrong.

use std::path::PathBuf;

use angioscope::io::volume::{VolumeError, read_volume, read_volume_files, read_volume_series};
use angioscope::volume::Volume;
use dicom_dictionary_std::uids;
use dicom_object::{FileMetaTableBuilder, OpenFileOptions};

use crate::common::dicom::{Encoding, SeriesOptions, write_multiframe, write_series};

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

/// RLE Lossless and JPEG Lossless read back the stored values exactly, JPEG baseline (8 bits,
/// dicom-rs's quality 85, on the MR's noise) within 10% of the range at most and 1% on
/// average (measured: 7.2% and 0.74%).
#[test]
fn compressed_series_read_back() {
    let image = slab(&aorta(), 3);
    for (name, encoding) in [
        ("rle", Encoding::Rle),
        ("jpeg-lossless", Encoding::JpegLossless),
        ("jpeg-baseline", Encoding::JpegBaseline),
    ] {
        let options = SeriesOptions::encoded(&image, "1.2.826.0.1.3680043.10.10", encoding);
        let dir = scratch(name);
        write_series(&image, &dir, &options);
        let read = read_volume(&dir).unwrap_or_else(|e| panic!("{name}: {e}"));
        let expected = options.quantised(&image);
        if encoding == Encoding::JpegBaseline {
            let steps: Vec<f64> = read
                .data
                .iter()
                .zip(&expected.data)
                .map(|(a, b)| f64::from((a - b).abs()) / options.slope)
                .collect();
            let worst = steps.iter().copied().fold(0.0, f64::max);
            let mean = steps.iter().sum::<f64>() / steps.len() as f64;
            eprintln!("{name}: {worst:.2} steps at worst, {mean:.3} on average");
            assert!(worst <= 25.0 && mean <= 2.5, "{worst} {mean}");
        } else {
            assert_same(&read, &expected, options.slope);
        }
    }
}

/// A transfer syntax this build does not decode (JPEG 2000) is refused by name, with what to
/// do; so is one dicom-rs does not know.
#[test]
fn an_undecodable_transfer_syntax_is_named() {
    let image = slab(&aorta(), 2);
    let dir = scratch("jpeg2000");
    let options = SeriesOptions::encoded(&image, "1.2.826.0.1.3680043.10.11", Encoding::Rle);
    let files = write_series(&image, &dir, &options);
    let relabel = |syntax: &str| {
        for file in &files {
            let object = OpenFileOptions::new().open_file(file).unwrap().into_inner();
            object
                .with_meta(FileMetaTableBuilder::new().transfer_syntax(syntax))
                .unwrap()
                .write_to_file(file)
                .unwrap();
        }
    };
    relabel(uids::JPEG2000_LOSSLESS);
    let message = refusal(read_volume(&dir));
    assert!(
        message.contains(
            "JPEG 2000 Image Compression (Lossless Only) (1.2.840.10008.1.2.4.90), which \
             angioscope does not decode"
        ),
        "{message}"
    );
    assert!(message.contains("gdcmconv --raw"), "{message}");
    // An unknown UID (dicom-rs writes none): patched over RLE's, which is as long.
    let dir = scratch("unknown-syntax");
    for file in write_series(&image, &dir, &options) {
        let mut bytes = std::fs::read(&file).unwrap();
        let at = bytes
            .windows(20)
            .position(|w| w == b"1.2.840.10008.1.2.5\0")
            .unwrap();
        bytes[at..at + 20].copy_from_slice(b"1.2.840.10008.1.2.9\0");
        std::fs::write(&file, bytes).unwrap();
    }
    let message = refusal(read_volume(&dir));
    assert!(
        message.contains("transfer syntax 1.2.840.10008.1.2.9 is not one DICOM defines"),
        "{message}"
    );
    assert!(message.contains("gdcmconv --raw"), "{message}");
}

/// A list of files reads as their directory does (sorted, one series chosen among several);
/// a file that is not DICOM, or a directory, among them is refused by name.
#[test]
fn a_list_of_files_reads_as_their_directory() {
    let image = slab(&aorta(), 4);
    let dir = scratch("list");
    let a = SeriesOptions::covering(&image, "1.2.826.0.1.3680043.10.12");
    let mut files = write_series(&image, &dir.join("a"), &a);
    assert_eq!(
        read_volume_files(&files, None).unwrap(),
        read_volume(&dir.join("a")).unwrap()
    );
    let b = SeriesOptions::covering(&slab(&image, 2), "1.2.826.0.1.3680043.10.13");
    files.extend(write_series(&slab(&image, 2), &dir.join("b"), &b));
    let message = refusal(read_volume_files(&files, None));
    assert!(
        message.contains("(6 files): holds 2 series; choose one with --series UID"),
        "{message}"
    );
    let read = read_volume_files(&files, Some("1.2.826.0.1.3680043.10.13")).unwrap();
    assert_eq!(read.dims[2], 2);
    let notes = dir.join("notes.txt");
    std::fs::write(&notes, "not DICOM").unwrap();
    for (extra, says) in [
        (notes, "is not a DICOM file"),
        (dir.join("b"), "is a directory"),
    ] {
        let mut listed = files.clone();
        listed.insert(1, extra.clone());
        let message = refusal(read_volume_files(&listed, None));
        assert!(
            message.starts_with(&format!("{}: {says}", extra.display())),
            "{message}"
        );
    }
}

/// Bytes of two RLE and two JPEG Lossless slices overwritten at random, mostly in their pixel
/// data, 150 times each: every one reads or is refused, none panics in the decoders (RLE's
/// did, unchecked). A JPEG frame header larger than the image is refused by its size.
#[test]
fn corrupted_compressed_files_are_refused_without_a_panic() {
    let image = slab(&aorta(), 2);
    let mut next = crate::common::xorshift(0x2545_F491_4F6C_DD1D);
    for (name, encoding) in [
        ("corrupt-rle", Encoding::Rle),
        ("corrupt-jpeg", Encoding::JpegLossless),
    ] {
        let dir = scratch(name);
        let options = SeriesOptions::encoded(&image, "1.2.826.0.1.3680043.10.14", encoding);
        let files = write_series(&image, &dir, &options);
        let originals: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
        let (mut read, mut refused) = (0, 0);
        for _ in 0..150 {
            let which = (next() % 2) as usize;
            let mut bytes = originals[which].clone();
            // The pixel data's first bytes (the RLE header, the JPEG markers) most often.
            let data = bytes
                .windows(4)
                .rposition(|w| w == [0xE0, 0x7F, 0x10, 0x00])
                .unwrap();
            for _ in 0..1 + next() % 4 {
                let at = match next() % 4 {
                    0 => next() as usize % bytes.len(),
                    1 => data + next() as usize % (bytes.len() - data),
                    _ => (data + next() as usize % 200).min(bytes.len() - 1),
                };
                bytes[at] = next() as u8;
            }
            std::fs::write(&files[which], &bytes).unwrap();
            match std::panic::catch_unwind(|| read_volume(&dir)) {
                Ok(Ok(_)) => read += 1,
                Ok(Err(_)) => refused += 1,
                Err(_) => panic!("{name}: a corrupted file panicked the reader"),
            }
            std::fs::write(&files[which], &originals[which]).unwrap();
        }
        eprintln!("{name}: {read} read, {refused} refused");
        assert!(refused > 30, "{name}: {refused} refused");
    }
    // A JPEG frame header declaring more rows than the image has: dicom-rs would copy the
    // decoded frame past its buffer.
    let dir = scratch("corrupt-jpeg-rows");
    let options =
        SeriesOptions::encoded(&image, "1.2.826.0.1.3680043.10.15", Encoding::JpegBaseline);
    let files = write_series(&image, &dir, &options);
    let mut bytes = std::fs::read(&files[0]).unwrap();
    let sof = bytes.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
    bytes[sof + 5..sof + 7].copy_from_slice(&(image.dims[1] as u16 + 8).to_be_bytes());
    std::fs::write(&files[0], bytes).unwrap();
    let message = refusal(read_volume(&dir));
    assert!(
        message.contains("holds a 157x401 image of 1 component(s) of 8 bits, where the attributes declare 157x393"),
        "{message}"
    );
}

//! `angioscope reconstruct` on bad input, the real binary: truncated and corrupt files, wrong
//! dimensions, missing data files, empty and all-inside masks, an absent label, seeds outside
//! the vessel or the image, and NaN or infinite voxels. Each must exit 1 (not 101, a panic,
//! nor a signal) with a message that names the file and says what is wrong, and leave no
//! output: none where there was none, the old one byte for byte where there was one. A valid
//! tube reconstructs, so that the harness can tell a failure from a success.

use crate::common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use angioscope::field::VesselField;
use angioscope::io::volume::write_metaimage;
use angioscope::phantom::{Imaging, voxelise};
use angioscope::volume::Volume;
use flate2::Compression;
use flate2::write::{GzEncoder, ZlibEncoder};
use glam::DVec3;

/// How long one run of the binary may take before it counts as a hang.
const TIMEOUT: Duration = Duration::from_secs(60);

/// The address space one run may take (`ulimit -v`, KiB): 3 GiB, far above what any case
/// here needs, far below what the files declare (8 GiB of voxels, 775 MB of inflated array).
/// A reader that allocates what a header says before checking it is killed, and fails here.
const MEMORY_KIB: u64 = 3 << 20;

/// What a pre-existing output holds; a failed run must leave it so.
const OLD_OUTPUT: &[u8] = b"// an earlier reconstruction, not to be touched\n";

/// A folder of its own for one test, under one folder per test process; removed when the
/// test passes, kept (and named) when it fails.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir = process_dir().join(name);
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// `bytes` written to `name` here.
    fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {} for the failure above", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
            // Succeeds for the last test of the process to finish.
            let _ = std::fs::remove_dir(process_dir());
        }
    }
}

fn process_dir() -> PathBuf {
    std::env::temp_dir().join(format!("angioscope-reconstruct-cli-{}", std::process::id()))
}

/// One run of the binary: its exit code (`None` for a signal) and stderr.
struct Run {
    code: Option<i32>,
    stderr: String,
}

/// Runs the binary with `args` in `dir`'s folder (stdout and stderr to files there, so that no
/// pipe can fill) within [`MEMORY_KIB`], killed and failed after [`TIMEOUT`].
fn run(dir: &Scratch, args: &[&str]) -> Run {
    let (out, err) = (dir.path("stdout.txt"), dir.path("stderr.txt"));
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_KIB} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_angioscope"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("the binary starts");
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("angioscope {args:?} hung: killed after {TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = String::from_utf8_lossy(&std::fs::read(&err).unwrap()).into_owned();
    std::fs::remove_file(out).unwrap();
    std::fs::remove_file(err).unwrap();
    Run {
        code: status.code(),
        stderr,
    }
}

fn text(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Asserts that `reconstruct INPUT ARGS -o OUT.ron` fails with exit 1, its message naming
/// `names` (the input unless told otherwise) and saying each of `says`, without a panic; that
/// OUT.ron is not made; and that a pre-existing OUT.ron is left byte for byte. Returns the
/// message.
fn refused(dir: &Scratch, input: &Path, args: &[&str], says: &[&str]) -> String {
    refused_naming(dir, input, args, input, says)
}

fn refused_naming(
    dir: &Scratch,
    input: &Path,
    args: &[&str],
    names: &Path,
    says: &[&str],
) -> String {
    let output = dir.path("out.ron");
    let mut command = vec!["reconstruct", text(input)];
    command.extend(args);
    command.extend(["-o", text(&output)]);
    let mut message = String::new();
    for existing in [false, true] {
        let _ = std::fs::remove_file(&output);
        if existing {
            std::fs::write(&output, OLD_OUTPUT).unwrap();
        }
        let run = run(dir, &command);
        let err = &run.stderr;
        assert_eq!(
            run.code,
            Some(1),
            "angioscope {command:?} should exit 1 (101 is a panic, none a signal): {err}"
        );
        assert!(!err.contains("panicked"), "{command:?} panicked: {err}");
        assert!(
            err.contains(&format!("error: {}", names.display())),
            "{command:?}: the message does not start with {}: {err}",
            names.display()
        );
        for part in says {
            assert!(
                err.contains(part),
                "{command:?}: '{err}' does not say '{part}'"
            );
        }
        if existing {
            assert_eq!(
                std::fs::read(&output).unwrap(),
                OLD_OUTPUT,
                "{command:?} changed the existing output"
            );
        } else {
            assert!(!output.exists(), "{command:?} left an output behind");
        }
        let leftovers: Vec<_> = std::fs::read_dir(&dir.0)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|name| name.starts_with(".out.ron"))
            .collect();
        assert!(leftovers.is_empty(), "{command:?} left {leftovers:?}");
        message = err.clone();
    }
    let _ = std::fs::remove_file(&output);
    message
}

/// `scenes/tube.ron` (radius 3 mm along z from 0 to 40 mm) voxelised at 0.5 mm with partial
/// volume: each voxel's lumen fraction, 21 x 21 x 96 voxels.
fn tube_fractions() -> &'static Volume {
    static TUBE: OnceLock<Volume> = OnceLock::new();
    TUBE.get_or_init(|| {
        let field = VesselField::new(&common::scene("tube")).unwrap();
        let imaging = Imaging {
            voxel: 0.5,
            ..Imaging::default()
        };
        voxelise(&field, &imaging, &|_, _| {}).unwrap()
    })
}

/// [`tube_fractions`] less 0.5: a level set, positive inside.
fn tube() -> &'static Volume {
    static TUBE: OnceLock<Volume> = OnceLock::new();
    TUBE.get_or_init(|| mapped(tube_fractions(), |v| v - 0.5))
}

/// `volume` with each value replaced by `f` of it.
fn mapped(volume: &Volume, f: impl Fn(f32) -> f32) -> Volume {
    Volume {
        data: volume.data.iter().map(|&v| f(v)).collect(),
        ..volume.clone()
    }
}

/// `volume` written by the library's writer to `name` in `dir`.
fn mha(dir: &Scratch, name: &str, volume: &Volume) -> PathBuf {
    let path = dir.path(name);
    write_metaimage(volume, &path).unwrap();
    path
}

/// A MetaImage header for an 8 x 8 x 8 float32 grid, with `changes` replacing (or, when new,
/// added before `ElementDataFile`) its lines, then `data`.
fn metaimage(changes: &[(&str, &str)], data: &[u8]) -> Vec<u8> {
    let mut fields = vec![
        ("ObjectType", "Image".to_string()),
        ("NDims", "3".into()),
        ("BinaryData", "True".into()),
        ("DimSize", "8 8 8".into()),
        ("ElementSpacing", "0.5 0.5 0.5".into()),
        ("ElementType", "MET_FLOAT".into()),
    ];
    for (key, value) in changes {
        match fields.iter_mut().find(|(k, _)| k == key) {
            Some(field) => field.1 = value.to_string(),
            None => fields.push((key, value.to_string())),
        }
    }
    if !changes.iter().any(|(k, _)| *k == "ElementDataFile") {
        fields.push(("ElementDataFile", "LOCAL".into()));
    }
    let mut bytes: Vec<u8> = fields
        .iter()
        .flat_map(|(k, v)| format!("{k} = {v}\n").into_bytes())
        .collect();
    bytes.extend(data);
    bytes
}

/// A ball of radius 1.5 mm in the 8 x 8 x 8 grid of 0.5 mm, as float32 mask values.
fn ball_bytes() -> Vec<u8> {
    (0..512)
        .flat_map(|n: usize| {
            let p = DVec3::new((n % 8) as f64, ((n / 8) % 8) as f64, (n / 64) as f64);
            let inside = (p - DVec3::splat(3.5)).length() * 0.5 < 1.5;
            f32::from(u8::from(inside)).to_le_bytes()
        })
        .collect()
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = ZlibEncoder::new(Vec::new(), Compression::default());
    encoder.write_all(bytes).unwrap();
    encoder.finish().unwrap()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut encoder = GzEncoder::new(Vec::new(), Compression::default());
    encoder.write_all(bytes).unwrap();
    encoder.finish().unwrap()
}

/// A single-file NIfTI-1 of the ball, float32, little-endian, placed by pixdim alone.
fn nifti() -> Vec<u8> {
    let mut h = vec![0u8; 352];
    h[0..4].copy_from_slice(&348i32.to_le_bytes());
    for (c, d) in [3i16, 8, 8, 8, 1, 1, 1, 1].into_iter().enumerate() {
        h[40 + 2 * c..42 + 2 * c].copy_from_slice(&d.to_le_bytes());
    }
    h[70..72].copy_from_slice(&16i16.to_le_bytes());
    h[72..74].copy_from_slice(&32i16.to_le_bytes());
    for (c, p) in [1.0f32, 0.5, 0.5, 0.5].into_iter().enumerate() {
        h[76 + 4 * c..80 + 4 * c].copy_from_slice(&p.to_le_bytes());
    }
    h[108..112].copy_from_slice(&352f32.to_le_bytes());
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(ball_bytes());
    h
}

/// A NRRD of the ball with `fields` after its type and dimension, then `data`.
fn nrrd(fields: &str, data: &[u8]) -> Vec<u8> {
    let mut bytes = format!(
        "NRRD0004\ntype: float\ndimension: 3\nendian: little\nspacings: 0.5 0.5 0.5\n{fields}\n"
    )
    .into_bytes();
    bytes.extend(data);
    bytes
}

#[test]
fn truncated_and_corrupt_metaimages() {
    let dir = Scratch::new("mha-data");
    let ball = ball_bytes();

    let path = dir.file("cut.mha", &metaimage(&[], &ball[..1000]));
    refused(
        &dir,
        &path,
        &[],
        &["the data is 1000 bytes but 8x8x8 float32 voxels need 2048"],
    );

    // The library's own form (CompressedDataSize given), cut short.
    let whole = std::fs::read(mha(&dir, "whole.mha", tube())).unwrap();
    let path = dir.file("cut-zlib.mha", &whole[..whole.len() - 100]);
    refused(
        &dir,
        &path,
        &["--inside", "positive"],
        &["CompressedDataSize is", "bytes follow"],
    );

    // A zlib stream cut in half, no CompressedDataSize.
    let stream = zlib(&ball);
    let path = dir.file(
        "half-zlib.mha",
        &metaimage(&[("CompressedData", "True")], &stream[..stream.len() / 2]),
    );
    refused(&dir, &path, &[], &["decompress"]);

    // Garbage where the zlib stream should be.
    let garbage: Vec<u8> = (0..600u32).map(|n| (n * 7919 % 251) as u8).collect();
    let path = dir.file(
        "garbage-zlib.mha",
        &metaimage(&[("CompressedData", "True")], &garbage),
    );
    refused(&dir, &path, &[], &["cannot decompress"]);

    // A good zlib header, its deflate data corrupted.
    let mut corrupt = stream.clone();
    for b in &mut corrupt[2..stream.len() - 4] {
        *b ^= 0x5a;
    }
    let path = dir.file(
        "corrupt-zlib.mha",
        &metaimage(&[("CompressedData", "True")], &corrupt),
    );
    refused(&dir, &path, &[], &["decompress"]);

    // Every voxel there, but the stream cut inside its checksum.
    let path = dir.file(
        "no-checksum-zlib.mha",
        &metaimage(&[("CompressedData", "True")], &stream[..stream.len() - 2]),
    );
    refused(&dir, &path, &[], &["cannot decompress"]);

    // Only the checksum wrong: every voxel there, but not to be trusted.
    let mut checksum = stream.clone();
    let last = checksum.len() - 1;
    checksum[last] ^= 1;
    let path = dir.file(
        "checksum-zlib.mha",
        &metaimage(&[("CompressedData", "True")], &checksum),
    );
    refused(&dir, &path, &[], &["cannot decompress"]);
}

#[test]
fn metaimages_with_wrong_dimensions() {
    let dir = Scratch::new("mha-dims");
    let ball = ball_bytes();
    let path = dir.file("more.mha", &metaimage(&[("DimSize", "8 8 9")], &ball));
    refused(
        &dir,
        &path,
        &[],
        &["the data is 2048 bytes but 8x8x9 float32 voxels need 2304"],
    );
    let cases = [
        (
            "zero.mha",
            "8 0 8",
            "DimSize: the grid 8x0x8 has an empty axis",
        ),
        (
            "negative.mha",
            "8 -8 8",
            "DimSize: '-8' is not a positive integer",
        ),
        (
            "word.mha",
            "8 eight 8",
            "DimSize: 'eight' is not a positive integer",
        ),
        ("two.mha", "8 64", "DimSize has 2 numbers but NDims is 3"),
    ];
    for (name, dims, says) in cases {
        let path = dir.file(name, &metaimage(&[("DimSize", dims)], &ball));
        // DimSize is the header's fourth line.
        refused(&dir, &path, &[], &[&format!("{name}:4: "), says]);
    }
    let path = dir.file("flat.mha", &metaimage(&[("NDims", "2")], &ball));
    refused(
        &dir,
        &path,
        &[],
        &["flat.mha:2: ", "NDims is 2; only 3-D images are read"],
    );
}

#[test]
fn a_header_whose_data_file_is_missing_or_short() {
    let dir = Scratch::new("mhd");
    let header = metaimage(&[("ElementDataFile", "ball.raw")], &[]);
    let path = dir.file("ball.mhd", &header);
    // ElementDataFile is the seventh line.
    refused(
        &dir,
        &path,
        &[],
        &["ball.mhd:7: ", "cannot read data file", "ball.raw"],
    );
    let raw = dir.file("ball.raw", &ball_bytes()[..2000]);
    refused_naming(
        &dir,
        &path,
        &[],
        &raw,
        &["the data is 2000 bytes but 8x8x8 float32 voxels need 2048"],
    );
}

#[test]
fn truncated_and_corrupt_nifti_and_nrrd() {
    let dir = Scratch::new("nifti-nrrd");
    let good = nifti();
    let path = dir.file("cut.nii", &good[..good.len() - 9]);
    refused(
        &dir,
        &path,
        &[],
        &["the data is 2039 bytes but 8x8x8 float32 voxels need 2048"],
    );
    let path = dir.file("header.nii", &good[..200]);
    refused(&dir, &path, &[], &["shorter than a NIfTI-1 header"]);
    let mut negative = good.clone();
    negative[44..46].copy_from_slice(&(-8i16).to_le_bytes());
    let path = dir.file("negative.nii", &negative);
    refused(&dir, &path, &[], &["sizes must be positive"]);

    let zipped = gzip(&good);
    let mut corrupt = zipped.clone();
    for b in &mut corrupt[10..zipped.len() - 8] {
        *b ^= 0xa5;
    }
    let path = dir.file("corrupt.nii.gz", &corrupt);
    refused(&dir, &path, &[], &["cannot decompress"]);
    let path = dir.file("cut.nii.gz", &zipped[..zipped.len() / 2]);
    refused(&dir, &path, &[], &["decompress"]);
    // Every voxel there, but the gzip trailer's CRC wrong, or the trailer cut off.
    let mut crc = zipped.clone();
    let at = zipped.len() - 8;
    crc[at] ^= 1;
    let path = dir.file("crc.nii.gz", &crc);
    refused(&dir, &path, &[], &["cannot decompress", "checksum"]);
    let path = dir.file("trailer.nii.gz", &zipped[..zipped.len() - 4]);
    refused(&dir, &path, &[], &["cannot decompress"]);
    let path = dir.file("plain.nii.gz", &good);
    refused(&dir, &path, &[], &["cannot decompress"]);

    let ball = ball_bytes();
    let path = dir.file("zstd.nrrd", &nrrd("sizes: 8 8 8\nencoding: zstd\n", &ball));
    refused(
        &dir,
        &path,
        &[],
        &["zstd.nrrd:7: ", "unknown encoding 'zstd'"],
    );
    let path = dir.file("sizes.nrrd", &nrrd("sizes: 8 8 9\nencoding: raw\n", &ball));
    refused(
        &dir,
        &path,
        &[],
        &["the data is 2048 bytes but 8x8x9 float32 voxels need 2304"],
    );
    let path = dir.file("two.nrrd", &nrrd("sizes: 8 64\nencoding: raw\n", &ball));
    refused(
        &dir,
        &path,
        &[],
        &["two.nrrd:6: ", "has 2 numbers but dimension is 3"],
    );
    let stream = gzip(&ball);
    let path = dir.file(
        "gzip.nrrd",
        &nrrd(
            "sizes: 8 8 8\nencoding: gzip\n",
            &stream[..stream.len() / 2],
        ),
    );
    refused(&dir, &path, &[], &["decompress"]);
    let mut crc = stream.clone();
    let at = stream.len() - 8;
    crc[at] ^= 1;
    let path = dir.file("crc.nrrd", &nrrd("sizes: 8 8 8\nencoding: gzip\n", &crc));
    refused(&dir, &path, &[], &["cannot decompress", "checksum"]);
    let fields = "sizes: 8 8 8\nencoding: raw\nbyte skip: 0\nbyteskip: 4\n";
    let path = dir.file("synonym.nrrd", &nrrd(fields, &ball));
    refused(
        &dir,
        &path,
        &[],
        &[
            "synonym.nrrd:9: ",
            "'byteskip' is given a second time (as 'byte skip' on line 8)",
        ],
    );
}

#[test]
fn masks_with_no_boundary_and_an_absent_label() {
    let dir = Scratch::new("masks");
    let empty = mha(&dir, "empty.mha", &mapped(tube(), |_| 0.0));
    refused(
        &dir,
        &empty,
        &[],
        &["no voxel inside: no value above 0.5", "from 0 to 0"],
    );
    let full = mha(&dir, "full.mha", &mapped(tube(), |_| 1.0));
    refused(
        &dir,
        &full,
        &[],
        &["every voxel inside (every value is above 0.5), so no boundary"],
    );
    let level_set = mha(&dir, "level.mha", &mapped(tube(), |v| v.abs() + 0.1));
    refused(
        &dir,
        &level_set,
        &["--inside", "positive"],
        &["every voxel inside (every value is above 0)"],
    );
    // A lumen one voxel wide (a line of voxels along z): no seed is deep enough to probe from.
    let [nx, ny, _] = tube().dims;
    let line = Volume {
        data: (0..tube().data.len())
            .map(|o| f32::from(o % (nx * ny) == nx / 2 + nx * (ny / 2)))
            .collect(),
        ..tube().clone()
    };
    let line = mha(&dir, "line.mha", &line);
    refused(
        &dir,
        &line,
        &[],
        &[
            "the lumen is at most 0.250 mm deep",
            "no deeper than the probe's smallest radius of 0.500 mm",
        ],
    );
    // Labels 0 (background), 1 (the lumen) and 2 (its wall).
    let labels = mha(
        &dir,
        "labels.mha",
        &mapped(tube(), |v| {
            if v > 0.0 {
                1.0
            } else if v > -0.5 {
                2.0
            } else {
                0.0
            }
        }),
    );
    refused(
        &dir,
        &labels,
        &["--label", "5"],
        &["label 5 not present", "values range from 0 to 2"],
    );
}

#[test]
fn seeds_outside_the_vessel_or_the_image_and_malformed() {
    let dir = Scratch::new("seeds");
    let path = mha(&dir, "tube.mha", tube());
    let positive = ["--inside", "positive"];
    // Inside the image, 1.6 mm outside the wall.
    refused(
        &dir,
        &path,
        &[&positive[..], &["--seed", "3.2,3.2,20"]].concat(),
        &[
            "the seed (3.20, 3.20, 20.00) is not inside the lumen",
            "--seed",
        ],
    );
    // Far outside the image (a RAS seed given to an LPS image lands like this).
    refused(
        &dir,
        &path,
        &[&positive[..], &["--seed", "-1000,0,20"]].concat(),
        &[
            "the seed (-1000.00, 0.00, 20.00) is outside the image",
            "x -4.96 to 5.04",
        ],
    );
    for (seed, says) in [
        ("1,2", "'1,2' is not a point X,Y,Z"),
        ("1,2,3,4", "is not a point X,Y,Z"),
        ("1,2,nan", "is not a point X,Y,Z"),
        ("1,two,3", "'two'"),
    ] {
        let output = dir.path("out.ron");
        let run = run(
            &dir,
            &[
                "reconstruct",
                text(&path),
                "--inside",
                "positive",
                "--seed",
                seed,
                "-o",
                text(&output),
            ],
        );
        assert_eq!(
            run.code,
            Some(2),
            "--seed {seed} is a usage error: {}",
            run.stderr
        );
        assert!(run.stderr.contains(says), "--seed {seed}: {}", run.stderr);
        assert!(!output.exists());
    }
}

/// Memory offset `o` of `volume` as the voxel index (i, j, k) the messages print.
fn voxel(volume: &Volume, o: usize) -> String {
    let [nx, ny, _] = volume.dims;
    format!("[{}, {}, {}]", o % nx, (o / nx) % ny, o / (nx * ny))
}

/// Inside voxels of the tube at the wall (a 6-neighbour outside), in memory order.
fn at_the_wall(volume: &Volume) -> Vec<usize> {
    let [nx, ny, _] = volume.dims;
    (0..volume.len())
        .filter(|&o| {
            let (i, j, k) = (o % nx, (o / nx) % ny, o / (nx * ny));
            volume.data[o] > 0.0
                && [(1, 0, 0), (0, 1, 0), (0, 0, 1)].iter().any(|&(a, b, c)| {
                    let up = volume.get(i + a, j + b, k + c);
                    let down = (i >= a && j >= b && k >= c)
                        .then(|| volume.get(i - a, j - b, k - c))
                        .flatten();
                    [up, down].iter().any(|v| v.is_some_and(|v| v <= 0.0))
                })
        })
        .collect()
}

#[test]
fn nan_and_infinite_voxels_where_they_place_the_wall_are_refused() {
    let dir = Scratch::new("nan");
    let tube = tube();
    let wall = at_the_wall(tube);
    assert!(wall.len() > 1000, "{}", wall.len());
    // Three NaN voxels at the wall, far apart.
    let picked = [wall[100], wall[wall.len() / 2], wall[wall.len() - 100]];
    let mut nan = tube.clone();
    for &o in &picked {
        nan.data[o] = f32::NAN;
    }
    let path = mha(&dir, "nan.mha", &nan);
    let positive = ["--inside", "positive"];
    refused(
        &dir,
        &path,
        &positive,
        &[
            "the level set is not finite at 3 voxels next to its boundary",
            &format!("the first at voxel {} (NaN)", voxel(tube, picked[0])),
            "3 non-finite voxels in all",
        ],
    );
    // One +inf: inside by its sign, but no place for the wall between it and its neighbour.
    let mut inf = tube.clone();
    inf.data[wall[wall.len() / 3]] = f32::INFINITY;
    let path = mha(&dir, "inf.mha", &inf);
    refused(
        &dir,
        &path,
        &positive,
        &[
            "not finite at 1 voxel next to its boundary",
            &format!(
                "the first at voxel {} (inf)",
                voxel(tube, wall[wall.len() / 3])
            ),
        ],
    );
    // A mask: a NaN voxel next to the lumen is neither inside nor outside.
    let mut mask = mapped(tube, |v| f32::from(u8::from(v > 0.0)));
    mask.data[picked[1]] = f32::NAN;
    mask.data[0] = f32::NAN;
    let path = mha(&dir, "nan-mask.mha", &mask);
    refused(
        &dir,
        &path,
        &[],
        &[
            "1 NaN voxel next to the lumen",
            &format!("the first at voxel {}", voxel(tube, picked[1])),
            "2 NaN voxels in all",
        ],
    );
}

#[test]
fn a_valid_tube_reconstructs_and_nan_far_from_the_wall_is_reported() {
    let dir = Scratch::new("valid");
    let output = dir.path("tube.ron");
    std::fs::write(&output, OLD_OUTPUT).unwrap();
    let path = mha(&dir, "tube.mha", tube());
    let args = [
        "reconstruct",
        text(&path),
        "--inside",
        "positive",
        "-o",
        text(&output),
    ];
    let ok = run(&dir, &args);
    assert_eq!(ok.code, Some(0), "{}", ok.stderr);
    assert!(ok.stderr.contains("1 branches"), "{}", ok.stderr);
    assert!(!ok.stderr.contains("warning"), "{}", ok.stderr);
    let written = std::fs::read(&output).unwrap();
    assert_ne!(written, OLD_OUTPUT);
    let check = run(&dir, &["check", text(&output)]);
    assert_eq!(check.code, Some(0), "{}", check.stderr);
    let scene = angioscope::scene::load_scene(&output).unwrap().scene;
    assert_eq!(scene.branches.len(), 1);
    let z: Vec<f64> = scene.branches[0].centerline.iter().map(|p| p[2]).collect();
    let (first, last) = (z[0].min(z[z.len() - 1]), z[0].max(z[z.len() - 1]));
    assert!(
        first < 3.0 && last > 37.0,
        "the tube runs from {first} to {last} mm"
    );

    // NaN and -inf padding in a corner, far from the lumen: they decide nothing, are taken as
    // outside, and said.
    let mut padded = tube().clone();
    let [nx, ny, _] = padded.dims;
    for o in [0, 1, nx, nx * ny] {
        padded.data[o] = f32::NAN;
    }
    padded.data[nx - 1] = f32::NEG_INFINITY;
    let path = mha(&dir, "padded.mha", &padded);
    let output = dir.path("padded.ron");
    let run_padded = run(
        &dir,
        &[
            "reconstruct",
            text(&path),
            "--inside",
            "positive",
            "-o",
            text(&output),
        ],
    );
    let err = &run_padded.stderr;
    assert_eq!(run_padded.code, Some(0), "{err}");
    assert!(
        err.contains(&format!(
            "warning: {}: 4 NaN voxels, the first at voxel [0, 0, 0]",
            path.display()
        )),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "warning: {}: 1 infinite voxel, the first at voxel [{}, 0, 0] (-inf)",
            path.display(),
            nx - 1
        )),
        "{err}"
    );
    let check = run(&dir, &["check", text(&output)]);
    assert_eq!(check.code, Some(0), "{}", check.stderr);
}

#[test]
fn fractions_reconstruct_as_their_level_set_at_one_half_with_edges_fitted() {
    let dir = Scratch::new("fraction");
    let reconstructed = |name: &str, volume: &Volume, segmentation: &[&str]| {
        let (path, output) = (
            dir.path(&format!("{name}.mha")),
            dir.path(&format!("{name}.ron")),
        );
        write_metaimage(volume, &path).unwrap();
        let mut args = vec!["reconstruct", text(&path)];
        args.extend(segmentation);
        args.extend(["-o", text(&output)]);
        let ok = run(&dir, &args);
        assert_eq!(ok.code, Some(0), "{}", ok.stderr);
        (
            angioscope::scene::load_scene(&output).unwrap().scene,
            ok.stderr,
        )
    };
    let (fractions, said) = reconstructed("fractions", tube_fractions(), &["--fraction"]);
    let (level_set, _) = reconstructed("level", tube(), &["--inside", "positive"]);
    assert!(said.contains("edge fit: spread"), "{said}");
    let notes = fractions.notes.clone().unwrap_or_default();
    assert!(
        notes.contains("Contours refined against the fractions"),
        "{notes}"
    );
    // The same skeleton and knots (the same boundary), each section a little larger: the
    // tube's 3 mm wall is 0.01 mm outside the fractions' 0.5 level.
    let sections = |scene: &angioscope::scene::Scene| scene.branches[0].sections.clone();
    let (a, b) = (sections(&fractions), sections(&level_set));
    assert_eq!(a.len(), b.len());
    let area = |s: &angioscope::scene::Section| {
        let polygon: Vec<glam::DVec2> = s.polygon.iter().map(|&v| v.into()).collect();
        angioscope::geometry::polygon::signed_area(&polygon)
    };
    for (x, y) in a.iter().zip(&b) {
        let moved = DVec3::from(x.center).distance(DVec3::from(y.center));
        assert!(
            (x.s - y.s).abs() < 1e-4 && moved < 1e-4,
            "knots moved {moved} mm"
        );
        let grown = area(x) / area(y) - 1.0;
        assert!(
            (0.002..0.015).contains(&grown),
            "section at s = {:.2}: {:.2}% larger",
            x.s,
            100.0 * grown
        );
    }

    // Only fractions above one half are inside, fractions are 0 to 1 (a labelmap of 0 to 255
    // is not), and the flags exclude each other.
    let bytes = mha(&dir, "bytes.mha", &mapped(tube_fractions(), |v| 255.0 * v));
    refused(
        &dir,
        &bytes,
        &["--fraction"],
        &["values run from 0 to 1", "a median of 255", "--label"],
    );
    let faint = mha(&dir, "faint.mha", &mapped(tube_fractions(), |v| 0.5 * v));
    refused(
        &dir,
        &faint,
        &["--fraction"],
        &["no voxel inside: no fraction above 0.5"],
    );
    let both = run(
        &dir,
        &[
            "reconstruct",
            text(&faint),
            "--fraction",
            "--inside",
            "positive",
            "-o",
            "x.ron",
        ],
    );
    assert_eq!(both.code, Some(2), "{}", both.stderr);
    assert!(
        both.stderr.contains("cannot be used with"),
        "{}",
        both.stderr
    );
}

#[test]
fn devices_fifos_and_zip_bombs_are_refused_before_they_are_read() {
    let dir = Scratch::new("bombs");
    // A data file that never ends, and one that blocks until a writer comes.
    let zero = dir.file(
        "zero.mhd",
        &metaimage(&[("ElementDataFile", "/dev/zero")], &[]),
    );
    refused_naming(
        &dir,
        &zero,
        &[],
        &zero,
        &["/dev/zero", "not a regular file"],
    );
    let fifo = dir.path("fifo.mha");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success(), "mkfifo");
    refused(&dir, &fifo, &[], &["not a regular file"]);

    // 2^31 voxels (8 GiB as floats) declared by a header over 2 KiB of zlib data.
    let bomb = dir.file(
        "bomb.mha",
        &metaimage(
            &[
                ("DimSize", "1024 1024 2048"),
                ("ElementType", "MET_UCHAR"),
                ("CompressedData", "True"),
            ],
            &zlib(&vec![0u8; 1 << 20]),
        ),
    );
    refused(&dir, &bomb, &[], &["2.0 GiB of data", "inflate to at most"]);
    let mut header = nifti();
    header.truncate(352);
    for (c, d) in [3i16, 1024, 1024, 512].into_iter().enumerate() {
        header[40 + 2 * c..42 + 2 * c].copy_from_slice(&d.to_le_bytes());
    }
    header.extend(vec![0u8; 1 << 16]);
    let nii = dir.file("bomb.nii.gz", &gzip(&header));
    refused(&dir, &nii, &[], &["inflate to at most"]);

    // An uncompressed header that declares more than the machine's memory budget allows.
    let budget = dir.file(
        "big.mha",
        &metaimage(&[("DimSize", "64 64 64")], &vec![0u8; 64 * 64 * 64 * 4]),
    );
    refused(
        &dir,
        &budget,
        &["--max-memory", "512K"],
        &["more than the memory budget of 512.0 KiB"],
    );
}

#[test]
fn headers_that_would_be_read_wrongly_are_refused() {
    let dir = Scratch::new("headers");
    let ball = ball_bytes();
    let cases: [(&str, (&str, &str), &[&str]); 4] = [
        (
            "scaled.mha",
            ("TransformMatrix", "2 0 0 0 2 0 0 0 2"),
            &["has length 2.0000, not 1", "ElementSpacing"],
        ),
        (
            "sheared.mha",
            ("TransformMatrix", "1 0 0 0.6 0.8 0 0 0 1"),
            &["not orthogonal", "sheared"],
        ),
        (
            "flat.mha",
            ("ElementSpacing", "0.001 0.001 100"),
            &["100000 times another", "is the spacing right?"],
        ),
        (
            "tiny.mha",
            ("ElementSpacing", "1e-30 1e-30 1e-30"),
            &["voxel side is 1e-30 mm, less than 1e-4 mm"],
        ),
    ];
    for (name, change, says) in cases {
        let path = dir.file(name, &metaimage(&[change], &ball));
        refused(&dir, &path, &[], says);
    }
    let mut twice = metaimage(&[], &ball);
    let at = twice.windows(7).position(|w| w == b"DimSize").unwrap();
    twice.splice(at..at, b"DimSize = 4 4 4\n".iter().copied());
    let twice = dir.file("twice.mha", &twice);
    refused(&dir, &twice, &[], &["DimSize is given a second time"]);
    let synonym = metaimage(&[("Offset", "0 0 0"), ("Origin", "1 0 0")], &ball);
    let synonym = dir.file("synonym.mha", &synonym);
    refused(
        &dir,
        &synonym,
        &[],
        &["Origin is given a second time (as Offset on line 7)"],
    );
    let mut long = ball.clone();
    long.extend(&ball);
    let long = dir.file("long.mha", &metaimage(&[], &long));
    refused(
        &dir,
        &long,
        &[],
        &["4096 bytes, more than the 2048", "ElementType"],
    );
}

#[test]
fn a_segmentation_read_the_wrong_way_says_which_flag_fits() {
    let dir = Scratch::new("readings");
    // The tube as a level set, negative inside (vmtk's), read as a mask: no value is above
    // one half, and the values' signs say what they are.
    let negative = mha(&dir, "negative.mha", &mapped(tube(), |v| -v));
    let message = refused(
        &dir,
        &negative,
        &[],
        &["no voxel inside", "--inside negative"],
    );
    assert!(!message.contains("LevelSet {"), "{message}");
    // A scan (tissue at 40, contrast at 1040) read as a mask: all of it is "inside".
    let scan = mha(
        &dir,
        "scan.mha",
        &mapped(tube_fractions(), |v| 1000.0 * v + 40.0),
    );
    refused(&dir, &scan, &[], &["every voxel inside", "intensity image"]);
}

/// The tube's fractions at a coarse voxel as an uncompressed MetaImage (so that a flipped bit
/// changes a voxel or a header field, not a checksum): small enough that every corruption of
/// it below reconstructs, or is refused, in well under a second.
fn small_tube() -> Vec<u8> {
    let field = VesselField::new(&common::scene("tube")).unwrap();
    let imaging = Imaging {
        voxel: 1.0,
        ..Imaging::default()
    };
    let volume = voxelise(&field, &imaging, &|_, _| {}).unwrap();
    let [nx, ny, nz] = volume.dims;
    let (o, h) = (volume.origin, volume.spacing);
    let data: Vec<u8> = volume.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    metaimage(
        &[
            ("DimSize", &format!("{nx} {ny} {nz}")),
            ("ElementSpacing", &format!("{} {} {}", h.x, h.y, h.z)),
            ("Offset", &format!("{} {} {}", o.x, o.y, o.z)),
        ],
        &data,
    )
}

#[test]
fn truncated_and_flipped_volumes_exit_cleanly_and_what_is_written_passes_check() {
    let dir = Scratch::new("corpus");
    let valid = small_tube();
    let output = dir.path("out.ron");
    let mut next = common::xorshift(0x2545_f491_4f6c_dd1du64);
    let mut cases: Vec<(String, Vec<u8>)> = vec![("the valid volume".into(), valid.clone())];
    cases.extend(
        [0, 1, 40, 150, valid.len() / 2, valid.len() - 1]
            .into_iter()
            .map(|n| (format!("cut at {n}"), valid[..n].to_vec())),
    );
    for k in 0..24 {
        let mut bytes = valid.clone();
        let at = (next() as usize) % bytes.len();
        bytes[at] ^= 1 << (next() % 8);
        cases.push((format!("flip {k} at byte {at}"), bytes));
    }
    let mut written = 0;
    for (name, bytes) in &cases {
        let input = dir.file("case.mha", bytes);
        let _ = std::fs::remove_file(&output);
        let run = run(
            &dir,
            &[
                "reconstruct",
                text(&input),
                "--fraction",
                "-o",
                text(&output),
            ],
        );
        assert!(
            matches!(run.code, Some(0 | 1)),
            "{name}: exit {:?} (101 is a panic, none a signal): {}",
            run.code,
            run.stderr
        );
        assert_eq!(
            &std::fs::read(&input).unwrap(),
            bytes,
            "{name}: input changed"
        );
        if run.code == Some(1) {
            assert!(!output.exists(), "{name}: a refused input left an output");
            assert!(run.stderr.contains("error: "), "{name}: {}", run.stderr);
            continue;
        }
        written += 1;
        let check = run_check(&dir, &output);
        assert_eq!(
            check.code,
            Some(0),
            "{name}: check refuses what reconstruct wrote: {}",
            check.stderr
        );
    }
    assert!(
        written > 0,
        "no corrupted volume reconstructed: the harness tells nothing"
    );
    let names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(names.is_empty(), "stray files: {names:?}");
}

fn run_check(dir: &Scratch, scene: &Path) -> Run {
    run(dir, &["check", text(scene)])
}

/// Like vmtk's fast-marching initial level set (`vmtkimageinitialization`): negative inside,
/// a wide region around the tree reached, and every voxel the front never reached at 1.7e38.
/// Whatever reconstruct makes of it must pass `check`, with each refused section said.
#[test]
fn a_fast_marching_level_set_of_a_tree_reconstructs_to_a_scene_check_accepts() {
    let dir = Scratch::new("fast-marching");
    let field = VesselField::new(&common::scene("tree")).unwrap();
    let fractions = voxelise(&field, &Imaging::default(), &|_, _| {}).unwrap();
    let [nx, ny, nz] = fractions.dims;
    let reach = 4usize;
    let mut reached = vec![false; fractions.len()];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                if fractions.data[i + nx * (j + ny * k)] <= 0.0 {
                    continue;
                }
                for z in k.saturating_sub(reach)..(k + reach + 1).min(nz) {
                    for y in j.saturating_sub(reach)..(j + reach + 1).min(ny) {
                        for x in i.saturating_sub(reach)..(i + reach + 1).min(nx) {
                            reached[x + nx * (y + ny * z)] = true;
                        }
                    }
                }
            }
        }
    }
    let mut level_set = mapped(&fractions, |v| 0.5 - v);
    for (v, &r) in level_set.data.iter_mut().zip(&reached) {
        if !r {
            *v = 1.7e38;
        }
    }
    let unreached = reached.iter().filter(|r| !**r).count();
    assert!(
        unreached > fractions.len() / 4,
        "{unreached} unreached voxels"
    );
    let path = mha(&dir, "initial-levelset.mha", &level_set);
    let output = dir.path("tree.ron");
    let args = [
        "reconstruct",
        text(&path),
        "--inside",
        "negative",
        "-o",
        text(&output),
    ];
    let made = run(&dir, &args);
    assert_eq!(made.code, Some(0), "{}", made.stderr);
    let check = run_check(&dir, &output);
    assert_eq!(check.code, Some(0), "{}", check.stderr);
    let scene = angioscope::scene::load_scene(&output).unwrap().scene;
    let tree = common::scene("tree").branches.len();
    assert_eq!(
        scene.branches.len(),
        tree,
        "from a tree of {tree} branches: {}",
        made.stderr
    );
}

/// vmtk's aorta split into two labels (the aorta 1, the iliacs 2): refused as a mask with the
/// labels listed, reconstructed whole from their union.
#[test]
fn a_label_map_of_two_labels_is_refused_until_they_are_chosen() {
    use angioscope::io::volume::read_volume;
    use angioscope::io::volume::write_metaimage;
    let dir = common::scratch("labels", "two");
    let level_set = read_volume("tests/data/vmtk-aorta/aorta-final-levelset.mha".as_ref()).unwrap();
    let [nx, ny, _] = level_set.dims;
    let mut labels = level_set.clone();
    for (v, x) in labels.data.iter_mut().enumerate() {
        let j = (v / nx) % ny;
        *x = if *x >= 0.0 {
            0.0
        } else if j > 130 {
            1.0
        } else {
            2.0
        };
    }
    let input = dir.join("labels.mha");
    write_metaimage(&labels, &input).unwrap();
    let scene = dir.join("aorta.ron");
    let (input, out) = (input.to_str().unwrap(), scene.to_str().unwrap());
    let o = common::angioscope(&["reconstruct", input, "-o", out]);
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    assert!(
        common::stderr(&o).contains("the volume holds 2 labels: 1 (")
            && common::stderr(&o).contains("unite several with --label N,M"),
        "{}",
        common::stderr(&o)
    );
    assert!(!scene.exists());
    let o = common::angioscope(&["reconstruct", input, "--label", "1,2", "-o", out]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let loaded = angioscope::scene::load_scene(&scene).unwrap();
    assert_eq!(loaded.scene.branches.len(), 3, "{}", common::stderr(&o));
}

/// A 4-D 3D Slicer segmentation of vmtk's aorta: the aorta (layer 0, label 1) and the
/// iliacs (layer 1, label 1) overlapping a "wall" segment (layer 0, label 2). Segments are
/// chosen by name and united; without a choice they are listed.
#[test]
fn a_slicer_segmentation_is_read_by_its_segments_names() {
    use angioscope::io::volume::read_volume;
    let dir = common::scratch("labels", "slicer");
    let level_set = read_volume("tests/data/vmtk-aorta/aorta-final-levelset.mha".as_ref()).unwrap();
    let [nx, ny, nz] = level_set.dims;
    let mut data = Vec::with_capacity(2 * level_set.len());
    for (v, &x) in level_set.data.iter().enumerate() {
        let aorta = (v / nx) % ny > 130;
        let (layer0, layer1) = match (x < 0.0, aorta) {
            (true, true) => (1u8, 0u8),
            (true, false) => (0, 1),
            // A shell outside the lumen, in the aorta's layer.
            (false, _) if x < 1.0 => (2, 0),
            (false, _) => (0, 0),
        };
        data.extend([layer0, layer1]);
    }
    let d = level_set.direction;
    let s = level_set.spacing;
    let axis = |c: glam::DVec3, h: f64| format!("({},{},{})", c.x * h, c.y * h, c.z * h);
    let o = level_set.origin;
    let header = format!(
        "NRRD0004\ntype: unsigned char\ndimension: 4\nspace: left-posterior-superior\n\
         sizes: 2 {nx} {ny} {nz}\nspace directions: none {} {} {}\n\
         kinds: list domain domain domain\nencoding: raw\nspace origin: ({},{},{})\n\
         Segment0_ID:=Segment_1\nSegment0_Name:=Aorta\nSegment0_LabelValue:=1\nSegment0_Layer:=0\n\
         Segment1_ID:=Segment_2\nSegment1_Name:=Iliacs\nSegment1_LabelValue:=1\nSegment1_Layer:=1\n\
         Segment2_ID:=Segment_3\nSegment2_Name:=Wall\nSegment2_LabelValue:=2\nSegment2_Layer:=0\n\n",
        axis(d.x_axis, s.x),
        axis(d.y_axis, s.y),
        axis(d.z_axis, s.z),
        o.x,
        o.y,
        o.z
    );
    let input = dir.join("aorta.seg.nrrd");
    let mut bytes = header.into_bytes();
    bytes.extend(data);
    std::fs::write(&input, bytes).unwrap();
    let scene = dir.join("aorta.ron");
    let (input, out) = (input.to_str().unwrap(), scene.to_str().unwrap());
    let o = common::angioscope(&["reconstruct", input, "-o", out]);
    assert_eq!(o.status.code(), Some(1), "{}", common::stderr(&o));
    let message = common::stderr(&o);
    assert!(
        message.contains("holds 3 segments; choose the lumen with --label NAME"),
        "{message}"
    );
    assert!(
        message.contains("\"Iliacs\": label 1, layer 1,"),
        "{message}"
    );
    let o = common::angioscope(&["reconstruct", input, "--label", "1", "-o", out]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("has several segments of label 1"),
        "{}",
        common::stderr(&o)
    );
    assert!(!scene.exists());
    let o = common::angioscope(&["reconstruct", input, "--label", "Aorta,Iliacs", "-o", out]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let loaded = angioscope::scene::load_scene(&scene).unwrap();
    assert_eq!(loaded.scene.branches.len(), 3, "{}", common::stderr(&o));
    // The plain NRRD reader takes no 4-D file of several layers without a choice.
    let refused = read_volume(input.as_ref()).unwrap_err().to_string();
    assert!(
        refused.contains("is a 4-D segmentation of 2 layers"),
        "{refused}"
    );
}

/// `--names`: labelled points (one on the aorta, one on each iliac, from
/// scenes/vmtk-aorta.ron's centrelines) name the branches they lie in.
#[test]
fn labelled_points_name_the_branches_they_lie_in() {
    let dir = common::scratch("names", "points");
    let names = dir.join("names.csv");
    std::fs::write(
        &names,
        "x,y,z,label\n-221.545,-162.386,22.504,aorta\n-214.600,-122.191,26.928,left iliac\n\
         -229.355,-122.355,24.654,right iliac\n",
    )
    .unwrap();
    let scene = dir.join("aorta.ron");
    let args = |names: &Path| {
        common::angioscope(&[
            "reconstruct",
            "tests/data/vmtk-aorta/aorta-final-levelset.mha",
            "--inside",
            "negative",
            "--names",
            names.to_str().unwrap(),
            "-o",
            scene.to_str().unwrap(),
        ])
    };
    let o = args(&names);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let loaded = angioscope::scene::load_scene(&scene).unwrap().scene;
    let mut got: Vec<&str> = loaded.branches.iter().map(|b| b.name.as_str()).collect();
    got.sort_unstable();
    assert_eq!(got, ["aorta", "left iliac", "right iliac"]);
    std::fs::remove_file(&scene).unwrap();
    std::fs::write(&names, "0,0,0,nowhere\n").unwrap();
    let o = args(&names);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o)
            .contains("point 1 (0.00, 0.00, 0.00) \"nowhere\" lies outside every vessel"),
        "{}",
        common::stderr(&o)
    );
    assert!(!scene.exists());
}

/// `--centerlines`: vmtk's own centrelines of the aorta (two paths, RAS, shared up to the
/// iliac division) become the skeleton: a trunk and two iliacs leaving its end, along vmtk's
/// lines (smoothed: within 0.2 mm on average, 0.51 at most, measured), with a surface as
/// close to vmtk's as the probing sphere's (measured: Dice 0.989 against its level set, mean
/// distance 0.055 mm and 95th percentile 0.20 mm from its surface; the probe's committed
/// scene 0.991, 0.051 and 0.19). Read in the wrong frame, or with no lines, they are refused
/// saying why.
#[test]
fn vmtk_centerlines_become_the_skeleton_of_the_reconstruction() {
    let dir = common::scratch("centerlines", "aorta");
    let scene = dir.join("aorta.ron");
    let centerlines = "tests/data/vmtk-aorta/aorta-centerline.vtp";
    let reconstruct = |extra: &[&str]| {
        let mut args = vec![
            "reconstruct",
            "tests/data/vmtk-aorta/aorta-final-levelset.mha",
            "--inside",
            "negative",
            "-o",
            scene.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        common::angioscope(&args)
    };
    let o = reconstruct(&["--centerlines", centerlines, "--centerlines-frame", "ras"]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let made = angioscope::scene::load_scene(&scene).unwrap().scene;
    assert_eq!(made.branches.len(), 3, "{}", common::stderr(&o));
    assert_eq!(made.branches[0].parent, None);
    assert_eq!(made.branches[1].parent, Some(0));
    assert_eq!(made.branches[2].parent, Some(0));
    assert!(
        made.notes
            .as_deref()
            .unwrap()
            .contains("Skeleton from the centrelines in")
    );
    let validate = |against: &str, extra: [&str; 2]| {
        // A coarse mesh for the AUMC, which is not asserted here.
        let o = common::angioscope(&[
            "validate",
            scene.to_str().unwrap(),
            "--against",
            against,
            extra[0],
            extra[1],
            "--voxel",
            "0.8",
            "--json",
        ]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        eprintln!("{against}: {json}");
        json
    };
    // vmtk's points lie on the scene's centrelines, to the smoothing of vmtk's kinks (the
    // scene's run on beyond vmtk's ends, to the lumen's).
    let skeleton = validate(centerlines, ["--reference-frame", "ras"]);
    assert!(
        skeleton["reference_to_scene_mean"].as_f64().unwrap() < 0.3,
        "{skeleton}"
    );
    assert!(
        skeleton["reference_to_scene_max"].as_f64().unwrap() < 0.75,
        "{skeleton}"
    );
    let volume = validate(
        "tests/data/vmtk-aorta/aorta-final-levelset.mha",
        ["--inside", "negative"],
    );
    assert!(volume["dice"].as_f64().unwrap() >= 0.98, "{volume}");
    let surface = validate(
        "tests/data/vmtk-aorta/aorta-surface.stl",
        ["--reference-frame", "ras"],
    );
    assert!(surface["mean"].as_f64().unwrap() <= 0.1, "{surface}");
    assert!(surface["p95"].as_f64().unwrap() <= 0.3, "{surface}");

    // The round trip: the scene's own skeleton (a polyline per branch, the children starting
    // at the trunk's end) gives back its tree, along its lines.
    let exported = dir.join("skeleton.vtp");
    let o = common::angioscope(&[
        "export-skeleton",
        scene.to_str().unwrap(),
        "-o",
        exported.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let o = reconstruct(&["--centerlines", exported.to_str().unwrap()]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let again = angioscope::scene::load_scene(&scene).unwrap().scene;
    let parents: Vec<Option<usize>> = again.branches.iter().map(|b| b.parent).collect();
    assert_eq!(parents, [None, Some(0), Some(0)]);
    let skeleton = validate(exported.to_str().unwrap(), ["--reference-frame", "lps"]);
    assert!(
        skeleton["reference_to_scene_mean"].as_f64().unwrap() < 0.2,
        "{skeleton}"
    );
    std::fs::remove_file(&scene).unwrap();

    let o = reconstruct(&["--centerlines", centerlines]);
    assert_eq!(o.status.code(), Some(1));
    let message = common::stderr(&o);
    assert!(
        message.contains("aorta-centerline.vtp: only 0% of the centrelines' points lie inside")
            && message.contains("give --centerlines-frame ras"),
        "{message}"
    );
    let surface = dir.join("surface.vtp");
    let o = common::angioscope(
        &[
            "export-mesh",
            "scenes/tube.ron",
            "--voxel",
            "0.5",
            "--cpu",
            "-o",
        ]
        .iter()
        .copied()
        .chain([surface.to_str().unwrap()])
        .collect::<Vec<_>>(),
    );
    assert!(o.status.success(), "{}", common::stderr(&o));
    let o = reconstruct(&["--centerlines", surface.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("surface.vtp: no polylines"),
        "{}",
        common::stderr(&o)
    );
    // A line of 20,001 points (ASCII VTK PolyData) is refused before it is laid out.
    let n = 20_001;
    let points: String = (0..n).map(|i| format!("0 0 {i} ")).collect();
    let ids: String = (0..n).map(|i| format!("{i} ")).collect();
    let long = dir.join("long.vtp");
    std::fs::write(
        &long,
        format!(
            "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\"><PolyData>\
             <Piece NumberOfPoints=\"{n}\" NumberOfLines=\"1\"><Points><DataArray \
             type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">{points}</DataArray>\
             </Points><Lines><DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\
             {ids}</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">{n}\
             </DataArray></Lines></Piece></PolyData></VTKFile>"
        ),
    )
    .unwrap();
    let o = reconstruct(&["--centerlines", long.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("long.vtp: the lines have 20001 points, more than the 20000"),
        "{}",
        common::stderr(&o)
    );
    let o = reconstruct(&["--centerlines", centerlines, "--seed=-221.5,-162.4,22.5"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        common::stderr(&o).contains("--centerlines replaces"),
        "{}",
        common::stderr(&o)
    );
    assert!(!scene.exists());
}

//! Image volume files, read into and written from a [`Volume`].
//!
//! [`read_volume`] reads MetaImage ([`metaimage`]), NIfTI-1 ([`nifti`]) and NRRD ([`nrrd`],
//! 3D Slicer's `.seg.nrrd` segmentations too) files, and DICOM series ([`dicom`], through
//! dicom-rs), every value converted to `f32` and every geometry brought to ITK's LPS frame.
//! The first three readers are written here rather than taken from a crate: no well-kept Rust
//! crate reads MetaImage or NRRD with ITK's LPS geometry, and nifti-rs brings ndarray and
//! leaves the RAS/LPS frame and the sform/qform choice to the caller. Each reader parses its
//! header into a plain struct, then reads the data; none panics on any input, and each error
//! names the file (and, for a header field, its line). [`write_volume`] writes MetaImage, NRRD
//! or NIfTI-1.

pub mod dicom;
pub mod metaimage;
pub mod nifti;
pub mod nrrd;

pub use metaimage::write_metaimage;
pub use nifti::write_nifti;
pub use nrrd::write_nrrd;

use std::io::{self, Read};
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};

use crate::volume::Volume;

/// Why a volume could not be read. Every message starts with the file it is about.
#[derive(Debug, thiserror::Error)]
pub enum VolumeError {
    /// The file could not be read at all, or written.
    #[error("{}: cannot {action}: {cause}", path.display())]
    Io {
        path: PathBuf,
        action: &'static str,
        /// Not a `source`: the message already includes it, and would say it twice.
        cause: io::Error,
    },
    /// A header field (at `line`, counted from 1) is malformed or not supported.
    #[error("{}:{line}: {message}", path.display())]
    Header {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// The file as a whole is wrong: a missing field, its data, or its geometry.
    #[error("{}: {message}", path.display())]
    Invalid { path: PathBuf, message: String },
    /// The file's name ends in none of the extensions [`read_volume`] knows.
    #[error(
        "{}: unknown volume format (expected .mha, .mhd, .nii, .nii.gz, .nrrd, .nhdr, a DICOM \
         file .dcm or a directory of DICOM files)",
        path.display()
    )]
    UnknownFormat { path: PathBuf },
}

impl VolumeError {
    fn header(path: &Path, line: usize, message: impl Into<String>) -> Self {
        VolumeError::Header {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    fn invalid(path: &Path, message: impl Into<String>) -> Self {
        VolumeError::Invalid {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

/// Reads the volume at `path`, choosing the format by its extension (case-insensitive):
/// `.mha`/`.mhd` MetaImage, `.nii`/`.nii.gz` NIfTI-1, `.nrrd`/`.nhdr` NRRD, `.dcm` or a
/// directory DICOM (a directory must hold one series). The result is in ITK's LPS frame
/// whatever the file's own frame.
pub fn read_volume(path: &Path) -> Result<Volume, VolumeError> {
    read_volume_series(path, None)
}

/// Whether [`read_volume`] reads `path` (by its extension, or as a DICOM directory).
pub fn is_volume(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let extensions = [".mha", ".mhd", ".nii", ".nii.gz", ".nrrd", ".nhdr"];
    dicom::is_dicom(path) || extensions.iter().any(|e| name.ends_with(e))
}

/// [`read_volume`], with `series` choosing a DICOM series by its SeriesInstanceUID where a
/// directory holds several (ignored by the other formats).
pub fn read_volume_series(path: &Path, series: Option<&str>) -> Result<Volume, VolumeError> {
    if dicom::is_dicom(path) {
        return dicom::read_files(&[path.to_path_buf()], series);
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if name.ends_with(".mha") || name.ends_with(".mhd") {
        metaimage::read(path)
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        nifti::read(path)
    } else if name.ends_with(".nrrd") || name.ends_with(".nhdr") {
        nrrd::read(path)
    } else {
        Err(VolumeError::UnknownFormat {
            path: path.to_path_buf(),
        })
    }
}

/// The volume `paths` hold: one path as [`read_volume_series`] reads it; several, the files
/// of one DICOM series (each must be a DICOM file, whatever its name), read as the same files
/// in a directory would be ([`dicom::read_files`]).
pub fn read_volume_files(paths: &[PathBuf], series: Option<&str>) -> Result<Volume, VolumeError> {
    match paths {
        [path] => read_volume_series(path, series),
        several => dicom::read_files(several, series),
    }
}

/// The lines of the text header at the start of `bytes` (MetaImage's, NRRD's), numbered
/// from 1, each with its newline and the offset just past it, where the data would start
/// if the header ended there.
fn header_lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8], usize)> {
    let mut start = 0;
    let mut line = 0;
    std::iter::from_fn(move || {
        if start >= bytes.len() {
            return None;
        }
        line += 1;
        let end = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |n| start + n + 1);
        let raw = &bytes[start..end];
        start = end;
        Some((line, raw, end))
    })
}

/// How messages name the inputs `paths`: one path as it is; several as the first and last
/// in sorted order and their count (`a/IM001 ... a/IM120 (120 files)`).
pub fn name_inputs(paths: &[PathBuf]) -> PathBuf {
    let mut sorted: Vec<&PathBuf> = paths.iter().collect();
    sorted.sort();
    sorted.dedup();
    match sorted[..] {
        [] => PathBuf::from("(no input)"),
        [one] => one.clone(),
        [first, .., last] => PathBuf::from(format!(
            "{} ... {} ({} files)",
            first.display(),
            last.display(),
            sorted.len()
        )),
    }
}

/// The most voxels a volume may have (2^31, 8 GiB of `f32`).
const MAX_VOXELS: u64 = 1 << 31;

/// The largest voxel side read, mm (a kilometre): a larger one is a broken header, and the
/// distance map's squared distances would overflow.
pub const MAX_SPACING: f64 = 1e6;

/// The smallest voxel side read, mm (0.1 micrometre, a tenth of the finest micro-CT's): a
/// smaller one is a broken header (`ElementSpacing 1e-30`), whose world would collapse to a
/// point.
pub const MIN_SPACING: f64 = 1e-4;

/// The most one voxel side may exceed another: a CT's or MR's thickest slices are about 20
/// times its finest in-plane spacing. Beyond, every step the reconstruction takes in the finest
/// voxel crosses a slice by a tiny fraction, and its work grows without a result worth it.
pub const MAX_ANISOTROPY: f64 = 50.0;

/// The stored type of a voxel value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ScalarType {
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F32,
    F64,
}

impl ScalarType {
    fn size(self) -> usize {
        match self {
            ScalarType::U8 | ScalarType::I8 => 1,
            ScalarType::U16 | ScalarType::I16 => 2,
            ScalarType::U32 | ScalarType::I32 | ScalarType::F32 => 4,
            ScalarType::U64 | ScalarType::I64 | ScalarType::F64 => 8,
        }
    }

    fn name(self) -> &'static str {
        match self {
            ScalarType::U8 => "uint8",
            ScalarType::I8 => "int8",
            ScalarType::U16 => "uint16",
            ScalarType::I16 => "int16",
            ScalarType::U32 => "uint32",
            ScalarType::I32 => "int32",
            ScalarType::U64 => "uint64",
            ScalarType::I64 => "int64",
            ScalarType::F32 => "float32",
            ScalarType::F64 => "float64",
        }
    }

    /// The values of `bytes` (a whole number of values, in the given byte order) as `f32`.
    fn decode(self, bytes: &[u8], big_endian: bool) -> Vec<f32> {
        match self {
            ScalarType::U8 => bytes.iter().map(|&b| f32::from(b)).collect(),
            ScalarType::I8 => bytes.iter().map(|&b| f32::from(b as i8)).collect(),
            ScalarType::U16 => decode_as(bytes, big_endian, |b| f32::from(u16::from_le_bytes(b))),
            ScalarType::I16 => decode_as(bytes, big_endian, |b| f32::from(i16::from_le_bytes(b))),
            ScalarType::U32 => decode_as(bytes, big_endian, |b| u32::from_le_bytes(b) as f32),
            ScalarType::I32 => decode_as(bytes, big_endian, |b| i32::from_le_bytes(b) as f32),
            ScalarType::U64 => decode_as(bytes, big_endian, |b| u64::from_le_bytes(b) as f32),
            ScalarType::I64 => decode_as(bytes, big_endian, |b| i64::from_le_bytes(b) as f32),
            ScalarType::F32 => decode_as(bytes, big_endian, f32::from_le_bytes),
            ScalarType::F64 => decode_as(bytes, big_endian, |b| f64::from_le_bytes(b) as f32),
        }
    }
}

/// `value` of each `N`-byte chunk, handed over in little-endian order.
fn decode_as<const N: usize>(
    bytes: &[u8],
    big_endian: bool,
    value: impl Fn([u8; N]) -> f32,
) -> Vec<f32> {
    bytes
        .chunks_exact(N)
        .map(|chunk| {
            let mut b = [0; N];
            b.copy_from_slice(chunk);
            if big_endian {
                b.reverse();
            }
            value(b)
        })
        .collect()
}

/// The voxel count of a grid of `dims`, refused when an axis is empty or the count exceeds
/// [`MAX_VOXELS`].
fn voxel_count(dims: [u64; 3]) -> Result<usize, String> {
    if dims.contains(&0) {
        return Err(format!(
            "the grid {} has an empty axis",
            grid_name(dims.map(|d| d as usize))
        ));
    }
    dims.iter()
        .try_fold(1u64, |n, &d| n.checked_mul(d))
        .filter(|&n| n <= MAX_VOXELS)
        .and_then(|n| usize::try_from(n).ok())
        .ok_or_else(|| {
            format!(
                "the grid {}x{}x{} has more than 2^31 voxels",
                dims[0], dims[1], dims[2]
            )
        })
}

fn grid_name(dims: [usize; 3]) -> String {
    format!("{}x{}x{}", dims[0], dims[1], dims[2])
}

/// The first `dims` voxels of `bytes` as `f32`; an error when `bytes` is too short.
fn decode_voxels(
    bytes: &[u8],
    dims: [usize; 3],
    ty: ScalarType,
    big_endian: bool,
) -> Result<Vec<f32>, String> {
    let count = dims[0] * dims[1] * dims[2];
    let needed = count * ty.size();
    if bytes.len() < needed {
        return Err(format!(
            "the data is {} bytes but {} {} voxels need {needed}",
            bytes.len(),
            grid_name(dims),
            ty.name(),
        ));
    }
    crate::budget::ensure(
        format!("the {} grid's voxels as floats", grid_name(dims)),
        count as u64 * 4,
    )
    .map_err(|e| e.to_string())?;
    Ok(ty.decode(&bytes[..needed], big_endian))
}

/// The whole file at `path`; an empty file is an error.
fn read_file(path: &Path) -> Result<Vec<u8>, VolumeError> {
    let bytes = crate::io::files::read_input(path, 1).map_err(|cause| VolumeError::Io {
        path: path.to_path_buf(),
        action: "read",
        cause,
    })?;
    if bytes.is_empty() {
        return Err(VolumeError::invalid(path, "the file is empty"));
    }
    Ok(bytes)
}

/// At most `limit` bytes decompressed from `reader` (a zlib or gzip decoder of `compressed`
/// bytes). Refused before anything is inflated when `compressed` bytes cannot hold `limit`
/// (deflate inflates at most [`crate::budget::MAX_INFLATION`]-fold: the file is truncated or
/// its header's grid is wrong) or `limit` exceeds the memory budget.
fn decompress(mut reader: impl Read, limit: usize, compressed: usize) -> Result<Vec<u8>, String> {
    let most = (compressed as u64)
        .saturating_mul(crate::budget::MAX_INFLATION)
        .saturating_add(1024);
    if limit as u64 > most {
        return Err(format!(
            "the header asks for {} of data, but {} of compressed data inflate to at most {}: \
             the file is truncated or its grid is wrong",
            crate::budget::size(limit as u64),
            crate::budget::size(compressed as u64),
            crate::budget::size(most)
        ));
    }
    crate::budget::ensure("the decompressed data", limit as u64).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    reader
        .by_ref()
        .take(limit as u64)
        .read_to_end(&mut out)
        .map_err(|e| format!("cannot decompress: {e}"))?;
    Ok(out)
}

/// Reads `reader` (a zlib or gzip decoder that [`decompress`] has taken all the voxels from)
/// on past them, so that where the stream ends there its trailer is read and checked: a
/// stream cut inside its checksum, or whose checksum does not match, is an error, though all
/// its voxels came out. Data beyond the voxels are left unread, as in uncompressed files.
fn check_stream_end(mut reader: impl Read) -> Result<(), String> {
    reader
        .read(&mut [0; 1])
        .map(drop)
        .map_err(|e| format!("cannot decompress: {e}"))
}

/// A number of a header field: finite, or an error naming the text.
fn parse_number(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(format!("'{text}' is not a finite number")),
        Err(_) => Err(format!("'{text}' is not a number")),
    }
}

/// Spacing and direction from the grid's index-to-world axes (column c: the world step of one
/// voxel along axis c, mm): spacing their lengths, direction their unit vectors. Refused when a
/// value is not finite, an axis has no length, or the axes are (nearly) coplanar.
fn axes_geometry(axes: DMat3) -> Result<(DVec3, DMat3), String> {
    if !axes.is_finite() {
        return Err("the direction or spacing is not finite".into());
    }
    // Each column's length scaled by its largest entry first: a side of 1e300 mm would
    // overflow the sum of squares and read as an infinite spacing.
    let length = |v: DVec3| {
        let scale = v.abs().max_element();
        if scale > 0.0 {
            scale * (v / scale).length()
        } else {
            0.0
        }
    };
    let spacing = DVec3::new(
        length(axes.x_axis),
        length(axes.y_axis),
        length(axes.z_axis),
    );
    if let Some(axis) = (0..3).find(|&a| spacing[a] <= 0.0) {
        return Err(format!("axis {axis} has zero length (spacing 0)"));
    }
    if let Some(axis) = (0..3).find(|&a| spacing[a] < MIN_SPACING) {
        return Err(format!(
            "axis {axis}'s voxel side is {:e} mm, less than {MIN_SPACING:e} mm",
            spacing[axis]
        ));
    }
    if let Some(axis) = (0..3).find(|&a| spacing[a] > MAX_SPACING) {
        return Err(format!(
            "axis {axis}'s voxel side is {:e} mm, more than {MAX_SPACING:e} mm",
            spacing[axis]
        ));
    }
    let ratio = spacing.max_element() / spacing.min_element();
    if ratio > MAX_ANISOTROPY {
        return Err(format!(
            "the voxel is {:.4} x {:.4} x {:.4} mm: one side is {ratio:.0} times another, more than \
             the {MAX_ANISOTROPY} a scan's slices may be; is the spacing right?",
            spacing.x, spacing.y, spacing.z
        ));
    }
    let direction = DMat3::from_cols(
        axes.x_axis / spacing.x,
        axes.y_axis / spacing.y,
        axes.z_axis / spacing.z,
    );
    if direction.determinant().abs() < 1e-6 {
        return Err("the direction matrix is singular (its axes are coplanar)".into());
    }
    // A sheared grid's voxels are not boxes, which every reader of a volume here assumes.
    for (a, b) in [(0, 1), (0, 2), (1, 2)] {
        let cosine = direction.col(a).dot(direction.col(b));
        if cosine.abs() > 1e-3 {
            return Err(format!(
                "axes {a} and {b} are not orthogonal ({:.2} degrees apart): a sheared grid is \
                 not supported",
                cosine.clamp(-1.0, 1.0).acos().to_degrees()
            ));
        }
    }
    Ok((spacing, direction))
}

/// LPS from RAS (and back): x and y negated.
const RAS_TO_LPS: DMat3 = DMat3::from_diagonal(DVec3::new(-1.0, -1.0, 1.0));

/// Refuses, before anything is written to `path`, a volume that no reader would accept: an
/// empty axis, data of the wrong length, spacing not positive, or geometry not finite.
fn check_writable(volume: &Volume, path: &Path) -> Result<(), VolumeError> {
    let invalid = |m: &str| VolumeError::invalid(path, format!("cannot write: {m}"));
    if volume.dims.contains(&0) {
        return Err(invalid(&format!(
            "the grid {} has an empty axis",
            grid_name(volume.dims)
        )));
    }
    if volume
        .dims
        .iter()
        .try_fold(1usize, |n, &d| n.checked_mul(d))
        != Some(volume.data.len())
    {
        return Err(invalid(&format!(
            "{} values for a grid of {}",
            volume.data.len(),
            grid_name(volume.dims)
        )));
    }
    if !(volume.spacing.is_finite() && volume.spacing.cmpgt(DVec3::ZERO).all()) {
        return Err(invalid("the spacing must be positive and finite"));
    }
    if !(volume.origin.is_finite() && volume.direction.is_finite()) {
        return Err(invalid("the origin and direction must be finite"));
    }
    Ok(())
}

/// The volume file extensions [`write_volume`] writes.
pub const WRITTEN: [&str; 4] = ["mha", "nrrd", "nii", "nii.gz"];

/// Writes `volume` as float32 to `path` in the format its extension names: MetaImage
/// (`.mha`), NRRD (`.nrrd`, gzip) or NIfTI-1 (`.nii`, `.nii.gz`), atomically.
pub fn write_volume(volume: &Volume, path: &Path) -> Result<(), VolumeError> {
    let name = path.to_string_lossy().to_ascii_lowercase();
    if name.ends_with(".nrrd") {
        write_nrrd(volume, path)
    } else if name.ends_with(".nii") || name.ends_with(".nii.gz") {
        write_nifti(volume, path)
    } else {
        write_metaimage(volume, path)
    }
}

/// `volume`'s values as little-endian float32 bytes.
fn little_endian(volume: &Volume) -> Vec<u8> {
    volume.data.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// `bytes` compressed by gzip.
fn gzip(bytes: &[u8]) -> std::io::Result<Vec<u8>> {
    use std::io::Write;
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    encoder.write_all(bytes)?;
    encoder.finish()
}

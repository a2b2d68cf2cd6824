//! MetaImage (ITK's MetaIO): `.mha`, header and data in one file, and `.mhd`, a header naming
//! its data file. The header is `Key = Value` lines ending with `ElementDataFile`; the data
//! (raw, or one zlib stream when `CompressedData = True`) follow that line for `LOCAL`, or fill
//! the named file (relative to the header's folder).
//!
//! Geometry as ITK reads it: world (LPS) = Offset + M (index * ElementSpacing), where M's
//! columns are the world directions of the i, j, k axes and `TransformMatrix` lists them in
//! turn (its first three numbers are the i axis's direction). `Position` and `Origin` are read
//! as `Offset`; `Rotation` and `Orientation` as `TransformMatrix`; `ElementSize` stands in
//! for a missing `ElementSpacing`. `AnatomicalOrientation` is informational and not read.
//! `HeaderSize` -1 takes the data's last bytes; n > 0 skips n bytes of a separate data file
//! (`LOCAL` data start right after the header). Only 3-D, one-channel, binary images are
//! read.
//!
//! [`write_metaimage`] writes the `.mha` form: `MET_FLOAT`, little-endian, one zlib stream.

use std::io::Write;
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;
use glam::{DMat3, DVec3};

use super::{
    MAX_SPACING, ScalarType, Volume, VolumeError, axes_geometry, check_stream_end, decode_voxels,
    decompress, grid_name, header_lines, parse_number, read_file, voxel_count,
};

/// One `Key = Value` line of the header.
struct Field {
    key: String,
    value: String,
    line: usize,
}

/// Where the voxels are.
enum DataFile {
    /// In the header's file, from `start`.
    Local { start: usize },
    /// In the named file (already joined to the header's folder), declared at `line`.
    Separate { path: PathBuf, line: usize },
}

/// A MetaImage header, checked.
struct Header {
    dims: [usize; 3],
    spacing: DVec3,
    origin: DVec3,
    /// Columns: the i, j, k axes' world directions as written (not yet normalised).
    matrix: DMat3,
    matrix_line: Option<usize>,
    ty: ScalarType,
    big_endian: bool,
    compressed: bool,
    compressed_size: Option<usize>,
    /// `HeaderSize`: `Some(-1)` for the data file's last bytes, `Some(n)` to skip n bytes.
    header_size: Option<i64>,
    data: DataFile,
}

/// Reads the MetaImage (`.mha` or `.mhd`) at `path`.
pub fn read(path: &Path) -> Result<Volume, VolumeError> {
    let bytes = read_file(path)?;
    let (fields, data_start) = fields(path, &bytes)?;
    let header = header(path, &fields, data_start)?;
    let data = match &header.data {
        DataFile::Local { start } => voxels(path, &bytes[*start..], &header, false)?,
        DataFile::Separate {
            path: data_path,
            line,
        } => {
            let data_bytes = crate::io::files::read_input(data_path, 1).map_err(|e| {
                VolumeError::header(
                    path,
                    *line,
                    format!("cannot read data file '{}': {e}", data_path.display()),
                )
            })?;
            voxels(data_path, &data_bytes, &header, true)?
        }
    };
    let (spacing, direction) = axes_geometry(header.matrix * DMat3::from_diagonal(header.spacing))
        .map_err(|m| match header.matrix_line {
            Some(line) => VolumeError::header(path, line, format!("TransformMatrix: {m}")),
            None => VolumeError::invalid(path, m),
        })?;
    Ok(Volume {
        dims: header.dims,
        spacing,
        origin: header.origin,
        direction,
        data,
    })
}

/// The header's fields up to and including `ElementDataFile`, and the offset of the byte after
/// that line.
fn fields(path: &Path, bytes: &[u8]) -> Result<(Vec<Field>, usize), VolumeError> {
    let mut fields = Vec::new();
    for (line, raw, end) in header_lines(bytes) {
        let text = std::str::from_utf8(raw)
            .map_err(|_| VolumeError::header(path, line, "not a MetaImage header line (not text)"))?
            .trim();
        if text.is_empty() {
            continue;
        }
        let Some((key, value)) = text.split_once('=') else {
            return Err(VolumeError::header(
                path,
                line,
                format!("expected 'Key = Value', found '{}'", shorten(text)),
            ));
        };
        let key = key.trim().to_string();
        if let Some(first) = fields.iter().find(|f: &&Field| same_key(&f.key, &key)) {
            return Err(VolumeError::header(
                path,
                line,
                format!(
                    "{key} is given a second time (as {} on line {}); which one holds?",
                    first.key, first.line
                ),
            ));
        }
        let last = key.eq_ignore_ascii_case("ElementDataFile");
        fields.push(Field {
            key,
            value: value.trim().to_string(),
            line,
        });
        if last {
            return Ok((fields, end));
        }
    }
    Err(VolumeError::invalid(
        path,
        "no ElementDataFile line (it must end a MetaImage header)",
    ))
}

/// The names the MetaIO library reads as one field.
const ORIGIN: &[&str] = &["Offset", "Position", "Origin"];
const MATRIX: &[&str] = &["TransformMatrix", "Rotation", "Orientation"];
const BYTE_ORDER: &[&str] = &["BinaryDataByteOrderMSB", "ElementByteOrderMSB"];
const SYNONYMS: [&[&str]; 3] = [ORIGIN, MATRIX, BYTE_ORDER];

/// Whether keys `a` and `b` name one field: equal but for case, or synonyms.
fn same_key(a: &str, b: &str) -> bool {
    let group = |k: &str| {
        SYNONYMS
            .iter()
            .position(|names| names.iter().any(|n| n.eq_ignore_ascii_case(k)))
    };
    a.eq_ignore_ascii_case(b) || group(a).is_some_and(|g| group(b) == Some(g))
}

fn shorten(text: &str) -> String {
    text.chars().take(40).collect()
}

/// The first field named any of `keys`.
fn find<'a>(fields: &'a [Field], keys: &[&str]) -> Option<&'a Field> {
    fields
        .iter()
        .find(|f| keys.iter().any(|k| f.key.eq_ignore_ascii_case(k)))
}

fn numbers(path: &Path, field: &Field, count: usize) -> Result<Vec<f64>, VolumeError> {
    let values = field
        .value
        .split_whitespace()
        .map(parse_number)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|m| VolumeError::header(path, field.line, format!("{}: {m}", field.key)))?;
    if values.len() != count {
        return Err(VolumeError::header(
            path,
            field.line,
            format!(
                "{} has {} numbers but {count} are needed",
                field.key,
                values.len()
            ),
        ));
    }
    Ok(values)
}

fn boolean(path: &Path, field: &Field) -> Result<bool, VolumeError> {
    match field.value.to_ascii_lowercase().as_str() {
        "true" | "1" => Ok(true),
        "false" | "0" => Ok(false),
        _ => Err(VolumeError::header(
            path,
            field.line,
            format!("{} is '{}', not True or False", field.key, field.value),
        )),
    }
}

fn integer(path: &Path, field: &Field) -> Result<i64, VolumeError> {
    field.value.parse().map_err(|_| {
        VolumeError::header(
            path,
            field.line,
            format!("{} is '{}', not an integer", field.key, field.value),
        )
    })
}

fn element_type(name: &str) -> Option<ScalarType> {
    Some(match name {
        "MET_UCHAR" => ScalarType::U8,
        "MET_CHAR" => ScalarType::I8,
        "MET_USHORT" => ScalarType::U16,
        "MET_SHORT" => ScalarType::I16,
        "MET_UINT" | "MET_ULONG" => ScalarType::U32,
        "MET_INT" | "MET_LONG" => ScalarType::I32,
        "MET_ULONG_LONG" => ScalarType::U64,
        "MET_LONG_LONG" => ScalarType::I64,
        "MET_FLOAT" => ScalarType::F32,
        "MET_DOUBLE" => ScalarType::F64,
        _ => return None,
    })
}

fn header(path: &Path, fields: &[Field], data_start: usize) -> Result<Header, VolumeError> {
    let required = |key: &str| {
        find(fields, &[key])
            .ok_or_else(|| VolumeError::invalid(path, format!("the header has no {key}")))
    };
    if let Some(f) = find(fields, &["ObjectType"])
        && !f.value.eq_ignore_ascii_case("Image")
    {
        return Err(VolumeError::header(
            path,
            f.line,
            format!("ObjectType is '{}', not Image", f.value),
        ));
    }
    let ndims = required("NDims")?;
    if integer(path, ndims)? != 3 {
        return Err(VolumeError::header(
            path,
            ndims.line,
            format!("NDims is {}; only 3-D images are read", ndims.value),
        ));
    }
    let dim_field = required("DimSize")?;
    let dim_words: Vec<&str> = dim_field.value.split_whitespace().collect();
    if dim_words.len() != 3 {
        return Err(VolumeError::header(
            path,
            dim_field.line,
            format!("DimSize has {} numbers but NDims is 3", dim_words.len()),
        ));
    }
    let mut dims = [0u64; 3];
    for (d, word) in dims.iter_mut().zip(&dim_words) {
        *d = word.parse().map_err(|_| {
            VolumeError::header(
                path,
                dim_field.line,
                format!("DimSize: '{word}' is not a positive integer"),
            )
        })?;
    }
    voxel_count(dims)
        .map_err(|m| VolumeError::header(path, dim_field.line, format!("DimSize: {m}")))?;
    let dims = dims.map(|d| d as usize);

    let spacing = match find(fields, &["ElementSpacing"]).or_else(|| find(fields, &["ElementSize"]))
    {
        Some(f) => {
            let s = DVec3::from_slice(&numbers(path, f, 3)?);
            if s.cmple(DVec3::ZERO).any() || s.cmpgt(DVec3::splat(MAX_SPACING)).any() {
                return Err(VolumeError::header(
                    path,
                    f.line,
                    format!(
                        "{} must be positive and at most {MAX_SPACING:e} mm: {} {} {}",
                        f.key, s.x, s.y, s.z
                    ),
                ));
            }
            s
        }
        None => DVec3::ONE,
    };
    let origin = match find(fields, ORIGIN) {
        Some(f) => DVec3::from_slice(&numbers(path, f, 3)?),
        None => DVec3::ZERO,
    };
    let matrix_field = find(fields, MATRIX);
    let matrix = match matrix_field {
        Some(f) => {
            let matrix = DMat3::from_cols_slice(&numbers(path, f, 9)?);
            // The spacing is ElementSpacing's alone: a scaled matrix would silently change it.
            if let Some(axis) = (0..3).find(|&a| (matrix.col(a).length() - 1.0).abs() > 1e-3) {
                return Err(VolumeError::header(
                    path,
                    f.line,
                    format!(
                        "{}: the direction of axis {axis} has length {:.4}, not 1; the \
                         directions must be unit vectors (the voxel size goes in \
                         ElementSpacing)",
                        f.key,
                        matrix.col(axis).length()
                    ),
                ));
            }
            matrix
        }
        None => DMat3::IDENTITY,
    };

    let type_field = required("ElementType")?;
    let ty = element_type(&type_field.value).ok_or_else(|| {
        VolumeError::header(
            path,
            type_field.line,
            format!("unknown element type '{}'", type_field.value),
        )
    })?;
    if let Some(f) = find(fields, &["ElementNumberOfChannels"])
        && integer(path, f)? != 1
    {
        return Err(VolumeError::header(
            path,
            f.line,
            format!(
                "ElementNumberOfChannels is {}; only one channel is read",
                f.value
            ),
        ));
    }
    if let Some(f) = find(fields, &["BinaryData"])
        && !boolean(path, f)?
    {
        return Err(VolumeError::header(
            path,
            f.line,
            "BinaryData is False; text voxels are not read",
        ));
    }
    let big_endian = match find(fields, BYTE_ORDER) {
        Some(f) => boolean(path, f)?,
        None => false,
    };
    let compressed = match find(fields, &["CompressedData"]) {
        Some(f) => boolean(path, f)?,
        None => false,
    };
    let compressed_size = match find(fields, &["CompressedDataSize"]) {
        Some(f) => Some(usize::try_from(integer(path, f)?).map_err(|_| {
            VolumeError::header(path, f.line, "CompressedDataSize must not be negative")
        })?),
        None => None,
    };
    let header_size = match find(fields, &["HeaderSize"]) {
        Some(f) => {
            let n = integer(path, f)?;
            if n < -1 {
                return Err(VolumeError::header(
                    path,
                    f.line,
                    format!("HeaderSize is {n}; it must be -1 or at least 0"),
                ));
            }
            Some(n)
        }
        None => None,
    };

    let data_field = required("ElementDataFile")?;
    let data = if data_field.value.eq_ignore_ascii_case("LOCAL") {
        DataFile::Local { start: data_start }
    } else if data_field.value.eq_ignore_ascii_case("LIST") || data_field.value.contains('%') {
        return Err(VolumeError::header(
            path,
            data_field.line,
            "ElementDataFile names several files; only one data file is read",
        ));
    } else {
        let folder = path.parent().unwrap_or(Path::new(""));
        DataFile::Separate {
            path: folder.join(&data_field.value),
            line: data_field.line,
        }
    };
    Ok(Header {
        dims,
        spacing,
        origin,
        matrix,
        matrix_line: matrix_field.map(|f| f.line),
        ty,
        big_endian,
        compressed,
        compressed_size,
        header_size,
        data,
    })
}

/// The voxels in `bytes`, the data of `path`; `separate` when `bytes` is a whole data file
/// (so that `HeaderSize` skips into it).
fn voxels(path: &Path, bytes: &[u8], h: &Header, separate: bool) -> Result<Vec<f32>, VolumeError> {
    let err = |m: String| VolumeError::invalid(path, m);
    let needed = h.dims.iter().product::<usize>() * h.ty.size();
    let stored = if h.compressed {
        h.compressed_size
    } else {
        Some(needed)
    };
    let bytes = match (h.header_size, separate) {
        (Some(-1), _) => {
            let Some(stored) = stored else {
                return Err(err(
                    "HeaderSize = -1 with compressed data needs CompressedDataSize".into(),
                ));
            };
            let start = bytes.len().checked_sub(stored).ok_or_else(|| {
                err(format!(
                    "the data is {} bytes but {} {} voxels need {stored}",
                    bytes.len(),
                    grid_name(h.dims),
                    h.ty.name()
                ))
            })?;
            &bytes[start..]
        }
        (Some(skip), true) => {
            let skip = skip as usize;
            bytes.get(skip..).ok_or_else(|| {
                err(format!(
                    "HeaderSize is {skip} but the file is {} bytes",
                    bytes.len()
                ))
            })?
        }
        _ => bytes,
    };
    if !h.compressed {
        // More data than the grid holds: the ElementType or DimSize is wrong, and reading the
        // first bytes would give a plausible-looking, wrong image.
        if bytes.len() > needed {
            return Err(err(format!(
                "the data is {} bytes, more than the {needed} that {} {} voxels take: is \
                 ElementType or DimSize wrong?",
                bytes.len(),
                grid_name(h.dims),
                h.ty.name()
            )));
        }
        return decode_voxels(bytes, h.dims, h.ty, h.big_endian).map_err(err);
    }
    let stream = match h.compressed_size {
        Some(size) => bytes.get(..size).ok_or_else(|| {
            err(format!(
                "CompressedDataSize is {size} but only {} bytes follow",
                bytes.len()
            ))
        })?,
        None => bytes,
    };
    let mut decoder = ZlibDecoder::new(stream);
    let raw = decompress(&mut decoder, needed, stream.len()).map_err(err)?;
    check_stream_end(&mut decoder).map_err(err)?;
    decode_voxels(&raw, h.dims, h.ty, h.big_endian).map_err(|m| err(format!("decompressed, {m}")))
}

/// Writes `volume` to `path` as a MetaImage with its data in the same file (`.mha`):
/// `MET_FLOAT` little-endian voxels compressed as one zlib stream, `TransformMatrix` the
/// direction's columns in turn, `Offset` the origin, `ElementSpacing` and `DimSize`; numbers
/// in Rust's shortest round-trip form, so that [`read`] gives the volume back bit for bit
/// (the direction too wherever normalising its columns again is exact, as for any signed
/// permutation). Written atomically ([`crate::io::files::write_atomically`]). Refused, before
/// anything is written, when the volume is not one a reader would accept: an empty axis,
/// data of the wrong length, spacing not positive, or geometry not finite.
pub fn write_metaimage(volume: &Volume, path: &Path) -> Result<(), VolumeError> {
    super::check_writable(volume, path)?;
    let io = |cause| VolumeError::Io {
        path: path.to_path_buf(),
        action: "write",
        cause,
    };
    let mut encoder = ZlibEncoder::new(Vec::new(), Compression::fast());
    let mut buffer = Vec::with_capacity(4 << 16);
    for chunk in volume.data.chunks(1 << 16) {
        buffer.clear();
        buffer.extend(chunk.iter().flat_map(|v| v.to_le_bytes()));
        encoder.write_all(&buffer).map_err(io)?;
    }
    let compressed = encoder.finish().map_err(io)?;
    let numbers = |values: &[f64]| {
        values
            .iter()
            .map(|v| format!("{v:?}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let [nx, ny, nz] = volume.dims;
    let header = format!(
        "ObjectType = Image\n\
         NDims = 3\n\
         BinaryData = True\n\
         BinaryDataByteOrderMSB = False\n\
         CompressedData = True\n\
         CompressedDataSize = {}\n\
         TransformMatrix = {}\n\
         Offset = {}\n\
         ElementSpacing = {}\n\
         DimSize = {nx} {ny} {nz}\n\
         ElementNumberOfChannels = 1\n\
         ElementType = MET_FLOAT\n\
         ElementDataFile = LOCAL\n",
        compressed.len(),
        numbers(&volume.direction.to_cols_array()),
        numbers(&volume.origin.to_array()),
        numbers(&volume.spacing.to_array()),
    );
    let mut bytes = header.into_bytes();
    bytes.extend_from_slice(&compressed);
    crate::io::files::write_atomically(path, &bytes).map_err(io)
}

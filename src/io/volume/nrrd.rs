//! NRRD: `.nrrd`, the data attached after the header, and `.nhdr`, a header naming its data
//! file (`data file`, relative to the header's folder). The header is the `NRRD000n` magic
//! line, then `field: value` lines (`#` comments, `key:=value` pairs ignored), ending at the
//! first blank line. Encodings `raw` and `gzip` (`gz`); `line skip` lines and then
//! `byte skip` bytes are skipped (`byte skip` counts decompressed bytes for gzip, and -1 takes
//! the last bytes of raw data).
//!
//! Geometry: world = `space origin` + Σ index_c `space directions`_c, so each direction is a
//! voxel step and its length the spacing, in the frame `space` names. Left-posterior-superior
//! (`LPS`), `3D-right-handed`, a bare `space dimension: 3` and no space at all are taken as
//! LPS; right-anterior-superior (`RAS`) and left-anterior-superior (`LAS`) are brought to LPS
//! by negating x and y, or y. Without `space directions`, the older `spacings` scale the
//! grid's axes, taken as the LPS axes. `dimension: 3` is read, every axis spatial, and
//! `dimension: 4` whose first axis is not spatial (`space directions: none ...`): 3D Slicer's
//! segmentations (`.seg.nrrd`) with overlapping segments in layers, read by
//! [`read_segmentation`] with the segments' names, label values and layers (`Segment0_Name:=`
//! and the like); [`read`] takes one layer only.

use std::path::{Path, PathBuf};

use flate2::read::MultiGzDecoder;
use glam::{DMat3, DVec3};

use super::{
    RAS_TO_LPS, ScalarType, Volume, VolumeError, axes_geometry, check_stream_end, check_writable,
    decode_voxels, decompress, gzip, header_lines, little_endian, parse_number, read_file,
    voxel_count,
};
use crate::volume::labels::{Segment, SlicerSegmentation};

/// One `field: value` line of the header, its field name in lower case.
struct Field {
    key: String,
    value: String,
    line: usize,
}

/// A NRRD header, checked; its geometry in LPS.
struct Header {
    dims: [usize; 3],
    /// Values a voxel (a 4-D file's first axis), 1 for a 3-D one.
    layers: usize,
    ty: ScalarType,
    gzip: bool,
    big_endian: bool,
    axes: DMat3,
    origin: DVec3,
    line_skip: usize,
    byte_skip: i64,
    /// The separate data file, joined to the header's folder, and its line.
    data_file: Option<(PathBuf, usize)>,
}

/// Reads the NRRD (`.nrrd` or `.nhdr`) at `path`: a 3-D one, or a 4-D one of a single layer.
pub fn read(path: &Path) -> Result<Volume, VolumeError> {
    let (mut layers, _) = read_layers(path)?;
    if layers.len() > 1 {
        return Err(VolumeError::invalid(
            path,
            format!(
                "is a 4-D segmentation of {} layers (overlapping segments): choose its \
                 segments with --label NAME[,NAME...]",
                layers.len()
            ),
        ));
    }
    Ok(layers.remove(0))
}

/// Reads a 3D Slicer segmentation: the layers, and each `SegmentN_` entry's `Name`,
/// `LabelValue` (default 1 in a 4-D file, N + 1 in a 3-D one, as Slicer's older files have
/// it) and `Layer` (default N in a 4-D file, else 0). A NRRD without segment entries is one
/// layer whose every label is a segment named by its value.
pub fn read_segmentation(path: &Path) -> Result<SlicerSegmentation, VolumeError> {
    let (layers, entries) = read_layers(path)?;
    let entry = |n: usize, key: &str| {
        entries
            .iter()
            .find(|(k, _)| *k == format!("Segment{n}_{key}"))
            .map(|(_, v)| v.trim())
    };
    let mut segments = Vec::new();
    for n in (0..).take_while(|&n| entry(n, "Name").is_some() || entry(n, "ID").is_some()) {
        let number = |key: &str, default: usize| -> Result<usize, VolumeError> {
            entry(n, key).map_or(Ok(default), |v| {
                v.parse().map_err(|_| {
                    VolumeError::invalid(
                        path,
                        format!("Segment{n}_{key} '{v}' is not a whole number"),
                    )
                })
            })
        };
        let four_d = layers.len() > 1;
        let label = number("LabelValue", if four_d { 1 } else { n + 1 })?;
        let layer = number("Layer", if four_d { n } else { 0 })?;
        if layer >= layers.len() {
            return Err(VolumeError::invalid(
                path,
                format!(
                    "Segment{n}_Layer is {layer} but the file has {} layers",
                    layers.len()
                ),
            ));
        }
        let name = entry(n, "Name")
            .or_else(|| entry(n, "ID"))
            .unwrap_or_default()
            .to_string();
        segments.push(Segment {
            name,
            label: label as i64,
            layer,
        });
    }
    if segments.is_empty() && layers.len() == 1 {
        let counts = crate::volume::labels::label_counts(&layers[0]).unwrap_or_default();
        segments = counts
            .iter()
            .map(|&(label, _)| Segment {
                name: label.to_string(),
                label,
                layer: 0,
            })
            .collect();
    }
    Ok(SlicerSegmentation { layers, segments })
}

/// The file's layers (3-D volumes) and its `key:=value` entries.
fn read_layers(path: &Path) -> Result<(Vec<Volume>, Entries), VolumeError> {
    let bytes = read_file(path)?;
    let (fields, entries, data_start) = fields(path, &bytes)?;
    let header = header(path, &fields)?;
    let data = match &header.data_file {
        Some((data_path, line)) => {
            let data_bytes = crate::io::files::read_input(data_path, 1).map_err(|e| {
                VolumeError::header(
                    path,
                    *line,
                    format!("cannot read data file '{}': {e}", data_path.display()),
                )
            })?;
            voxels(&data_bytes, &header).map_err(|m| VolumeError::invalid(data_path, m))?
        }
        None => voxels(&bytes[data_start..], &header).map_err(|m| VolumeError::invalid(path, m))?,
    };
    let (spacing, direction) = axes_geometry(header.axes).map_err(|m| {
        match find(&fields, &["space directions"]).or_else(|| find(&fields, &["spacings"])) {
            Some(f) => VolumeError::header(path, f.line, format!("{}: {m}", f.key)),
            None => VolumeError::invalid(path, m),
        }
    })?;
    let layer = |l: usize| Volume {
        dims: header.dims,
        spacing,
        origin: header.origin,
        direction,
        data: data
            .iter()
            .skip(l)
            .step_by(header.layers)
            .copied()
            .collect(),
    };
    let layers = if header.layers == 1 {
        vec![Volume {
            dims: header.dims,
            spacing,
            origin: header.origin,
            direction,
            data,
        }]
    } else {
        (0..header.layers).map(layer).collect()
    };
    Ok((layers, entries))
}

/// A header's `key:=value` entries, in order.
type Entries = Vec<(String, String)>;

/// The header's fields, its `key:=value` entries, and the offset of the first byte after the
/// blank line ending it (the file's length when it has none).
type Fields = (Vec<Field>, Entries, usize);

fn fields(path: &Path, bytes: &[u8]) -> Result<Fields, VolumeError> {
    if !bytes.starts_with(b"NRRD") {
        return Err(VolumeError::invalid(
            path,
            "not a NRRD file (it does not start with 'NRRD')",
        ));
    }
    let mut fields = Vec::new();
    let mut entries = Vec::new();
    let mut data = bytes.len();
    for (line, raw, end) in header_lines(bytes) {
        let text = std::str::from_utf8(raw)
            .map_err(|_| VolumeError::header(path, line, "not a NRRD header line (not text)"))?
            .trim_end_matches(['\n', '\r']);
        if text.trim().is_empty() {
            data = end;
            break;
        }
        if line == 1 || text.starts_with('#') {
            continue;
        }
        if let Some((key, value)) = text.split_once(":=") {
            entries.push((key.to_string(), value.to_string()));
            continue;
        }
        let Some((key, value)) = text.split_once(": ") else {
            return Err(VolumeError::header(
                path,
                line,
                format!(
                    "expected 'field: value', found '{}'",
                    text.chars().take(40).collect::<String>()
                ),
            ));
        };
        let key = key.trim().to_ascii_lowercase();
        if let Some(first) = fields.iter().find(|f: &&Field| same_key(&f.key, &key)) {
            return Err(VolumeError::header(
                path,
                line,
                format!(
                    "'{key}' is given a second time (as '{}' on line {}); which one holds?",
                    first.key, first.line
                ),
            ));
        }
        fields.push(Field {
            key,
            value: value.trim().to_string(),
            line,
        });
    }
    Ok((fields, entries, data))
}

/// The names NRRD readers take for one field (lower case).
const LINE_SKIP: &[&str] = &["line skip", "lineskip"];
const BYTE_SKIP: &[&str] = &["byte skip", "byteskip"];
const DATA_FILE: &[&str] = &["data file", "datafile"];
const SYNONYMS: [&[&str]; 6] = [
    LINE_SKIP,
    BYTE_SKIP,
    DATA_FILE,
    &["centers", "centerings"],
    &["old min", "oldmin"],
    &["old max", "oldmax"],
];

/// Whether keys `a` and `b` (lower case) name one field: equal, or synonyms.
fn same_key(a: &str, b: &str) -> bool {
    let group = |k: &str| SYNONYMS.iter().position(|names| names.contains(&k));
    a == b || group(a).is_some_and(|g| group(b) == Some(g))
}

/// The field named any of `keys` (lower case).
fn find<'a>(fields: &'a [Field], keys: &[&str]) -> Option<&'a Field> {
    fields.iter().find(|f| keys.contains(&f.key.as_str()))
}

fn scalar_type(name: &str) -> Option<ScalarType> {
    Some(match name {
        "signed char" | "int8" | "int8_t" => ScalarType::I8,
        "uchar" | "unsigned char" | "uint8" | "uint8_t" => ScalarType::U8,
        "short" | "short int" | "signed short" | "signed short int" | "int16" | "int16_t" => {
            ScalarType::I16
        }
        "ushort" | "unsigned short" | "unsigned short int" | "uint16" | "uint16_t" => {
            ScalarType::U16
        }
        "int" | "signed int" | "int32" | "int32_t" => ScalarType::I32,
        "uint" | "unsigned int" | "uint32" | "uint32_t" => ScalarType::U32,
        "longlong"
        | "long long"
        | "long long int"
        | "signed long long"
        | "signed long long int"
        | "int64"
        | "int64_t" => ScalarType::I64,
        "ulonglong" | "unsigned long long" | "unsigned long long int" | "uint64" | "uint64_t" => {
            ScalarType::U64
        }
        "float" => ScalarType::F32,
        "double" => ScalarType::F64,
        _ => return None,
    })
}

/// The vectors `(x,y,z)` of a `space directions` or `space origin` value.
fn vectors(value: &str) -> Result<Vec<DVec3>, String> {
    let mut rest = value.trim();
    let mut out = Vec::new();
    while !rest.is_empty() {
        if rest.starts_with("none") {
            return Err("an axis is 'none'; every axis must be spatial".into());
        }
        let Some(inner) = rest.strip_prefix('(') else {
            return Err(format!("expected '(x,y,z)', found '{rest}'"));
        };
        let Some((inner, after)) = inner.split_once(')') else {
            return Err("a vector has no closing ')'".into());
        };
        let numbers = inner
            .split(',')
            .map(|n| parse_number(n.trim()))
            .collect::<Result<Vec<_>, _>>()?;
        if numbers.len() != 3 {
            return Err(format!(
                "a vector has {} components but the space has 3",
                numbers.len()
            ));
        }
        out.push(DVec3::from_slice(&numbers));
        rest = after.trim_start();
    }
    Ok(out)
}

fn header(path: &Path, fields: &[Field]) -> Result<Header, VolumeError> {
    let at = |f: &Field, m: String| VolumeError::header(path, f.line, format!("{}: {m}", f.key));
    let required = |key: &str| {
        find(fields, &[key])
            .ok_or_else(|| VolumeError::invalid(path, format!("the header has no '{key}' field")))
    };
    let dimension = required("dimension")?;
    let four_d = match dimension.value.as_str() {
        "3" => false,
        "4" => true,
        other => {
            return Err(at(
                dimension,
                format!("is {other}; only 3-D volumes and 4-D segmentations are read"),
            ));
        }
    };
    let sizes = required("sizes")?;
    let mut words: Vec<&str> = sizes.value.split_whitespace().collect();
    if words.len() != 3 + usize::from(four_d) {
        return Err(at(
            sizes,
            format!(
                "has {} numbers but dimension is {}",
                words.len(),
                dimension.value
            ),
        ));
    }
    let layers = if four_d {
        let word = words.remove(0);
        match word.parse::<usize>() {
            Ok(n) if (1..=crate::volume::labels::MAX_LABELS).contains(&n) => n,
            _ => {
                return Err(at(
                    sizes,
                    format!(
                        "'{word}' layers: a 4-D segmentation has 1 to {}",
                        crate::volume::labels::MAX_LABELS
                    ),
                ));
            }
        }
    } else {
        1
    };
    let mut dims = [0u64; 3];
    for (d, word) in dims.iter_mut().zip(&words) {
        *d = word
            .parse()
            .map_err(|_| at(sizes, format!("'{word}' is not a positive integer")))?;
    }
    voxel_count([dims[0] * layers as u64, dims[1], dims[2]]).map_err(|m| at(sizes, m))?;

    let type_field = required("type")?;
    let ty = scalar_type(&type_field.value)
        .ok_or_else(|| at(type_field, format!("unknown type '{}'", type_field.value)))?;
    let encoding = required("encoding")?;
    let gzip = match encoding.value.as_str() {
        "raw" => false,
        "gzip" | "gz" => true,
        "ascii" | "text" | "txt" | "hex" | "bzip2" | "bz2" => {
            return Err(at(
                encoding,
                format!("'{}' is not read; only raw and gzip are", encoding.value),
            ));
        }
        other => return Err(at(encoding, format!("unknown encoding '{other}'"))),
    };
    let big_endian = match find(fields, &["endian"]) {
        Some(f) if f.value == "big" => true,
        Some(f) if f.value == "little" => false,
        Some(f) => return Err(at(f, format!("is '{}', not little or big", f.value))),
        None if ty.size() == 1 => false,
        None => {
            return Err(VolumeError::invalid(
                path,
                format!(
                    "the header has no 'endian' field, needed for {} data",
                    ty.name()
                ),
            ));
        }
    };

    let frame = match (find(fields, &["space"]), find(fields, &["space dimension"])) {
        (Some(f), _) => match f.value.as_str() {
            "left-posterior-superior" | "LPS" | "3D-right-handed" => DMat3::IDENTITY,
            "right-anterior-superior" | "RAS" => RAS_TO_LPS,
            "left-anterior-superior" | "LAS" => DMat3::from_diagonal(DVec3::new(1.0, -1.0, 1.0)),
            other => return Err(at(f, format!("space '{other}' is not read"))),
        },
        (None, Some(f)) if f.value == "3" => DMat3::IDENTITY,
        (None, Some(f)) => return Err(at(f, format!("is {}; only 3 is read", f.value))),
        (None, None) => DMat3::IDENTITY,
    };
    let origin = match find(fields, &["space origin"]) {
        Some(f) => match vectors(&f.value).map_err(|m| at(f, m))?[..] {
            [o] => frame * o,
            _ => return Err(at(f, "must be one vector".into())),
        },
        None => DVec3::ZERO,
    };
    let axes = match (
        find(fields, &["space directions"]),
        find(fields, &["spacings"]),
    ) {
        (Some(f), _) => match vectors(spatial(&f.value, four_d)).map_err(|m| at(f, m))?[..] {
            [i, j, k] => frame * DMat3::from_cols(i, j, k),
            ref v => {
                return Err(at(f, format!("has {} vectors but dimension is 3", v.len())));
            }
        },
        (None, Some(f)) => {
            let s = f
                .value
                .split_whitespace()
                .map(parse_number)
                .collect::<Result<Vec<_>, _>>()
                .map_err(|m| at(f, m))?;
            if s.len() != 3 {
                return Err(at(f, format!("has {} numbers but dimension is 3", s.len())));
            }
            if s.iter().any(|&v| v <= 0.0) {
                return Err(at(f, "must be positive".into()));
            }
            DMat3::from_diagonal(DVec3::from_slice(&s))
        }
        (None, None) => DMat3::IDENTITY,
    };

    let line_skip = match find(fields, LINE_SKIP) {
        Some(f) => f
            .value
            .parse()
            .map_err(|_| at(f, format!("'{}' is not a count of lines", f.value)))?,
        None => 0,
    };
    let byte_skip = match find(fields, BYTE_SKIP) {
        Some(f) => match f.value.parse::<i64>() {
            Ok(-1) if gzip => return Err(at(f, "-1 is only for raw data".into())),
            Ok(n) if n >= -1 => n,
            _ => {
                return Err(at(
                    f,
                    format!("'{}' is not -1 or a count of bytes", f.value),
                ));
            }
        },
        None => 0,
    };
    let data_file = match find(fields, DATA_FILE) {
        Some(f) if f.value.starts_with("LIST") || f.value.split_whitespace().count() > 1 => {
            return Err(at(
                f,
                "names several files; only one data file is read".into(),
            ));
        }
        Some(f) => {
            let folder = path.parent().unwrap_or(Path::new(""));
            Some((folder.join(&f.value), f.line))
        }
        None => None,
    };
    Ok(Header {
        dims: dims.map(|d| d as usize),
        layers,
        ty,
        gzip,
        big_endian,
        axes,
        origin,
        line_skip,
        byte_skip,
        data_file,
    })
}

/// The voxels of `bytes`, the data as stored (after the header, or a whole data file).
fn voxels(bytes: &[u8], h: &Header) -> Result<Vec<f32>, String> {
    let mut bytes = bytes;
    for _ in 0..h.line_skip {
        let Some(n) = bytes.iter().position(|&b| b == b'\n') else {
            return Err(format!(
                "line skip is {} but the data has fewer lines",
                h.line_skip
            ));
        };
        bytes = &bytes[n + 1..];
    }
    let stored = [h.layers * h.dims[0], h.dims[1], h.dims[2]];
    let needed = stored.iter().product::<usize>() * h.ty.size();
    let skip = usize::try_from(h.byte_skip).ok();
    if h.gzip {
        let skip = skip.unwrap_or_default();
        let mut decoder = MultiGzDecoder::new(bytes);
        let raw = decompress(&mut decoder, skip.saturating_add(needed), bytes.len())?;
        check_stream_end(&mut decoder)?;
        let raw = raw.get(skip..).unwrap_or_default();
        return decode_voxels(raw, stored, h.ty, h.big_endian)
            .map_err(|m| format!("decompressed, {m}"));
    }
    let data = match skip {
        Some(skip) => bytes
            .get(skip..)
            .ok_or_else(|| format!("byte skip is {skip} but the data is {} bytes", bytes.len()))?,
        None => &bytes[bytes.len().saturating_sub(needed)..],
    };
    decode_voxels(data, stored, h.ty, h.big_endian)
}

/// A 4-D file's `space directions` without the leading `none` of its layer axis.
fn spatial(value: &str, four_d: bool) -> &str {
    match value.trim_start().strip_prefix("none") {
        Some(rest) if four_d => rest,
        _ => value,
    }
}

/// Writes `volume` to `path` as a NRRD of float32, gzip-encoded, in LPS (`space:
/// left-posterior-superior`, each `space directions` vector a direction's column times its
/// spacing), numbers in Rust's shortest round-trip form, atomically; refused before anything
/// is written as [`super::write_metaimage`] refuses.
pub fn write_nrrd(volume: &Volume, path: &Path) -> Result<(), VolumeError> {
    check_writable(volume, path)?;
    let io = |cause| VolumeError::Io {
        path: path.to_path_buf(),
        action: "write",
        cause,
    };
    let vector = |v: DVec3| format!("({:?},{:?},{:?})", v.x, v.y, v.z);
    let directions: Vec<String> = (0..3)
        .map(|c| vector(volume.direction.col(c) * volume.spacing[c]))
        .collect();
    let [nx, ny, nz] = volume.dims;
    let header = format!(
        "NRRD0004\n\
         type: float\n\
         dimension: 3\n\
         space: left-posterior-superior\n\
         sizes: {nx} {ny} {nz}\n\
         space directions: {}\n\
         kinds: domain domain domain\n\
         endian: little\n\
         encoding: gzip\n\
         space origin: {}\n\n",
        directions.join(" "),
        vector(volume.origin),
    );
    let mut bytes = header.into_bytes();
    bytes.extend(gzip(&little_endian(volume)).map_err(io)?);
    crate::io::files::write_atomically(path, &bytes).map_err(io)
}

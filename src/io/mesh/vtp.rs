//! VTK XML PolyData (`.vtp`) reader: points, polygons (as triangles), triangle strips (as
//! triangles), polylines and named point-data arrays, from ASCII, inline base64 binary (raw
//! or zlib-compressed, UInt32 or UInt64 headers, either byte order) and appended data (raw or
//! base64). This is what vmtk writes its centrelines and surfaces as.
//!
//! **Why hand-written.** The `vtkio` crate's last stable release (0.6.3, 2021) does not read
//! compressed inline `DataArray`s: that came with its 0.7 release candidates (PR #24, which
//! also fixed its decompression and made UInt32 the default header type), not yet released;
//! raw appended data fails (issue #27, open); it builds on an older quick-xml (moving on is
//! listed as to do) and pulls the lz4 and xz2 C libraries in by default. A polyline file of
//! 409 points needs none of that. The format itself is small (the VTK file formats
//! documentation, "XML file formats"):
//!
//! - `format="ascii"`: numbers separated by white space;
//! - `format="binary"`: base64 of a header and the data. Uncompressed, the header is one
//!   integer of type `header_type` (UInt32 unless stated), the data's byte count. With
//!   `compressor="vtkZLibDataCompressor"` it is `[nblocks, blocksize, lastblocksize,
//!   csize_1 .. csize_n]` (lastblocksize 0 meaning a full block), followed by the n blocks,
//!   each zlib-compressed. VTK base64-encodes the header and the data separately (each with
//!   its own padding), other writers encode them as one stream; decoding each padded run
//!   separately and concatenating the bytes reads both;
//! - `format="appended"`: the same header-and-data bytes, at the array's `offset` into the
//!   `AppendedData` section after its `_`: raw bytes (offsets in bytes, which makes the file
//!   invalid XML, so the section is cut off before the XML is parsed) or base64 (offsets in
//!   characters).
//!
//! Types Int8 .. Int64, UInt8 .. UInt64, Float32, Float64 are read, into f64 (exact for
//! every index a file of any realistic size holds). Several `Piece`s are concatenated. No
//! file makes this panic: sizes, counts, offsets and indices are all checked against what
//! is there, and reported with the file, the array and what is wrong.

use std::io::Read;
use std::path::Path;

use base64::Engine;
use base64::engine::DecodePaddingMode;
use base64::engine::general_purpose::{GeneralPurpose, GeneralPurposeConfig};
use glam::DVec3;
use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};

use super::MeshError;
use crate::geometry::TriangleMesh;

/// A point-data array: `components` values per point, point-major.
#[derive(Clone, Debug, PartialEq)]
pub struct PointArray {
    pub name: String,
    pub components: usize,
    pub values: Vec<f64>,
}

/// The geometry and point data of a `.vtp` file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolyData {
    pub points: Vec<DVec3>,
    /// Polygons split into fans (0, i, i + 1) and strips into their triangles, each in the
    /// file's orientation.
    pub triangles: Vec<[u32; 3]>,
    /// Polylines, as point indices in order.
    pub lines: Vec<Vec<u32>>,
    /// Point-data arrays of numeric types; arrays of other types (strings) are skipped.
    pub point_data: Vec<PointArray>,
}

impl PolyData {
    /// The point-data array called `name`.
    pub fn point_array(&self, name: &str) -> Option<&PointArray> {
        self.point_data.iter().find(|a| a.name == name)
    }

    /// The polygons as a mesh of all the points (no normals).
    pub fn surface(&self) -> TriangleMesh {
        TriangleMesh {
            vertices: self.points.clone(),
            triangles: self.triangles.clone(),
            normals: Vec::new(),
        }
    }
}

/// Reads a `.vtp` file.
pub fn read_vtp(path: &Path) -> Result<PolyData, MeshError> {
    let bytes = crate::io::files::read_input(path, 4).map_err(|e| MeshError::io(path, e))?;
    parse_vtp(&bytes, path)
}

/// Parses the bytes of a `.vtp` file; `path` names them in errors.
pub fn parse_vtp(bytes: &[u8], path: &Path) -> Result<PolyData, MeshError> {
    read_poly_data(bytes).map_err(|message| MeshError::format(path, message))
}

/// An XML element with its attributes, text and children.
#[derive(Debug, Default)]
struct Element {
    name: String,
    attributes: Vec<(String, String)>,
    text: String,
    children: Vec<Element>,
}

impl Element {
    fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    fn child(&self, name: &str) -> Option<&Element> {
        self.children.iter().find(|c| c.name == name)
    }

    /// The attribute `key` as a count; `default` when absent.
    fn count(&self, key: &str, default: usize) -> Result<usize, String> {
        match self.attribute(key) {
            None => Ok(default),
            Some(v) => v
                .trim()
                .parse()
                .map_err(|_| format!("<{}> {key}=\"{v}\" is not a count", self.name)),
        }
    }
}

fn element(start: &BytesStart) -> Result<Element, String> {
    let name = String::from_utf8_lossy(start.name().as_ref()).into_owned();
    let mut attributes = Vec::new();
    for a in start.attributes() {
        let a = a.map_err(|e| format!("<{name}>: bad attribute: {e}"))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| format!("<{name}> {key}: {e}"))?
            .into_owned();
        attributes.push((key, value));
    }
    Ok(Element {
        name,
        attributes,
        ..Element::default()
    })
}

/// The root element of an XML document.
fn parse_xml(text: &str) -> Result<Element, String> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut stack: Vec<Element> = Vec::new();
    let mut root = None;
    loop {
        let event = reader.read_event().map_err(|e| {
            format!(
                "not well-formed XML near byte {}: {e}",
                reader.error_position()
            )
        })?;
        let done = match event {
            Event::Start(s) => {
                stack.push(element(&s)?);
                None
            }
            Event::Empty(s) => Some(element(&s)?),
            Event::End(_) => stack.pop(),
            Event::Text(t) => {
                if let Some(top) = stack.last_mut() {
                    let text = t.decode().map_err(|e| format!("bad text: {e}"))?;
                    top.text.push_str(&text);
                }
                None
            }
            Event::CData(t) => {
                if let Some(top) = stack.last_mut() {
                    let text = t.decode().map_err(|e| format!("bad CDATA: {e}"))?;
                    top.text.push_str(&text);
                }
                None
            }
            Event::Eof => break,
            _ => None,
        };
        if let Some(e) = done {
            match stack.last_mut() {
                Some(parent) => parent.children.push(e),
                None if root.is_none() => root = Some(e),
                None => return Err("more than one root element".into()),
            }
        }
    }
    if let Some(open) = stack.last() {
        return Err(format!("the file ends inside <{}>", open.name));
    }
    root.ok_or_else(|| "no XML element".to_string())
}

/// The appended-data section: where it is and how it is encoded.
enum Appended<'a> {
    None,
    Raw(&'a [u8]),
    Base64(&'a str),
}

/// Splits off the `AppendedData` section: the XML before it (closed again) and its data.
fn split_appended(bytes: &[u8]) -> Result<(String, Appended<'_>), String> {
    let utf8 = |b: &[u8]| {
        std::str::from_utf8(b)
            .map(str::to_string)
            .map_err(|e| format!("the XML is not UTF-8 (byte {})", e.valid_up_to()))
    };
    let Some(start) = find(bytes, b"<AppendedData") else {
        return Ok((utf8(bytes)?, Appended::None));
    };
    let tag_end = find(&bytes[start..], b">")
        .map(|i| start + i)
        .ok_or("<AppendedData is not closed")?;
    let tag = utf8(&bytes[start..=tag_end])?;
    let encoding = match parse_xml(&format!("{tag}</AppendedData>"))?.attribute("encoding") {
        Some("raw") => "raw",
        Some("base64") => "base64",
        other => {
            return Err(format!(
                "<AppendedData encoding=\"{}\"> is neither raw nor base64",
                other.unwrap_or("")
            ));
        }
    };
    let underscore = bytes[tag_end + 1..]
        .iter()
        .position(|&b| b == b'_')
        .map(|i| tag_end + 2 + i)
        .ok_or("<AppendedData> has no '_' before its data")?;
    let end = rfind(&bytes[underscore..], b"</AppendedData>")
        .map(|i| underscore + i)
        .ok_or("<AppendedData> is not closed")?;
    let data = &bytes[underscore..end];
    let xml = format!("{}</VTKFile>", utf8(&bytes[..start])?);
    let appended = if encoding == "raw" {
        Appended::Raw(data)
    } else {
        Appended::Base64(
            std::str::from_utf8(data)
                .map_err(|_| "base64 appended data that is not text".to_string())?,
        )
    };
    Ok((xml, appended))
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

fn rfind(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).rposition(|w| w == needle)
}

/// How binary data is laid out, from the `VTKFile` element.
struct Layout<'a> {
    /// Bytes of a header integer: 4 (UInt32) or 8 (UInt64).
    header: usize,
    big_endian: bool,
    zlib: bool,
    appended: Appended<'a>,
    /// Every appended array's offset, sorted: a base64 array runs to the next one.
    offsets: Vec<usize>,
}

fn read_poly_data(bytes: &[u8]) -> Result<PolyData, String> {
    let (xml, appended) = split_appended(bytes)?;
    let root = parse_xml(&xml)?;
    if root.name != "VTKFile" {
        return Err(format!(
            "the root element is <{}>, not <VTKFile>",
            root.name
        ));
    }
    if let Some(t) = root.attribute("type").filter(|&t| t != "PolyData") {
        return Err(format!(
            "a VTK {t} file, not PolyData (this reader reads .vtp)"
        ));
    }
    let header = match root.attribute("header_type").unwrap_or("UInt32") {
        "UInt32" => 4,
        "UInt64" => 8,
        other => {
            return Err(format!(
                "header_type=\"{other}\" is neither UInt32 nor UInt64"
            ));
        }
    };
    let big_endian = match root.attribute("byte_order").unwrap_or("LittleEndian") {
        "LittleEndian" => false,
        "BigEndian" => true,
        other => {
            return Err(format!(
                "byte_order=\"{other}\" is neither LittleEndian nor BigEndian"
            ));
        }
    };
    let zlib = match root.attribute("compressor") {
        None | Some("") => false,
        Some("vtkZLibDataCompressor") => true,
        Some(other) => {
            return Err(format!(
                "compressor=\"{other}\" is not supported (only vtkZLibDataCompressor)"
            ));
        }
    };
    let poly = root.child("PolyData").ok_or("no <PolyData> in <VTKFile>")?;
    let mut offsets = Vec::new();
    collect_offsets(poly, &mut offsets)?;
    offsets.sort_unstable();
    offsets.dedup();
    let layout = Layout {
        header,
        big_endian,
        zlib,
        appended,
        offsets,
    };
    let mut out = PolyData::default();
    for (p, piece) in poly.children_named("Piece").enumerate() {
        let arrays = read_piece(piece, &layout, &mut out).map_err(|e| format!("Piece {p}: {e}"))?;
        if p == 0 {
            out.point_data = arrays;
        } else {
            // Keep the arrays every piece has.
            out.point_data.retain_mut(|a| {
                arrays
                    .iter()
                    .find(|b| b.name == a.name && b.components == a.components)
                    .map(|b| a.values.extend_from_slice(&b.values))
                    .is_some()
            });
        }
    }
    Ok(out)
}

fn collect_offsets(e: &Element, offsets: &mut Vec<usize>) -> Result<(), String> {
    if e.name == "DataArray" && e.attribute("format") == Some("appended") {
        offsets.push(e.count("offset", 0)?);
    }
    e.children
        .iter()
        .try_for_each(|c| collect_offsets(c, offsets))
}

/// Adds a piece's points and cells to `out`; returns its point-data arrays.
fn read_piece(
    piece: &Element,
    layout: &Layout,
    out: &mut PolyData,
) -> Result<Vec<PointArray>, String> {
    let n_points = piece.count("NumberOfPoints", 0)?;
    let first = out.points.len();
    let base = u32::try_from(first).map_err(|_| "more points than u32 indices")?;
    if n_points > 0 {
        let array = piece
            .child("Points")
            .and_then(|p| p.child("DataArray"))
            .ok_or("NumberOfPoints > 0 but no <Points><DataArray>")?;
        if array.count("NumberOfComponents", 1)? != 3 {
            return Err("the points' DataArray does not have 3 components".into());
        }
        let values = read_array(array, layout, Some(3 * n_points))?;
        for p in values.chunks_exact(3) {
            let p = DVec3::new(p[0], p[1], p[2]);
            if !p.is_finite() {
                return Err(format!(
                    "point {} has a non-finite coordinate",
                    out.points.len() - first
                ));
            }
            out.points.push(p);
        }
    }
    let cells = |kind: &str, count_key: &str| -> Result<Vec<Vec<u32>>, String> {
        let count = piece.count(count_key, 0)?;
        read_cells(piece.child(kind), count, n_points, base, layout)
            .map_err(|e| format!("<{kind}>: {e}"))
    };
    for (i, polygon) in cells("Polys", "NumberOfPolys")?.into_iter().enumerate() {
        if polygon.len() < 3 {
            return Err(format!("polygon {i} has {} points", polygon.len()));
        }
        out.triangles
            .extend((1..polygon.len() - 1).map(|k| [polygon[0], polygon[k], polygon[k + 1]]));
    }
    for (i, strip) in cells("Strips", "NumberOfStrips")?.into_iter().enumerate() {
        if strip.len() < 3 {
            return Err(format!("strip {i} has {} points", strip.len()));
        }
        out.triangles
            .extend(strip.windows(3).enumerate().map(|(k, w)| {
                if k % 2 == 0 {
                    [w[0], w[1], w[2]]
                } else {
                    [w[1], w[0], w[2]]
                }
            }));
    }
    out.lines.extend(cells("Lines", "NumberOfLines")?);
    read_point_data(piece, layout, n_points)
}

fn read_point_data(
    piece: &Element,
    layout: &Layout,
    n_points: usize,
) -> Result<Vec<PointArray>, String> {
    let Some(data) = piece.child("PointData") else {
        return Ok(Vec::new());
    };
    let mut arrays = Vec::new();
    for array in data.children_named("DataArray") {
        let name = array.attribute("Name").unwrap_or("").to_string();
        if scalar_type(array.attribute("type").unwrap_or("")).is_none() {
            continue;
        }
        let components = array.count("NumberOfComponents", 1)?;
        if components == 0 {
            return Err(format!("point array \"{name}\" has 0 components"));
        }
        let expected = n_points
            .checked_mul(components)
            .ok_or_else(|| format!("point array \"{name}\": too many values"))?;
        let values = read_array(array, layout, Some(expected))
            .map_err(|e| format!("point array \"{name}\": {e}"))?;
        arrays.push(PointArray {
            name,
            components,
            values,
        });
    }
    Ok(arrays)
}

/// Cells from `connectivity` and `offsets` (the end of each cell in the connectivity),
/// indices checked against the piece's points and shifted by `base`.
fn read_cells(
    element: Option<&Element>,
    count: usize,
    n_points: usize,
    base: u32,
    layout: &Layout,
) -> Result<Vec<Vec<u32>>, String> {
    if count == 0 {
        return Ok(Vec::new());
    }
    let element = element.ok_or(format!("{count} cells announced but none given"))?;
    let named = |name: &str| {
        element
            .children_named("DataArray")
            .find(|a| a.attribute("Name") == Some(name))
            .ok_or(format!("no \"{name}\" DataArray"))
    };
    let offsets =
        read_array(named("offsets")?, layout, Some(count)).map_err(|e| format!("offsets: {e}"))?;
    let connectivity = read_array(named("connectivity")?, layout, None)
        .map_err(|e| format!("connectivity: {e}"))?;
    let mut cells = Vec::with_capacity(count);
    let mut start = 0usize;
    for (i, &end) in offsets.iter().enumerate() {
        let end_index = as_index(end)
            .filter(|&e| e >= start && e <= connectivity.len())
            .ok_or(format!(
                "offset {i} ({end}) is not between the previous one ({start}) and the \
                 connectivity's length ({})",
                connectivity.len()
            ))?;
        let cell = connectivity[start..end_index]
            .iter()
            .map(|&v| {
                as_index(v)
                    .filter(|&p| p < n_points)
                    .and_then(|p| u32::try_from(p).ok())
                    .and_then(|p| p.checked_add(base))
                    .ok_or(format!(
                        "cell {i} refers to point {v}, the piece has {n_points}"
                    ))
            })
            .collect::<Result<Vec<u32>, String>>()?;
        cells.push(cell);
        start = end_index;
    }
    Ok(cells)
}

/// `v` as an index when it is a non-negative integer.
fn as_index(v: f64) -> Option<usize> {
    (v >= 0.0 && v.fract() == 0.0 && v < 2f64.powi(53)).then_some(v as usize)
}

/// The kinds of numbers a DataArray holds.
#[derive(Clone, Copy)]
enum Scalar {
    Int(usize),
    UInt(usize),
    Float(usize),
}

impl Scalar {
    fn size(self) -> usize {
        match self {
            Scalar::Int(s) | Scalar::UInt(s) | Scalar::Float(s) => s,
        }
    }

    /// One value from its bytes, little-endian.
    fn value(self, le: &[u8]) -> f64 {
        let mut b = [0u8; 8];
        b[..le.len()].copy_from_slice(le);
        let negative = le.last().is_some_and(|&top| top & 0x80 != 0);
        match self {
            Scalar::Float(4) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            Scalar::Float(_) => f64::from_le_bytes(b),
            Scalar::UInt(_) => u64::from_le_bytes(b) as f64,
            Scalar::Int(s) => {
                if negative {
                    b[s..].fill(0xff);
                }
                i64::from_le_bytes(b) as f64
            }
        }
    }
}

fn scalar_type(name: &str) -> Option<Scalar> {
    Some(match name {
        "Int8" | "Char" => Scalar::Int(1),
        "Int16" => Scalar::Int(2),
        "Int32" => Scalar::Int(4),
        "Int64" => Scalar::Int(8),
        "UInt8" | "UnsignedChar" => Scalar::UInt(1),
        "UInt16" => Scalar::UInt(2),
        "UInt32" => Scalar::UInt(4),
        "UInt64" => Scalar::UInt(8),
        "Float32" => Scalar::Float(4),
        "Float64" => Scalar::Float(8),
        _ => return None,
    })
}

/// A DataArray's values, in any format, checked against `expected` values when known.
fn read_array(
    array: &Element,
    layout: &Layout,
    expected: Option<usize>,
) -> Result<Vec<f64>, String> {
    let type_name = array.attribute("type").unwrap_or("");
    let scalar =
        scalar_type(type_name).ok_or(format!("DataArray type=\"{type_name}\" is not numeric"))?;
    let format = array.attribute("format").unwrap_or("ascii");
    let values = match format {
        "ascii" => array
            .text
            .split_ascii_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| format!("\"{t}\" is not a number"))
            })
            .collect::<Result<Vec<f64>, String>>()?,
        "binary" => {
            let bytes = decode_base64(&array.text)?;
            numbers(&payload(&bytes, layout)?, scalar, layout.big_endian)?
        }
        "appended" => {
            let offset = array.count("offset", 0)?;
            let bytes = match layout.appended {
                Appended::None => return Err("appended data but no <AppendedData>".into()),
                Appended::Raw(data) => {
                    let at = data.get(offset..).ok_or(format!(
                        "offset {offset} is past the appended data ({} bytes)",
                        data.len()
                    ))?;
                    payload(at, layout)?
                }
                Appended::Base64(text) => {
                    let next = layout
                        .offsets
                        .iter()
                        .copied()
                        .find(|&o| o > offset)
                        .unwrap_or(text.len());
                    let section = text.get(offset..next.min(text.len())).ok_or(format!(
                        "offset {offset} is past the appended data ({} characters)",
                        text.len()
                    ))?;
                    payload(&decode_base64(section)?, layout)?
                }
            };
            numbers(&bytes, scalar, layout.big_endian)?
        }
        other => {
            return Err(format!(
                "format=\"{other}\" is not ascii, binary or appended"
            ));
        }
    };
    match expected {
        Some(n) if values.len() != n => {
            Err(format!("{} values where {n} were expected", values.len()))
        }
        _ => Ok(values),
    }
}

const BASE64: GeneralPurpose = GeneralPurpose::new(
    &base64::alphabet::STANDARD,
    GeneralPurposeConfig::new().with_decode_padding_mode(DecodePaddingMode::Indifferent),
);

/// Base64 that may be several encodings one after the other (VTK encodes a header and its
/// data separately): each run up to and including its padding is decoded on its own.
fn decode_base64(text: &str) -> Result<Vec<u8>, String> {
    let clean: Vec<u8> = text.bytes().filter(|b| !b.is_ascii_whitespace()).collect();
    let mut out = Vec::with_capacity(clean.len() / 4 * 3);
    let mut start = 0;
    while start < clean.len() {
        let mut end = start;
        while end < clean.len() && clean[end] != b'=' {
            end += 1;
        }
        while end < clean.len() && clean[end] == b'=' {
            end += 1;
        }
        BASE64
            .decode_vec(&clean[start..end], &mut out)
            .map_err(|e| format!("bad base64 at character {start}: {e}"))?;
        start = end;
    }
    Ok(out)
}

/// A header integer at `at` (in header integers).
fn header_word(bytes: &[u8], at: usize, layout: &Layout) -> Result<usize, String> {
    let size = layout.header;
    let word = bytes
        .get(at * size..(at + 1) * size)
        .ok_or("the data ends inside its header")?;
    let mut b = [0u8; 8];
    b[..size].copy_from_slice(word);
    if layout.big_endian {
        b[..size].reverse();
    }
    usize::try_from(u64::from_le_bytes(b)).map_err(|_| "a header size too large".to_string())
}

/// The data bytes after the header: the byte count and that many bytes, or the zlib blocks
/// decompressed. Trailing bytes are ignored (in raw appended data, the next array's).
fn payload(bytes: &[u8], layout: &Layout) -> Result<Vec<u8>, String> {
    if !layout.zlib {
        let size = header_word(bytes, 0, layout)?;
        return bytes
            .get(layout.header..)
            .and_then(|rest| rest.get(..size))
            .map(<[u8]>::to_vec)
            .ok_or(format!(
                "the header announces {size} bytes, {} follow",
                bytes.len().saturating_sub(layout.header)
            ));
    }
    let blocks = header_word(bytes, 0, layout)?;
    let block_size = header_word(bytes, 1, layout)?;
    let last_size = header_word(bytes, 2, layout)?;
    let header_bytes = blocks
        .checked_add(3)
        .and_then(|w| w.checked_mul(layout.header))
        .filter(|&h| h <= bytes.len())
        .ok_or(format!(
            "a compressed header of {blocks} blocks is longer than the data"
        ))?;
    // What the blocks inflate to, by their header, checked before any is inflated: against
    // what their compressed bytes can hold and against the memory budget.
    let total = (blocks as u64)
        .saturating_sub(1)
        .saturating_mul(block_size as u64)
        .saturating_add(if last_size != 0 {
            last_size
        } else {
            block_size
        } as u64);
    let compressed = (bytes.len() - header_bytes) as u64;
    let most = compressed
        .saturating_mul(crate::budget::MAX_INFLATION)
        .saturating_add(1024);
    if blocks > 0 && total > most {
        return Err(format!(
            "the header says its blocks inflate to {}, but {} of compressed data inflate to at \
             most {}",
            crate::budget::size(total),
            crate::budget::size(compressed),
            crate::budget::size(most)
        ));
    }
    crate::budget::ensure("the decompressed array", total).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    let mut at = header_bytes;
    for b in 0..blocks {
        let compressed = header_word(bytes, 3 + b, layout)?;
        let block = at
            .checked_add(compressed)
            .and_then(|end| bytes.get(at..end))
            .ok_or(format!("compressed block {b} runs past the data"))?;
        let size = if b + 1 == blocks && last_size != 0 {
            last_size
        } else {
            block_size
        };
        let before = out.len();
        flate2::read::ZlibDecoder::new(block)
            .take(size as u64 + 1)
            .read_to_end(&mut out)
            .map_err(|e| format!("compressed block {b}: {e}"))?;
        if out.len() - before != size {
            return Err(format!(
                "compressed block {b} inflates to {} bytes, its header says {size}",
                out.len() - before
            ));
        }
        at += compressed;
    }
    Ok(out)
}

/// Values of `scalar` from raw bytes in the file's byte order.
fn numbers(bytes: &[u8], scalar: Scalar, big_endian: bool) -> Result<Vec<f64>, String> {
    let size = scalar.size();
    if !bytes.len().is_multiple_of(size) {
        return Err(format!(
            "{} bytes is not a whole number of {size}-byte values",
            bytes.len()
        ));
    }
    Ok(bytes
        .chunks_exact(size)
        .map(|chunk| {
            let mut le = [0u8; 8];
            le[..size].copy_from_slice(chunk);
            if big_endian {
                le[..size].reverse();
            }
            scalar.value(&le[..size])
        })
        .collect())
}

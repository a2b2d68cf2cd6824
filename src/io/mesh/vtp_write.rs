//! VTK XML PolyData (`.vtp`) writer, the counterpart of [`super::vtp`]'s reader: points,
//! triangles (as `Polys`), polylines (as `Lines`) and typed point-data arrays, in one `Piece`.
//!
//! Every `DataArray` is `format="binary"`: base64 of an uncompressed UInt64 byte count and the
//! little-endian values, encoded as one stream (VTK decodes an uncompressed array as one
//! stream; [`super::vtp`] reads it too). Binary keeps every float64 exact and every value,
//! NaN included, representable; no compression keeps the writer free of block bookkeeping.
//! The root element is `<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian"
//! header_type="UInt64">`, as VTK 9 writes it.
//!
//! The frame ([`CoordinateSystem`]) is written twice: an XML comment before the root
//! (`SPACE=LPS`), for people, and a one-value `String` array named `SPACE` in the data set's
//! `FieldData`, which Slicer reads (and removes) when it loads a model, and which VTK and
//! ParaView show as field data.

use std::fmt::Write as _;

use base64::Engine;
use base64::engine::general_purpose::STANDARD;
use glam::DVec3;

use crate::geometry::TriangleMesh;
use crate::io::coordinates::CoordinateSystem;

/// The values of a written array, in the VTK type they are written as.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    Float64(Vec<f64>),
    Float32(Vec<f32>),
    Int64(Vec<i64>),
    Int32(Vec<i32>),
    UInt8(Vec<u8>),
}

impl Values {
    fn len(&self) -> usize {
        match self {
            Values::Float64(v) => v.len(),
            Values::Float32(v) => v.len(),
            Values::Int64(v) => v.len(),
            Values::Int32(v) => v.len(),
            Values::UInt8(v) => v.len(),
        }
    }

    fn type_name(&self) -> &'static str {
        match self {
            Values::Float64(_) => "Float64",
            Values::Float32(_) => "Float32",
            Values::Int64(_) => "Int64",
            Values::Int32(_) => "Int32",
            Values::UInt8(_) => "UInt8",
        }
    }

    fn le_bytes(&self) -> Vec<u8> {
        match self {
            Values::Float64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::Float32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::Int64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::Int32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::UInt8(v) => v.clone(),
        }
    }
}

/// A point-data array to write: `components` values per point, point-major.
#[derive(Clone, Debug, PartialEq)]
pub struct OutArray {
    /// The array's name; plain ASCII without `"`, `<` or `&` (the writer's callers name their
    /// arrays themselves).
    pub name: &'static str,
    pub components: usize,
    pub values: Values,
}

/// What a `.vtp` file is written from. Indices refer to `points`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolyDataOut {
    /// World mm, already in the frame `space`.
    pub points: Vec<DVec3>,
    pub triangles: Vec<[u32; 3]>,
    pub lines: Vec<Vec<u32>>,
    pub point_data: Vec<OutArray>,
    /// The point array that holds unit normals (marked `Normals` on `PointData`), if any.
    pub normals: Option<&'static str>,
    pub space: CoordinateSystem,
}

/// The binary `DataArray` text of `values`: base64 of the UInt64 byte count and the bytes.
fn encoded(values: &Values) -> String {
    let data = values.le_bytes();
    let mut bytes = (data.len() as u64).to_le_bytes().to_vec();
    bytes.extend_from_slice(&data);
    STANDARD.encode(bytes)
}

fn data_array(out: &mut String, name: &str, components: usize, values: &Values) {
    let _ = writeln!(
        out,
        "        <DataArray type=\"{}\" Name=\"{name}\" NumberOfComponents=\"{components}\" \
         format=\"binary\">{}</DataArray>",
        values.type_name(),
        encoded(values)
    );
}

/// Cells as VTK's `connectivity` and `offsets` (the end of each cell in the connectivity),
/// Int64 as VTK 9 writes them.
fn cells<'a>(out: &mut String, kind: &str, cells: impl Iterator<Item = &'a [u32]>) {
    let mut connectivity = Vec::new();
    let mut offsets = Vec::new();
    for cell in cells {
        connectivity.extend(cell.iter().map(|&i| i64::from(i)));
        offsets.push(connectivity.len() as i64);
    }
    let _ = writeln!(out, "      <{kind}>");
    data_array(out, "connectivity", 1, &Values::Int64(connectivity));
    data_array(out, "offsets", 1, &Values::Int64(offsets));
    let _ = writeln!(out, "      </{kind}>");
}

/// The file's bytes (module documentation). Arrays whose value count is not `components`
/// times the points' are a caller's error and are left out rather than written malformed.
pub fn vtp_bytes(poly: &PolyDataOut) -> Vec<u8> {
    let n = poly.points.len();
    let space = poly.space.name();
    let mut out = format!(
        "<?xml version=\"1.0\"?>\n<!-- angioscope, world mm, SPACE={space} -->\n\
         <VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n  <PolyData>\n    <FieldData>\n      \
         <Array type=\"String\" Name=\"SPACE\" NumberOfTuples=\"1\" format=\"binary\">{}</Array>\n\
         \x20   </FieldData>\n",
        encoded(&Values::UInt8(format!("{space}\0").into_bytes()))
    );
    let _ = writeln!(
        out,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"{}\" \
         NumberOfStrips=\"0\" NumberOfPolys=\"{}\">",
        poly.lines.len(),
        poly.triangles.len()
    );
    let normals = poly
        .normals
        .map(|name| format!(" Normals=\"{name}\""))
        .unwrap_or_default();
    let _ = writeln!(out, "      <PointData{normals}>");
    for array in &poly.point_data {
        if array.values.len() == n * array.components {
            data_array(&mut out, array.name, array.components, &array.values);
        }
    }
    out.push_str("      </PointData>\n      <Points>\n");
    let coordinates = poly.points.iter().flat_map(|p| p.to_array()).collect();
    data_array(&mut out, "Points", 3, &Values::Float64(coordinates));
    out.push_str("      </Points>\n");
    cells(&mut out, "Lines", poly.lines.iter().map(Vec::as_slice));
    cells(
        &mut out,
        "Polys",
        poly.triangles.iter().map(<[u32; 3]>::as_slice),
    );
    out.push_str("    </Piece>\n  </PolyData>\n</VTKFile>\n");
    out.into_bytes()
}

/// The mesh, given in LPS, as `.vtp` bytes in the frame `space`: its triangles (those with an
/// index past the vertices left out) and, where it has one per vertex, its unit normals as a
/// Float32 point array `Normals`.
pub fn mesh_vtp_bytes(mesh: &TriangleMesh, space: CoordinateSystem) -> Vec<u8> {
    let mesh = space.mesh_from_lps(mesh);
    let n = mesh.vertices.len();
    let with_normals = mesh.normals.len() == n;
    let point_data = with_normals
        .then(|| OutArray {
            name: "Normals",
            components: 3,
            values: Values::Float32(
                mesh.normals
                    .iter()
                    .flat_map(|v| v.as_vec3().to_array())
                    .collect(),
            ),
        })
        .into_iter()
        .collect();
    vtp_bytes(&PolyDataOut {
        triangles: mesh
            .triangles
            .iter()
            .copied()
            .filter(|t| t.iter().all(|&i| (i as usize) < n))
            .collect(),
        points: mesh.vertices,
        lines: Vec::new(),
        point_data,
        normals: with_normals.then_some("Normals"),
        space,
    })
}

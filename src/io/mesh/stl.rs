//! STL, binary and ASCII, through the `stl_io` crate: reading into an indexed mesh (vertices
//! with bit-identical coordinates merged into one, as `stl_io` indexes them), and writing
//! binary STL with each facet's normal from its triangle.
//!
//! Binary or ASCII is decided by size first: a file of exactly 84 + 50 n bytes, n the count
//! at byte 80, is binary even when its 80-byte header starts with "solid" (many exporters
//! write that), which `stl_io`'s own probe would take for ASCII; the header is blanked before
//! `stl_io` reads it. Otherwise a file starting with "solid" is ASCII, and anything else is a
//! binary STL of the wrong size, refused with both sizes.
//!
//! Written files say their frame in the header, `SPACE=LPS` or `SPACE=RAS`, as Slicer reads
//! it from an STL's header ([`crate::io::coordinates`]).

use std::io::Cursor;
use std::path::Path;

use super::MeshError;
use crate::geometry::mesh::{TriangleMesh, face_normal, first_invalid_triangle};
use crate::io::coordinates::CoordinateSystem;
use crate::io::files::write_atomically;

/// Bytes before the first facet of a binary STL: the header and the facet count.
const BINARY_HEADER: usize = 84;
/// Bytes per facet: normal, three vertices (12 f32) and a u16 attribute count.
const BINARY_FACET: usize = 50;

/// Reads a binary or ASCII STL file.
pub fn read_stl(path: &Path) -> Result<TriangleMesh, MeshError> {
    let bytes = crate::io::files::read_input(path, 4).map_err(|e| MeshError::io(path, e))?;
    parse_stl(&bytes, path)
}

/// Parses the bytes of a binary or ASCII STL; `path` names them in errors.
pub fn parse_stl(bytes: &[u8], path: &Path) -> Result<TriangleMesh, MeshError> {
    let starts_solid = bytes.trim_ascii_start().starts_with(b"solid");
    let binary_size = (bytes.len() >= BINARY_HEADER).then(|| {
        let count = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
        (count, BINARY_HEADER as u64 + BINARY_FACET as u64 * count)
    });
    let mut data = match binary_size {
        Some((_, size)) if size == bytes.len() as u64 => {
            let mut data = bytes.to_vec();
            data[..80].fill(0);
            data
        }
        _ if starts_solid => bytes.trim_ascii_start().to_vec(),
        Some((count, size)) => {
            return Err(MeshError::format(
                path,
                format!(
                    "a binary STL of {count} triangles has {size} bytes, this file has {}",
                    bytes.len()
                ),
            ));
        }
        None => {
            return Err(MeshError::format(
                path,
                format!(
                    "{} bytes is neither an ASCII STL (no \"solid\") nor a binary one (at least \
                     {BINARY_HEADER} bytes)",
                    bytes.len()
                ),
            ));
        }
    };
    if starts_solid && binary_size.is_none_or(|(_, size)| size != bytes.len() as u64) {
        // stl_io's ASCII probe wants "solid " with a space; "solid\n" (no name) is valid too.
        if data.get(5) != Some(&b' ') {
            data.insert(5, b' ');
        }
    }
    let indexed = stl_io::read_stl(&mut Cursor::new(data))
        .map_err(|e| MeshError::format(path, format!("not a valid STL: {e}")))?;
    let mut mesh = TriangleMesh::default();
    for v in &indexed.vertices {
        let p = glam::DVec3::new(v[0] as f64, v[1] as f64, v[2] as f64);
        if !p.is_finite() {
            return Err(MeshError::format(
                path,
                format!("vertex {} has a non-finite coordinate", mesh.vertices.len()),
            ));
        }
        mesh.vertices.push(p);
    }
    mesh.triangles = indexed
        .faces
        .iter()
        .map(|f| f.vertices.map(|i| u32::try_from(i).unwrap_or(u32::MAX)))
        .collect();
    if let Some(t) = first_invalid_triangle(&mesh) {
        return Err(MeshError::format(
            path,
            format!("triangle {t} has more vertices than u32 indices can number"),
        ));
    }
    Ok(mesh)
}

/// The mesh, given in LPS, as binary STL in the frame `space` (f32 coordinates), one facet per
/// triangle with index within the vertices, each with its unit normal from the triangle by the
/// right-hand rule (zero for a degenerate one); the per-vertex normals are not stored, STL has
/// no place for them. The 80-byte header reads `angioscope: the surface F = 0, mm, SPACE=LPS`
/// (or `RAS`), padded with zeros.
pub fn stl_bytes(mesh: &TriangleMesh, space: CoordinateSystem) -> Vec<u8> {
    let n = mesh.vertices.len();
    let facets: Vec<stl_io::Triangle> = mesh
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < n))
        .map(|t| {
            let corners = t.map(|i| space.point_from_lps(mesh.vertices[i as usize]));
            let normal = face_normal(corners).normalize_or_zero().as_vec3();
            stl_io::Triangle {
                normal: stl_io::Normal::new(normal.to_array()),
                vertices: corners.map(|p| stl_io::Vertex::new(p.as_vec3().to_array())),
            }
        })
        .collect();
    let mut bytes = Vec::with_capacity(BINARY_HEADER + BINARY_FACET * facets.len());
    // Writing to a Vec cannot fail.
    let _ = stl_io::write_stl(&mut bytes, facets.iter());
    let header = format!("angioscope: the surface F = 0, mm, SPACE={}", space.name());
    bytes[..80].fill(0);
    bytes[..header.len()].copy_from_slice(header.as_bytes());
    bytes
}

/// Writes the mesh, given in LPS, to `path` as binary STL in the frame `space`
/// ([`stl_bytes`]), atomically.
pub fn write_stl(
    mesh: &TriangleMesh,
    space: CoordinateSystem,
    path: &Path,
) -> Result<(), MeshError> {
    write_atomically(path, &stl_bytes(mesh, space)).map_err(|e| MeshError::io(path, e))
}

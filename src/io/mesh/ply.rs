//! PLY writer: binary little-endian, vertices as float64 (the exporter refines them onto F = 0
//! to about 1e-10, which float32 would round to 1e-6 of the model's size), per-vertex unit
//! normals as float32 where the mesh has them, faces as `list uchar int`. Hand-written: the
//! header is a dozen lines of text and the body a packed array, less than a crate's API. The
//! frame is a header comment, `comment SPACE=LPS` or `comment SPACE=RAS`
//! ([`crate::io::coordinates`]).

use crate::geometry::TriangleMesh;
use crate::io::coordinates::CoordinateSystem;

/// The mesh, given in LPS, as binary little-endian PLY in the frame `space`. Triangles with an
/// index past the vertices are left out; normals are written when there is one per vertex.
pub fn ply_bytes(mesh: &TriangleMesh, space: CoordinateSystem) -> Vec<u8> {
    let mesh = &space.mesh_from_lps(mesh);
    let n = mesh.vertices.len();
    let with_normals = mesh.normals.len() == n;
    let faces: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .copied()
        .filter(|t| t.iter().all(|&i| (i as usize) < n))
        .collect();
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment angioscope: the surface F = 0, mm\n\
         comment SPACE={space}\nelement vertex {n}\n\
         property double x\nproperty double y\nproperty double z\n",
        space = space.name()
    );
    if with_normals {
        header.push_str("property float nx\nproperty float ny\nproperty float nz\n");
    }
    header.push_str(&format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        faces.len()
    ));
    let vertex_size = 24 + if with_normals { 12 } else { 0 };
    let mut bytes = Vec::with_capacity(header.len() + n * vertex_size + faces.len() * 13);
    bytes.extend_from_slice(header.as_bytes());
    for (i, p) in mesh.vertices.iter().enumerate() {
        for c in p.to_array() {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
        if with_normals {
            for c in mesh.normals[i].as_vec3().to_array() {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    for t in &faces {
        bytes.push(3);
        for &i in t {
            bytes.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    bytes
}

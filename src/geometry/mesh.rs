//! Triangle meshes as plain data: vertices, triangles as vertex indices, optional normals.
//!
//! A [`TriangleMesh`]'s triangles are counter-clockwise seen from outside, so their normals
//! (right-hand rule) point outwards and the signed volume of a closed mesh is positive. The
//! files meshes come in and go out as are [`crate::io::mesh`]'s; the measures of a mesh (its
//! edges, Euler characteristic, volume) and the meshes of F = 0 are
//! [`crate::analysis::mesh`]'s.

use glam::DVec3;

/// An indexed triangle mesh, world mm.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriangleMesh {
    pub vertices: Vec<DVec3>,
    /// Vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Unit normal per vertex, pointing outwards; empty when the mesh has none.
    pub normals: Vec<DVec3>,
}

/// The triangle's normal by the right-hand rule, with length twice its area.
pub fn face_normal([a, b, c]: [DVec3; 3]) -> DVec3 {
    (b - a).cross(c - a)
}

/// The first triangle (by index) with an index past the vertices, for readers to refuse.
pub fn first_invalid_triangle(mesh: &TriangleMesh) -> Option<usize> {
    let n = mesh.vertices.len();
    mesh.triangles
        .iter()
        .position(|t| t.iter().any(|&i| i as usize >= n))
}

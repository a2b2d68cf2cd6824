//! Wavefront OBJ writer: `v` lines (float64, shortest text that reads back exactly), `vn`
//! lines where the mesh has a normal per vertex, and `f` lines with 1-based indices
//! (`f a//a b//b c//c` with normals). Hand-written: the format is three kinds of text line.
//! The frame is the second comment line, `# SPACE=LPS` or `# SPACE=RAS`
//! ([`crate::io::coordinates`]).

use std::fmt::Write as _;

use crate::geometry::TriangleMesh;
use crate::io::coordinates::CoordinateSystem;

/// The mesh, given in LPS, as OBJ text in the frame `space`. Triangles with an index past the
/// vertices are left out.
pub fn obj_text(mesh: &TriangleMesh, space: CoordinateSystem) -> String {
    let mesh = &space.mesh_from_lps(mesh);
    let n = mesh.vertices.len();
    let with_normals = mesh.normals.len() == n;
    let mut text = format!(
        "# angioscope: the surface F = 0, mm\n# SPACE={}\n",
        space.name()
    );
    for p in &mesh.vertices {
        let _ = writeln!(text, "v {} {} {}", p.x, p.y, p.z);
    }
    if with_normals {
        for v in &mesh.normals {
            let _ = writeln!(text, "vn {} {} {}", v.x, v.y, v.z);
        }
    }
    for t in mesh
        .triangles
        .iter()
        .filter(|t| t.iter().all(|&i| (i as usize) < n))
    {
        let [a, b, c] = t.map(|i| i as u64 + 1);
        let _ = if with_normals {
            writeln!(text, "f {a}//{a} {b}//{b} {c}//{c}")
        } else {
            writeln!(text, "f {a} {b} {c}")
        };
    }
    text
}

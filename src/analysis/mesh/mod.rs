//! Triangle meshes of the field: the surface F = 0 polygonised ([`mod@polygonise`]) and refined
//! onto F = 0 for export and validation ([`surface`], [`adapt`]; Hull, *Accurate geometry
//! reconstruction of vascular structures using implicit splines*, section 5, polygonises its
//! implicit models too, and table 5.1 splits the time into field evaluation and
//! polygonisation), and the measures that tell whether a mesh is a closed surface at all (its
//! edges, Euler characteristic, volume).
//!
//! A [`TriangleMesh`] is plain data ([`crate::geometry::mesh`]); the files such surfaces come
//! in and go out as are [`crate::io::mesh`]'s. Nothing here panics on any mesh, even one whose
//! indices point past its vertices: such triangles are skipped by the measures, and the
//! readers refuse them.

pub mod adapt;
pub mod polygonise;
pub mod surface;

use glam::DVec3;

use crate::field::Aabb;
use crate::geometry::mesh::{TriangleMesh, face_normal};

pub use polygonise::{GridError, Isosurface, MAX_SAMPLES, SampleGrid, edge_point, polygonise};

/// How a mesh's undirected edges are used by its triangles.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EdgeReport {
    /// Distinct undirected edges.
    pub edges: usize,
    /// Edges of exactly one triangle: holes.
    pub boundary: usize,
    /// Edges of more than two triangles.
    pub non_manifold: usize,
    /// Edges of two triangles that run along it the same way: a flipped neighbour.
    pub misoriented: usize,
}

impl EdgeReport {
    /// Every edge is used by exactly two triangles, in opposite directions: the mesh is a
    /// closed, consistently oriented surface (a union of closed 2-manifolds as far as edges
    /// tell; vertices where two sheets touch are not detected).
    pub fn is_watertight(&self) -> bool {
        self.boundary == 0 && self.non_manifold == 0 && self.misoriented == 0
    }
}

/// The triangles whose three indices are vertices of the mesh.
fn valid_triangles(mesh: &TriangleMesh) -> impl Iterator<Item = [u32; 3]> + '_ {
    let n = mesh.vertices.len();
    mesh.triangles
        .iter()
        .copied()
        .filter(move |t| t.iter().all(|&i| (i as usize) < n))
}

/// The corner positions of every valid triangle.
fn corners(mesh: &TriangleMesh) -> impl Iterator<Item = [DVec3; 3]> + '_ {
    valid_triangles(mesh).map(|t| t.map(|i| mesh.vertices[i as usize]))
}

/// Total area, mm^2.
pub fn area(mesh: &TriangleMesh) -> f64 {
    corners(mesh).map(|t| 0.5 * face_normal(t).length()).sum()
}

/// Signed volume, mm^3, by the divergence theorem (sum of the tetrahedra from the origin to
/// every triangle): the enclosed volume, positive, for a closed mesh oriented outwards.
/// Terms are taken about the bounding box's centre, so that a mesh far from the origin loses
/// no digits.
pub fn signed_volume(mesh: &TriangleMesh) -> f64 {
    let bounds = bounding_box(mesh);
    let centre = if bounds.is_empty() {
        DVec3::ZERO
    } else {
        bounds.center()
    };
    corners(mesh)
        .map(|[a, b, c]| (a - centre).dot((b - centre).cross(c - centre)) / 6.0)
        .sum()
}

/// The box around the vertices; [`Aabb::EMPTY`] for a mesh with none.
pub fn bounding_box(mesh: &TriangleMesh) -> Aabb {
    Aabb::around(mesh.vertices.iter().copied())
}

/// Every undirected edge of the valid triangles with how it is used: sorts the 3T directed
/// edges, O(T log T).
pub fn edge_report(mesh: &TriangleMesh) -> EdgeReport {
    let mut directed: Vec<(u32, u32, bool)> = valid_triangles(mesh)
        .flat_map(|[a, b, c]| [(a, b), (b, c), (c, a)])
        .map(|(p, q)| (p.min(q), p.max(q), p < q))
        .collect();
    directed.sort_unstable();
    let mut report = EdgeReport::default();
    for group in directed.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1)) {
        report.edges += 1;
        match group {
            [_] => report.boundary += 1,
            [x, y] if x.2 == y.2 => report.misoriented += 1,
            [_, _] => {}
            _ => report.non_manifold += 1,
        }
    }
    report
}

/// Whether every edge is used by exactly two triangles in opposite directions
/// ([`EdgeReport::is_watertight`]).
pub fn is_watertight(mesh: &TriangleMesh) -> bool {
    edge_report(mesh).is_watertight()
}

/// V - E + F over the valid triangles, V counting only the vertices they use: 2 for a closed
/// surface of genus 0 (a sphere, a capped tube), 0 for a torus, 2 c - 2 g summed over c
/// components of total genus g.
pub fn euler_characteristic(mesh: &TriangleMesh) -> i64 {
    let mut used = vec![false; mesh.vertices.len()];
    let mut faces = 0i64;
    for t in valid_triangles(mesh) {
        faces += 1;
        for i in t {
            used[i as usize] = true;
        }
    }
    let vertices = used.iter().filter(|&&u| u).count() as i64;
    vertices - edge_report(mesh).edges as i64 + faces
}

/// The connected components (triangles sharing a vertex), each as its own mesh with its
/// vertices (and normals, where the mesh has one per vertex) renumbered in order of first
/// use, components in order of their first triangle. Invalid triangles are dropped.
pub fn components(mesh: &TriangleMesh) -> Vec<TriangleMesh> {
    let n = mesh.vertices.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn root(parent: &mut [u32], mut i: u32) -> u32 {
        while parent[i as usize] != i {
            let up = parent[parent[i as usize] as usize];
            parent[i as usize] = up;
            i = up;
        }
        i
    }
    for [a, b, c] in valid_triangles(mesh) {
        for (p, q) in [(a, b), (a, c)] {
            let (rp, rq) = (root(&mut parent, p), root(&mut parent, q));
            if rp != rq {
                parent[rp.max(rq) as usize] = rp.min(rq);
            }
        }
    }
    let with_normals = mesh.normals.len() == n;
    let mut component_of_root = vec![u32::MAX; n];
    let mut renumbered = vec![u32::MAX; n];
    let mut out: Vec<TriangleMesh> = Vec::new();
    for t in valid_triangles(mesh) {
        let r = root(&mut parent, t[0]) as usize;
        if component_of_root[r] == u32::MAX {
            component_of_root[r] = out.len() as u32;
            out.push(TriangleMesh::default());
        }
        let part = &mut out[component_of_root[r] as usize];
        let local = t.map(|i| {
            let i = i as usize;
            if renumbered[i] == u32::MAX {
                renumbered[i] = part.vertices.len() as u32;
                part.vertices.push(mesh.vertices[i]);
                if with_normals {
                    part.normals.push(mesh.normals[i]);
                }
            }
            renumbered[i]
        });
        part.triangles.push(local);
    }
    out
}

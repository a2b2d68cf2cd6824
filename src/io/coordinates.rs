//! The patient frame a file's coordinates are written in. Scenes are in LPS (left-posterior-
//! superior, ITK's and DICOM's frame); VTK-based tools (vmtk, Slicer's models by default)
//! work in RAS (right-anterior-superior): (x, y, z)_RAS = (-x, -y, z)_LPS. The map negates two
//! axes, a rotation by half a turn about z, so it keeps handedness: a mesh's triangles stay
//! counter-clockwise seen from outside and its signed volume keeps its sign.
//!
//! Every exporter writes the frame into the file as Slicer reads it: `SPACE=LPS` or
//! `SPACE=RAS` in a header or comment, a `SPACE` string in a VTK file's field data, or a
//! markups file's `coordinateSystem`.

use glam::DVec3;

use crate::geometry::TriangleMesh;

/// A patient frame for exported coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CoordinateSystem {
    /// Left-posterior-superior: the scene's own frame.
    #[default]
    Lps,
    /// Right-anterior-superior: x and y negated.
    Ras,
}

impl CoordinateSystem {
    /// The frame's name as Slicer spells it: `LPS` or `RAS`.
    pub fn name(self) -> &'static str {
        match self {
            CoordinateSystem::Lps => "LPS",
            CoordinateSystem::Ras => "RAS",
        }
    }

    /// The point (or direction) `p`, given in LPS, in this frame.
    pub fn point_from_lps(self, p: DVec3) -> DVec3 {
        match self {
            CoordinateSystem::Lps => p,
            CoordinateSystem::Ras => DVec3::new(-p.x, -p.y, p.z),
        }
    }

    /// The point (or direction) `p`, given in this frame, in LPS (the same map: it is its own
    /// inverse).
    pub fn point_to_lps(self, p: DVec3) -> DVec3 {
        self.point_from_lps(p)
    }

    /// `mesh`, given in LPS, in this frame: vertices and normals mapped, triangles as they
    /// are (the map is a rotation, so their orientation is kept).
    pub fn mesh_from_lps(self, mesh: &TriangleMesh) -> TriangleMesh {
        TriangleMesh {
            vertices: mesh
                .vertices
                .iter()
                .map(|&p| self.point_from_lps(p))
                .collect(),
            triangles: mesh.triangles.clone(),
            normals: mesh
                .normals
                .iter()
                .map(|&n| self.point_from_lps(n))
                .collect(),
        }
    }
}

//! Scene data for the shaders: [`VesselField`] in float32, scene-local, in the layouts of
//! `shaders/field.wgsl` (`Field`, `PlacedSection`, the vertex and index arrays).

use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use crate::field::{Kernel, VesselField};

/// `Field` of field.wgsl: the index grid and the union's parameters.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuField {
    pub grid_origin: [f32; 3],
    pub grid_cell: f32,
    pub grid_dims: [i32; 3],
    pub section_count: u32,
    pub level: f32,
    pub blend: f32,
    pub pad: [f32; 2],
}

/// `PlacedSection` of field.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuSection {
    pub center: [f32; 3],
    pub smoothing: f32,
    pub normal: [f32; 3],
    pub falloff: f32,
    pub binormal: [f32; 3],
    pub extent_a: f32,
    pub tangent: [f32; 3],
    pub extent_b: f32,
    pub local_min: [f32; 3],
    pub branch: u32,
    pub local_max: [f32; 3],
    pub first_vertex: u32,
    /// The polygon's vertex count padded to a multiple of [`EDGES_PER_ITERATION`].
    pub vertex_count: u32,
    pub pad: [u32; 3],
}

/// `section_field` in field.wgsl takes this many edges per loop iteration; every polygon is
/// padded to a multiple of it with repeats of its last vertex (zero-length edges, which add
/// exactly 0).
pub const EDGES_PER_ITERATION: usize = 4;

/// A field packed for the GPU. Positions are relative to `origin` (the centre of the field's
/// box), so that float32 keeps sub-micrometre precision however far the scene sits from the
/// world origin.
#[derive(Clone, Debug)]
pub struct PackedField {
    pub origin: DVec3,
    pub field: GpuField,
    pub sections: Vec<GpuSection>,
    /// Every section's polygon, each padded with repeats of its last vertex to a multiple of
    /// [`EDGES_PER_ITERATION`].
    pub vertices: Vec<[f32; 2]>,
    pub cell_starts: Vec<u32>,
    pub cell_ids: Vec<u32>,
    /// The kernel, whose constants every program on the field starts from
    /// ([`super::shaders::field_program`]).
    pub kernel: Kernel,
}

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().into()
}

impl PackedField {
    pub fn new(f: &VesselField) -> PackedField {
        let bounds = f.bounds();
        let origin = if bounds.is_empty() {
            DVec3::ZERO
        } else {
            bounds.center()
        };
        let index = f.index();
        // Polygons padded to a multiple of EDGES_PER_ITERATION vertices.
        let mut vertices: Vec<[f32; 2]> =
            Vec::with_capacity(f.vertices().len() + 3 * f.sections().len());
        let sections = f
            .sections()
            .iter()
            .enumerate()
            .map(|(id, s)| {
                let first_vertex = vertices.len() as u32;
                let polygon = f.polygon(id);
                vertices.extend(polygon.iter().map(|v| <[f32; 2]>::from(v.as_vec2())));
                let last = vertices.last().copied().unwrap_or_default();
                while !vertices.len().is_multiple_of(EDGES_PER_ITERATION) {
                    vertices.push(last);
                }
                let p = &s.placement;
                GpuSection {
                    center: f32x3(p.center - origin),
                    smoothing: s.smoothing as f32,
                    normal: f32x3(p.normal),
                    falloff: s.falloff as f32,
                    binormal: f32x3(p.binormal),
                    extent_a: s.extent.0 as f32,
                    tangent: f32x3(p.tangent),
                    extent_b: s.extent.1 as f32,
                    local_min: f32x3(s.local_min),
                    branch: s.branch as u32,
                    local_max: f32x3(s.local_max),
                    first_vertex,
                    vertex_count: vertices.len() as u32 - first_vertex,
                    pad: [0; 3],
                }
            })
            .collect();
        PackedField {
            origin,
            field: GpuField {
                grid_origin: f32x3(index.origin() - origin),
                grid_cell: index.cell_size() as f32,
                grid_dims: index.dims().into(),
                section_count: f.sections().len() as u32,
                level: f.level() as f32,
                blend: f.blend() as f32,
                pad: [0.0; 2],
            },
            sections,
            vertices,
            cell_starts: index.starts().to_vec(),
            cell_ids: index.ids().to_vec(),
            kernel: f.kernel().clone(),
        }
    }

    /// The same field with another index in place of its support-box grid: the grid of
    /// cubic cells of edge `cell` from `origin` (world mm), `dims` of them, x fastest, cell c
    /// listing `ids[starts[c]..starts[c + 1]]`, ascending, a superset of the sections whose
    /// support boxes meet it. F through it is F by brute force, as through the support-box
    /// index. The renderer packs its acceleration grid this way.
    pub fn with_index(
        mut self,
        origin: DVec3,
        cell: f64,
        dims: glam::IVec3,
        starts: &[u32],
        ids: &[u32],
    ) -> PackedField {
        self.field.grid_origin = self.local(origin);
        self.field.grid_cell = cell as f32;
        self.field.grid_dims = dims.into();
        self.cell_starts = starts.to_vec();
        self.cell_ids = ids.to_vec();
        self
    }

    /// A world point in the packed field's coordinates.
    pub fn local(&self, p: DVec3) -> [f32; 3] {
        f32x3(p - self.origin)
    }
}

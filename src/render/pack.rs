//! Scene data for the shaders: [`VesselField`] in float32, scene-local, in the layouts of
//! `shaders/field.wgsl` (`Field`, `PlacedSection`, the vertex and index arrays).

use bytemuck::{Pod, Zeroable};
use glam::DVec3;

use crate::field::{Kernel, VesselField};

/// `Kernel` of field.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuKernel {
    pub smoothness: u32,
    pub node_count: u32,
    pub peak: f32,
    pub smooth_abs_floor: f32,
    pub h_coef: [[f32; 4]; 2],
    pub a_coef: [[f32; 4]; 2],
    pub nodes: [[f32; 4]; 3],
    pub weights: [[f32; 4]; 3],
}

/// `Field` of field.wgsl: the kernel, the index grid and the union's parameters.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuField {
    pub kernel: GpuKernel,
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
    pub vertex_count: u32,
    pub pad: [u32; 3],
}

/// A field packed for the GPU. Positions are relative to `origin` (the centre of the field's
/// box), so that float32 keeps sub-micrometre precision however far the scene sits from the
/// world origin.
#[derive(Clone, Debug)]
pub struct PackedField {
    pub origin: DVec3,
    pub field: GpuField,
    pub sections: Vec<GpuSection>,
    pub vertices: Vec<[f32; 2]>,
    pub cell_starts: Vec<u32>,
    pub cell_ids: Vec<u32>,
}

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().into()
}

/// `values` into vec4s, four to a row, zero-padded.
fn packed<const N: usize>(values: &[f64]) -> [[f32; 4]; N] {
    let mut out = [[0.0; 4]; N];
    for (i, v) in values.iter().enumerate().take(4 * N) {
        out[i / 4][i % 4] = *v as f32;
    }
    out
}

fn gpu_kernel(k: &Kernel) -> GpuKernel {
    let (nodes, weights) = k.gauss_rule();
    GpuKernel {
        smoothness: k.smoothness(),
        node_count: nodes.len() as u32,
        peak: k.peak() as f32,
        smooth_abs_floor: k.smooth_abs_floor() as f32,
        h_coef: packed(k.smooth_step_coefficients()),
        a_coef: packed(k.smooth_abs_coefficients()),
        nodes: packed(nodes),
        weights: packed(weights),
    }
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
        let sections = f
            .sections()
            .iter()
            .map(|s| {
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
                    first_vertex: s.vertices.start as u32,
                    vertex_count: s.vertices.len() as u32,
                    pad: [0; 3],
                }
            })
            .collect();
        PackedField {
            origin,
            field: GpuField {
                kernel: gpu_kernel(f.kernel()),
                grid_origin: f32x3(index.origin() - origin),
                grid_cell: index.cell_size() as f32,
                grid_dims: index.dims().into(),
                section_count: f.sections().len() as u32,
                level: f.level() as f32,
                blend: f.blend() as f32,
                pad: [0.0; 2],
            },
            sections,
            vertices: f.vertices().iter().map(|v| v.as_vec2().into()).collect(),
            cell_starts: index.starts().to_vec(),
            cell_ids: index.ids().to_vec(),
        }
    }

    /// A world point in the packed field's coordinates.
    pub fn local(&self, p: DVec3) -> [f32; 3] {
        f32x3(p - self.origin)
    }
}

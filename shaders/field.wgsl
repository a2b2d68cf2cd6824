// The SIS field F of docs/sis-math.md in float32: the same functions, names and structure as
// src/field/ (kernel.rs, weight.rs, section.rs, union.rs, placement.rs, vessel.rs), so that a
// change to one shows where the other must change. Coordinates are scene-local: the packer
// (src/render/pack.rs) subtracts the scene's centre, so that world offsets cost no precision.
//
// Bindings 0-4 of group 0; a shader that includes this file adds its own from binding 5.

// kernel.rs: Kernel. Coefficient arrays are packed four to a vec4.
struct Kernel {
    smoothness: u32,
    node_count: u32,
    peak: f32,
    smooth_abs_floor: f32,
    h_coef: array<vec4<f32>, 2>,
    a_coef: array<vec4<f32>, 2>,
    nodes: array<vec4<f32>, 3>,
    weights: array<vec4<f32>, 3>,
}

// vessel.rs: the parameters of VesselField, and index.rs: Grid.
struct Field {
    kernel: Kernel,
    grid_origin: vec3<f32>,
    grid_cell: f32,
    grid_dims: vec3<i32>,
    section_count: u32,
    level: f32,
    blend: f32,
    _pad: vec2<f32>,
}

// vessel.rs: PlacedSection.
struct PlacedSection {
    center: vec3<f32>,
    smoothing: f32,
    normal: vec3<f32>,
    falloff: f32,
    binormal: vec3<f32>,
    extent_a: f32,
    tangent: vec3<f32>,
    extent_b: f32,
    local_min: vec3<f32>,
    branch: u32,
    local_max: vec3<f32>,
    first_vertex: u32,
    vertex_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> field: Field;
@group(0) @binding(1) var<storage, read> sections: array<PlacedSection>;
@group(0) @binding(2) var<storage, read> vertices: array<vec2<f32>>;
@group(0) @binding(3) var<storage, read> cell_starts: array<u32>;
@group(0) @binding(4) var<storage, read> cell_ids: array<u32>;

// ---- kernel.rs ----

fn packed(a: array<vec4<f32>, 2>, k: u32) -> f32 {
    return a[k / 4u][k % 4u];
}

fn kernel_k(u: f32) -> f32 {
    let q = 1.0 - u * u;
    if q <= 0.0 {
        return 0.0;
    }
    var p = 1.0;
    for (var i = 0u; i < field.kernel.smoothness; i++) {
        p *= q;
    }
    return field.kernel.peak * p;
}

fn odd_poly(u: f32) -> f32 {
    let u2 = u * u;
    var acc = 0.0;
    for (var k = i32(field.kernel.smoothness); k >= 0; k--) {
        acc = acc * u2 + packed(field.kernel.h_coef, u32(k));
    }
    return acc * u;
}

fn kernel_h(u: f32) -> f32 {
    if u <= -1.0 {
        return 0.0;
    }
    if u >= 1.0 {
        return 1.0;
    }
    return 0.5 + odd_poly(u);
}

fn smooth_abs_unit(w: f32) -> f32 {
    if w >= 1.0 {
        return w;
    }
    let w2 = w * w;
    var acc = 0.0;
    for (var k = i32(field.kernel.smoothness); k >= 0; k--) {
        acc = acc * w2 + packed(field.kernel.a_coef, u32(k));
    }
    return field.kernel.smooth_abs_floor + acc * w2;
}

// ---- weight.rs ----

fn psp_weight(a: f32, b: f32, falloff: f32, t: f32) -> f32 {
    let inv = 1.0 / falloff;
    return kernel_h((b - t) * inv) - kernel_h((a - t) * inv);
}

// ---- union.rs ----

fn smooth_max(a: f32, b: f32) -> f32 {
    if field.blend <= 0.0 {
        return max(a, b);
    }
    return 0.5 * (a + b + field.blend * smooth_abs_unit(abs(a - b) / field.blend));
}

// ---- section.rs ----

// EdgePieces: one edge in unit-width coordinates, its window [-1, 1] cut where the edge
// line leaves the band |L| < 1.
struct EdgePieces {
    sigma: f32,
    a: vec2<f32>,
    slope: f32,
    cuts: vec4<f32>,
    count: u32,
}

fn edge_line(e: EdgePieces, x: f32) -> f32 {
    return e.a.y + (x - e.a.x) * e.slope;
}

// EdgePieces::new; count = 0 for an edge that contributes nothing.
fn edge_pieces(a: vec2<f32>, b: vec2<f32>) -> EdgePieces {
    var e: EdgePieces;
    e.count = 0u;
    if a.x == b.x {
        return e;
    }
    let lo = max(min(a.x, b.x), -1.0);
    let hi = min(max(a.x, b.x), 1.0);
    if lo >= hi {
        return e;
    }
    e.a = a;
    e.slope = (b.y - a.y) / (b.x - a.x);
    e.sigma = select(-1.0, 1.0, a.x > b.x);
    e.cuts = vec4<f32>(lo, hi, hi, hi);
    e.count = 1u;
    if e.slope != 0.0 {
        for (var i = 0; i < 2; i++) {
            let level = select(-1.0, 1.0, i == 1);
            let x = a.x + (level - a.y) / e.slope;
            if x > lo && x < hi {
                e.cuts[e.count] = x;
                e.count += 1u;
            }
        }
        if e.count == 3u && e.cuts[1] > e.cuts[2] {
            let t = e.cuts[1];
            e.cuts[1] = e.cuts[2];
            e.cuts[2] = t;
        }
    }
    e.cuts[e.count] = hi;
    return e;
}

// Kernel::integrate of K(x) H(L(x)) over [x1, x2].
fn integrate_band(e: EdgePieces, x1: f32, x2: f32) -> f32 {
    let half = 0.5 * (x2 - x1);
    let mid = 0.5 * (x2 + x1);
    var sum = 0.0;
    for (var i = 0u; i < field.kernel.node_count; i++) {
        let x = mid + half * field.kernel.nodes[i / 4u][i % 4u];
        sum += field.kernel.weights[i / 4u][i % 4u] * kernel_k(x) * kernel_h(edge_line(e, x));
    }
    return sum * half;
}

fn edge_term(a: vec2<f32>, b: vec2<f32>) -> f32 {
    let e = edge_pieces(a, b);
    var value = 0.0;
    for (var i = 0u; i < e.count; i++) {
        let x1 = e.cuts[i];
        let x2 = e.cuts[i + 1u];
        if x2 <= x1 {
            continue;
        }
        let mid = edge_line(e, 0.5 * (x1 + x2));
        if mid >= 1.0 {
            value += kernel_h(x2) - kernel_h(x1);
        } else if mid > -1.0 {
            value += integrate_band(e, x1, x2);
        }
    }
    return e.sigma * value;
}

// kernel_window and outside_window: edges whose u-range misses the kernel's window
// contribute exactly 0 and are skipped before their vertices are transformed.
fn outside_window(u0: f32, u1: f32, lo: f32, hi: f32) -> bool {
    return max(u0, u1) <= lo || min(u0, u1) >= hi;
}

fn section_field(s: PlacedSection, at: vec2<f32>) -> f32 {
    let inv = 1.0 / s.smoothing;
    let reach = s.smoothing * (1.0 + 1e-6);
    var value = 0.0;
    for (var k = 0u; k < s.vertex_count; k++) {
        let p = vertices[s.first_vertex + k];
        let q = vertices[s.first_vertex + (k + 1u) % s.vertex_count];
        if outside_window(p.x, q.x, at.x - reach, at.x + reach) {
            continue;
        }
        let a = (p - at) * inv;
        let b = (q - at) * inv;
        value += edge_term(a, b);
    }
    return value;
}

// ---- placement.rs ----

fn placement_local(s: PlacedSection, p: vec3<f32>) -> vec3<f32> {
    let d = p - s.center;
    return vec3<f32>(dot(d, s.normal), dot(d, s.binormal), dot(d, s.tangent));
}

fn supports(s: PlacedSection, local: vec3<f32>) -> bool {
    return all(local >= s.local_min) && all(local <= s.local_max);
}

// ---- index.rs: Grid::cell_range for a point; -1 outside the grid ----

fn grid_cell(p: vec3<f32>) -> i32 {
    let top = field.grid_dims - vec3<i32>(1);
    if any(top < vec3<i32>(0)) {
        return -1;
    }
    let c = floor((p - field.grid_origin) / field.grid_cell);
    if any(c < vec3<f32>(0.0)) || any(c > vec3<f32>(top)) {
        return -1;
    }
    let i = vec3<i32>(c);
    return (i.z * field.grid_dims.y + i.y) * field.grid_dims.x + i.x;
}

// ---- vessel.rs: VesselField::section_term and fold ----

fn section_term(s: PlacedSection, local: vec3<f32>) -> f32 {
    let w = psp_weight(s.extent_a, s.extent_b, s.falloff, local.z);
    if w == 0.0 {
        return 0.0;
    }
    return w * section_field(s, local.xy);
}

// F(p): the union over active branches, in file order, of the cell's candidate sections.
fn vessel_value(p: vec3<f32>) -> f32 {
    let cell = grid_cell(p);
    if cell < 0 {
        return -field.level;
    }
    var have_union = false;
    var union_value = 0.0;
    var open = false;
    var open_branch = 0u;
    var sum = 0.0;
    for (var c = cell_starts[cell]; c < cell_starts[cell + 1]; c++) {
        let s = sections[cell_ids[c]];
        let local = placement_local(s, p);
        if !supports(s, local) {
            continue;
        }
        let term = section_term(s, local);
        if open && s.branch == open_branch {
            sum += term;
            continue;
        }
        if open {
            let f = sum - field.level;
            union_value = select(f, smooth_max(union_value, f), have_union);
            have_union = true;
        }
        open = true;
        open_branch = s.branch;
        sum = term;
    }
    if open {
        let f = sum - field.level;
        union_value = select(f, smooth_max(union_value, f), have_union);
        have_union = true;
    }
    return select(-field.level, union_value, have_union);
}

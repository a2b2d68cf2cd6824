//! The acceleration grid baked on load: a uniform grid over the field's support, every cell
//! holding a Lipschitz bound of F over it ([`region_bound`], tighter than field-math.md
//! section 7's constants) and, where that bound proves it, that F keeps one sign on the whole
//! cell. Rays cross cells of their own side without evaluating F and march the others with
//! steps the cell's bound certifies (`march` in `shaders/inside.wgsl`).

use bytemuck::{Pod, Zeroable};
use glam::{DVec3, IVec3};
use rayon::prelude::*;

use crate::field::{Aabb, VesselField, region_bound};

/// F > 0 on the whole cell.
pub const INSIDE: i32 = 1;
/// F < 0 on the whole cell (in particular where no section reaches it: F = -h).
pub const OUTSIDE: i32 = -1;
/// Neither is proven: rays march through the cell.
pub const MIXED: i32 = 0;

/// Target edge length of a cell, mm: about the wall's smoothing width, so that the cells
/// next to the wall are few and the lumen's are certified.
pub const CELL_SIZE: f64 = 0.25;
/// Most cells a grid may have (8 bytes each); the cells grow until the grid fits.
pub const MAX_CELLS: usize = 1 << 22;

/// One cell, as `CellBound` in `shaders/inside.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct CellBound {
    /// L(cell), rounded up to float32: bounds |F(p) - F(q)| / |p - q| for p, q in the cell
    /// with the same active branches; 0 where no section reaches the cell.
    pub lipschitz: f32,
    /// [`INSIDE`], [`OUTSIDE`] or [`MIXED`].
    pub side: i32,
}

/// The grid: cell (i, j, k) spans `origin + cell * [i, i + 1] x [j, j + 1] x [k, k + 1]`
/// (world mm), stored x fastest.
#[derive(Clone, Debug)]
pub struct Acceleration {
    pub origin: DVec3,
    pub cell: f64,
    pub dims: IVec3,
    pub cells: Vec<CellBound>,
    /// Cell c's candidate sections are `cell_ids[cell_starts[c]..cell_starts[c + 1]]`,
    /// ascending: every section whose support box meets the cell. The renderer evaluates F
    /// through these lists (see [`crate::render::PackedField::with_index`]), which in this
    /// grid's small cells are shorter than the support-box index's.
    pub cell_starts: Vec<u32>,
    pub cell_ids: Vec<u32>,
    /// The largest cell bound: a Lipschitz bound of F everywhere, the one step bound of
    /// unaccelerated marching.
    pub global_lipschitz: f64,
}

impl Acceleration {
    /// How many cells have each class: (inside, outside, mixed).
    pub fn census(&self) -> (usize, usize, usize) {
        let count = |c: i32| self.cells.iter().filter(|b| b.side == c).count();
        (count(INSIDE), count(OUTSIDE), count(MIXED))
    }
}

/// The smallest f32 at or above `x` (x >= 0, finite).
fn f32_up(x: f64) -> f32 {
    let y = x as f32;
    if (y as f64) < x {
        f32::from_bits(y.to_bits() + 1)
    } else {
        y
    }
}

/// Bakes the grid of `field`: F and grad F at the centre and one [`region_bound`] per cell
/// that some support box meets, in parallel.
///
/// With r the half-diagonal, F(p) >= low = F(c) - L r on the cell, or, where the region's
/// Hessian bound M2 exists, the larger F(c) - r |grad F(c)| - M2 r^2 / 2 (and then L is at
/// most |grad F(c)| + M2 r too). A cell is [`INSIDE`] when low > 0: F's jumps (field-math.md
/// section 6) happen only where F < 0, so they cannot intervene. It is [`OUTSIDE`] when no
/// section reaches it, or when F(c) < -(L r + J), J the largest total jump: A0 delta_b / 2
/// for each branch that reaches the cell.
pub fn bake(field: &VesselField) -> Acceleration {
    let bounds = field.bounds();
    if bounds.is_empty() || !bounds.size().is_finite() {
        return Acceleration {
            origin: DVec3::ZERO,
            cell: 1.0,
            dims: IVec3::ZERO,
            cells: Vec::new(),
            cell_starts: vec![0],
            cell_ids: Vec::new(),
            global_lipschitz: 0.0,
        };
    }
    let size = bounds.size();
    let mut cell = CELL_SIZE.max(size.max_element() * 1e-4);
    let dims = loop {
        let dims = (size / cell).ceil().max(DVec3::ONE);
        if dims.element_product() <= MAX_CELLS as f64 {
            break dims.as_ivec3();
        }
        cell *= 1.25;
    };
    let origin = bounds.min;
    let half_diagonal = 0.5 * cell * 3f64.sqrt();
    let jump = field.kernel().smooth_abs_floor() * field.blend() / 2.0;
    let cells = (0..dims.x * dims.y * dims.z)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new()),
            |(candidates, per_branch), c| {
                let index = IVec3::new(c % dims.x, (c / dims.x) % dims.y, c / (dims.x * dims.y));
                let lo = origin + index.as_dvec3() * cell;
                let region = Aabb {
                    min: lo,
                    max: lo + DVec3::splat(cell),
                };
                field.index().meeting_into(&region, candidates);
                candidates
                    .retain(|&id| field.sections()[id as usize].world_box.intersects(&region));
                if candidates.is_empty() {
                    let empty = CellBound {
                        lipschitz: 0.0,
                        side: OUTSIDE,
                    };
                    return (empty, Vec::new());
                }
                let bound = region_bound(field, &region, candidates, per_branch);
                let r = half_diagonal;
                let (f, grad) = field.value_grad(region.center());
                let (low, lipschitz) = match bound.hessian {
                    Some(m2) => (
                        (f - bound.lipschitz * r).max(f - r * grad.length() - 0.5 * m2 * r * r),
                        bound.lipschitz.min(grad.length() + m2 * r),
                    ),
                    None => (f - bound.lipschitz * r, bound.lipschitz),
                };
                let class = if low > 0.0 {
                    INSIDE
                } else if f < -(lipschitz * r + jump * bound.branches as f64) {
                    OUTSIDE
                } else {
                    MIXED
                };
                let bound = CellBound {
                    lipschitz: f32_up(lipschitz),
                    side: class,
                };
                (bound, candidates.clone())
            },
        )
        .collect::<Vec<(CellBound, Vec<u32>)>>();
    let mut cell_starts = Vec::with_capacity(cells.len() + 1);
    let mut cell_ids = Vec::new();
    cell_starts.push(0);
    for (_, ids) in &cells {
        cell_ids.extend_from_slice(ids);
        cell_starts.push(cell_ids.len() as u32);
    }
    let cells: Vec<CellBound> = cells.into_iter().map(|(bound, _)| bound).collect();
    let global_lipschitz = cells.iter().map(|c| c.lipschitz as f64).fold(0.0, f64::max);
    Acceleration {
        origin,
        cell,
        dims,
        cells,
        cell_starts,
        cell_ids,
        global_lipschitz,
    }
}

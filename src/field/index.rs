//! A uniform grid over section support boxes, so that F(p) visits only the sections whose
//! box can contain p. Stored flat (cell starts and ids, compressed-row form) so that the
//! same arrays can be packed into GPU buffers.

use glam::{DVec3, IVec3};

use super::Aabb;

/// Most cells the grid may have; the cell size grows until the grid fits.
const MAX_CELLS: usize = 1 << 22;
/// Most (cell, section) entries the grid may hold.
const MAX_ENTRIES: usize = 1 << 24;
/// Largest extent, mm, indexed by a real grid; beyond it (1 km) a single cell is used.
const MAX_EXTENT: f64 = 1e6;

/// Grid of cubic cells; cell c lists, in ascending order, every section whose box meets it.
#[derive(Clone, Debug)]
pub struct SectionIndex {
    grid: Grid,
    starts: Vec<u32>,
    ids: Vec<u32>,
}

/// The cells' placement: cell (i, j, k) spans origin + cell * [i, i + 1] x ...
#[derive(Clone, Copy, Debug)]
struct Grid {
    origin: DVec3,
    cell: f64,
    dims: IVec3,
}

impl SectionIndex {
    /// Indexes `boxes` (section i's support box is `boxes[i]`) over their union.
    pub fn build(boxes: &[Aabb]) -> SectionIndex {
        let bounds = boxes.iter().fold(Aabb::EMPTY, |b, x| b.union(x));
        if boxes.is_empty() || bounds.is_empty() {
            return SectionIndex {
                grid: Grid {
                    origin: DVec3::ZERO,
                    cell: 1.0,
                    dims: IVec3::ZERO,
                },
                starts: vec![0],
                ids: Vec::new(),
            };
        }
        let extent = bounds.size().max_element();
        if !(extent.is_finite() && extent < MAX_EXTENT) {
            // Coordinates no vessel has: one cell holding everything is still exact.
            let grid = Grid {
                origin: bounds.min,
                cell: f64::INFINITY,
                dims: IVec3::ONE,
            };
            return Self::fill(boxes, grid);
        }
        let mut sides: Vec<f64> = boxes.iter().map(|b| b.size().min_element()).collect();
        sides.sort_by(f64::total_cmp);
        let mut cell = (0.5 * sides[sides.len() / 2]).max(extent * 1e-4).max(1e-6);
        loop {
            let dims = (bounds.size() / cell).floor().as_ivec3() + 1;
            let cells = dims.as_dvec3().element_product();
            let entries: f64 = boxes
                .iter()
                .map(|b| ((b.size() / cell).floor() + 2.0).element_product())
                .sum();
            if cells <= MAX_CELLS as f64 && entries <= MAX_ENTRIES as f64 {
                let grid = Grid {
                    origin: bounds.min,
                    cell,
                    dims,
                };
                return Self::fill(boxes, grid);
            }
            cell *= 1.5;
        }
    }

    fn fill(boxes: &[Aabb], grid: Grid) -> SectionIndex {
        let mut starts = vec![0u32; grid.dims.as_uvec3().element_product() as usize + 1];
        for b in boxes {
            grid.for_cells(b, |c| starts[c + 1] += 1);
        }
        for c in 1..starts.len() {
            starts[c] += starts[c - 1];
        }
        let mut next: Vec<u32> = starts[..starts.len() - 1].to_vec();
        let mut ids = vec![0; *starts.last().unwrap_or(&0) as usize];
        for (id, b) in boxes.iter().enumerate() {
            grid.for_cells(b, |c| {
                ids[next[c] as usize] = id as u32;
                next[c] += 1;
            });
        }
        SectionIndex { grid, starts, ids }
    }

    /// Ids, ascending, of every section whose box may contain `p` (a superset of those
    /// that do); empty outside the grid or for a non-finite `p`.
    #[inline]
    pub fn candidates(&self, p: DVec3) -> &[u32] {
        match self.grid.cell_range(&Aabb { min: p, max: p }) {
            Some((c, _)) => {
                let f = self.grid.flat(c);
                &self.ids[self.starts[f] as usize..self.starts[f + 1] as usize]
            }
            None => &[],
        }
    }

    /// Ids, ascending and without repeats, of every section whose box may meet `region`.
    pub fn meeting(&self, region: &Aabb) -> Vec<u32> {
        let mut out = Vec::new();
        self.meeting_into(region, &mut out);
        out
    }

    /// [`SectionIndex::meeting`] into `out` (cleared first), for loops that reuse one buffer.
    pub fn meeting_into(&self, region: &Aabb, out: &mut Vec<u32>) {
        out.clear();
        self.grid.for_cells(region, |c| {
            out.extend_from_slice(&self.ids[self.starts[c] as usize..self.starts[c + 1] as usize])
        });
        out.sort_unstable();
        out.dedup();
    }

    /// Grid origin (the minimum corner of cell (0, 0, 0)), mm.
    pub fn origin(&self) -> DVec3 {
        self.grid.origin
    }

    /// Edge length of a cell, mm.
    pub fn cell_size(&self) -> f64 {
        self.grid.cell
    }

    /// Cells along x, y, z.
    pub fn dims(&self) -> IVec3 {
        self.grid.dims
    }

    /// Compressed rows: cell c's ids are `ids()[starts()[c]..starts()[c + 1]]`, cells in
    /// x-fastest order.
    pub fn starts(&self) -> &[u32] {
        &self.starts
    }

    pub fn ids(&self) -> &[u32] {
        &self.ids
    }
}

impl Grid {
    /// Calls `f` with the flat index of every cell the closed box `b` meets.
    fn for_cells(&self, b: &Aabb, mut f: impl FnMut(usize)) {
        let Some((lo, hi)) = self.cell_range(b) else {
            return;
        };
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    f(self.flat(IVec3::new(x, y, z)));
                }
            }
        }
    }

    fn cell_range(&self, b: &Aabb) -> Option<(IVec3, IVec3)> {
        let top = self.dims - 1;
        if top.min_element() < 0 || b.is_empty() {
            return None;
        }
        let lo = ((b.min - self.origin) / self.cell).floor();
        let hi = ((b.max - self.origin) / self.cell).floor();
        let far = top.as_dvec3();
        if hi.cmplt(DVec3::ZERO).any() || lo.cmpgt(far).any() || !(lo.is_finite() && hi.is_finite())
        {
            return None;
        }
        let lo = lo.max(DVec3::ZERO).as_ivec3();
        let hi = hi.min(far).as_ivec3();
        Some((lo, hi))
    }

    fn flat(&self, c: IVec3) -> usize {
        ((c.z * self.dims.y + c.y) * self.dims.x + c.x) as usize
    }
}

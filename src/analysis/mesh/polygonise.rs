//! The surface where a sampled field crosses a level, as a closed, consistently oriented
//! triangle mesh: marching tetrahedra on the Freudenthal (Kuhn) triangulation of the grid.
//!
//! **Why not marching cubes.** Marching cubes (Lorensen & Cline, "Marching cubes: a high
//! resolution 3D surface construction algorithm", SIGGRAPH 1987) triangulates each cube from
//! a table of its 256 sign patterns. On a face whose four corners alternate in sign the
//! classic table decides the face's connectivity per cube, and the two cubes sharing the face
//! may decide it differently: the surface then has holes (Dürst, 1988). Tables that are
//! topologically consistent exist (the asymptotic decider, Nielson & Hamann 1991; MC33) but
//! need the face saddles, and are long.
//!
//! **Marching tetrahedra.** Each cube is cut into six tetrahedra around its main diagonal
//! (0,0,0)-(1,1,1), one per ordering x_a >= x_b >= x_c of the coordinates (Kuhn, "Some
//! combinatorial lemmas in topology", 1960; the triangulation of space of Freudenthal, 1942):
//! the tetrahedron of the ordering (a, b, c) has corners 0, e_a, e_a + e_b, (1,1,1). Every
//! tetrahedron's edges join grid points p and p + d with d a 0/1 vector (seven directions).
//! These tetrahedra triangulate all of space, translated cube to cube: two cubes cut their
//! common face along the same diagonal, so neighbouring tetrahedra share whole faces, edges
//! and vertices. In a tetrahedron the level set of the linear interpolant of its corner
//! values is one triangle (one corner or three on one side) or a quadrilateral (two and two,
//! split into two triangles inside the tetrahedron), with its vertices on the tetrahedron's
//! edges; a face shared by two tetrahedra carries the same segment in both, since it depends
//! on that face's three values only. Vertices are identified by grid edge (not position), so
//! each surface edge inside the grid is shared by exactly two triangles: the mesh is
//! watertight by construction, with no ambiguous case, whatever the values. It has about twice
//! the triangles of marching cubes (Doi & Koide, "An efficient method of triangulating
//! equi-valued surfaces by using tetrahedral cells", 1991), which the exporter accepts for a
//! surface that is always closed.
//!
//! **Orientation.** A sample is inside when its value is above the level (F > 0 is the lumen;
//! values equal to the level, and NaN, are outside, so no vertex class is ambiguous).
//! Corners are listed in each tetrahedron in positive orientation, det(b - a, c - a, d - a) >
//! 0; the triangle on the edges from a lone inside corner a to b, c, d, in that order, then
//! faces away from a, and the others follow from it (see `triangulate_tetrahedron`). Every
//! triangle is counter-clockwise seen from outside: its normal points to the side where the
//! value is below the level, along -grad F.
//!
//! **Closed.** The surface can only leave the grid through its border. When every border
//! sample is outside (the caller samples a box larger than the field's support) the mesh is
//! closed; otherwise it has a boundary on the grid's faces.
//!
//! Vertex positions are the linear interpolation of the values along their grid edge,
//! p = p_a + t (p_b - p_a), t = (level - v_a) / (v_b - v_a); callers refine them on the real
//! field ([`Isosurface::vertex_edges`] gives each vertex's bracketing edge). A sample exactly
//! at the level is outside, so every edge from it to an inside sample has its vertex at that
//! sample: coincident vertices with distinct ids, and zero-area triangles, topologically
//! still closed (a writer indexing by position, like STL, would merge them).

use glam::DVec3;

use crate::geometry::TriangleMesh;

/// A regular grid of samples: `dims` points along x, y, z, x fastest (sample (i, j, k) at
/// index `i + dims[0] (j + dims[1] k)`), point (i, j, k) at `origin + spacing * (i, j, k)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleGrid {
    pub dims: [usize; 3],
    pub origin: DVec3,
    pub spacing: DVec3,
}

impl SampleGrid {
    /// Number of samples, saturating (a grid that large cannot be sampled anyway).
    pub fn len(&self) -> usize {
        self.dims
            .iter()
            .try_fold(1usize, |n, &d| n.checked_mul(d))
            .unwrap_or(usize::MAX)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The linear index of sample (i, j, k).
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The world position of sample (i, j, k).
    pub fn point(&self, i: usize, j: usize, k: usize) -> DVec3 {
        self.origin + self.spacing * DVec3::new(i as f64, j as f64, k as f64)
    }

    /// The world position of the sample at linear index `n`.
    pub fn point_at(&self, n: usize) -> DVec3 {
        let [nx, ny, _] = self.dims;
        self.point(n % nx, (n / nx) % ny, n / (nx * ny))
    }
}

/// Samples that cannot be polygonised.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GridError {
    #[error(
        "{values} values for a {}x{}x{} grid of {expected} samples",
        .dims[0], .dims[1], .dims[2]
    )]
    Mismatch {
        values: usize,
        expected: usize,
        dims: [usize; 3],
    },
    /// More samples than [`MAX_SAMPLES`]: vertex ids (u32) could overflow.
    #[error("a grid of {0} samples is more than the {MAX_SAMPLES} this polygoniser takes")]
    TooLarge(usize),
}

/// The most samples [`polygonise`] takes: at most 7 vertices per sample fit u32 ids.
pub const MAX_SAMPLES: usize = (u32::MAX / 8) as usize;

/// The polygonised surface and where each vertex came from.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Isosurface {
    /// The surface, without normals.
    pub mesh: TriangleMesh,
    /// For vertex v, the linear indices of the grid edge's two samples `[inside, outside]`:
    /// the value is above the level at the first and not above it at the second, so the
    /// surface crosses the segment between them.
    pub vertex_edges: Vec<[usize; 2]>,
}

/// Cube corner c (0..8) is the offset (c & 1, c >> 1 & 1, c >> 2 & 1).
fn corner_offset(c: usize) -> [usize; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

/// The six Kuhn tetrahedra of the unit cube as cube corners, each in positive orientation.
const TETRAHEDRA: [[u8; 4]; 6] = kuhn_tetrahedra();

const fn kuhn_tetrahedra() -> [[u8; 4]; 6] {
    let orders = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut out = [[0u8; 4]; 6];
    let mut t = 0;
    while t < 6 {
        let [a, b, _] = orders[t];
        let v1 = 1u8 << a;
        let v2 = v1 | (1u8 << b);
        let mut tet = [0, v1, v2, 7];
        if orientation(tet) < 0 {
            tet = [0, v2, v1, 7];
        }
        out[t] = tet;
        t += 1;
    }
    out
}

/// sign of det(b - a, c - a, d - a) for cube corners a, b, c, d.
const fn orientation(tet: [u8; 4]) -> i32 {
    let [a, b, c, d] = [
        corner_point(tet[0]),
        corner_point(tet[1]),
        corner_point(tet[2]),
        corner_point(tet[3]),
    ];
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0])
}

const fn corner_point(c: u8) -> [i32; 3] {
    [(c & 1) as i32, ((c >> 1) & 1) as i32, ((c >> 2) & 1) as i32]
}

/// Up to two triangles, each three tetrahedron edges given as (inside, outside) local corners.
#[derive(Clone, Copy)]
struct TetCase {
    count: u8,
    triangles: [[[u8; 2]; 3]; 2],
}

/// The triangles of a positively oriented tetrahedron for each set of inside corners (bit i
/// for local corner i).
const CASES: [TetCase; 16] = tet_cases();

const fn tet_cases() -> [TetCase; 16] {
    let mut out = [TetCase {
        count: 0,
        triangles: [[[0; 2]; 3]; 2],
    }; 16];
    let mut mask = 0;
    while mask < 16 {
        out[mask] = triangulate_tetrahedron(mask);
        mask += 1;
    }
    out
}

/// The triangles of one sign pattern. The corners are reordered as (a, b, c, d) by an even
/// permutation, so (a, b, c, d) stays positively oriented, with the lone corner (or the two
/// inside corners) first. With one inside corner a, the triangle on edges ab, ac, ad is a
/// positive multiple of face bcd as seen from a, whose normal (c - b) x (d - b) points away
/// from a: outwards. With three inside, a is the lone outside corner and the same triangle
/// reversed faces towards it. With a, b inside and c, d outside, the quadrilateral ac, ad, bd,
/// bc is counter-clockwise seen from the edge cd (outside), split along ac-bd.
const fn triangulate_tetrahedron(mask: usize) -> TetCase {
    let inside = mask.count_ones();
    let mut order = [0u8; 4];
    let mut n = 0;
    // Corners of the minority side (or the inside ones when two and two) come first.
    let lead_inside = inside != 3;
    let mut pass = 0;
    while pass < 2 {
        let mut c = 0;
        while c < 4 {
            let is_inside = (mask >> c) & 1 == 1;
            if (is_inside == lead_inside) == (pass == 0) {
                order[n] = c as u8;
                n += 1;
            }
            c += 1;
        }
        pass += 1;
    }
    if !even_permutation(order) {
        order.swap(2, 3);
    }
    let [a, b, c, d] = order;
    let empty = [[0u8; 2]; 3];
    match inside {
        1 => TetCase {
            count: 1,
            triangles: [[[a, b], [a, c], [a, d]], empty],
        },
        3 => TetCase {
            count: 1,
            triangles: [[[b, a], [d, a], [c, a]], empty],
        },
        2 => TetCase {
            count: 2,
            triangles: [[[a, c], [a, d], [b, d]], [[a, c], [b, d], [b, c]]],
        },
        _ => TetCase {
            count: 0,
            triangles: [empty, empty],
        },
    }
}

const fn even_permutation(p: [u8; 4]) -> bool {
    let mut inversions = 0;
    let mut i = 0;
    while i < 4 {
        let mut j = i + 1;
        while j < 4 {
            if p[i] > p[j] {
                inversions += 1;
            }
            j += 1;
        }
        i += 1;
    }
    inversions % 2 == 0
}

/// Vertex ids of the grid edges starting in one z-layer of samples: 7 directions (a 0/1
/// vector d = (d & 1, d >> 1 & 1, d >> 2 & 1), slot d - 1) per sample.
struct EdgeLayer {
    ids: Vec<u32>,
}

const NO_VERTEX: u32 = u32::MAX;

impl EdgeLayer {
    fn new(samples: usize) -> EdgeLayer {
        EdgeLayer {
            ids: vec![NO_VERTEX; samples * 7],
        }
    }

    fn clear(&mut self) {
        self.ids.fill(NO_VERTEX);
    }
}

/// The surface being built: the values, and the vertices of the edges starting in the
/// current layer of cubes' bottom (`lower`) and top (`upper`) sample layers.
struct Builder<'a> {
    values: &'a [f64],
    grid: &'a SampleGrid,
    level: f64,
    lower: EdgeLayer,
    upper: EdgeLayer,
    out: Isosurface,
}

impl Builder<'_> {
    /// The vertex on the edge between cube corners `a` (inside) and `b` (outside) of the cube
    /// at `cube`, whose corners are the samples `corners`, created on first use. The edge is
    /// keyed by its lower end (the corner whose offset is the other's with bits removed: in a
    /// Kuhn tetrahedron one always is) and its direction.
    fn vertex(&mut self, cube: [usize; 3], corners: &[usize; 8], (a, b): (u8, u8)) -> u32 {
        let (low, high) = if a & b == a { (a, b) } else { (b, a) };
        let direction = (low ^ high) as usize;
        let [oi, oj, ok] = corner_offset(low as usize);
        let slot = ((cube[0] + oi) + self.grid.dims[0] * (cube[1] + oj)) * 7 + direction - 1;
        let cache = if ok == 0 {
            &mut self.lower
        } else {
            &mut self.upper
        };
        if cache.ids[slot] != NO_VERTEX {
            return cache.ids[slot];
        }
        let id = self.out.mesh.vertices.len() as u32;
        cache.ids[slot] = id;
        let edge = [corners[a as usize], corners[b as usize]];
        let p = edge_point(self.grid, edge, edge.map(|n| self.values[n]), self.level);
        self.out.mesh.vertices.push(p);
        self.out.vertex_edges.push(edge);
        id
    }

    /// The triangles of the cube with lower corner `cube`.
    fn cube(&mut self, cube: [usize; 3]) {
        let [i, j, k] = cube;
        let mut corners = [0usize; 8];
        let mut mask = 0u8;
        for (c, slot) in corners.iter_mut().enumerate() {
            let [di, dj, dk] = corner_offset(c);
            *slot = self.grid.index(i + di, j + dj, k + dk);
            if self.values[*slot] > self.level {
                mask |= 1 << c;
            }
        }
        if mask == 0 || mask == 0xff {
            return;
        }
        for tet in &TETRAHEDRA {
            let local_mask = (0..4).fold(0usize, |m, v| m | (((mask >> tet[v]) & 1) as usize) << v);
            let case = &CASES[local_mask];
            for triangle in &case.triangles[..case.count as usize] {
                let ids = triangle.map(|[from, to]| {
                    self.vertex(cube, &corners, (tet[from as usize], tet[to as usize]))
                });
                self.out.mesh.triangles.push(ids);
            }
        }
    }
}

/// Polygonises `values` on `grid` at `level`: the closed surface where the values cross the
/// level when every border sample is at or below it (see the module documentation), oriented
/// outwards (towards values below the level). The mesh has no normals. Deterministic: the
/// same signs give the same triangles in the same order, whatever the values' magnitudes.
pub fn polygonise(values: &[f64], grid: &SampleGrid, level: f64) -> Result<Isosurface, GridError> {
    if values.len() != grid.len() {
        return Err(GridError::Mismatch {
            values: values.len(),
            expected: grid.len(),
            dims: grid.dims,
        });
    }
    if grid.len() > MAX_SAMPLES {
        return Err(GridError::TooLarge(grid.len()));
    }
    let [nx, ny, nz] = grid.dims;
    if nx < 2 || ny < 2 || nz < 2 {
        return Ok(Isosurface::default());
    }
    let mut builder = Builder {
        values,
        grid,
        level,
        lower: EdgeLayer::new(nx * ny),
        upper: EdgeLayer::new(nx * ny),
        out: Isosurface::default(),
    };
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                builder.cube([i, j, k]);
            }
        }
        std::mem::swap(&mut builder.lower, &mut builder.upper);
        builder.upper.clear();
    }
    Ok(builder.out)
}

/// Where the level crosses the grid edge between samples `ia` and `ib` (linear indices) with
/// values `va` and `vb`: p_a + t (p_b - p_a), t = (level - va) / (vb - va) clamped to [0, 1]
/// (the midpoint where that is not a number). [`polygonise`] places every vertex this way, so
/// a caller that improves the values at a vertex's edge ([`Isosurface::vertex_edges`]) gets
/// the position polygonising the improved values would give.
pub fn edge_point(
    grid: &SampleGrid,
    [ia, ib]: [usize; 2],
    [va, vb]: [f64; 2],
    level: f64,
) -> DVec3 {
    let t = (level - va) / (vb - va);
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.5
    };
    let pa = grid.point_at(ia);
    let pb = grid.point_at(ib);
    pa + (pb - pa) * t
}

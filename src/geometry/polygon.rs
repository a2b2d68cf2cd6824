//! Planar polygons and point sets: area, simplicity, winding, convex hull, Feret diameters.
//!
//! A polygon is a slice of vertices `(u, v)`; edge `i` runs from vertex `i` to vertex
//! `(i + 1) % n`, so the closing edge is implicit. Section polygons (`docs/scene-format.md`)
//! have at most a few hundred vertices, so the O(n^2) simplicity test is cheap, exact in its
//! predicates up to f64 rounding, and needs no sweep-line crate with its own float conventions.
//!
//! No function here panics, whatever the input (empty, NaN, infinite, huge values); results
//! for non-finite input are unspecified.

use glam::DVec2;

/// The twice-signed area of triangle `(a, b, c)`: > 0 when `a, b, c` turn counter-clockwise.
fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Sign of [`orient`]: 1, -1, or 0 (collinear, or not comparable because of NaN).
fn orient_sign(a: DVec2, b: DVec2, c: DVec2) -> i8 {
    let o = orient(a, b, c);
    if o > 0.0 {
        1
    } else if o < 0.0 {
        -1
    } else {
        0
    }
}

/// Signed area by the shoelace formula: positive for a counter-clockwise polygon, negative for
/// a clockwise one, 0 for fewer than 3 vertices.
pub fn signed_area(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    let twice: f64 = (0..n).map(|i| poly[i].perp_dot(poly[(i + 1) % n])).sum();
    0.5 * twice
}

/// Length of the closed polygon's boundary, the last vertex joined to the first.
pub fn perimeter(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].distance(poly[(i + 1) % n])).sum()
}

/// The centroid of the region a simple polygon encloses (area-weighted, by the shoelace
/// decomposition); `None` when its area is 0.
pub fn centroid(poly: &[DVec2]) -> Option<DVec2> {
    let area = signed_area(poly);
    if area == 0.0 || !area.is_finite() {
        return None;
    }
    let n = poly.len();
    let sum: DVec2 = (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            (a + b) * a.perp_dot(b)
        })
        .sum();
    Some(sum / (6.0 * area))
}

/// Why a polygon is not simple; indices are vertex indices, and edge `i` starts at vertex `i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimplicityDefect {
    /// Fewer than 3 vertices.
    TooFewVertices,
    /// Vertices `.0 < .1` are equal.
    RepeatedVertex(usize, usize),
    /// Edges `.0 < .1` intersect or touch away from a vertex they share.
    EdgesIntersect(usize, usize),
}

/// A reason why `poly` is not a simple polygon, or `None` if it is.
///
/// Simple means: at least 3 vertices, no two vertices equal, no two non-adjacent edges
/// intersecting or touching, and no two adjacent edges overlapping beyond their shared vertex
/// (a spike that folds back on itself). Repeated vertices are found by sorting, crossing edges
/// by a sweep along x that tests only edges whose boxes overlap: O(n log n + k) for k such
/// pairs, which is O(n) for a vessel's contour (only a comb-like polygon whose edges all span
/// one x range costs O(n^2), which is why scenes bound the vertex count). Of the defects the
/// sweep meets it reports the first, so the same polygon always gets the same reason.
pub fn simplicity_defect(poly: &[DVec2]) -> Option<SimplicityDefect> {
    let n = poly.len();
    if n < 3 {
        return Some(SimplicityDefect::TooFewVertices);
    }
    let by_position = |a: &usize, b: &usize| {
        let (p, q) = (poly[*a], poly[*b]);
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(a.cmp(b))
    };
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by(by_position);
    let repeated = order
        .windows(2)
        .filter(|w| poly[w[0]] == poly[w[1]])
        .map(|w| (w[0].min(w[1]), w[0].max(w[1])))
        .min();
    if let Some((a, b)) = repeated {
        return Some(SimplicityDefect::RepeatedVertex(a, b));
    }

    let edge = |i: usize| (poly[i], poly[(i + 1) % n]);
    let low_x = |i: usize| {
        let (a, b) = edge(i);
        a.x.min(b.x)
    };
    let mut edges: Vec<usize> = (0..n).collect();
    edges.sort_unstable_by(|&i, &j| low_x(i).total_cmp(&low_x(j)).then(i.cmp(&j)));
    // Edges whose x range may still overlap the next edge's: (index, high x, low y, high y).
    let mut active: Vec<(usize, f64, f64, f64)> = Vec::new();
    for &j in &edges {
        let (c, d) = edge(j);
        let (x0, y0, y1) = (c.x.min(d.x), c.y.min(d.y), c.y.max(d.y));
        active.retain(|&(_, x1, _, _)| x1 >= x0);
        for &(i, _, a_y0, a_y1) in &active {
            if a_y0 > y1 || y0 > a_y1 {
                continue;
            }
            let (i, j) = (i.min(j), i.max(j));
            if edges_meet(poly, i, j) {
                return Some(SimplicityDefect::EdgesIntersect(i, j));
            }
        }
        active.push((j, c.x.max(d.x), y0, y1));
    }
    None
}

/// Whether edges `i < j` of `poly` meet where a simple polygon's may not: beyond their
/// shared vertex for adjacent edges, anywhere for others.
fn edges_meet(poly: &[DVec2], i: usize, j: usize) -> bool {
    let n = poly.len();
    let (a, b) = (poly[i], poly[(i + 1) % n]);
    let (c, d) = (poly[j], poly[(j + 1) % n]);
    if j == i + 1 {
        // Share b == c: overlap iff d lies on a-b or a lies on c-d.
        adjacent_edges_overlap(a, b, d)
    } else if i == 0 && j == n - 1 {
        // Share a == d.
        adjacent_edges_overlap(b, a, c)
    } else {
        segments_intersect(a, b, c, d)
    }
}

/// Whether `poly` is a simple polygon (see [`simplicity_defect`]).
pub fn is_simple(poly: &[DVec2]) -> bool {
    simplicity_defect(poly).is_none()
}

/// Edges `a-b` and `b-c` share `b`; they overlap beyond it iff they are collinear and turn back.
fn adjacent_edges_overlap(a: DVec2, b: DVec2, c: DVec2) -> bool {
    orient_sign(a, b, c) == 0 && (a - b).dot(c - b) > 0.0
}

/// Whether `p`, known collinear with `a-b`, lies on the closed segment `a-b`.
fn on_segment(a: DVec2, b: DVec2, p: DVec2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Whether closed segments `a-b` and `c-d` share at least one point.
fn segments_intersect(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let o1 = orient_sign(a, b, c);
    let o2 = orient_sign(a, b, d);
    let o3 = orient_sign(c, d, a);
    let o4 = orient_sign(c, d, b);
    if o1 * o2 < 0 && o3 * o4 < 0 {
        return true;
    }
    (o1 == 0 && on_segment(a, b, c))
        || (o2 == 0 && on_segment(a, b, d))
        || (o3 == 0 && on_segment(c, d, a))
        || (o4 == 0 && on_segment(c, d, b))
}

/// How many times `poly` winds counter-clockwise around `p` (negative for clockwise turns).
/// Points on the boundary get the winding number of one side or the other.
pub fn winding_number(poly: &[DVec2], p: DVec2) -> i32 {
    let n = poly.len();
    let mut w = 0;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if a.y <= p.y {
            if b.y > p.y && orient(a, b, p) > 0.0 {
                w += 1;
            }
        } else if b.y <= p.y && orient(a, b, p) < 0.0 {
            w -= 1;
        }
    }
    w
}

/// The convex hull of `points` by Andrew's monotone chain: its vertices counter-clockwise,
/// starting at the lowest-x (then lowest-y) point, without collinear or repeated vertices.
/// Fewer than 3 distinct points give those points (0, 1 or 2); collinear points give the two
/// extreme ones.
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * pts.len());
    let half = |hull: &mut Vec<DVec2>, p: DVec2, floor: usize| {
        while hull.len() >= floor + 2
            && orient(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    };
    for &p in &pts {
        half(&mut hull, p, 0);
    }
    let lower_len = hull.len() - 1;
    for &p in pts.iter().rev().skip(1) {
        half(&mut hull, p, lower_len);
    }
    hull.pop();
    hull
}

/// The Feret diameters of a point set: `(min, max)`, the smallest width over all directions and
/// the largest distance between two points, by rotating calipers on the convex hull.
/// Fewer than 2 distinct points give `(0, 0)`; collinear points give `(0, length)`.
pub fn feret_diameters(points: &[DVec2]) -> (f64, f64) {
    let hull = convex_hull(points);
    let h = hull.len();
    match h {
        0 | 1 => return (0.0, 0.0),
        2 => return (0.0, hull[0].distance(hull[1])),
        _ => {}
    }
    let mut min_width = f64::INFINITY;
    let mut max_diameter: f64 = 0.0;
    let mut j = 1;
    for i in 0..h {
        let a = hull[i];
        let b = hull[(i + 1) % h];
        // Advance j to the vertex farthest from the line a-b; at most h steps in total per i
        // (bounded so that rounding can never make it loop).
        let mut steps = 0;
        while steps < h && orient(a, b, hull[(j + 1) % h]) > orient(a, b, hull[j]) {
            j = (j + 1) % h;
            steps += 1;
        }
        let edge = a.distance(b);
        if edge > 0.0 {
            min_width = min_width.min(orient(a, b, hull[j]) / edge);
        }
        max_diameter = max_diameter
            .max(a.distance(hull[j]))
            .max(b.distance(hull[j]));
    }
    if !min_width.is_finite() {
        min_width = 0.0;
    }
    (min_width, max_diameter)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn v(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    fn square() -> Vec<DVec2> {
        vec![v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 1.0)]
    }

    fn l_shape() -> Vec<DVec2> {
        vec![
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 1.0),
            v(1.0, 1.0),
            v(1.0, 2.0),
            v(0.0, 2.0),
        ]
    }

    fn bow_tie() -> Vec<DVec2> {
        vec![v(0.0, 0.0), v(1.0, 1.0), v(1.0, 0.0), v(0.0, 1.0)]
    }

    fn regular(n: usize, r: f64) -> Vec<DVec2> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                v(r * a.cos(), r * a.sin())
            })
            .collect()
    }

    #[test]
    fn centroid_known_answers() {
        assert_eq!(centroid(&square()), Some(v(0.5, 0.5)));
        let mut cw = square();
        cw.reverse();
        assert_eq!(centroid(&cw), Some(v(0.5, 0.5)));
        let c = centroid(&l_shape()).unwrap();
        assert!(c.distance(v(5.0 / 6.0, 5.0 / 6.0)) < 1e-12, "{c}");
        assert_eq!(centroid(&bow_tie()), None);
        assert_eq!(centroid(&[]), None);
    }

    #[test]
    fn signed_area_known_answers() {
        assert_eq!(signed_area(&square()), 1.0);
        let mut cw = square();
        cw.reverse();
        assert_eq!(signed_area(&cw), -1.0);
        assert_eq!(signed_area(&l_shape()), 3.0);
        assert_eq!(signed_area(&bow_tie()), 0.0);
        assert_eq!(signed_area(&[]), 0.0);
        assert_eq!(signed_area(&[v(0.0, 0.0), v(1.0, 1.0)]), 0.0);
        let hexagon = signed_area(&regular(6, 1.0));
        assert!((hexagon - 1.5 * 3f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn simplicity_known_answers() {
        assert!(is_simple(&square()));
        assert!(is_simple(&l_shape()));
        assert!(is_simple(&regular(200, 3.0)));
        assert_eq!(
            simplicity_defect(&bow_tie()),
            Some(SimplicityDefect::EdgesIntersect(0, 2))
        );
        assert_eq!(
            simplicity_defect(&[v(0.0, 0.0), v(1.0, 0.0)]),
            Some(SimplicityDefect::TooFewVertices)
        );
        let repeated = [v(0.0, 0.0), v(1.0, 0.0), v(1.0, 1.0), v(0.0, 0.0)];
        assert_eq!(
            simplicity_defect(&repeated),
            Some(SimplicityDefect::RepeatedVertex(0, 3))
        );
        // Vertex 4 touches edge 1 (from (2,0) to (2,2)) without being one of its vertices.
        let touching = [
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 2.0),
            v(0.0, 2.0),
            v(2.0, 1.0),
        ];
        assert_eq!(
            simplicity_defect(&touching),
            Some(SimplicityDefect::EdgesIntersect(1, 3))
        );
        // A degenerate triangle folds its closing edge back over the first two.
        let flat = [v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0)];
        assert!(!is_simple(&flat));
        // A spike: edges 1 and 2 are collinear and overlap (and edge 3 starts on edge 1).
        let spike = [
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 2.0),
            v(2.0, 1.0),
            v(0.0, 1.0),
        ];
        assert!(matches!(
            simplicity_defect(&spike),
            Some(SimplicityDefect::EdgesIntersect(1, 2 | 3))
        ));
        let _ = is_simple(&[v(f64::NAN, 0.0), v(1e308, 0.0), v(0.0, f64::INFINITY)]);
    }

    #[test]
    fn winding_numbers() {
        assert_eq!(winding_number(&square(), v(0.5, 0.5)), 1);
        assert_eq!(winding_number(&square(), v(1.5, 0.5)), 0);
        let mut cw = square();
        cw.reverse();
        assert_eq!(winding_number(&cw, v(0.5, 0.5)), -1);
        assert_eq!(winding_number(&l_shape(), v(1.5, 1.5)), 0);
        assert_eq!(winding_number(&l_shape(), v(0.5, 1.5)), 1);
        assert_eq!(winding_number(&bow_tie(), v(0.8, 0.5)), -1);
        assert_eq!(winding_number(&bow_tie(), v(0.2, 0.5)), 1);
        assert_eq!(winding_number(&bow_tie(), v(0.5, 0.2)), 0);
        let twice: Vec<DVec2> = regular(5, 1.0)
            .into_iter()
            .cycle()
            .step_by(2)
            .take(5)
            .collect();
        assert_eq!(winding_number(&twice, v(0.0, 0.0)), 2);
        assert_eq!(winding_number(&[], v(0.0, 0.0)), 0);
    }

    #[test]
    fn convex_hull_known_answers() {
        let mut pts = l_shape();
        pts.push(v(0.5, 0.5));
        pts.push(v(1.0, 0.0)); // collinear on the bottom edge
        assert_eq!(
            convex_hull(&pts),
            vec![
                v(0.0, 0.0),
                v(2.0, 0.0),
                v(2.0, 1.0),
                v(1.0, 2.0),
                v(0.0, 2.0)
            ]
        );
        let collinear = [v(2.0, 2.0), v(0.0, 0.0), v(1.0, 1.0), v(3.0, 3.0)];
        assert_eq!(convex_hull(&collinear), vec![v(0.0, 0.0), v(3.0, 3.0)]);
        assert_eq!(convex_hull(&[v(1.0, 1.0), v(1.0, 1.0)]), vec![v(1.0, 1.0)]);
        assert!(convex_hull(&[]).is_empty());
        assert_eq!(convex_hull(&regular(7, 1.0)).len(), 7);
    }

    #[test]
    fn feret_known_answers() {
        let rect = [v(0.0, 0.0), v(4.0, 0.0), v(4.0, 2.0), v(0.0, 2.0)];
        assert_eq!(feret_diameters(&rect), (2.0, 20f64.sqrt()));
        let (min, max) = feret_diameters(&square());
        assert_eq!((min, max), (1.0, 2f64.sqrt()));
        let (min, max) = feret_diameters(&regular(6, 1.0));
        assert!((min - 3f64.sqrt()).abs() < 1e-12 && (max - 2.0).abs() < 1e-12);
        let (min, max) = feret_diameters(&regular(3, 1.0));
        assert!((min - 1.5).abs() < 1e-12 && (max - 3f64.sqrt()).abs() < 1e-12);
        let collinear = [v(0.0, 0.0), v(1.0, 1.0), v(3.0, 3.0)];
        assert_eq!(feret_diameters(&collinear), (0.0, 18f64.sqrt()));
        assert_eq!(feret_diameters(&[v(1.0, 2.0)]), (0.0, 0.0));
        assert_eq!(feret_diameters(&[]), (0.0, 0.0));
        let _ = feret_diameters(&[v(f64::NAN, 0.0), v(1e308, -1e308), v(f64::INFINITY, 1.0)]);
    }

    fn brute_force_feret(points: &[DVec2]) -> (f64, f64) {
        let hull = convex_hull(points);
        let h = hull.len();
        let mut max: f64 = 0.0;
        for p in points {
            for q in points {
                max = max.max(p.distance(*q));
            }
        }
        let mut min = f64::INFINITY;
        for i in 0..h {
            let (a, b) = (hull[i], hull[(i + 1) % h]);
            let width = hull
                .iter()
                .map(|&p| orient(a, b, p) / a.distance(b))
                .fold(0.0, f64::max);
            min = min.min(width);
        }
        (min, max)
    }

    proptest! {
        #[test]
        fn feret_matches_brute_force(
            pts in prop::collection::vec((-10i32..10, -10i32..10), 3..30)
        ) {
            let pts: Vec<DVec2> = pts.iter().map(|&(x, y)| v(x as f64, y as f64)).collect();
            prop_assume!(convex_hull(&pts).len() >= 3);
            let (min, max) = feret_diameters(&pts);
            let (bmin, bmax) = brute_force_feret(&pts);
            prop_assert!((min - bmin).abs() < 1e-9, "min {} vs {}", min, bmin);
            prop_assert!((max - bmax).abs() < 1e-9, "max {} vs {}", max, bmax);
        }
    }
}

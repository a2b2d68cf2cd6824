//! The lumen's boundary in a cross-section plane (thesis sections 4.3.2 and 4.3.4): the zero
//! contour of the signed distance D, sampled on a square grid in the plane at sub-voxel
//! spacing and traced by marching squares, the component around the skeleton point kept.

use glam::DVec2;

use super::DistanceAt;
use crate::geometry::Frame;
use crate::geometry::polygon::{signed_area, winding_number};

/// The sampling square: its side is `3 r + voxel` (thesis: three local radii and a voxel),
/// sampled every `voxel / SUBDIVISION`.
pub const SUBDIVISION: f64 = 4.0;

/// The lumen's contour in the plane of `frame` (through its point, normal to its tangent),
/// in the frame's (u, v) = (normal, binormal) coordinates, counter-clockwise: the closed
/// zero curve of D that encloses the skeleton point, found by marching squares on D sampled
/// over the square of side 3 `radius` + `voxel` centred there. Points outside the square's
/// inscribed circle are dropped: they belong to a neighbouring branch or to the square's
/// edge, not to this lumen. `None` where no closed curve encloses the point or fewer than 8
/// points remain.
pub fn section_contour(
    distance: &DistanceAt<'_>,
    frame: &Frame,
    radius: f64,
    voxel: f64,
) -> Option<Vec<DVec2>> {
    let (contour, _) = contour_in_square(distance, frame, 3.0 * radius + voxel, voxel)?;
    Some(contour)
}

/// Most doublings of the square in [`whole_contour`].
pub const MAX_DOUBLINGS: usize = 3;

/// As [`section_contour`], for a lumen that may reach beyond the thesis's square (an
/// ellipse's long axis, a crescent's horns: D at the skeleton point is the lumen's smallest
/// half-width, not its extent): while the contour reaches the square's edge the square is
/// doubled, at most [`MAX_DOUBLINGS`] times and only while its half-diagonal stays within
/// `room` mm (how far the nearest other branch's lumen is; near a junction the contour is
/// the thesis's, clipped where the neighbour's lumen merges). Also says whether the contour
/// still reaches the last square's edge.
pub fn whole_contour(
    distance: &DistanceAt<'_>,
    frame: &Frame,
    radius: f64,
    voxel: f64,
    room: f64,
) -> Option<(Vec<DVec2>, bool)> {
    let mut side = 3.0 * radius + voxel;
    let (mut contour, mut clipped) = contour_in_square(distance, frame, side, voxel)?;
    for _ in 0..MAX_DOUBLINGS {
        if !clipped || side * std::f64::consts::SQRT_2 > room {
            break;
        }
        side *= 2.0;
        match contour_in_square(distance, frame, side, voxel) {
            Some(found) => (contour, clipped) = found,
            None => break,
        }
    }
    Some((contour, clipped))
}

/// The contour around the skeleton point in the square of `side` (see [`section_contour`]),
/// its points beyond the inscribed circle dropped, and whether the traced curve reached the
/// square's edge (the lumen goes on beyond it).
fn contour_in_square(
    distance: &DistanceAt<'_>,
    frame: &Frame,
    side: f64,
    voxel: f64,
) -> Option<(Vec<DVec2>, bool)> {
    let step = voxel / SUBDIVISION;
    let n = ((side / step).ceil() as usize).max(4) + 1;
    let half = 0.5 * step * (n - 1) as f64;
    let binormal = frame.binormal();
    let at = |i: usize, j: usize| DVec2::new(-half + step * i as f64, -half + step * j as f64);
    // The border is outside, so that every curve closes within the square.
    let values: Vec<f64> = (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            if i == 0 || j == 0 || i == n - 1 || j == n - 1 {
                return -1.0;
            }
            let q = at(i, j);
            let p = frame.point + frame.normal * q.x + binormal * q.y;
            distance(p).unwrap_or(-1.0)
        })
        .collect();
    let loops = marching_squares(&values, n, &|i, j| at(i, j));
    let best = loops
        .into_iter()
        .filter(|l| signed_area(l) > 0.0 && winding_number(l, DVec2::ZERO) != 0)
        .min_by(|a, b| signed_area(a).abs().total_cmp(&signed_area(b).abs()))?;
    // A curve that crosses the last cells before the border runs along it: the lumen was cut.
    let edge = half - 1.5 * step;
    let clipped = best.iter().any(|q| q.x.abs().max(q.y.abs()) >= edge);
    let kept: Vec<DVec2> = best.into_iter().filter(|q| q.length() <= half).collect();
    (kept.len() >= 8).then_some((kept, clipped))
}

/// The closed zero curves of `values` (n x n, row j at i + n j) by marching squares, each
/// counter-clockwise about the region where values are positive (holes clockwise), with
/// points at the linear interpolation of each crossing edge; `at(i, j)` places grid points.
/// Saddle cells are resolved by the value at the cell's centre (the mean of its corners),
/// so neighbouring cells always agree and every curve closes. Curves start at their
/// smallest grid edge, so the same values give the same points in the same order.
fn marching_squares(
    values: &[f64],
    n: usize,
    at: &dyn Fn(usize, usize) -> DVec2,
) -> Vec<Vec<DVec2>> {
    use std::collections::BTreeMap;
    // An edge of the grid: from (i, j) along x (false) or y (true).
    type Edge = (usize, usize, bool);
    let v = |i: usize, j: usize| values[i + n * j];
    let point = |e: Edge| {
        let (i, j, vertical) = e;
        let (i2, j2) = if vertical { (i, j + 1) } else { (i + 1, j) };
        let (a, b) = (v(i, j), v(i2, j2));
        let t = if a != b { a / (a - b) } else { 0.5 };
        at(i, j).lerp(at(i2, j2), t.clamp(0.0, 1.0))
    };
    let mut next: BTreeMap<Edge, Edge> = BTreeMap::new();
    for j in 0..n - 1 {
        for i in 0..n - 1 {
            // Corners counter-clockwise from (i, j); edges between them.
            let corners = [v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)];
            let edges: [Edge; 4] = [
                (i, j, false),
                (i + 1, j, true),
                (i, j + 1, false),
                (i, j, true),
            ];
            let inside: Vec<bool> = corners.iter().map(|&c| c > 0.0).collect();
            let centre = corners.iter().sum::<f64>() / 4.0 > 0.0;
            // Walking the cell's boundary counter-clockwise, the boundary leaves the inside
            // at an edge whose first corner is inside and enters it at the next crossing. A
            // curve with the inside on its left (counter-clockwise about the lumen) runs from
            // each leaving edge to an entering one.
            let crossings: Vec<(usize, bool)> = (0..4)
                .filter(|&k| inside[k] != inside[(k + 1) % 4])
                .map(|k| (k, inside[k]))
                .collect();
            match crossings.len() {
                2 => {
                    let (leave, enter) = if crossings[0].1 {
                        (crossings[0].0, crossings[1].0)
                    } else {
                        (crossings[1].0, crossings[0].0)
                    };
                    next.insert(edges[leave], edges[enter]);
                }
                4 => {
                    // A saddle: through the centre, the inside corners are joined when it is
                    // inside (each curve cuts off an outside corner), else each inside corner
                    // is cut off on its own.
                    for k in (0..4).filter(|&k| crossings[k].1) {
                        let partner = if centre { (k + 1) % 4 } else { (k + 3) % 4 };
                        next.insert(edges[crossings[k].0], edges[crossings[partner].0]);
                    }
                }
                _ => {}
            }
        }
    }
    let mut loops = Vec::new();
    while let Some((&start, _)) = next.iter().next() {
        let mut curve = Vec::new();
        let mut e = start;
        while let Some(f) = next.remove(&e) {
            curve.push(point(e));
            e = f;
            if e == start {
                break;
            }
        }
        if e == start && curve.len() >= 3 {
            loops.push(curve);
        }
    }
    loops
}

//! The skeleton of a segmented vessel tree by a probing sphere (thesis section 4.3.1).
//!
//! The input is the signed distance D to the lumen's boundary, positive inside (mm). From a
//! seed on the medial axis the probe moves along the vessel: at the current point p, of local
//! radius r = D(p), it samples D on a sphere of radius `sphere` r about p, within `cap` degrees
//! of the direction of motion. The sphere cuts the vessel ahead in a disc whose centre, where
//! the medial axis pierces the sphere, is where D is largest; that maximum, re-centred in the
//! plane normal to the new direction, is the next point. Where the sphere finds a second
//! maximum as deep as `branch_ratio` of the first, the vessel divides: the branch ends there
//! and each maximum starts a child branch. A branch ends at the boundary (no maximum with D
//! above `min_radius`), where it leaves the volume, where it runs into a branch already
//! traced (a loop), or where it turns back into itself (at the end of a lumen wider one way
//! than the other, along a flat ridge of D). The raw points are smoothed and resampled
//! next, by [`super::centerline`].

use std::f64::consts::PI;

use glam::DVec3;

use super::DistanceAt;
use super::contour::{section_contour, whole_contour};
use crate::geometry::polygon::centroid;
use crate::geometry::{Frame, any_normal};

/// How the probe moves and when it divides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeOptions {
    /// The probing sphere's radius as a multiple of the local radius D(p): above 1, so that
    /// it cuts the vessel ahead.
    pub sphere: f64,
    /// Maxima are sought within this angle of the direction of motion, degrees.
    pub cap: f64,
    /// Divisions are sought on a wider sphere, this multiple of the local radius, which
    /// sees the daughter vessels apart sooner than the stepping sphere.
    pub divide_sphere: f64,
    /// A second vessel on the wider sphere at least this fraction as deep as the first (and
    /// as the current point: two shallow remnants where a vessel ends are not a division)
    /// divides the branch; each vessel of a division is also at least two `min_radius`
    /// deep (two voxels: thinner, a daughter cannot be told from a tapering end's remnants).
    pub branch_ratio: f64,
    /// A step is taken to a maximum at least this fraction as deep as the current point; a
    /// shallower one (a narrowing, or the vessel's end) is retried on a sphere half the size,
    /// down to `min_step`, where the branch ends.
    pub depth_ratio: f64,
    /// The probe moves this fraction of the way to the maximum it found, so that the wider
    /// sphere looks for divisions often enough: a step as long as the sphere can carry the
    /// probe past a division into one daughter, from where the other is beside or behind
    /// it, not ahead.
    pub advance: f64,
    /// The boundary: a branch ends where no maximum is deeper than this, mm.
    pub min_radius: f64,
    /// The smallest step, mm (about a voxel).
    pub min_step: f64,
    /// Directions sampled on the whole sphere (the cap holds its share of them).
    pub directions: usize,
    /// Most steps per branch, and most branches.
    pub max_steps: usize,
    pub max_branches: usize,
}

impl ProbeOptions {
    /// Options for an image of voxel size `voxel` (the smallest spacing), mm.
    pub fn for_voxel(voxel: f64) -> ProbeOptions {
        ProbeOptions {
            sphere: 1.5,
            cap: 75.0,
            divide_sphere: 2.5,
            branch_ratio: 0.35,
            depth_ratio: 0.5,
            advance: 0.5,
            min_radius: voxel,
            min_step: voxel,
            directions: 4000,
            max_steps: 2000,
            max_branches: 64,
        }
    }
}

/// One branch of the skeleton as the probe found it.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbedBranch {
    /// Points along the medial axis, from the branch's start (its parent's end, for a
    /// child) to its end.
    pub points: Vec<DVec3>,
    /// D at each point: the inscribed radius, mm.
    pub radii: Vec<f64>,
    pub parent: Option<usize>,
    /// Whether the branch's start and end are free: the lumen's end or the image's edge,
    /// where the vessel stops, rather than a junction with its parent, its children or a
    /// branch it ran into.
    pub free_ends: [bool; 2],
}

/// An inscribed ball of the lumen: a point of a traced axis and D there, mm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ball {
    pub centre: DVec3,
    pub radius: f64,
}

/// The inscribed balls along an axis: its points with their radii.
fn balls<'a>(points: &'a [DVec3], radii: &'a [f64]) -> impl Iterator<Item = Ball> + 'a {
    points
        .iter()
        .zip(radii)
        .map(|(&centre, &radius)| Ball { centre, radius })
}

impl ProbedBranch {
    /// The branch's inscribed balls, from its start to its end.
    pub fn balls(&self) -> impl Iterator<Item = Ball> + '_ {
        balls(&self.points, &self.radii)
    }

    /// The median of the branch's radii, mm (`None` without points).
    pub fn median_radius(&self) -> Option<f64> {
        let mut radii = self.radii.clone();
        radii.sort_by(f64::total_cmp);
        radii.get(radii.len() / 2).copied()
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProbeError {
    #[error(
        "the seed ({0:.2}, {1:.2}, {2:.2}) is not inside the lumen (D = {3:.3} mm): give \
         --seed inside a vessel"
    )]
    SeedOutside(f64, f64, f64, f64),
    #[error("the probe found no vessel around the seed: no direction leads along the lumen")]
    NoDirection,
}

/// Fibonacci points on the unit sphere: nearly uniform directions.
fn sphere_directions(n: usize) -> Vec<DVec3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let a = golden * i as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// A maximum of D on the sphere: its point, direction from the centre and depth.
#[derive(Clone, Copy, Debug)]
struct Maximum {
    point: DVec3,
    direction: DVec3,
    depth: f64,
}

/// The vessels crossing the sphere of radius `radius` about `p`: the connected regions of
/// the sampled directions (within `cap` of `ahead`; all when `ahead` is `None`) where D
/// exceeds `min_radius`, each given by its deepest sample, deepest first. Two vessels
/// crossing the sphere are two regions, however close in angle, because the wall between
/// them is outside. A region touching the image's edge (a sample with no value) is dropped:
/// its deepest point may be that edge rather than a vessel's axis; so is a region deepest on
/// the cap's rim, a vessel leaving sideways, behind or beside the probe rather than ahead. A
/// region that reaches the rim but is deepest within the cap (a division's merged lumen,
/// wider than the sphere) is kept.
fn maxima(
    distance: &DistanceAt<'_>,
    p: DVec3,
    radius: f64,
    ahead: Option<DVec3>,
    directions: &[DVec3],
    options: &ProbeOptions,
) -> Vec<Maximum> {
    let cos_cap = options.cap.to_radians().cos();
    let samples: Vec<(DVec3, Option<f64>)> = directions
        .iter()
        .filter(|u| ahead.is_none_or(|a| u.dot(a) >= cos_cap))
        .map(|&u| (u, distance(p + u * radius)))
        .collect();
    let spacing = 2.0 * (4.0 / directions.len() as f64).sqrt();
    let neighbourhood = spacing.cos();
    let rim = (options.cap.to_radians() - spacing).cos();
    let inside = |k: usize| samples[k].1.is_some_and(|d| d > options.min_radius);
    let on_rim = |k: usize| ahead.is_some_and(|a| samples[k].0.dot(a) < rim);
    let mut region = vec![usize::MAX; samples.len()];
    let mut found = Vec::new();
    for seed in 0..samples.len() {
        if region[seed] != usize::MAX || !inside(seed) {
            continue;
        }
        let id = found.len();
        region[seed] = id;
        let mut stack = vec![seed];
        let mut deepest = seed;
        let mut at_edge = false;
        while let Some(k) = stack.pop() {
            if samples[k].1 > samples[deepest].1 {
                deepest = k;
            }
            for (n, (v, d)) in samples.iter().enumerate() {
                if samples[k].0.dot(*v) < neighbourhood || region[n] != usize::MAX {
                    continue;
                }
                if d.is_none() {
                    at_edge = true;
                } else if inside(n) {
                    region[n] = id;
                    stack.push(n);
                }
            }
        }
        let (u, d) = samples[deepest];
        found.push((
            Maximum {
                point: p + u * radius,
                direction: u,
                depth: d.unwrap_or(0.0),
            },
            at_edge || on_rim(deepest),
        ));
    }
    let mut found: Vec<Maximum> = found
        .into_iter()
        .filter(|(_, at_edge)| !at_edge)
        .map(|(m, _)| m)
        .collect();
    found.sort_by(|a, b| b.depth.total_cmp(&a.depth));
    found
}

/// `q` moved to the deepest point of D in the plane through it normal to `normal`, within
/// `reach` (pattern search, to a twentieth of `min_step`).
fn centre(
    distance: &DistanceAt<'_>,
    q: DVec3,
    normal: DVec3,
    reach: f64,
    min_step: f64,
) -> (DVec3, f64) {
    let e1 = normal.any_orthonormal_vector();
    let e2 = normal.cross(e1);
    let mut best = (q, distance(q).unwrap_or(f64::NEG_INFINITY));
    let mut step = 0.25 * reach;
    while step > 0.05 * min_step {
        let mut moved = false;
        for k in 0..8 {
            let a = PI / 4.0 * k as f64;
            let c = best.0 + (e1 * a.cos() + e2 * a.sin()) * step;
            if c.distance(q) > reach {
                continue;
            }
            if let Some(d) = distance(c)
                && d > best.1
            {
                best = (c, d);
                moved = true;
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    best
}

/// Where a branch starts: a point on the axis and the direction to go.
#[derive(Clone, Copy, Debug)]
struct Start {
    from: DVec3,
    from_radius: f64,
    towards: Maximum,
    parent: Option<usize>,
}

/// The skeleton of the vessel tree around `seed` (mm, world), from `distance`: D at a world
/// point, positive inside, `None` outside the image. The first branch runs through the seed
/// (its two directions joined); every other branch starts at its parent's end.
pub fn probe_skeleton(
    distance: &DistanceAt<'_>,
    seed: DVec3,
    options: &ProbeOptions,
) -> Result<Vec<ProbedBranch>, ProbeError> {
    let d0 = distance(seed)
        .filter(|d| d.is_finite())
        .unwrap_or(f64::NEG_INFINITY);
    if d0 <= options.min_radius {
        return Err(ProbeError::SeedOutside(seed.x, seed.y, seed.z, d0));
    }
    let directions = sphere_directions(options.directions);
    let (seed, r0) = deepest_near(distance, seed, d0, &directions, options);
    let (first, back) = ways(distance, seed, r0, &directions, options)?;
    let mut branches: Vec<ProbedBranch> = Vec::new();
    let mut queue: Vec<Start> = Vec::new();
    let forward = trace(distance, seed, r0, first, &directions, options, &branches);
    let mut root = ProbedBranch {
        points: vec![seed],
        radii: vec![r0],
        parent: None,
        free_ends: [true, forward.free],
    };
    // The way back is traced against the forward trace: near a vessel's end, the sphere's
    // second maximum may lie on the end's face or along a flat ridge of D beside the seed,
    // and a trace from there turns and runs down the vessel the forward trace went along.
    // Such a way back runs into the forward trace's tube, and is dropped.
    let ahead = [ProbedBranch {
        points: forward.points.clone(),
        radii: forward.radii.clone(),
        parent: None,
        free_ends: [true, forward.free],
    }];
    let backward = back
        .map(|back| trace(distance, seed, r0, back, &directions, options, &ahead))
        .filter(|backward| backward.free || !backward.divides.is_empty());
    if let Some(backward) = backward {
        // Both traces start at the seed: it is the last of the reversed way back.
        root.points = backward.points.iter().rev().copied().collect();
        root.radii = backward.radii.iter().rev().copied().collect();
        root.free_ends[0] = backward.free;
        // The way back may divide too: its children start where it ends, the root's start.
        queue.extend(backward.divides.into_iter().map(|m| Start {
            from: backward.end,
            from_radius: backward.end_radius,
            towards: m,
            parent: Some(0),
        }));
    }
    root.points.extend(forward.points.iter().skip(1));
    root.radii.extend(forward.radii.iter().skip(1));
    branches.push(centred(distance, root, options));
    queue.extend(forward.divides.into_iter().map(|m| Start {
        from: forward.end,
        from_radius: forward.end_radius,
        towards: m,
        parent: Some(0),
    }));
    while let Some(start) = queue.pop() {
        if branches.len() >= options.max_branches {
            break;
        }
        let traced = trace(
            distance,
            start.from,
            start.from_radius,
            start.towards,
            &directions,
            options,
            &branches,
        );
        if traced.points.len() < 2 {
            continue;
        }
        let index = branches.len();
        let branch = ProbedBranch {
            points: traced.points,
            radii: traced.radii,
            parent: start.parent,
            free_ends: [false, traced.free],
        };
        branches.push(centred(distance, branch, options));
        queue.extend(traced.divides.into_iter().map(|m| Start {
            from: traced.end,
            from_radius: traced.end_radius,
            towards: m,
            parent: Some(index),
        }));
    }
    Ok(branches)
}

/// The deepest point near `seed` (D there `d0`): the seed re-centred along 200 directions.
fn deepest_near(
    distance: &DistanceAt<'_>,
    seed: DVec3,
    d0: f64,
    directions: &[DVec3],
    options: &ProbeOptions,
) -> (DVec3, f64) {
    let mut best = (seed, d0);
    for u in &directions[..directions.len().min(200)] {
        let (c, d) = centre(distance, seed, *u, 0.5 * d0, options.min_step);
        if d > best.1 {
            best = (c, d);
        }
    }
    best
}

/// The two ways along the vessel from a seed `seed` of radius `r0`: the deepest maximum on
/// the whole sphere, and the deepest roughly opposite it (none at a vessel's end). Where the
/// sphere lies inside the lumen all round but for two sides (an ellipse's short axis), the
/// lumen on it is one region with one maximum; the way back is then the deepest within the
/// cap about the opposite direction.
fn ways(
    distance: &DistanceAt<'_>,
    seed: DVec3,
    r0: f64,
    directions: &[DVec3],
    options: &ProbeOptions,
) -> Result<(Maximum, Option<Maximum>), ProbeError> {
    let around = maxima(
        distance,
        seed,
        (options.sphere * r0).max(options.min_step),
        None,
        directions,
        options,
    );
    let first = *around.first().ok_or(ProbeError::NoDirection)?;
    let opposite = |m: &&Maximum| m.direction.dot(first.direction) < 0.0;
    let back = around.iter().skip(1).find(opposite).copied().or_else(|| {
        maxima(
            distance,
            seed,
            (options.sphere * r0).max(options.min_step),
            Some(-first.direction),
            directions,
            options,
        )
        .iter()
        .find(opposite)
        .copied()
    });
    Ok((first, back))
}

/// Adds to `branches` the vessel through `seed`, a point of a lumen the probe passed by:
/// a daughter that leaves a division backwards, seen from the other daughter (the probe
/// looks within `cap` of its heading; from a seed in the carotid's bulb it runs down the
/// internal carotid and the common one past the external carotid, which leaves upwards).
/// The vessel is traced both ways from the seed; the way that runs into a branch joins it,
/// at that branch's point nearest to where it ran in, and the branch is split there, so
/// that every child still starts at its parent's end: the first half keeps the branch's
/// index, start and parent, and the second half and the new vessel are its children.
/// Returns [`Missed::Joined`] when it did, else what was traced ([`Missed::Apart`]).
pub fn add_missed(
    distance: &DistanceAt<'_>,
    branches: &mut Vec<ProbedBranch>,
    seed: DVec3,
    options: &ProbeOptions,
) -> Missed {
    let d0 = distance(seed).filter(|d| d.is_finite()).unwrap_or(0.0);
    let alone = |centre: DVec3, r: f64| {
        Missed::Apart(vec![Ball {
            centre,
            radius: r.max(options.min_radius),
        }])
    };
    if d0 <= options.min_radius || branches.is_empty() {
        return alone(seed, d0);
    }
    let directions = sphere_directions(options.directions);
    let (seed, r0) = deepest_near(distance, seed, d0, &directions, options);
    let Ok((first, back)) = ways(distance, seed, r0, &directions, options) else {
        return alone(seed, r0);
    };
    let met = |t: &Traced| !t.free && t.divides.is_empty();
    let forward = trace(distance, seed, r0, first, &directions, options, branches);
    let backward = back.map(|b| trace(distance, seed, r0, b, &directions, options, branches));
    let apart = || {
        let traced = std::iter::once(&forward).chain(&backward);
        Missed::Apart(traced.flat_map(|t| balls(&t.points, &t.radii)).collect())
    };
    // Points and radii from the end that met a branch to the other end.
    let (mut points, mut radii, far_free) = match &backward {
        Some(backward) if met(backward) => {
            let mut points: Vec<DVec3> = backward.points.iter().rev().copied().collect();
            let mut radii: Vec<f64> = backward.radii.iter().rev().copied().collect();
            points.extend(forward.points.iter().skip(1));
            radii.extend(forward.radii.iter().skip(1));
            (points, radii, forward.free)
        }
        _ if met(&forward) => {
            let mut points: Vec<DVec3> = forward.points.iter().rev().copied().collect();
            let mut radii: Vec<f64> = forward.radii.iter().rev().copied().collect();
            if let Some(backward) = &backward {
                points.extend(backward.points.iter().skip(1));
                radii.extend(backward.radii.iter().skip(1));
            }
            (points, radii, backward.as_ref().is_none_or(|b| b.free))
        }
        _ => return apart(),
    };
    let Some(&meeting) = points.first() else {
        return apart();
    };
    let Some((k, j)) = nearest_point(branches, meeting) else {
        return apart();
    };
    let parent = &branches[k];
    let n = parent.points.len();
    if n < 3 {
        return apart();
    }
    let j = j.clamp(1, n - 2);
    let junction = (parent.points[j], parent.radii[j]);
    let (first_end, last_end) = (parent.points[0], parent.points[n - 1]);
    let second = ProbedBranch {
        points: parent.points[j..].to_vec(),
        radii: parent.radii[j..].to_vec(),
        parent: Some(k),
        free_ends: [false, parent.free_ends[1]],
    };
    let second_index = branches.len();
    for child in branches.iter_mut().filter(|c| c.parent == Some(k)) {
        let start = child.points[0];
        if start.distance(last_end) < start.distance(first_end) {
            child.parent = Some(second_index);
        }
    }
    let first_half = &mut branches[k];
    first_half.points.truncate(j + 1);
    first_half.radii.truncate(j + 1);
    first_half.free_ends[1] = false;
    branches.push(second);
    points.insert(0, junction.0);
    radii.insert(0, junction.1);
    let vessel = ProbedBranch {
        points,
        radii,
        parent: Some(k),
        free_ends: [false, far_free],
    };
    branches.push(centred(distance, vessel, options));
    Missed::Joined
}

/// What [`add_missed`] made of its seed.
#[derive(Clone, Debug, PartialEq)]
pub enum Missed {
    /// The vessel through it joined a branch and was added.
    Joined,
    /// It is in a lumen that meets no branch (a vessel of its own), or in none that leads
    /// anywhere: the inscribed balls of what was traced from it, at least its own, which the
    /// search for passed-by vessels then leaves out.
    Apart(Vec<Ball>),
}

/// The branch and point index of `branches`' point nearest to `p`.
fn nearest_point(branches: &[ProbedBranch], p: DVec3) -> Option<(usize, usize)> {
    branches
        .iter()
        .enumerate()
        .flat_map(|(k, b)| {
            b.points
                .iter()
                .enumerate()
                .map(move |(j, q)| (k, j, q.distance(p)))
        })
        .min_by(|a, b| a.2.total_cmp(&b.2))
        .map(|(k, j, _)| (k, j))
}

/// A traced stretch of vessel: its points from `from` on, and the maxima where it divides.
struct Traced {
    points: Vec<DVec3>,
    radii: Vec<f64>,
    end: DVec3,
    end_radius: f64,
    divides: Vec<Maximum>,
    /// Whether it ended free (see [`ProbedBranch::free_ends`]) rather than dividing or
    /// meeting a branch.
    free: bool,
}

/// Follows the vessel from `from` towards `first` until it ends, divides, leaves the image
/// or meets one of `branches`.
fn trace(
    distance: &DistanceAt<'_>,
    from: DVec3,
    from_radius: f64,
    first: Maximum,
    directions: &[DVec3],
    options: &ProbeOptions,
    branches: &[ProbedBranch],
) -> Traced {
    let mut points = vec![from];
    let mut radii = vec![from_radius];
    let mut next = first;
    let mut free = true;
    for _ in 0..options.max_steps {
        let (p, r) = centre(
            distance,
            next.point,
            next.direction,
            0.5 * next.depth.max(options.min_step),
            options.min_step,
        );
        if met(branches, p, from, 2.0 * options.sphere * from_radius) {
            free = false;
            break;
        }
        if let Some(k) = turned_back(&points, &radii, p, 2.0 * options.sphere * r) {
            let Some(course) = (points[(k + 1).min(points.len() - 1)]
                - points[k.saturating_sub(1)])
            .try_normalize() else {
                break;
            };
            let ahead = |j: usize| (points[j] - points[k]).dot(course);
            let apex = (k..points.len())
                .max_by(|&a, &b| ahead(a).total_cmp(&ahead(b)))
                .unwrap_or(k);
            points.truncate(apex + 1);
            radii.truncate(apex + 1);
            let clear = 2.0 * options.sphere * from_radius;
            run_out(distance, &mut points, &mut radii, course, options, |q| {
                met(branches, q, from, clear)
            });
            break;
        }
        let heading = (p - *points.last().unwrap_or(&from))
            .try_normalize()
            .unwrap_or(next.direction);
        points.push(p);
        radii.push(r);
        let mut ahead = Vec::new();
        let mut radius = (options.sphere * r).max(options.min_step);
        while radius >= options.min_step {
            ahead = maxima(distance, p, radius, Some(heading), directions, options);
            if ahead
                .first()
                .is_some_and(|m| m.depth >= options.depth_ratio * r)
            {
                break;
            }
            ahead.clear();
            radius *= 0.5;
        }
        let Some(&best) = ahead.first() else {
            let clear = 2.0 * options.sphere * from_radius;
            run_out(distance, &mut points, &mut radii, heading, options, |q| {
                met(branches, q, from, clear)
            });
            break;
        };
        let wide = maxima(
            distance,
            p,
            options.divide_sphere * r,
            Some(heading),
            directions,
            options,
        );
        let deepest = wide.first().map_or(0.0, |m| m.depth).max(r);
        let divides: Vec<Maximum> = wide
            .iter()
            .filter(|m| m.depth >= (options.branch_ratio * deepest).max(2.0 * options.min_radius))
            .copied()
            .collect();
        if divides.len() > 1 {
            return Traced {
                end: p,
                end_radius: r,
                points,
                radii,
                divides,
                free: false,
            };
        }
        next = Maximum {
            point: p + (best.point - p) * options.advance,
            ..best
        };
    }
    let end = *points.last().unwrap_or(&from);
    let end_radius = *radii.last().unwrap_or(&from_radius);
    Traced {
        points,
        radii,
        end,
        end_radius,
        divides: Vec::new(),
        free,
    }
}

/// The last stretch of a branch whose sphere finds no vessel ahead: the sphere, a radius
/// and a half ahead, stops that far short of a blunt end (or the image's edge), and a
/// sphere smaller than the vessel lies wholly inside it. Steps of a quarter of the local
/// radius (at least `min_step`) straight along the heading go on while D stays above
/// `min_radius`, inside the image and clear of other branches (`blocked`): the branch then
/// ends within about a voxel of where the lumen does. The steps are not re-centred on D's
/// maximum, which near a blunt end is the point farthest from the end's face, not the axis;
/// [`centred`] puts them on the axis.
fn run_out(
    distance: &DistanceAt<'_>,
    points: &mut Vec<DVec3>,
    radii: &mut Vec<f64>,
    heading: DVec3,
    options: &ProbeOptions,
    blocked: impl Fn(DVec3) -> bool,
) {
    for _ in 0..options.max_steps {
        let (Some(&p), Some(&r)) = (points.last(), radii.last()) else {
            return;
        };
        let q = p + heading * (0.25 * r).max(options.min_step);
        let d = distance(q).unwrap_or(f64::NEG_INFINITY);
        if d <= options.min_radius || blocked(q) {
            return;
        }
        points.push(q);
        radii.push(d);
    }
}

/// `branch` resampled every `min_step` along the C^2 spline through its points, each point
/// but the joined ends moved (two rounds) to the centroid of the lumen's cross-section in
/// its normal plane ([`section_contour`]): the probe's steps are a radius and more long, a
/// spline through so few points cuts the vessel's bends and its first stretch after a
/// division, and D's maxima, trilinear between voxel centres, sit on the voxel grid; the
/// contour is sub-voxel. Joined ends stay put: a child starts exactly where its parent ends;
/// free ends are made straight ([`straighten_free_ends`]).
fn centred(
    distance: &DistanceAt<'_>,
    branch: ProbedBranch,
    options: &ProbeOptions,
) -> ProbedBranch {
    let Ok(line) = crate::geometry::Centerline::new(&branch.points) else {
        return branch;
    };
    let n = (line.length() / options.min_step).ceil().max(1.0) as usize;
    let mut points: Vec<DVec3> = (0..=n)
        .map(|i| line.point(line.length() * i as f64 / n as f64))
        .collect();
    for _ in 0..2 {
        let before = points.clone();
        for i in 0..points.len() {
            if (i == 0 && !branch.free_ends[0]) || (i == n && !branch.free_ends[1]) {
                continue;
            }
            let (a, b) = (before[i.saturating_sub(1)], before[(i + 1).min(n)]);
            let Some(tangent) = (b - a).try_normalize() else {
                continue;
            };
            let Some(radius) = distance(before[i]).filter(|&d| d > options.min_radius) else {
                continue;
            };
            let frame = Frame {
                point: before[i],
                tangent,
                normal: any_normal(tangent),
            };
            let centre = section_contour(distance, &frame, radius, options.min_step)
                .and_then(|contour| centroid(&contour));
            if let Some(c) = centre.filter(|c| c.length() < radius) {
                points[i] = frame.point + frame.normal * c.x + frame.binormal() * c.y;
            }
        }
    }
    straighten_free_ends(
        distance,
        &mut points,
        &branch,
        line.length() / n as f64,
        options,
    );
    let radii = points.iter().map(|&p| distance(p).unwrap_or(0.0)).collect();
    ProbedBranch {
        points,
        radii,
        ..branch
    }
}

/// How much further than its median radius a lumen reaches from the axis, at most, for
/// [`straighten_free_ends`] to take it as round: above what round vessels' ends reach, below
/// what an ellipse's or a crescent's do (figures: docs/reconstruction.md, "Free ends").
const FLAT: f64 = 1.5;

/// The last stretch of each free end of `points` (`step` mm apart) made straight, along
/// the line the centred points held a further stretch before it. Near a free end D is the
/// distance to the end's face and the normal plane cuts that face: the cross-section's
/// centroid there is the part of the lumen in front of the face, off the axis, and following
/// it would hook the centreline's end in its last few millimetres, and the sections'
/// planes, turning with it, would break the PSP weights' partition of unity into rings. A tilted plane cuts the face as far from the end as the lumen reaches from
/// its axis: the stretch is a median radius of `branch`, or, where the lumen is flat (the
/// farthest point of its whole contour, [`whole_contour`], two median radii from the end,
/// is more than [`FLAT`] median radii out), that reach, since a median radius's stretch
/// leaves a flat lumen's end hooked (figures: docs/reconstruction.md, "Free ends"). Points
/// of the straight run where D is below 0 (outside the lumen; not where D is unknown, past
/// the image's edge) are dropped.
fn straighten_free_ends(
    distance: &DistanceAt<'_>,
    points: &mut Vec<DVec3>,
    branch: &ProbedBranch,
    step: f64,
    options: &ProbeOptions,
) {
    let Some(median) = branch.median_radius() else {
        return;
    };
    let n = points.len();
    let stretch = |length: f64| {
        let m = (length / step).ceil();
        (m.is_finite() && m >= 1.0 && (n as f64) > 3.0 * m + 1.0).then_some(m as usize)
    };
    let Some(inner) = stretch(median) else {
        return;
    };
    let mut straightened = [0, 0];
    for (end, straight) in straightened.iter_mut().enumerate() {
        if !branch.free_ends[end] {
            continue;
        }
        let at = |i: usize| if end == 0 { i } else { n - 1 - i };
        let reach = (points[at(2 * inner)] - points[at(3 * inner)])
            .try_normalize()
            .and_then(|tangent| {
                let frame = Frame {
                    point: points[at(2 * inner)],
                    tangent,
                    normal: any_normal(tangent),
                };
                whole_contour(distance, &frame, median, options.min_step, f64::INFINITY)
            })
            .map_or(0.0, |(contour, _)| {
                contour.iter().map(|q| q.length()).fold(0.0, f64::max)
            });
        let length = if reach > FLAT * median { reach } else { median };
        let Some(m) = stretch(length) else {
            continue;
        };
        let (anchor, behind) = (points[at(m)], points[at(2 * m)]);
        let Some(direction) = (anchor - behind).try_normalize() else {
            continue;
        };
        for i in 0..m {
            points[at(i)] = anchor + direction * (step * (m - i) as f64);
        }
        *straight = m;
    }
    // The straight run is the hook's chord laid out at its arc's length: it ends where the
    // lumen does (at the image's edge, where D is not known, it runs to the edge as before).
    let outside = |p: &DVec3| distance(*p).is_some_and(|d| d <= 0.0);
    let back = points[n - straightened[1]..]
        .iter()
        .rev()
        .take_while(|p| outside(p))
        .count();
    points.truncate(n - back);
    let front = points[..straightened[0]]
        .iter()
        .take_while(|p| outside(p))
        .count();
    points.drain(..front);
}

/// The latest point of a trace (`points`, radii `radii`) more than `clear` mm back along
/// it whose inscribed ball holds `p`: where a trace that turned back runs into itself. At a
/// vessel's end whose cross-section is longer one way than the other (an ellipse's long
/// axis, a crescent's arc), D's maximum within the cap lies sideways, along that flat
/// ridge; a few such steps turn the probe round, and it would run back down the vessel it
/// came up. A vessel cannot turn back within its own radius, so the trace ends there: at
/// the turn's apex (its point farthest along the course it had where it ran into itself),
/// run out along that course.
fn turned_back(points: &[DVec3], radii: &[f64], p: DVec3, clear: f64) -> Option<usize> {
    let mut behind = 0.0;
    let mut last = p;
    for k in (0..points.len()).rev() {
        behind += last.distance(points[k]);
        last = points[k];
        if behind > clear && p.distance(points[k]) < radii[k] {
            return Some(k);
        }
    }
    None
}

/// Whether `p` lies in the tube of a branch already traced (within the radius of one of its
/// points), leaving out the points within `clear` of `start`, where the branch being traced
/// leaves its parent and siblings by design.
fn met(branches: &[ProbedBranch], p: DVec3, start: DVec3, clear: f64) -> bool {
    branches.iter().any(|b| {
        b.points
            .iter()
            .zip(&b.radii)
            .any(|(q, r)| q.distance(start) > clear && q.distance(p) < *r)
    })
}

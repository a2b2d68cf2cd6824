//! Paths through a scene's branch tree, as the area plots draw them: each branch the child of
//! the one before, on one continuous s axis that runs on from where each child leaves its
//! parent. `angioscope area --plot` and the explorer's panel both place their curves by
//! [`path_spans`].

use anyhow::Result;

use super::branch_centerline;
use crate::scene::Scene;

/// The spacing at which [`leaves_at`] samples the parent's centreline, mm.
const LEAVE_STEP: f64 = 0.05;

/// Where a path runs on one of its branches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathSpan {
    pub branch: usize,
    /// The path's s at which the span begins, mm.
    pub offset: f64,
    /// The branch's s the path runs over, `from <= to` (a parent stops where the path's next
    /// branch leaves it).
    pub from: f64,
    pub to: f64,
    /// Whether the path runs against the branch's s (a first branch whose child leaves nearer
    /// its start than its end): then `to` is at `offset` and `from` at `offset + to - from`,
    /// else the reverse.
    pub reversed: bool,
}

impl PathSpan {
    /// The path's s of the branch's `s`.
    pub fn path_s(&self, s: f64) -> f64 {
        if self.reversed {
            self.offset + (self.to - s)
        } else {
            self.offset + (s - self.from)
        }
    }

    /// The branch's s of the path's `s`.
    pub fn branch_s(&self, s: f64) -> f64 {
        if self.reversed {
            self.to - (s - self.offset)
        } else {
            self.from + (s - self.offset)
        }
    }

    /// The path's s where the span ends.
    pub fn end(&self) -> f64 {
        self.offset + (self.to - self.from)
    }
}

/// The spans of the path through `branches` (each the child of the one before), `length`
/// giving each branch's length (mm, as its area curve measures it). The path enters each
/// branch at its start and leaves it where the next leaves it ([`leaves_at`]), except a first
/// branch whose child leaves nearer its start than its end: that one is run from its end.
pub fn path_spans(
    scene: &Scene,
    branches: &[usize],
    length: impl Fn(usize) -> f64,
) -> Result<Vec<PathSpan>> {
    let mut spans = Vec::with_capacity(branches.len());
    let mut offset = 0.0;
    for (k, &branch) in branches.iter().enumerate() {
        let length = length(branch);
        let cut = match branches.get(k + 1) {
            Some(&child) => Some(leaves_at(scene, branch, child)?),
            None => None,
        };
        let (from, to, reversed) = match cut {
            Some(cut) if k == 0 && cut < length / 2.0 => (cut, length, true),
            Some(cut) => (0.0, cut, false),
            None => (0.0, length, false),
        };
        let span = PathSpan {
            branch,
            offset,
            from,
            to,
            reversed,
        };
        offset = span.end();
        spans.push(span);
    }
    Ok(spans)
}

/// The branches of `scene` whose parent is `branch`, in index order.
pub fn children(scene: &Scene, branch: usize) -> Vec<usize> {
    (0..scene.branches.len())
        .filter(|&c| scene.branches[c].parent == Some(branch))
        .collect()
}

/// Every path from a root (a branch without a parent) to a leaf (a branch without children),
/// roots and children in index order.
pub fn root_to_leaf_paths(scene: &Scene) -> Vec<Vec<usize>> {
    let mut paths = Vec::new();
    let mut stack: Vec<Vec<usize>> = (0..scene.branches.len())
        .rev()
        .filter(|&b| scene.branches[b].parent.is_none())
        .map(|b| vec![b])
        .collect();
    while let Some(path) = stack.pop() {
        let last = path[path.len() - 1];
        let next = children(scene, last);
        for &c in next.iter().rev() {
            let mut longer = path.clone();
            longer.push(c);
            stack.push(longer);
        }
        if next.is_empty() {
            paths.push(path);
        }
    }
    paths
}

/// The root-to-leaf path through `branch`: its ancestors from its root, then, from `branch`
/// down, at each division the child that leads to `toward` where `toward` descends from it
/// (the leaf of the path shown before, so that a camera flying back up a path keeps the path
/// it came along), else the child of the largest `size` (the main vessel: its mean area),
/// the lower index on a tie.
pub fn path_through(
    scene: &Scene,
    branch: usize,
    toward: Option<usize>,
    size: impl Fn(usize) -> f64,
) -> Vec<usize> {
    let mut path = vec![branch];
    let mut up = branch;
    while let Some(parent) = scene.branches[up].parent
        && path.len() <= scene.branches.len()
    {
        path.insert(0, parent);
        up = parent;
    }
    let mut down = branch;
    loop {
        let next = children(scene, down);
        let toward_child = toward.and_then(|leaf| {
            next.iter()
                .copied()
                .find(|&c| descends_from(scene, leaf, c))
        });
        let chosen = toward_child.or_else(|| {
            next.iter()
                .copied()
                .reduce(|a, b| if size(b) > size(a) { b } else { a })
        });
        match chosen {
            Some(c) if path.len() <= scene.branches.len() => {
                path.push(c);
                down = c;
            }
            _ => return path,
        }
    }
}

/// The leaves of the tree below `branch` (itself where it has no children), in index order:
/// the ends a path through it may run to.
pub fn leaves_below(scene: &Scene, branch: usize) -> Vec<usize> {
    (0..scene.branches.len())
        .filter(|&b| children(scene, b).is_empty() && descends_from(scene, b, branch))
        .collect()
}

/// Whether `branch` is `ancestor` or lies below it.
pub fn descends_from(scene: &Scene, branch: usize, ancestor: usize) -> bool {
    let mut at = Some(branch);
    for _ in 0..=scene.branches.len() {
        match at {
            Some(b) if b == ancestor => return true,
            Some(b) => at = scene.branches.get(b).and_then(|b| b.parent),
            None => return false,
        }
    }
    false
}

/// Where `child` leaves `parent`: the parent's s (sampled every 0.05 mm) whose
/// centreline point is nearest the child's first centreline point.
pub fn leaves_at(scene: &Scene, parent: usize, child: usize) -> Result<f64> {
    let parent_line = branch_centerline(scene, parent)?;
    let start = branch_centerline(scene, child)?.point(0.0);
    let length = parent_line.length();
    let n = (length / LEAVE_STEP).ceil().max(1.0) as usize;
    let nearest = (0..=n)
        .map(|k| length * k as f64 / n as f64)
        .min_by(|&a, &b| {
            let da = parent_line.point(a).distance_squared(start);
            let db = parent_line.point(b).distance_squared(start);
            da.total_cmp(&db)
        })
        .unwrap_or(length);
    Ok(nearest)
}

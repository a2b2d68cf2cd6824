//! The skeleton as a tree the camera can travel: each branch's centreline, where it leaves its
//! parent, and how wide it is (the autopilot takes the larger branch at a bifurcation).

use glam::DVec3;

use crate::analysis::branch_centerline;
use crate::geometry::Centerline;
use crate::geometry::polygon::signed_area;
use crate::scene::Scene;

/// A point of the skeleton: arc length `s` (mm) along branch `branch`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Place {
    pub branch: usize,
    pub s: f64,
}

/// One branch of the skeleton tree.
#[derive(Clone, Debug)]
pub struct SkeletonBranch {
    pub name: String,
    pub centerline: Centerline,
    pub parent: Option<usize>,
    /// Where the branch leaves its parent: the parent's arc length nearest to this branch's
    /// first point (0 for a root).
    pub junction: f64,
    /// The branches that leave this one, in increasing [`SkeletonBranch::junction`].
    pub children: Vec<usize>,
    /// The median area of its sections' polygons, mm^2: the branch's size.
    pub size: f64,
}

/// The scene's branches as a tree. Branches whose centreline cannot be built (scene-format.md
/// allows none such in a valid scene) are absent: [`Skeleton::branch`] gives `None`.
#[derive(Clone, Debug, Default)]
pub struct Skeleton {
    pub branches: Vec<Option<SkeletonBranch>>,
}

impl Skeleton {
    pub fn new(scene: &Scene) -> Skeleton {
        let mut branches: Vec<Option<SkeletonBranch>> = scene
            .branches
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let centerline = branch_centerline(scene, i).ok()?;
                let mut areas: Vec<f64> = b
                    .sections
                    .iter()
                    .map(|s| {
                        let poly: Vec<_> = s.polygon.iter().map(|&v| v.into()).collect();
                        signed_area(&poly).abs()
                    })
                    .collect();
                areas.sort_by(f64::total_cmp);
                Some(SkeletonBranch {
                    name: b.name.clone(),
                    centerline,
                    parent: b.parent.filter(|&p| p < scene.branches.len() && p != i),
                    junction: 0.0,
                    children: Vec::new(),
                    size: areas.get(areas.len() / 2).copied().unwrap_or(0.0),
                })
            })
            .collect();
        for i in 0..branches.len() {
            let Some(start) = branches[i].as_ref().map(|b| b.centerline.point(0.0)) else {
                continue;
            };
            let parent = branches[i].as_ref().and_then(|b| b.parent);
            let junction = parent
                .and_then(|p| branches[p].as_ref())
                .map(|p| p.centerline.nearest(start).0);
            match (parent, junction) {
                (Some(_), Some(j)) => branches[i].as_mut().map(|b| b.junction = j),
                _ => branches[i].as_mut().map(|b| b.parent = None),
            };
        }
        for i in 0..branches.len() {
            if let Some(p) = branches[i].as_ref().and_then(|b| b.parent)
                && let Some(b) = branches[p].as_mut()
            {
                b.children.push(i)
            }
        }
        let junctions: Vec<f64> = branches
            .iter()
            .map(|b| b.as_ref().map_or(0.0, |b| b.junction))
            .collect();
        for b in branches.iter_mut().flatten() {
            b.children
                .sort_by(|&x, &y| junctions[x].total_cmp(&junctions[y]));
        }
        Skeleton { branches }
    }

    pub fn branch(&self, i: usize) -> Option<&SkeletonBranch> {
        self.branches.get(i)?.as_ref()
    }

    /// The roots: branches without a parent, in scene order.
    pub fn roots(&self) -> Vec<usize> {
        (0..self.branches.len())
            .filter(|&i| self.branch(i).is_some_and(|b| b.parent.is_none()))
            .collect()
    }

    /// The world point of `place` (its s clamped to the branch), `None` for a missing branch.
    pub fn point(&self, place: Place) -> Option<DVec3> {
        Some(self.branch(place.branch)?.centerline.point(place.s))
    }

    /// The unit tangent at `place`.
    pub fn tangent(&self, place: Place) -> Option<DVec3> {
        Some(self.branch(place.branch)?.centerline.tangent(place.s))
    }

    /// The skeleton point nearest to `p` and its distance; `None` for an empty skeleton or a
    /// non-finite `p`.
    pub fn nearest(&self, p: DVec3) -> Option<(Place, f64)> {
        self.branches
            .iter()
            .enumerate()
            .filter_map(|(i, b)| {
                let (s, d) = b.as_ref()?.centerline.nearest(p);
                d.is_finite().then_some((Place { branch: i, s }, d))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The chain of branches from a root down to `branch`, root first.
    pub fn lineage(&self, branch: usize) -> Vec<usize> {
        let mut chain = vec![branch];
        while let Some(p) = self.branch(*chain.last().unwrap()).and_then(|b| b.parent) {
            if chain.contains(&p) || chain.len() > self.branches.len() {
                break;
            }
            chain.push(p);
        }
        chain.reverse();
        chain
    }

    /// The far ends a tour of the tree under `root` visits, depth first: for each branch,
    /// its children in increasing junction s, then its own end where it has no children or
    /// runs on more than [`CONTINUATION`] past its last one.
    pub fn ends_depth_first(&self, root: usize) -> Vec<Place> {
        let mut ends = Vec::new();
        let mut seen = vec![false; self.branches.len()];
        self.visit(root, &mut seen, &mut ends);
        ends
    }

    fn visit(&self, i: usize, seen: &mut [bool], ends: &mut Vec<Place>) {
        let Some(b) = self.branch(i) else { return };
        if std::mem::replace(&mut seen[i], true) {
            return;
        }
        for &c in &b.children {
            self.visit(c, seen, ends);
        }
        let length = b.centerline.length();
        let last = b
            .children
            .iter()
            .filter_map(|&c| self.branch(c))
            .map(|c| c.junction);
        if last.fold(f64::NEG_INFINITY, f64::max) < length - CONTINUATION {
            ends.push(Place {
                branch: i,
                s: length,
            });
        }
    }
}

/// A parent that runs on this far (mm) past its last child's junction has an end of its own.
pub const CONTINUATION: f64 = 1.0;

//! A skeleton from centrelines another tool computed: vmtk's `vmtkcenterlines`, SlicerVMTK's
//! Extract Centerline, or branches already split by `vmtkbranchextractor` (`reconstruct
//! --centerlines`), so that a user keeps the centreline they trust and the reconstruction
//! fits its sections along it.
//!
//! vmtk writes one polyline per outlet, each from the inlet to its outlet, so the lines share
//! their way from the inlet to each division point by point and then part. The skeleton the
//! sections are fitted on is a tree of branches as the probing sphere makes it
//! ([`ProbedBranch`]): a parent ends at a division and its children start at its end. So the
//! lines are taken in order and each is laid onto the tree built so far ([`skeleton_tree`]):
//! - its points from the start that lie within [`SHARED`] of the local radius of the tree's
//!   lines are the tree's, not new; the line leaves the tree at the last of them;
//! - a line that does not start on the tree, but inside a branch's inscribed radius (a branch
//!   file, whose child starts at its parent's end or on its wall), leaves the tree at the
//!   branch point nearest its start; any other line starts a tree of its own (a root);
//! - where the line leaves a branch short of its ends, the branch is split there: it ends at
//!   the division, its rest becomes a child that keeps its children at the end, and the new
//!   line another child. Within [`END_REACH`] radii of a branch's end, a root's start or a
//!   child's start (lines written from a division leave it side by side) the line leaves
//!   from that end instead, so that no stub of a branch is made;
//! - a line that is the tree's all along (a duplicate) adds nothing.
//!
//! Ends of the tree that are no division (a root's start, a leaf's end) are free: the lumen
//! ends there or the image does.

use glam::DVec3;

use super::probe::ProbedBranch;

/// Points of a line within this fraction of the local radius of the tree's lines are on them.
/// vmtk's lines share their points exactly up to a division; a line that runs beside another
/// more than a twentieth of the radius away has parted from it, as two daughters' lines have
/// soon after their division (figures: docs/reconstruction.md, "Given centrelines").
pub const SHARED: f64 = 0.05;

/// A line leaves from a branch's end rather than splitting it when the branch's rest beyond
/// the point it leaves from is shorter than this many radii there.
pub const END_REACH: f64 = 0.5;

/// A centreline as another tool wrote it: points in order, in the scene's frame (LPS, mm),
/// and the lumen's radius at each (vmtk's `MaximumInscribedSphereRadius`, or the distance map
/// there).
#[derive(Clone, Debug, PartialEq)]
pub struct GivenLine {
    pub points: Vec<DVec3>,
    pub radii: Vec<f64>,
}

/// Why given centrelines make no skeleton.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CenterlinesError {
    #[error("no line has two distinct points")]
    NoLines,
    #[error("line {line}: {points} points but {radii} radii")]
    RadiusCount {
        line: usize,
        points: usize,
        radii: usize,
    },
    #[error("line {line}, point {point}: ({:.3}, {:.3}, {:.3}) is not a finite point", at.x, at.y, at.z)]
    NonFinite {
        line: usize,
        point: usize,
        at: DVec3,
    },
    #[error("line {line}, point {point}: the radius {radius} is not a positive number")]
    Radius {
        line: usize,
        point: usize,
        radius: f64,
    },
}

/// The point of the tree nearest a point: branch, point index, distance.
#[derive(Clone, Copy, Debug)]
struct Nearest {
    branch: usize,
    index: usize,
    distance: f64,
}

fn nearest(tree: &[ProbedBranch], p: DVec3) -> Option<Nearest> {
    tree.iter()
        .enumerate()
        .flat_map(|(branch, b)| {
            b.points.iter().enumerate().map(move |(index, q)| Nearest {
                branch,
                index,
                distance: p.distance(*q),
            })
        })
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
}

/// `line` checked, its repeated points (closer than 1e-9 mm to the one before) dropped.
fn cleaned(line: &GivenLine, index: usize) -> Result<GivenLine, CenterlinesError> {
    if line.points.len() != line.radii.len() {
        return Err(CenterlinesError::RadiusCount {
            line: index,
            points: line.points.len(),
            radii: line.radii.len(),
        });
    }
    let mut out = GivenLine {
        points: Vec::new(),
        radii: Vec::new(),
    };
    for (point, (&p, &r)) in line.points.iter().zip(&line.radii).enumerate() {
        if !p.is_finite() {
            return Err(CenterlinesError::NonFinite {
                line: index,
                point,
                at: p,
            });
        }
        if !(r > 0.0 && r.is_finite()) {
            return Err(CenterlinesError::Radius {
                line: index,
                point,
                radius: r,
            });
        }
        if out.points.last().is_some_and(|q| q.distance(p) < 1e-9) {
            continue;
        }
        out.points.push(p);
        out.radii.push(r);
    }
    Ok(out)
}

/// Arc length of `points[from..]`.
fn rest_length(points: &[DVec3], from: usize) -> f64 {
    points[from..].windows(2).map(|w| w[0].distance(w[1])).sum()
}

/// Makes `tree`'s point (`branch`, `index`) a branch end a child may start at, and returns
/// the branch that ends there, and the point: the branch itself at its end; at a root's
/// start, the root (its start no longer free); at a child's start, its parent (the division
/// it leaves from); elsewhere the branch split there, its rest a new child.
fn division(tree: &mut Vec<ProbedBranch>, branch: usize, index: usize) -> (usize, DVec3) {
    let b = &tree[branch];
    let r = b.radii[index];
    let last = b.points.len() - 1;
    if index == last || rest_length(&b.points, index) < END_REACH * r {
        tree[branch].free_ends[1] = false;
        return (branch, tree[branch].points[last]);
    }
    let before: f64 = b.points[..=index]
        .windows(2)
        .map(|w| w[0].distance(w[1]))
        .sum();
    if before < END_REACH * r {
        let start = b.points[0];
        return match b.parent {
            Some(parent) => (parent, start),
            None => {
                tree[branch].free_ends[0] = false;
                (branch, start)
            }
        };
    }
    let rest = ProbedBranch {
        points: b.points[index..].to_vec(),
        radii: b.radii[index..].to_vec(),
        parent: Some(branch),
        free_ends: [false, b.free_ends[1]],
    };
    let at = b.points[index];
    let end = b.points[last];
    let new = tree.len();
    for child in tree.iter_mut() {
        if child.parent == Some(branch) && child.points.first() == Some(&end) {
            child.parent = Some(new);
        }
    }
    let b = &mut tree[branch];
    b.points.truncate(index + 1);
    b.radii.truncate(index + 1);
    b.free_ends[1] = false;
    tree.push(rest);
    (branch, at)
}

/// The skeleton tree of `lines` (module documentation): every branch starts at its parent's
/// end or at its root's start, points in the lines' order and frame.
pub fn skeleton_tree(lines: &[GivenLine]) -> Result<Vec<ProbedBranch>, CenterlinesError> {
    let mut tree: Vec<ProbedBranch> = Vec::new();
    for (index, line) in lines.iter().enumerate() {
        let line = cleaned(line, index)?;
        let n = line.points.len();
        if n < 2 {
            continue;
        }
        let on_tree = |tree: &[ProbedBranch], i: usize| {
            nearest(tree, line.points[i]).filter(|near| {
                let r = tree[near.branch].radii[near.index].min(line.radii[i]);
                near.distance <= SHARED * r
            })
        };
        let shared = (0..n).take_while(|&i| on_tree(&tree, i).is_some()).last();
        let leaves = match shared {
            Some(i) if i == n - 1 => continue,
            Some(i) => on_tree(&tree, i).map(|near| (near, i + 1)),
            None => nearest(&tree, line.points[0])
                .filter(|near| near.distance < tree[near.branch].radii[near.index])
                .map(|near| (near, 0)),
        };
        let Some((near, from)) = leaves else {
            tree.push(ProbedBranch {
                points: line.points,
                radii: line.radii,
                parent: None,
                free_ends: [true, true],
            });
            continue;
        };
        let r = tree[near.branch].radii[near.index];
        let (parent, at) = division(&mut tree, near.branch, near.index);
        let mut points = vec![at];
        let mut radii = vec![r];
        for i in from..n {
            if line.points[i].distance(at) > 1e-9 {
                points.push(line.points[i]);
                radii.push(line.radii[i]);
            }
        }
        if points.len() < 2 {
            continue;
        }
        tree.push(ProbedBranch {
            points,
            radii,
            parent: Some(parent),
            free_ends: [false, true],
        });
    }
    if tree.is_empty() {
        return Err(CenterlinesError::NoLines);
    }
    Ok(tree)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(points: &[[f64; 3]], r: f64) -> GivenLine {
        GivenLine {
            points: points.iter().map(|&p| DVec3::from(p)).collect(),
            radii: vec![r; points.len()],
        }
    }

    /// Points every `step` mm from `a` to `b`, both included.
    fn run(a: DVec3, b: DVec3, step: f64) -> Vec<[f64; 3]> {
        let n = (a.distance(b) / step).ceil() as usize;
        (0..=n)
            .map(|i| a.lerp(b, i as f64 / n as f64).to_array())
            .collect()
    }

    fn joined(parts: &[Vec<[f64; 3]>]) -> Vec<[f64; 3]> {
        let mut out: Vec<[f64; 3]> = Vec::new();
        for part in parts {
            let skip = usize::from(!out.is_empty());
            out.extend(part.iter().skip(skip));
        }
        out
    }

    #[test]
    fn two_outlet_lines_make_a_trunk_and_two_children_at_the_division() {
        let inlet = DVec3::ZERO;
        let division_point = DVec3::new(0.0, 0.0, 30.0);
        let trunk = run(inlet, division_point, 0.5);
        let left = joined(&[
            trunk.clone(),
            run(division_point, DVec3::new(-10.0, 0.0, 50.0), 0.5),
        ]);
        let right = joined(&[trunk, run(division_point, DVec3::new(10.0, 0.0, 50.0), 0.5)]);
        let tree = skeleton_tree(&[line(&left, 4.0), line(&right, 4.0)]).unwrap();
        assert_eq!(tree.len(), 3);
        assert_eq!(tree[0].parent, None);
        assert_eq!(tree[0].free_ends, [true, false]);
        assert!(tree[0].points.last().unwrap().distance(division_point) < 1e-9);
        for child in &tree[1..] {
            assert_eq!(child.parent, Some(0));
            assert_eq!(child.free_ends, [false, true]);
            assert!(child.points[0].distance(division_point) < 1e-9);
            assert!(child.points.last().unwrap().z > 49.9);
        }
        let ends: Vec<f64> = tree[1..]
            .iter()
            .map(|b| b.points.last().unwrap().x)
            .collect();
        assert!(ends.contains(&-10.0) && ends.contains(&10.0), "{ends:?}");
    }

    #[test]
    fn a_third_line_divides_a_child_and_keeps_its_grandchildren() {
        let a = DVec3::ZERO;
        let d1 = DVec3::new(0.0, 0.0, 20.0);
        let d2 = DVec3::new(0.0, 0.0, 40.0);
        let trunk = run(a, d1, 0.5);
        let straight = joined(&[
            trunk.clone(),
            run(d1, d2, 0.5),
            run(d2, DVec3::new(0.0, 0.0, 60.0), 0.5),
        ]);
        let side = joined(&[trunk.clone(), run(d1, DVec3::new(15.0, 0.0, 30.0), 0.5)]);
        // Leaves the straight line at d2, after the first division.
        let late = joined(&[
            trunk,
            run(d1, d2, 0.5),
            run(d2, DVec3::new(-15.0, 0.0, 50.0), 0.5),
        ]);
        let tree =
            skeleton_tree(&[line(&straight, 3.0), line(&side, 3.0), line(&late, 3.0)]).unwrap();
        assert_eq!(tree.len(), 5, "{tree:#?}");
        // Every child starts at its parent's end; ends are free only at leaves and the inlet.
        for (i, b) in tree.iter().enumerate() {
            let has_children = tree.iter().any(|c| c.parent == Some(i));
            assert_eq!(b.free_ends[1], !has_children, "branch {i}");
            if let Some(p) = b.parent {
                assert!(b.points[0].distance(*tree[p].points.last().unwrap()) < 1e-9);
            }
        }
        let leaves: Vec<DVec3> = tree
            .iter()
            .enumerate()
            .filter(|(i, _)| !tree.iter().any(|c| c.parent == Some(*i)))
            .map(|(_, b)| *b.points.last().unwrap())
            .collect();
        assert_eq!(leaves.len(), 3);
        // Every input point is on the tree.
        for l in [&straight, &side, &late] {
            for p in l {
                let p = DVec3::from(*p);
                assert!(nearest(&tree, p).unwrap().distance < 1e-9, "{p}");
            }
        }
    }

    #[test]
    fn branch_files_attach_at_their_parents_end_and_duplicates_add_nothing() {
        let d = DVec3::new(0.0, 0.0, 30.0);
        let trunk = run(DVec3::ZERO, d, 1.0);
        // Children written as their own branches, one starting a millimetre off the division
        // inside the trunk's lumen, one leaving it side by side with the first (0.09 mm
        // from it a millimetre on).
        let left = run(d, DVec3::new(-10.0, 0.0, 50.0), 1.0);
        let right = run(
            d + DVec3::new(1.0, 0.0, 0.5),
            DVec3::new(10.0, 0.0, 50.0),
            1.0,
        );
        let beside = run(d, DVec3::new(-10.0, 2.0, 50.0), 1.0);
        let tree = skeleton_tree(&[
            line(&trunk, 4.0),
            line(&left, 4.0),
            line(&right, 4.0),
            line(&trunk, 4.0),
            line(&beside, 4.0),
        ])
        .unwrap();
        assert_eq!(tree.len(), 4, "{tree:#?}");
        assert_eq!(tree[0].free_ends, [true, false]);
        for child in &tree[1..] {
            assert_eq!(child.parent, Some(0));
            assert_eq!(child.points[0], d);
            assert_eq!(child.free_ends, [false, true]);
        }
        assert_eq!(tree[2].points[1], DVec3::new(1.0, 0.0, 30.5));
        assert_eq!(tree[3].points.last(), Some(&DVec3::new(-10.0, 2.0, 50.0)));
    }

    #[test]
    fn a_line_apart_from_the_tree_is_a_root_and_bad_lines_are_named() {
        let a = run(DVec3::ZERO, DVec3::new(0.0, 0.0, 20.0), 1.0);
        let b = run(DVec3::new(50.0, 0.0, 0.0), DVec3::new(50.0, 0.0, 20.0), 1.0);
        let tree = skeleton_tree(&[line(&a, 2.0), line(&b, 2.0)]).unwrap();
        assert_eq!(tree.len(), 2);
        assert!(
            tree.iter()
                .all(|t| t.parent.is_none() && t.free_ends == [true, true])
        );

        let mut bad = line(&a, 2.0);
        bad.radii[3] = f64::NAN;
        let e = skeleton_tree(&[line(&b, 2.0), bad]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "line 1, point 3: the radius NaN is not a positive number"
        );
        let mut bad = line(&a, 2.0);
        bad.points[2].y = f64::INFINITY;
        assert!(
            skeleton_tree(&[bad])
                .unwrap_err()
                .to_string()
                .starts_with("line 0, point 2:")
        );
        let one = line(&[[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]], 1.0);
        assert_eq!(
            skeleton_tree(&[one]).unwrap_err(),
            CenterlinesError::NoLines
        );
        assert_eq!(skeleton_tree(&[]).unwrap_err(), CenterlinesError::NoLines);
    }
}

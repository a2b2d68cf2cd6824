//! Routes along the skeleton: a polyline through centreline points no more than [`SPACING`]
//! apart, each point knowing its branch and s, with the places where the route turns
//! sharply (a reversal at a branch end, a junction taken back up) marked as stops where the
//! autopilot turns in place.

use glam::DVec3;

use super::skeleton::{CONTINUATION, Place, Skeleton};

/// Largest distance between consecutive route points, mm.
pub const SPACING: f64 = 0.25;
/// A route that turns by more than this (degrees) where one leg meets the next stops there
/// and turns in place.
pub const STOP_TURN: f64 = 60.0;
/// Length over which the turn at a leg boundary is measured, mm.
const TURN_WINDOW: f64 = 1.0;

/// One point of a route.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoutePoint {
    pub position: DVec3,
    pub place: Place,
}

/// A route: points, their distances along the route, and the stops.
#[derive(Clone, Debug, Default)]
pub struct Route {
    pub points: Vec<RoutePoint>,
    /// Distance along the route of each point, mm, from 0.
    pub distance: Vec<f64>,
    /// Distances of the stops, increasing; the route's ends are not among them.
    pub stops: Vec<f64>,
}

/// A stretch of one branch's centreline, from `from` to `to` (either way).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Leg {
    branch: usize,
    from: f64,
    to: f64,
}

impl Route {
    /// The route from `from` to `to` through the tree: up to their common ancestor, then down
    /// (each branch left at s = 0 for its parent at its junction). `None` when the places are
    /// in different trees or on missing branches.
    pub fn between(skeleton: &Skeleton, from: Place, to: Place) -> Option<Route> {
        Some(Route::from_legs(
            skeleton,
            &legs_between(skeleton, from, to)?,
        ))
    }

    /// The tour of the tree under the first root: from the root's start to every end in
    /// depth-first order ([`Skeleton::ends_depth_first`]) and back to the root's start, so
    /// every branch is flown out and back, returning through each bifurcation.
    pub fn tour(skeleton: &Skeleton) -> Option<Route> {
        let root = *skeleton.roots().first()?;
        let start = Place {
            branch: root,
            s: 0.0,
        };
        let mut places = vec![start];
        places.extend(skeleton.ends_depth_first(root));
        places.push(start);
        let mut legs = Vec::new();
        for pair in places.windows(2) {
            legs.extend(legs_between(skeleton, pair[0], pair[1])?);
        }
        Some(Route::from_legs(skeleton, &legs))
    }

    /// The route from `from` on, in the sense of increasing s when `forward`, else towards
    /// the root's start. Going forward, each bifurcation ahead takes `pick` where it is one of
    /// the options there ([`Route::options_ahead`]), else the larger branch (by
    /// [`super::skeleton::SkeletonBranch::size`]); the route ends at a branch end.
    pub fn ahead(
        skeleton: &Skeleton,
        from: Place,
        forward: bool,
        pick: Option<Option<usize>>,
    ) -> Route {
        let legs = if forward {
            legs_ahead(skeleton, from, pick)
        } else {
            let root = skeleton.lineage(from.branch)[0];
            legs_between(
                skeleton,
                from,
                Place {
                    branch: root,
                    s: 0.0,
                },
            )
            .unwrap_or_default()
        };
        Route::from_legs(skeleton, &legs)
    }

    /// The first bifurcation ahead of `from` going forward: its junction s on `from.branch`
    /// and its options, `Some(child)` or `None` to stay on the branch, largest first.
    pub fn options_ahead(skeleton: &Skeleton, from: Place) -> Option<(f64, Vec<Option<usize>>)> {
        bifurcation_ahead(skeleton, from)
    }

    fn from_legs(skeleton: &Skeleton, legs: &[Leg]) -> Route {
        let mut route = Route::default();
        let mut boundaries = Vec::new();
        for leg in legs {
            let Some(b) = skeleton.branch(leg.branch) else {
                continue;
            };
            let length = b.centerline.length();
            let (from, to) = (leg.from.clamp(0.0, length), leg.to.clamp(0.0, length));
            let n = ((to - from).abs() / SPACING).ceil().max(1.0) as usize;
            if let Some(last) = route.points.last().copied() {
                let first = b.centerline.point(from);
                let gap = last.position.distance(first);
                let k = (gap / SPACING).ceil() as usize;
                for j in 1..k {
                    let position = last.position.lerp(first, j as f64 / k as f64);
                    route.push(RoutePoint {
                        position,
                        place: last.place,
                    });
                }
                boundaries.push(route.points.len());
            }
            for j in 0..=n {
                let s = from + (to - from) * j as f64 / n as f64;
                let place = Place {
                    branch: leg.branch,
                    s,
                };
                route.push(RoutePoint {
                    position: b.centerline.point(s),
                    place,
                });
            }
        }
        for i in boundaries {
            if let Some(d) = route.sharp_turn_at(i)
                && route.stops.last().is_none_or(|&last| d > last)
            {
                route.stops.push(d);
            }
        }
        route
    }

    fn push(&mut self, point: RoutePoint) {
        match self.points.last() {
            Some(last) if last.position.distance(point.position) < 1e-9 => {
                *self.points.last_mut().unwrap() = point;
            }
            Some(last) => {
                let d = self.distance.last().unwrap() + last.position.distance(point.position);
                self.points.push(point);
                self.distance.push(d);
            }
            None => {
                self.points.push(point);
                self.distance.push(0.0);
            }
        }
    }

    /// The distance of a leg boundary near point index `i` if the route turns there by more
    /// than [`STOP_TURN`].
    fn sharp_turn_at(&self, i: usize) -> Option<f64> {
        let i = i.min(self.points.len().checked_sub(1)?);
        let d = self.distance[i];
        if d <= 0.0 || d >= self.length() {
            return None;
        }
        let here = self.position(d);
        let before = (here - self.position(d - TURN_WINDOW)).try_normalize()?;
        let after = (self.position(d + TURN_WINDOW) - here).try_normalize()?;
        (before.dot(after) < STOP_TURN.to_radians().cos()).then_some(d)
    }

    /// Total length, mm.
    pub fn length(&self) -> f64 {
        self.distance.last().copied().unwrap_or(0.0)
    }

    /// The route from point `first` on, its distances and stops measured from there (empty
    /// past the last point).
    pub fn from_point(&self, first: usize) -> Route {
        let Some(&d0) = self.distance.get(first) else {
            return Route::default();
        };
        Route {
            points: self.points[first..].to_vec(),
            distance: self.distance[first..].iter().map(|d| d - d0).collect(),
            stops: self
                .stops
                .iter()
                .filter(|&&d| d > d0)
                .map(|d| d - d0)
                .collect(),
        }
    }

    /// The route from its first point to its last `inside` accepts (the lumen: F above the
    /// navigator's margin), its distances and stops measured from there; empty where no point
    /// is inside. A route may begin or end on an open end whose cap comes within the margin
    /// of the skeleton: flown as built, the autopilot would press against the cap for ever.
    pub fn trimmed(&self, inside: impl Fn(DVec3) -> bool) -> Route {
        let Some(first) = self.points.iter().position(|p| inside(p.position)) else {
            return Route::default();
        };
        let last = self
            .points
            .iter()
            .rposition(|p| inside(p.position))
            .unwrap_or(first);
        let mut route = self.from_point(first);
        let keep = last - first + 1;
        route.points.truncate(keep);
        route.distance.truncate(keep);
        let length = route.length();
        route.stops.retain(|&d| d < length);
        route
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The point at distance `d` (clamped to the route), linear between route points.
    pub fn at(&self, d: f64) -> Option<RoutePoint> {
        let first = *self.points.first()?;
        let d = if d.is_nan() {
            0.0
        } else {
            d.clamp(0.0, self.length())
        };
        let k = self.distance.partition_point(|&x| x <= d);
        if k == 0 {
            return Some(first);
        }
        if k >= self.points.len() {
            return self.points.last().copied();
        }
        let (a, b) = (self.points[k - 1], self.points[k]);
        let span = self.distance[k] - self.distance[k - 1];
        let t = if span > 0.0 {
            (d - self.distance[k - 1]) / span
        } else {
            0.0
        };
        let place = if a.place.branch == b.place.branch {
            Place {
                branch: a.place.branch,
                s: a.place.s + t * (b.place.s - a.place.s),
            }
        } else {
            a.place
        };
        Some(RoutePoint {
            position: a.position.lerp(b.position, t),
            place,
        })
    }

    /// The position at distance `d` (the origin for an empty route).
    pub fn position(&self, d: f64) -> DVec3 {
        self.at(d).map_or(DVec3::ZERO, |p| p.position)
    }

    /// The next stop strictly beyond `d` in the sense `sense` (+1 or -1), or the route's end
    /// that way.
    pub fn next_stop(&self, d: f64, sense: f64) -> f64 {
        const BEYOND: f64 = 1e-9;
        if sense >= 0.0 {
            self.stops
                .iter()
                .copied()
                .find(|&s| s > d + BEYOND)
                .unwrap_or(self.length())
        } else {
            self.stops
                .iter()
                .rev()
                .copied()
                .find(|&s| s < d - BEYOND)
                .unwrap_or(0.0)
        }
    }

    /// The direction to look at distance `d` travelling in `sense`: towards the route point
    /// `lookahead` mm on, or the next stop if that is nearer. `None` at the route's end.
    pub fn heading(&self, d: f64, sense: f64, lookahead: f64) -> Option<DVec3> {
        let stop = self.next_stop(d, sense);
        let look = lookahead.min((stop - d).abs());
        if look < 1e-6 {
            return None;
        }
        let sense = if sense >= 0.0 { 1.0 } else { -1.0 };
        (self.position(d + sense * look) - self.position(d)).try_normalize()
    }

    /// The distance along the route of the first route point within [`SPACING`] of the
    /// nearest distance to `p`: where a route passes a place twice (out and back), the first
    /// pass.
    pub fn nearest(&self, p: DVec3) -> f64 {
        let gap = |q: &RoutePoint| q.position.distance(p);
        let least = self.points.iter().map(gap).fold(f64::INFINITY, f64::min);
        self.points
            .iter()
            .position(|q| gap(q) <= least + SPACING)
            .map_or(0.0, |i| self.distance[i])
    }
}

fn legs_between(skeleton: &Skeleton, from: Place, to: Place) -> Option<Vec<Leg>> {
    skeleton.branch(from.branch)?;
    skeleton.branch(to.branch)?;
    let up = skeleton.lineage(from.branch);
    let down = skeleton.lineage(to.branch);
    let common = up.iter().zip(&down).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return None;
    }
    let ancestor = up[common - 1];
    let mut legs = Vec::new();
    let mut s = from.s;
    for &b in up[common..].iter().rev() {
        legs.push(Leg {
            branch: b,
            from: s,
            to: 0.0,
        });
        s = skeleton.branch(b)?.junction;
    }
    let target = match down.get(common) {
        Some(&child) => skeleton.branch(child)?.junction,
        None => to.s,
    };
    legs.push(Leg {
        branch: ancestor,
        from: s,
        to: target,
    });
    for (k, &b) in down.iter().enumerate().skip(common) {
        let end = match down.get(k + 1) {
            Some(&child) => skeleton.branch(child)?.junction,
            None => to.s,
        };
        legs.push(Leg {
            branch: b,
            from: 0.0,
            to: end,
        });
    }
    Some(legs)
}

/// Children that leave within this distance of the first junction ahead form one bifurcation.
const SAME_JUNCTION: f64 = 1.0;
/// Junctions nearer than this ahead of the camera count as passed.
const PASSED: f64 = 0.5;

fn bifurcation_ahead(skeleton: &Skeleton, from: Place) -> Option<(f64, Vec<Option<usize>>)> {
    let b = skeleton.branch(from.branch)?;
    let junction_of = |c: usize| skeleton.branch(c).map_or(f64::NAN, |c| c.junction);
    let first = b
        .children
        .iter()
        .map(|&c| junction_of(c))
        .filter(|&j| j > from.s + PASSED)
        .fold(f64::INFINITY, f64::min);
    if !first.is_finite() {
        return None;
    }
    let mut options: Vec<(Option<usize>, f64)> = b
        .children
        .iter()
        .filter(|&&c| (junction_of(c) - first).abs() <= SAME_JUNCTION)
        .map(|&c| (Some(c), skeleton.branch(c).map_or(0.0, |c| c.size)))
        .collect();
    if b.centerline.length() - first > CONTINUATION {
        options.push((None, b.size));
    }
    options.sort_by(|x, y| y.1.total_cmp(&x.1));
    Some((first, options.into_iter().map(|o| o.0).collect()))
}

fn legs_ahead(skeleton: &Skeleton, from: Place, mut pick: Option<Option<usize>>) -> Vec<Leg> {
    let mut legs = Vec::new();
    let mut at = from;
    for _ in 0..=skeleton.branches.len() {
        let Some(b) = skeleton.branch(at.branch) else {
            break;
        };
        let Some((junction, options)) = bifurcation_ahead(skeleton, at) else {
            legs.push(Leg {
                branch: at.branch,
                from: at.s,
                to: b.centerline.length(),
            });
            break;
        };
        let choice = match pick.take() {
            Some(p) if options.contains(&p) => p,
            _ => options[0],
        };
        match choice {
            Some(child) => {
                legs.push(Leg {
                    branch: at.branch,
                    from: at.s,
                    to: junction,
                });
                at = Place {
                    branch: child,
                    s: 0.0,
                };
            }
            None => {
                let on = junction + SAME_JUNCTION + PASSED;
                legs.push(Leg {
                    branch: at.branch,
                    from: at.s,
                    to: on,
                });
                at = Place {
                    branch: at.branch,
                    s: on,
                };
            }
        }
    }
    merge(legs)
}

/// Consecutive legs on one branch in one sense joined into one.
fn merge(legs: Vec<Leg>) -> Vec<Leg> {
    let mut out: Vec<Leg> = Vec::new();
    for leg in legs {
        match out.last_mut() {
            Some(last)
                if last.branch == leg.branch
                    && last.to == leg.from
                    && (last.to - last.from) * (leg.to - leg.from) >= 0.0 =>
            {
                last.to = leg.to;
            }
            _ => out.push(leg),
        }
    }
    out
}

//! Centrelines and rotation-minimising frames (`src/geometry`).

use angioscope::geometry::{Centerline, CenterlineError, any_normal, rotation_minimising_frames};
use glam::{DVec2, DVec3};
use proptest::prelude::*;
use std::f64::consts::{FRAC_PI_2, PI};

const R: f64 = 15.0;

/// 90 degree arc of radius 15 mm in the z = 0 plane, centre at the origin, `n` points.
fn quarter_circle(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let a = FRAC_PI_2 * i as f64 / (n - 1) as f64;
            DVec3::new(R * a.cos(), R * a.sin(), 0.0)
        })
        .collect()
}

/// Helix of radius `a` and pitch parameter `c`: (a cos u, a sin u, c u).
fn helix_point(a: f64, c: f64, u: f64) -> DVec3 {
    DVec3::new(a * u.cos(), a * u.sin(), c * u)
}

fn helix(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| helix_point(10.0, 3.0, 4.0 * PI * i as f64 / (n - 1) as f64))
        .collect()
}

fn samples(c: &Centerline, n: usize) -> Vec<f64> {
    (0..=n).map(|i| c.length() * i as f64 / n as f64).collect()
}

#[test]
fn straight_line() {
    let (a, b) = (DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, -2.0, 15.0));
    let c = Centerline::new(&[a, b]).unwrap();
    assert!((c.length() - 13.0).abs() < 1e-12);
    let t = (b - a) / 13.0;
    for s in samples(&c, 50) {
        assert!(c.tangent(s).distance(t) < 1e-14);
        assert!(c.point(s).distance(a + s * t) < 1e-12);
        assert!(c.curvature_vector(s).length() < 1e-12);
    }
    // Collinear points give the same line.
    let c3 = Centerline::new(&[a, a + 2.0 * t, b]).unwrap();
    assert!((c3.length() - 13.0).abs() < 1e-12);
    assert!(c3.point(6.5).distance(a + 6.5 * t) < 1e-12);
}

#[test]
fn clamps_outside_range() {
    let c = Centerline::new(&quarter_circle(20)).unwrap();
    assert_eq!(c.point(-5.0), c.point(0.0));
    assert_eq!(c.point(1e9), c.point(c.length()));
    assert_eq!(c.point(f64::NAN), c.point(0.0));
    assert!(c.point(0.0).distance(DVec3::new(R, 0.0, 0.0)) < 1e-12);
    assert!(c.point(c.length()).distance(DVec3::new(0.0, R, 0.0)) < 1e-12);
    assert_eq!(c.points().len(), 20);
}

/// Worst radial error, error against the true arc at equal s, and tangent error (sine of the
/// angle) of `c` against the radius-R quarter circle, over s in [from, to].
fn arc_errors(c: &Centerline, from: f64, to: f64) -> (f64, f64, f64) {
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..=1000 {
        let s = from + (to - from) * i as f64 / 1000.0;
        let p = c.point(s);
        let a = s / R;
        let exact = DVec3::new(R * a.cos(), R * a.sin(), 0.0);
        worst.0 = worst.0.max((p.length() - R).abs());
        worst.1 = worst.1.max(p.distance(exact));
        worst.2 = worst.2.max(c.tangent(s).dot(p / R).abs());
    }
    worst
}

#[test]
fn circle_arc() {
    let c = Centerline::new(&quarter_circle(20)).unwrap();
    let (l, h) = (c.length(), R * FRAC_PI_2 / 19.0);
    let len_err = (l - R * FRAC_PI_2).abs();
    assert!(len_err < 1e-3, "length error {len_err}");
    // Natural end conditions force zero curvature at the ends, which costs accuracy in the end
    // two pieces at each end (about 5e-3 mm and 0.024 rad with 20 points); from the third piece
    // on the position error is below 4e-4 mm.
    let whole = arc_errors(&c, 0.0, l);
    let inner = arc_errors(&c, 2.0 * h, l - 2.0 * h);
    println!("20 points: length error {len_err:e}, whole {whole:?}, inner {inner:?}");
    assert!(whole.0 < 6e-3 && whole.1 < 6e-3 && whole.2 < 3e-2);
    assert!(inner.0 < 1e-3 && inner.1 < 1e-3 && inner.2 < 2e-3);
    let fine = Centerline::new(&quarter_circle(50)).unwrap();
    let fine_whole = arc_errors(&fine, 0.0, fine.length());
    println!(
        "50 points: length error {:e}, whole {fine_whole:?}",
        (fine.length() - R * FRAC_PI_2).abs()
    );
    assert!(fine_whole.0 < 1e-3 && fine_whole.1 < 1e-3);
    let mut worst_k = 0.0f64;
    for i in 0..=100 {
        let s = l * (0.25 + 0.5 * i as f64 / 100.0);
        let k = c.curvature_vector(s);
        worst_k = worst_k.max((k.length() * R - 1.0).abs());
        assert!(k.normalize().dot(-c.point(s).normalize()) > 1.0 - 1e-6);
    }
    println!("relative curvature error over the middle half: {worst_k:e}");
    assert!(worst_k < 5e-3);
}

#[test]
fn arc_length_parameterisation() {
    let c = Centerline::new(&helix(30)).unwrap();
    let ds = 1e-4;
    for s in samples(&c, 200) {
        let s = s.min(c.length() - ds);
        let step = c.point(s + ds).distance(c.point(s));
        assert!((step - ds).abs() < 1e-10, "|dS| = {step} for ds = {ds}");
        assert!((c.tangent(s).length() - 1.0).abs() < 1e-15);
    }
}

#[test]
fn nearest_on_helix() {
    let c = Centerline::new(&helix(40)).unwrap();
    let dense = samples(&c, 200_000);
    let queries = [
        DVec3::new(0.0, 0.0, 5.0),
        DVec3::new(12.0, 3.0, 10.0),
        DVec3::new(-9.0, 1.0, 19.0),
        DVec3::new(3.0, -30.0, 40.0),
        DVec3::new(10.0, 0.0, -4.0),
    ];
    for q in queries {
        let (s, d) = c.nearest(q);
        assert!((c.point(s).distance(q) - d).abs() < 1e-12);
        let brute = dense
            .iter()
            .map(|&t| c.point(t).distance(q))
            .fold(f64::INFINITY, f64::min);
        assert!(d <= brute + 1e-12, "nearest {d} > brute {brute} for {q}");
        assert!(brute - d < 1e-6, "nearest {d} vs brute {brute} for {q}");
        if s > 0.0 && s < c.length() {
            let along = (c.point(s) - q).dot(c.tangent(s));
            assert!(along.abs() < 1e-9, "not perpendicular: {along}");
        }
    }
    for u in [0.0, 2.3, 7.0, 4.0 * PI] {
        let (_, d) = c.nearest(helix_point(10.0, 3.0, u));
        assert!(d < 1e-3, "helix point {u} is {d} from the spline");
    }
}

#[test]
fn frames_planar_curve_no_twist() {
    // An S-shaped planar curve, with an inflection where the Frenet frame would flip.
    let pts: Vec<DVec3> = (0..25)
        .map(|i| {
            let x = i as f64;
            DVec3::new(x, 4.0 * (0.3 * x).sin(), 0.0)
        })
        .collect();
    let c = Centerline::new(&pts).unwrap();
    let s = samples(&c, 300);
    for f in rotation_minimising_frames(&c, &s, DVec3::new(0.0, 0.0, 2.0)) {
        assert!(
            (f.normal.z - 1.0).abs() < 1e-6,
            "normal left the plane's normal: {}",
            f.normal
        );
    }
    for f in rotation_minimising_frames(&c, &s, DVec3::Y) {
        assert!(
            f.normal.z.abs() < 1e-6,
            "normal left the plane: {}",
            f.normal
        );
        assert!(f.binormal().z.abs() > 1.0 - 1e-12);
    }
}

/// On a helix of radius a and pitch c, the rotation-minimising normal turns against the Frenet
/// normal at minus the torsion, tau = c / (a^2 + c^2): its Frenet angle is phi0 - tau s.
#[test]
fn frames_on_helix_follow_torsion() {
    let (a, cc) = (10.0f64, 3.0f64);
    let c = Centerline::new(&helix(60)).unwrap();
    let s = samples(&c, 2000);
    let frames = rotation_minimising_frames(&c, &s, DVec3::Z);
    let torsion = cc / (a * a + cc * cc);
    let speed = (a * a + cc * cc).sqrt();
    let angle = |i: usize| {
        let f = &frames[i];
        let u = s[i] / speed;
        let n = DVec3::new(-u.cos(), -u.sin(), 0.0);
        let b = DVec3::new(cc * u.sin(), -cc * u.cos(), a) / speed;
        f.normal.dot(b).atan2(f.normal.dot(n))
    };
    let phi0 = angle(s.len() / 4);
    let s0 = s[s.len() / 4];
    let mut worst_angle = 0.0f64;
    for (i, f) in frames.iter().enumerate() {
        assert!((f.normal.length() - 1.0).abs() < 1e-12);
        assert!(f.normal.dot(f.tangent).abs() < 1e-12);
        assert!((f.binormal().length() - 1.0).abs() < 1e-12);
        if i >= s.len() / 4 && i <= 3 * s.len() / 4 {
            let expect = phi0 - torsion * (s[i] - s0);
            let diff = (angle(i) - expect + PI).rem_euclid(2.0 * PI) - PI;
            worst_angle = worst_angle.max(diff.abs());
        }
    }
    // Rotation about the tangent between neighbours (Frenet would turn by tau ds = 1.8e-3).
    let worst_twist = frames
        .windows(2)
        .map(|w| w[1].normal.dot(w[0].binormal()).abs())
        .fold(0.0, f64::max);
    println!("helix RMF: angle error {worst_angle:e} rad, twist per step {worst_twist:e}");
    assert!(worst_angle < 1e-4, "RMF angle off by {worst_angle}");
    assert!(worst_twist < 1e-4, "twist {worst_twist}");
}

#[test]
fn degenerate_first_normal() {
    let c = Centerline::new(&[DVec3::ZERO, DVec3::Z]).unwrap();
    for n in [
        DVec3::Z,
        DVec3::ZERO,
        DVec3::splat(f64::NAN),
        3.0 * DVec3::NEG_Z,
    ] {
        let f = rotation_minimising_frames(&c, &[0.0, 0.5, 1.0], n);
        assert_eq!(f.len(), 3);
        for fr in &f {
            assert!((fr.normal.length() - 1.0).abs() < 1e-15);
            assert!(fr.normal.dot(DVec3::Z).abs() < 1e-15);
            assert_eq!(fr.normal, f[0].normal);
        }
    }
    assert!(rotation_minimising_frames(&c, &[], DVec3::X).is_empty());
    assert_eq!(any_normal(DVec3::ZERO), DVec3::X);
    let t = DVec3::new(1.0, 2.0, -0.5).normalize();
    assert!(any_normal(t).dot(t).abs() < 1e-15);
}

#[test]
fn construction_errors() {
    let p = DVec3::new(1.0, 2.0, 3.0);
    assert_eq!(
        Centerline::new(&[]).unwrap_err(),
        CenterlineError::TooFewPoints(0)
    );
    assert_eq!(
        Centerline::new(&[p]).unwrap_err(),
        CenterlineError::TooFewPoints(1)
    );
    assert_eq!(
        Centerline::new(&[p, DVec3::new(0.0, f64::NAN, 0.0)]).unwrap_err(),
        CenterlineError::NonFinite(1)
    );
    assert_eq!(
        Centerline::new(&[p, DVec3::INFINITY]).unwrap_err(),
        CenterlineError::NonFinite(1)
    );
    assert_eq!(
        Centerline::new(&[DVec3::ZERO, p, p]).unwrap_err(),
        CenterlineError::Coincident(2)
    );
    assert_eq!(
        Centerline::new(&[DVec3::splat(-1e308), DVec3::splat(1e308)]).unwrap_err(),
        CenterlineError::OutOfRange
    );
    // Equal but not consecutive points are fine: a closed loop.
    assert!(Centerline::new(&[DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ZERO]).is_ok());
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -50.0..50.0f64,
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => prop::num::f64::ANY,
    ]
}

fn point_list() -> impl Strategy<Value = Vec<DVec3>> {
    let point =
        (coordinate(), coordinate(), coordinate()).prop_map(|(x, y, z)| DVec3::new(x, y, z));
    prop::collection::vec(point, 0..12).prop_flat_map(|pts| {
        // Sometimes repeat points or make them collinear.
        let n = pts.len();
        (Just(pts), 0..3usize, 0..n.max(1)).prop_map(move |(mut pts, kind, k)| {
            if n >= 2 {
                match kind {
                    0 => pts[k.max(1)] = pts[k.max(1) - 1],
                    1 => {
                        let (a, b) = (pts[0], pts[1]);
                        for (i, p) in pts.iter_mut().enumerate() {
                            *p = a + (b - a) * i as f64;
                        }
                    }
                    _ => {}
                }
            }
            pts
        })
    })
}

proptest! {
    #[test]
    fn never_panics(pts in point_list(), q in (coordinate(), coordinate(), coordinate())) {
        let q = DVec3::new(q.0, q.1, q.2);
        match Centerline::new(&pts) {
            Err(_) => {}
            Ok(c) => {
                let l = c.length();
                prop_assert!(l.is_finite() && l > 0.0);
                for s in [-1.0, 0.0, 0.3 * l, l, 2.0 * l, f64::NAN, f64::INFINITY] {
                    prop_assert!(c.point(s).is_finite());
                    prop_assert!((c.tangent(s).length() - 1.0).abs() < 1e-9);
                    c.curvature_vector(s);
                    c.param(s);
                }
                let (s, d) = c.nearest(q);
                prop_assert!((0.0..=l).contains(&s));
                if q.is_finite() && d.is_finite() {
                    prop_assert!(d <= c.point(0.0).distance(q) * (1.0 + 1e-12));
                }
                let frames = rotation_minimising_frames(&c, &[0.0, 0.5 * l, l], q);
                for f in frames {
                    prop_assert!((f.normal.length() - 1.0).abs() < 1e-12);
                    prop_assert!(f.normal.dot(f.tangent).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn the_nearest_point_of_the_last_piece_stays_within_the_length() {
    // Found by `never_panics`: the nearest point is the line's end, and the arc length summed
    // over the last piece came out one rounding past the length.
    let pts = [
        DVec3::new(-33.77283826816147, 48.094882377213764, 48.18919745290259),
        DVec3::new(0.0, -8.520671068074321, -10.448310357362573),
        DVec3::new(0.0, 16.91999702523745, 45.66518721155114),
        DVec3::new(-0.6459620991825984, 5.219402274247173, -30.41728267953976),
    ];
    let q = DVec3::new(-0.4086391767793658, -3.12695127862961, -46.472302061175476);
    let line = Centerline::new(&pts).unwrap();
    let (s, d) = line.nearest(q);
    assert!(
        (0.0..=line.length()).contains(&s),
        "{s} of {}",
        line.length()
    );
    assert!((d - line.point(s).distance(q)).abs() < 1e-9);
}

/// The definition of a simple polygon, pair by pair in O(n^2), written independently of
/// `simplicity_defect`'s sweep: whether edges `i < j` meet where they may not.
fn edges_meet_by_definition(poly: &[DVec2], i: usize, j: usize) -> bool {
    let n = poly.len();
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let within = |a: DVec2, b: DVec2, p: DVec2| {
        p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
    };
    let (a, b, c, d) = (poly[i], poly[(i + 1) % n], poly[j], poly[(j + 1) % n]);
    let folds_back =
        |a: DVec2, b: DVec2, c: DVec2| cross(a, b, c) == 0.0 && (a - b).dot(c - b) > 0.0;
    if j == i + 1 {
        return folds_back(a, b, d);
    }
    if i == 0 && j == n - 1 {
        return folds_back(b, a, c);
    }
    let (o1, o2) = (cross(a, b, c), cross(a, b, d));
    let (o3, o4) = (cross(c, d, a), cross(c, d, b));
    (o1 * o2 < 0.0 && o3 * o4 < 0.0)
        || (o1 == 0.0 && within(a, b, c))
        || (o2 == 0.0 && within(a, b, d))
        || (o3 == 0.0 && within(c, d, a))
        || (o4 == 0.0 && within(c, d, b))
}

fn simple_by_definition(poly: &[DVec2]) -> bool {
    let n = poly.len();
    n >= 3
        && (0..n).all(|i| (i + 1..n).all(|j| poly[i] != poly[j]))
        && (0..n).all(|i| (i + 1..n).all(|j| !edges_meet_by_definition(poly, i, j)))
}

/// Polygons on a 6 x 6 grid (collinear edges, touching vertices, spikes are common), and
/// star-shaped ones with float vertices (mostly simple).
fn polygon() -> impl Strategy<Value = Vec<DVec2>> {
    let grid = prop::collection::vec((0..6i32, 0..6i32), 3..12).prop_map(|v| {
        v.into_iter()
            .map(|(x, y)| DVec2::new(x.into(), y.into()))
            .collect()
    });
    let star = prop::collection::vec((0.0..std::f64::consts::TAU, 0.2..3.0f64), 3..40).prop_map(
        |mut v| {
            v.sort_by(|a, b| a.0.total_cmp(&b.0));
            v.into_iter()
                .map(|(a, r)| DVec2::new(r * a.cos(), r * a.sin()))
                .collect()
        },
    );
    prop_oneof![grid, star]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn the_sweep_finds_what_the_definition_finds(poly in polygon()) {
        use angioscope::geometry::polygon::{SimplicityDefect, simplicity_defect};
        let defect = simplicity_defect(&poly);
        prop_assert_eq!(defect.is_none(), simple_by_definition(&poly), "{:?}: {:?}", poly, defect);
        match defect {
            Some(SimplicityDefect::RepeatedVertex(a, b)) => prop_assert!(a < b && poly[a] == poly[b]),
            Some(SimplicityDefect::EdgesIntersect(i, j)) => {
                prop_assert!(i < j && edges_meet_by_definition(&poly, i, j));
            }
            _ => {}
        }
    }
}

#[test]
fn a_contour_of_200_000_vertices_is_simple_and_one_swap_makes_it_cross() {
    use angioscope::geometry::polygon::is_simple;
    // 200,000 vertices: pair by pair this is 2e10 tests; the sweep's pairs are a few per edge.
    let n = 200_000;
    let circle: Vec<DVec2> = (0..n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            DVec2::new(a.cos(), a.sin()) * 10.0
        })
        .collect();
    assert!(is_simple(&circle));
    let mut bowtie = circle.clone();
    bowtie.swap(10, n / 2);
    assert!(!is_simple(&bowtie));
}

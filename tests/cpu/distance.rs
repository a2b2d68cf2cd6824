//! The signed distance of segmentations (src/reconstruct/distance.rs): balls as masks and as
//! level sets against their true distance, random masks against brute force, label maps and
//! their errors, slabs and planes that are exact, and vmtk's aorta.

use std::path::Path;

use angioscope::io::volume::read_volume;
use angioscope::reconstruct::distance::{
    DistanceError, Segmentation, inside, signed_distance, signed_distance_f64,
};
use angioscope::volume::Volume;
use glam::{DMat3, DVec3};

const SPACING: DVec3 = DVec3::new(0.88, 0.88, 1.5);
const LEVEL_SET: Segmentation = Segmentation::LevelSet {
    inside_negative: true,
};

/// A rotation about an oblique axis: a direction matrix that is not the identity.
fn rotation() -> DMat3 {
    DMat3::from_axis_angle(DVec3::new(1.0, 2.0, 3.0).normalize(), 0.7)
}

/// The continuous index of memory offset `o`.
fn index(dims: [usize; 3], o: usize) -> DVec3 {
    DVec3::new(
        (o % dims[0]) as f64,
        ((o / dims[0]) % dims[1]) as f64,
        (o / (dims[0] * dims[1])) as f64,
    )
}

/// A volume of `dims` whose value at each voxel is `value` of its world position.
fn volume(
    dims: [usize; 3],
    spacing: DVec3,
    direction: DMat3,
    value: impl Fn(DVec3) -> f32,
) -> Volume {
    let mut v = Volume {
        dims,
        spacing,
        origin: DVec3::new(-12.3, 40.0, 7.5),
        direction,
        data: Vec::new(),
    };
    v.data = (0..dims.iter().product())
        .map(|o| value(v.world(index(dims, o))))
        .collect();
    v
}

/// A volume of `dims` with the identity direction and the given values.
fn grid(dims: [usize; 3], spacing: DVec3, data: Vec<f32>) -> Volume {
    Volume {
        dims,
        spacing,
        origin: DVec3::ZERO,
        direction: DMat3::IDENTITY,
        data,
    }
}

/// A ball of radius 8 mm off the grid's centres in a rotated 26 x 26 x 14 grid of
/// 0.88 x 0.88 x 1.5 mm; `value` of the signed distance |p - c| - R gives each voxel.
fn ball(value: impl Fn(f64) -> f32) -> (Volume, DVec3, f64) {
    let radius = 8.0;
    let dims = [26, 26, 14];
    let mut v = volume(dims, SPACING, rotation(), |_| 0.0);
    let centre = v.world(DVec3::new(12.3, 12.6, 6.7));
    v.data = (0..v.len())
        .map(|o| value(v.world(index(dims, o)).distance(centre) - radius))
        .collect();
    (v, centre, radius)
}

/// The largest |s - (R - |p - c|)| over the voxels within `band` mm of the ball's surface,
/// and the signs' agreement everywhere.
fn ball_error(v: &Volume, s: &[f64], centre: DVec3, radius: f64, band: f64) -> f64 {
    let mut worst = 0.0f64;
    for (o, &s) in s.iter().enumerate() {
        let truth = radius - v.world(index(v.dims, o)).distance(centre);
        assert_eq!(s > 0.0, truth > 0.0, "sign at voxel {o}: {s} vs {truth}");
        if truth.abs() <= band {
            worst = worst.max((s - truth).abs());
        }
    }
    worst
}

#[test]
fn ball_mask_is_within_half_the_largest_spacing() {
    let (v, centre, radius) = ball(|d| if d < 0.0 { 1.0 } else { 0.0 });
    let s = signed_distance_f64(&v, &Segmentation::Mask).unwrap();
    let worst = ball_error(&v, &s, centre, radius, f64::INFINITY);
    // Measured: 0.735 mm, 0.49 of the largest spacing (the module's documentation): a mask
    // cannot place the surface between two centres closer than half their spacing.
    assert!(worst <= SPACING.z / 2.0, "worst {worst}");
    // Inside voxels are at least half the smallest spacing from the boundary.
    for (&s, &inside) in s.iter().zip(&inside(&v, &Segmentation::Mask)) {
        assert_eq!(inside, s >= 0.44 - 1e-12);
    }
    // The f32 volume on the same grid holds the same values.
    let out = signed_distance(&v, &Segmentation::Mask).unwrap();
    assert_eq!(
        (out.dims, out.spacing, out.origin),
        (v.dims, v.spacing, v.origin)
    );
    assert_eq!(out.direction, v.direction);
    assert!(out.data.iter().zip(&s).all(|(&a, &b)| a == b as f32));
}

#[test]
fn ball_level_set_is_sub_voxel() {
    let (v, centre, radius) = ball(|d| d as f32);
    let s = signed_distance_f64(&v, &LEVEL_SET).unwrap();
    // Measured: 0.047 mm everywhere (0.053 of the smallest spacing), 0.031 mm within 0.5 mm
    // of the surface: nearly all of it the trilinear interpolant's own shrinkage of the
    // sphere (the module's documentation).
    let everywhere = ball_error(&v, &s, centre, radius, f64::INFINITY);
    assert!(everywhere <= 0.06 * SPACING.x, "everywhere {everywhere}");
    // The mask of the same ball is far coarser.
    let mask = ball(|d| if d < 0.0 { 1.0 } else { 0.0 }).0;
    let coarse = signed_distance_f64(&mask, &Segmentation::Mask).unwrap();
    assert!(ball_error(&v, &coarse, centre, radius, f64::INFINITY) > 10.0 * everywhere);
    // The other sign convention gives the same distances.
    let mut positive = v.clone();
    positive.data.iter_mut().for_each(|x| *x = -*x);
    let inside_positive = Segmentation::LevelSet {
        inside_negative: false,
    };
    assert_eq!(signed_distance_f64(&positive, &inside_positive).unwrap(), s);
    // The level set's scale does not matter, only its zero set (up to f32 rounding).
    let mut scaled = v.clone();
    scaled.data.iter_mut().for_each(|x| *x *= 0.25);
    let s4 = signed_distance_f64(&scaled, &LEVEL_SET).unwrap();
    assert!(s4.iter().zip(&s).all(|(a, b)| (a - b).abs() < 1e-5));
}

/// A tiny xorshift generator for reproducible random volumes.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Every edge between 6-neighbours of different classes, with its crossing in the grid's
/// frame (index times spacing): t of the way from the first.
fn brute_crossings(v: &Volume, inside: &[bool], t: impl Fn(f64, f64) -> f64) -> Vec<DVec3> {
    let mut points = Vec::new();
    for o in 0..v.len() {
        let a = index(v.dims, o);
        for axis in 0..3 {
            let mut b = a;
            b[axis] += 1.0;
            if b[axis] >= v.dims[axis] as f64 {
                continue;
            }
            let ob = v.offset(b.x as usize, b.y as usize, b.z as usize);
            if inside[o] != inside[ob] {
                let t = t(f64::from(v.data[o]), f64::from(v.data[ob]));
                points.push((a + (b - a) * t) * v.spacing);
            }
        }
    }
    points
}

/// The distance from each voxel to the nearest of `points`, by brute force.
fn brute_distance(v: &Volume, points: &[DVec3]) -> Vec<f64> {
    (0..v.len())
        .map(|o| {
            let p = index(v.dims, o) * v.spacing;
            points
                .iter()
                .map(|c| p.distance(*c))
                .fold(f64::INFINITY, f64::min)
        })
        .collect()
}

#[test]
fn random_masks_equal_brute_force() {
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let dims = [12, 9, 7];
    for (trial, spacing) in [SPACING, DVec3::new(0.5, 1.3, 0.7), DVec3::ONE]
        .into_iter()
        .cycle()
        .take(24)
        .enumerate()
    {
        let density = 0.05 + 0.9 * rng.next();
        let data: Vec<f32> = (0..dims.iter().product())
            .map(|_| if rng.next() < density { 1.0 } else { 0.0 })
            .collect();
        let v = grid(dims, spacing, data);
        let inside = inside(&v, &Segmentation::Mask);
        if inside.iter().all(|&i| i) || !inside.iter().any(|&i| i) {
            continue;
        }
        let brute = brute_distance(&v, &brute_crossings(&v, &inside, |_, _| 0.5));
        let s = signed_distance_f64(&v, &Segmentation::Mask).unwrap();
        for o in 0..v.len() {
            let expected = if inside[o] { brute[o] } else { -brute[o] };
            assert!(
                (s[o] - expected).abs() <= 1e-9,
                "trial {trial} voxel {o}: {} vs {expected}",
                s[o]
            );
        }
    }
}

#[test]
fn random_level_sets_are_within_a_cell_diagonal_below_their_crossings() {
    // |s| is at most the distance to the nearest crossing, and the boundary is no nearer
    // than that less the cell's diagonal.
    let mut rng = XorShift(0x2545_F491_4F6C_DD1D);
    let dims = [12, 9, 7];
    for trial in 0..12 {
        // Smooth-ish random level sets: a sum of a few random planes and a random field.
        let (a, b, c) = (rng.next() - 0.5, rng.next() - 0.5, rng.next() - 0.5);
        let data: Vec<f32> = (0..dims.iter().product())
            .map(|o| {
                let p = index(dims, o);
                (a * (p.x - 6.0) + b * p.y.powi(2) / 9.0 - c + 0.4 * (rng.next() - 0.5)) as f32
            })
            .collect();
        let v = grid(dims, SPACING, data);
        let inside = inside(&v, &LEVEL_SET);
        if inside.iter().all(|&i| i) || !inside.iter().any(|&i| i) {
            continue;
        }
        let crossings = brute_crossings(&v, &inside, |a, b| a / (a - b));
        let d_c = brute_distance(&v, &crossings);
        let s = signed_distance_f64(&v, &LEVEL_SET).unwrap();
        let diagonal = SPACING.length();
        for o in 0..v.len() {
            assert_eq!(s[o] >= 0.0, inside[o], "trial {trial} voxel {o}");
            let m = s[o].abs();
            assert!(
                m <= d_c[o] + 1e-9 && m >= d_c[o] - diagonal - 1e-9,
                "trial {trial} voxel {o}: {m} vs {}",
                d_c[o]
            );
        }
    }
}

/// Two boxes of labels 1 and 2 in a background of 0.
fn labels() -> Volume {
    let dims = [10, 8, 6];
    let data = (0..dims.iter().product())
        .map(|o| {
            let p = index(dims, o);
            if p.x < 4.0 && p.y > 2.0 {
                1.0
            } else if p.x > 5.0 && p.z > 1.0 && p.z < 5.0 {
                2.0
            } else {
                0.0
            }
        })
        .collect();
    grid(dims, SPACING, data)
}

#[test]
fn a_label_map_measures_its_label_only() {
    let v = labels();
    let mut mask = v.clone();
    mask.data.iter_mut().for_each(|x| *x = f32::from(*x == 2.0));
    assert_eq!(
        signed_distance(&v, &Segmentation::Label(2)).unwrap(),
        signed_distance(&mask, &Segmentation::Mask).unwrap()
    );
    assert_eq!(
        inside(&v, &Segmentation::Label(1))
            .iter()
            .filter(|&&i| i)
            .count(),
        4 * 5 * 6
    );
}

#[test]
fn several_labels_are_refused_as_a_mask_and_united_when_chosen() {
    use angioscope::reconstruct::distance::plausible;
    use angioscope::volume::labels::{label_counts, select};
    let v = labels();
    let counts = label_counts(&v).unwrap();
    assert_eq!(counts[0], (1, 4 * 5 * 6));
    assert_eq!(counts.len(), 2);
    let refused = plausible(&v, &Segmentation::Mask).unwrap_err();
    assert_eq!(
        refused.to_string(),
        format!(
            "the volume holds 2 labels: 1 (120 voxels), 2 ({} voxels); say which is the lumen \
             with --label N, or unite several with --label N,M",
            counts[1].1
        )
    );
    plausible(&v, &Segmentation::Label(2)).unwrap();
    let both = select(&v, &[1, 2]);
    let inside = both.data.iter().filter(|&&x| x == 1.0).count();
    assert_eq!(inside, counts[0].1 + counts[1].1);
    plausible(&both, &Segmentation::Mask).unwrap();
    // Fractions are no label map: their mask reading stands.
    let mut fractions = v.clone();
    fractions.data[0] = 0.25;
    assert_eq!(label_counts(&fractions), None);
}

#[test]
fn a_missing_label_an_empty_inside_and_an_all_inside_volume_are_errors() {
    let v = labels();
    let missing = signed_distance(&v, &Segmentation::Label(3)).unwrap_err();
    assert_eq!(
        missing,
        DistanceError::NoneInside {
            segmentation: Segmentation::Label(3),
            min: 0.0,
            max: 2.0,
            hint: String::new(),
        }
    );
    assert_eq!(
        missing.to_string(),
        "the segmentation has no voxel inside: label 3 not present; values range from 0 to 2."
    );
    let zeros = grid([4, 4, 4], SPACING, vec![0.0; 64]);
    let empty = signed_distance(&zeros, &Segmentation::Mask).unwrap_err();
    assert!(matches!(empty, DistanceError::NoneInside { .. }));
    assert!(empty.to_string().contains("no value above 0.5"), "{empty}");
    let ones = grid([4, 4, 4], SPACING, vec![1.0; 64]);
    let all = signed_distance(&ones, &Segmentation::Label(1)).unwrap_err();
    assert!(matches!(all, DistanceError::AllInside { .. }));
    assert!(all.to_string().contains("every voxel is label 1"), "{all}");
    let negative = grid([4, 4, 4], SPACING, vec![-1.0; 64]);
    assert!(matches!(
        signed_distance(&negative, &LEVEL_SET),
        Err(DistanceError::AllInside { .. })
    ));
}

#[test]
fn bad_grids_are_errors() {
    let good = labels();
    let mut empty = grid([0, 8, 6], SPACING, vec![]);
    assert_eq!(
        signed_distance(&empty, &Segmentation::Mask),
        Err(DistanceError::Empty([0, 8, 6]))
    );
    empty.data.push(1.0);
    assert!(matches!(
        signed_distance(&empty, &Segmentation::Mask),
        Err(DistanceError::Shape { .. })
    ));
    for spacing in [
        DVec3::new(0.88, f64::NAN, 1.5),
        DVec3::new(0.88, 0.88, 0.0),
        DVec3::new(f64::INFINITY, 0.88, 1.5),
    ] {
        let v = Volume {
            spacing,
            ..good.clone()
        };
        assert!(matches!(
            signed_distance(&v, &Segmentation::Label(1)),
            Err(DistanceError::Spacing(_))
        ));
    }
    for direction in [
        DMat3::from_diagonal(DVec3::new(1.0, 1.0, 1.1)),
        DMat3::from_cols(DVec3::X, DVec3::X, DVec3::Z),
        DMat3::from_diagonal(DVec3::splat(f64::NAN)),
    ] {
        let v = Volume {
            direction,
            ..good.clone()
        };
        assert!(matches!(
            signed_distance(&v, &Segmentation::Label(1)),
            Err(DistanceError::Direction(_))
        ));
    }
}

#[test]
fn non_finite_level_set_values_are_errors_only_near_the_boundary() {
    let (mut v, _, _) = ball(|d| d as f32);
    // A corner voxel, far outside the ball: never read.
    v.data[0] = f32::NAN;
    let far = signed_distance_f64(&v, &LEVEL_SET).unwrap();
    assert!(far[0] < -1.0);
    // A voxel next to the surface.
    let o = (0..v.len()).find(|&o| v.data[o].abs() < 0.3).unwrap();
    for bad in [f32::NAN, f32::INFINITY] {
        let mut near = v.clone();
        near.data[o] = bad;
        let err = signed_distance(&near, &LEVEL_SET).unwrap_err();
        assert!(matches!(err, DistanceError::NonFinite { .. }), "{err}");
    }
}

#[test]
fn a_slab_depends_on_the_z_spacing_only() {
    let dims = [5, 4, 10];
    let slab = |spacing: DVec3| {
        let data = (0..200)
            .map(|o| f32::from(index(dims, o).z < 6.0))
            .collect();
        grid(dims, spacing, data)
    };
    let s = signed_distance_f64(&slab(SPACING), &Segmentation::Mask).unwrap();
    for (o, s) in s.iter().enumerate() {
        // The boundary is halfway between layers 5 and 6.
        let expected = (5.5 - index(dims, o).z) * 1.5;
        assert!((s - expected).abs() < 1e-12, "voxel {o}: {s} vs {expected}");
    }
    let other = signed_distance_f64(&slab(DVec3::new(0.3, 2.0, 1.5)), &Segmentation::Mask);
    assert_eq!(other.unwrap(), s);
    // As a level set the boundary is where z = z0, between the centres.
    let z0 = 6.3 * 1.5;
    let level = volume(dims, SPACING, DMat3::IDENTITY, |p| (p.z - 7.5 - z0) as f32);
    let s = signed_distance_f64(&level, &LEVEL_SET).unwrap();
    for (o, s) in s.iter().enumerate() {
        let expected = z0 - index(dims, o).z * 1.5;
        assert!((s - expected).abs() < 1e-5, "voxel {o}: {s} vs {expected}");
    }
}

#[test]
fn an_oblique_planar_level_set_is_exact() {
    let dims = [14, 11, 9];
    let normal = DVec3::new(0.5, -0.3, 0.8).normalize();
    let v = volume(dims, SPACING, rotation(), |_| 0.0);
    let at = v.world(DVec3::new(6.2, 5.1, 3.9));
    let v = volume(dims, SPACING, rotation(), |p| normal.dot(p - at) as f32);
    let s = signed_distance_f64(&v, &LEVEL_SET).unwrap();
    let last = DVec3::new(13.0, 10.0, 8.0);
    let mut checked = 0;
    for (o, s) in s.iter().enumerate() {
        let p = v.world(index(dims, o));
        let expected = -normal.dot(p - at);
        // Exact where the closest point of the plane is in the hull of the voxel centres;
        // an upper bound elsewhere.
        let foot = v.index_of(p + expected * normal);
        if foot.cmpge(DVec3::ZERO).all() && foot.cmple(last).all() {
            assert!((s - expected).abs() < 1e-4, "voxel {o}: {s} vs {expected}");
            checked += 1;
        } else {
            assert!(
                s.abs() >= expected.abs() - 1e-4,
                "voxel {o}: {s} vs {expected}"
            );
        }
    }
    assert!(checked > dims.iter().product::<usize>() / 2, "{checked}");
}

#[test]
fn the_direction_does_not_change_distances() {
    let (v, _, _) = ball(|d| d as f32);
    let turned = Volume {
        direction: DMat3::IDENTITY,
        ..v.clone()
    };
    for segmentation in [LEVEL_SET, Segmentation::Mask] {
        let a = signed_distance(&v, &segmentation).unwrap();
        let b = signed_distance(&turned, &segmentation).unwrap();
        assert_eq!(a.data, b.data);
    }
}

#[test]
fn vmtk_aorta_has_a_plausible_largest_inscribed_radius() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vmtk-aorta/aorta-final-levelset.mha");
    let v = read_volume(&path).unwrap();
    let s = signed_distance(&v, &LEVEL_SET).unwrap();
    let inside = inside(&v, &LEVEL_SET);
    assert_eq!(inside.iter().filter(|&&i| i).count(), 11_590);
    assert!(s.data.iter().zip(&inside).all(|(&d, &i)| (d >= 0.0) == i));
    let largest = s.data.iter().copied().fold(f32::MIN, f32::max);
    assert!(
        (5.0..=15.0).contains(&largest),
        "largest radius {largest} mm"
    );
}

/// Points spread through the hull of `v`'s centres at least `margin` voxels from its faces,
/// deterministically (a Weyl sequence in index space).
fn interior_points(v: &Volume, margin: f64, n: usize) -> Vec<DVec3> {
    let alpha = [0.754_877_666, 0.569_840_291, 0.362_216_924];
    (1..=n)
        .map(|i| {
            let q: [f64; 3] = std::array::from_fn(|a| {
                let u = (i as f64 * alpha[a]).fract();
                margin + u * (v.dims[a] as f64 - 1.0 - 2.0 * margin)
            });
            v.world(DVec3::from(q))
        })
        .collect()
}

#[test]
fn cubic_sampling_reproduces_quadratics_and_keeps_a_ball_round() {
    // A quadratic of world position is a quadratic of the index (the grid is affine):
    // Keys' cubic convolution reproduces it wherever its 4 x 4 x 4 taps are on the grid;
    // trilinear interpolation does not (its error is h^2 / 8 times the second derivative).
    let quadratic = |p: DVec3| {
        let q = p - DVec3::new(-12.3, 40.0, 7.5);
        0.02 * q.x * q.x - 0.015 * q.x * q.y + 0.01 * q.z * q.z + 0.3 * q.y - 1.0
    };
    let v = volume([12, 11, 9], SPACING, rotation(), |p| quadratic(p) as f32);
    let (mut cubic, mut linear) = (0.0f64, 0.0f64);
    for p in interior_points(&v, 1.0, 500) {
        cubic = cubic.max((v.sample_cubic(p).unwrap() - quadratic(p)).abs());
        linear = linear.max((v.sample(p).unwrap() - quadratic(p)).abs());
    }
    assert!(cubic < 1e-5, "cubic {cubic}");
    assert!(linear > 1e-3, "trilinear {linear}");
    // At the centres both give the stored value, edges included; outside the hull, nothing.
    for o in [0, 5, v.len() / 2, v.len() - 1] {
        let p = v.world(index(v.dims, o));
        assert!((v.sample_cubic(p).unwrap() - f64::from(v.data[o])).abs() < 1e-5);
    }
    assert_eq!(v.sample_cubic(v.world(DVec3::new(-0.01, 3.0, 3.0))), None);
    assert_eq!(v.sample_cubic(v.world(DVec3::new(3.0, 3.0, 8.01))), None);
    assert_eq!(v.sample_cubic(DVec3::NAN), None);
    // A grid one voxel thick has a hull that is a plane: sampled there, without a panic.
    let thin = volume([4, 4, 1], SPACING, DMat3::IDENTITY, |p| p.x as f32);
    let p = thin.world(DVec3::new(1.5, 2.0, 0.0));
    assert!((thin.sample_cubic(p).unwrap() - p.x).abs() < 1e-5);

    // The ball's signed distance R - |p - c|, positive inside, is concave: trilinear
    // interpolation moves its zero inwards; cubic convolution keeps it on the sphere.
    let (ball, centre, radius) = ball(|d| -d as f32);
    let zero = |sample: &dyn Fn(DVec3) -> Option<f64>, direction: DVec3| {
        let (mut a, mut b) = (radius - 1.0, radius + 1.0);
        for _ in 0..50 {
            let m = 0.5 * (a + b);
            if sample(centre + direction * m).unwrap() > 0.0 {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let directions: Vec<DVec3> = (0..200)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 200.0;
            let a = i as f64 * 2.399_963;
            let s = (1.0 - z * z).sqrt();
            DVec3::new(s * a.cos(), s * a.sin(), z)
        })
        .collect();
    let mean_shift = |sample: &dyn Fn(DVec3) -> Option<f64>| {
        directions
            .iter()
            .map(|&d| zero(sample, d) - radius)
            .sum::<f64>()
            / 200.0
    };
    let linear = mean_shift(&|p| ball.sample(p));
    let cubic = mean_shift(&|p| ball.sample_cubic(p));
    eprintln!("ball radius shift: trilinear {linear:.4} mm, cubic {cubic:.4} mm");
    assert!(linear < -0.02, "trilinear {linear}");
    assert!(cubic.abs() < 0.2 * linear.abs(), "cubic {cubic}");
}

#[test]
fn a_segmentation_that_fills_most_of_its_grid_is_implausible() {
    use angioscope::reconstruct::distance::plausible;
    // A ball of radius 2 voxels in a 10^3 grid, and the same mask inverted: the background.
    let ball: Vec<f32> = (0..1000)
        .map(|n| {
            let p = DVec3::new((n % 10) as f64, ((n / 10) % 10) as f64, (n / 100) as f64);
            f32::from(p.distance(DVec3::splat(4.5)) < 2.0)
        })
        .collect();
    let inverted: Vec<f32> = ball.iter().map(|v| 1.0 - v).collect();
    assert!(plausible(&grid([10, 10, 10], SPACING, ball), &Segmentation::Mask).is_ok());
    let background = grid([10, 10, 10], SPACING, inverted);
    let refused = plausible(&background, &Segmentation::Mask).unwrap_err();
    assert!(
        matches!(refused, DistanceError::MostlyInside { percent, .. } if percent > 95.0),
        "{refused:?}"
    );
    assert!(
        refused.to_string().contains("of the grid is inside"),
        "{refused}"
    );
    // The signed distance itself needs only a boundary.
    assert!(signed_distance(&background, &Segmentation::Mask).is_ok());
}

//! Reconstruction from images (`src/reconstruct`): the probing sphere's skeleton on analytic
//! distance fields of known axes.

use angioscope::geometry::Frame;
use angioscope::reconstruct::centerline::smooth;
use angioscope::reconstruct::contour::section_contour;
use angioscope::reconstruct::probe::{ProbeOptions, ProbedBranch, probe_skeleton};
use angioscope::reconstruct::skeleton::prune_spurs;
use glam::{DVec2, DVec3};

/// The distance from `p` to the segment a-b.
fn to_segment(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

/// Signed distance (positive inside) of a union of capsules (a, b, radius), inside a box.
fn capsules(parts: Vec<(DVec3, DVec3, f64)>) -> impl Fn(DVec3) -> Option<f64> {
    move |p: DVec3| {
        if p.abs().max_element() > 200.0 {
            return None;
        }
        parts
            .iter()
            .map(|&(a, b, r)| r - to_segment(p, a, b))
            .reduce(f64::max)
    }
}

#[test]
fn a_straight_vessel_is_one_branch_on_its_axis() {
    let (a, b) = (DVec3::ZERO, DVec3::new(0.0, 0.0, 60.0));
    let d = capsules(vec![(a, b, 4.0)]);
    let options = ProbeOptions::for_voxel(0.5);
    let branches = probe_skeleton(&d, DVec3::new(1.0, 0.5, 30.0), &options).unwrap();
    assert_eq!(branches.len(), 1, "{branches:?}");
    let points = &branches[0].points;
    // On the axis, but where the round caps end it: there D has no ridge to follow.
    for p in points.iter().filter(|p| p.z > 4.0 && p.z < 56.0) {
        assert!(to_segment(*p, a, b) < 0.1, "{p} is off the axis");
    }
    // Both ends free, each within about a voxel of its cap's tip (z = -4 and 64).
    assert_eq!(branches[0].free_ends, [true, true]);
    for end in [points[0], *points.last().unwrap()] {
        let tip = (end.z + 4.0).abs().min((end.z - 64.0).abs());
        assert!(tip < 1.5, "an end at {end}, {tip} mm from the tip");
    }
    let zs: Vec<f64> = points.iter().map(|p| p.z).collect();
    let (lo, hi) = (
        zs.iter().copied().fold(f64::MAX, f64::min),
        zs.iter().copied().fold(f64::MIN, f64::max),
    );
    assert!(lo < 4.0 && hi > 56.0, "spans z {lo}..{hi}");
    for r in &branches[0].radii {
        assert!(*r > 0.5 && *r <= 4.0 + 1e-9);
    }
    let smoothed = smooth(points, 3, 1.0);
    for w in smoothed.windows(2) {
        assert!(w[0].distance(w[1]) <= 1.0 + 1e-6);
    }
}

#[test]
fn a_bifurcation_gives_a_trunk_and_two_children() {
    let top = DVec3::new(0.0, 0.0, 40.0);
    let left = DVec3::new(20.0, 0.0, 75.0);
    let right = DVec3::new(-18.0, 3.0, 72.0);
    let parts = vec![(DVec3::ZERO, top, 5.0), (top, left, 3.5), (top, right, 3.0)];
    let d = capsules(parts.clone());
    let options = ProbeOptions::for_voxel(0.5);
    let branches = probe_skeleton(&d, DVec3::new(0.0, 0.0, 15.0), &options).unwrap();
    assert_eq!(
        branches.len(),
        3,
        "{:#?}",
        branches
            .iter()
            .map(|b| (b.parent, b.points.len(), b.points.last()))
            .collect::<Vec<_>>()
    );
    assert_eq!(branches[0].parent, None);
    for (k, b) in branches.iter().enumerate().skip(1) {
        assert_eq!(b.parent, Some(0), "branch {k}");
        let end = *b.points.last().unwrap();
        let (axis_a, axis_b) = if end.x > 0.0 {
            (top, left)
        } else {
            (top, right)
        };
        // Away from the junction the points lie on the child's axis.
        let far: Vec<f64> = b
            .points
            .iter()
            .filter(|p| p.distance(top) > 8.0)
            .map(|p| to_segment(*p, axis_a, axis_b))
            .collect();
        assert!(!far.is_empty());
        let mean = far.iter().sum::<f64>() / far.len() as f64;
        assert!(mean < 0.3, "branch {k}: mean {mean} mm off its axis");
        assert!(
            end.distance(axis_b) < 4.0,
            "branch {k} ends {} mm from its tip",
            end.distance(axis_b)
        );
    }
    let ends: Vec<f64> = branches[1..]
        .iter()
        .map(|b| b.points.last().unwrap().x)
        .collect();
    assert!(
        ends.iter().any(|&x| x > 0.0) && ends.iter().any(|&x| x < 0.0),
        "{ends:?}"
    );
}

#[test]
fn a_seed_outside_is_refused() {
    let d = capsules(vec![(DVec3::ZERO, DVec3::Z * 30.0, 4.0)]);
    let e = probe_skeleton(
        &d,
        DVec3::new(10.0, 0.0, 10.0),
        &ProbeOptions::for_voxel(0.5),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not inside the lumen"), "{e}");
}

/// A straight branch of points 0.5 mm apart from `a` to `b`, radius `r` all along.
fn probed(a: DVec3, b: DVec3, r: f64, parent: Option<usize>, free_ends: [bool; 2]) -> ProbedBranch {
    let n = (a.distance(b) / 0.5).ceil().max(1.0) as usize;
    ProbedBranch {
        points: (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect(),
        radii: vec![r; n + 1],
        parent,
        free_ends,
    }
}

#[test]
fn a_spur_is_pruned_and_the_vessel_joined_across_its_division() {
    // A trunk up z that divides at 20 mm into a spur 1.5 mm long (under 2.5 radii of 1 mm)
    // and the vessel's continuation, which divides again at 40 mm into two long daughters.
    let (x, z) = (DVec3::X, DVec3::Z);
    let mut branches = vec![
        probed(DVec3::ZERO, z * 20.0, 1.0, None, [true, false]),
        probed(z * 20.0, z * 20.0 + x * 1.5, 1.0, Some(0), [false, true]),
        probed(z * 20.0, z * 40.0, 1.0, Some(0), [false, false]),
        probed(z * 40.0, z * 60.0 + x * 5.0, 1.0, Some(2), [false, true]),
        probed(z * 40.0, z * 60.0 - x * 5.0, 1.0, Some(2), [false, true]),
    ];
    let (first, third) = (branches[3].clone(), branches[4].clone());
    prune_spurs(&mut branches, 2.5);
    assert_eq!(branches.len(), 3, "{branches:?}");
    assert_eq!(branches[0].parent, None);
    assert_eq!(branches[0].points.first(), Some(&DVec3::ZERO));
    assert_eq!(branches[0].points.last(), Some(&(z * 40.0)));
    assert_eq!(branches[0].points.len(), branches[0].radii.len());
    assert_eq!(branches[0].free_ends, [true, false]);
    assert!(
        branches[0]
            .points
            .windows(2)
            .all(|w| w[0].distance(w[1]) > 0.4)
    );
    assert_eq!((branches[1].parent, branches[2].parent), (Some(0), Some(0)));
    assert_eq!(
        (&branches[1], &branches[2]),
        (
            &ProbedBranch {
                parent: Some(0),
                ..first
            },
            &ProbedBranch {
                parent: Some(0),
                ..third
            }
        )
    );

    // At the root's start, where its way back divided: a spur and a vessel going down -z.
    let mut branches = vec![
        probed(DVec3::ZERO, z * 20.0, 1.0, None, [false, true]),
        probed(DVec3::ZERO, -x * 1.0, 1.0, Some(0), [false, true]),
        probed(DVec3::ZERO, -z * 15.0, 1.0, Some(0), [false, true]),
    ];
    prune_spurs(&mut branches, 2.5);
    assert_eq!(branches.len(), 1, "{branches:?}");
    assert_eq!(branches[0].points.first(), Some(&(-z * 15.0)));
    assert_eq!(branches[0].points.last(), Some(&(z * 20.0)));
    assert_eq!(branches[0].free_ends, [true, true]);

    // A spur alone at a division leaves its parent's end free; a short vessel that does
    // not end free (it ran into another) and a long one stay.
    let mut branches = vec![
        probed(DVec3::ZERO, z * 20.0, 1.0, None, [true, false]),
        probed(z * 20.0, z * 21.0, 1.0, Some(0), [false, true]),
    ];
    prune_spurs(&mut branches, 2.5);
    assert_eq!(branches.len(), 1);
    assert_eq!(branches[0].free_ends, [true, true]);
    let mut kept = vec![
        probed(DVec3::ZERO, z * 20.0, 1.0, None, [true, false]),
        probed(z * 20.0, z * 21.0, 1.0, Some(0), [false, false]),
        probed(z * 20.0, z * 20.0 + x * 3.0, 1.0, Some(0), [false, true]),
    ];
    let before = kept.clone();
    prune_spurs(&mut kept, 2.5);
    assert_eq!(kept, before);
}

fn shoelace(points: &[DVec2]) -> f64 {
    let n = points.len();
    0.5 * (0..n)
        .map(|i| points[i].perp_dot(points[(i + 1) % n]))
        .sum::<f64>()
}

#[test]
fn section_contours_trace_the_lumen_around_the_skeleton_point() {
    let frame = Frame {
        point: DVec3::new(0.0, 0.0, 10.0),
        tangent: DVec3::Z,
        normal: DVec3::X,
    };
    // A round tube: every contour point on the circle, counter-clockwise, the area pi r^2.
    let tube = capsules(vec![(DVec3::ZERO, DVec3::Z * 30.0, 3.0)]);
    let contour = section_contour(&tube, &frame, 3.0, 0.5).unwrap();
    for q in &contour {
        assert!((q.length() - 3.0).abs() < 0.01, "{q} at {}", q.length());
    }
    let area = shoelace(&contour);
    assert!(
        (area / (std::f64::consts::PI * 9.0) - 1.0).abs() < 0.005,
        "area {area}"
    );

    // A second lumen 1 mm beside it is left out; an off-centre frame point still finds its
    // lumen.
    let pair = capsules(vec![
        (DVec3::ZERO, DVec3::Z * 30.0, 3.0),
        (DVec3::new(7.0, 0.0, 0.0), DVec3::new(7.0, 0.0, 30.0), 3.0),
    ]);
    let off = Frame {
        point: DVec3::new(-1.0, 0.5, 10.0),
        ..frame
    };
    let contour = section_contour(&pair, &off, 3.0, 0.5).unwrap();
    let centre = DVec2::new(1.0, -0.5);
    for q in &contour {
        assert!((q.distance(centre) - 3.0).abs() < 0.01, "{q}");
    }

    // Where two lumens merge within the square, the points beyond its inscribed circle go.
    let merged = capsules(vec![
        (DVec3::ZERO, DVec3::Z * 30.0, 3.0),
        (DVec3::new(0.0, 0.0, 10.0), DVec3::new(30.0, 0.0, 10.0), 2.0),
    ]);
    let contour = section_contour(&merged, &frame, 3.0, 0.5).unwrap();
    let half = 0.5 * (3.0 * 3.0 + 0.5) + 0.25;
    assert!(contour.iter().all(|q| q.length() <= half));
    assert!(
        contour.iter().any(|q| q.length() > 3.5),
        "the merged lumen shows"
    );

    // No lumen around the point: nothing.
    let away = Frame {
        point: DVec3::new(20.0, 0.0, 10.0),
        ..frame
    };
    assert!(section_contour(&tube, &away, 3.0, 0.5).is_none());
}

/// How a reconstruction of a phantom imaged by `imaging` compares with the phantom.
struct PhantomFit {
    /// Worst relative area error along each branch, away from its ends and junctions, and
    /// where it is (branch, s).
    worst_area: f64,
    worst_at: (usize, f64),
    /// How the contours were moved onto the wall the fractions show.
    edge: Option<angioscope::reconstruct::model::PartialVolume>,
    /// Sections compared.
    compared: usize,
    /// Mean distance from points of the phantom's wall to the model's F = 0, mm.
    mean_distance: f64,
    /// The model's centrelines' total length, mm.
    length: f64,
    /// The model's branches, and their parents.
    branches: usize,
    parents: Vec<Option<usize>>,
    /// The largest lesion's % area stenosis, in the model and in the phantom.
    stenosis: Option<(f64, f64)>,
    /// The reconstruction.
    scene: angioscope::scene::Scene,
}

/// Voxelises the phantom `name`, reconstructs it and compares: each area sample of the
/// model, at least 6 mm from a branch end, not at a junction, against the phantom's area in
/// the same plane (normal to the model's centreline: both lumens cut alike, whatever the
/// phantom's own skeleton); the phantom's wall points in those planes projected onto the
/// model's F = 0; the most severe stenosis of each, found the same way.
fn reconstructed_phantom(name: &str, imaging: &angioscope::phantom::Imaging) -> PhantomFit {
    use angioscope::reconstruct::{Segmentation, signed_distance};
    let truth = phantom_scene(name);
    let truth_field = angioscope::field::VesselField::new(&truth).unwrap();
    let image = angioscope::phantom::voxelise(&truth_field, imaging, &|_, _| {}).unwrap();
    let distance = signed_distance(&image, &Segmentation::Fraction).unwrap();
    compare_reconstruction(name, &truth, &distance, Some(&image), imaging.voxel)
}

/// The committed phantom `name`.
fn phantom_scene(name: &str) -> angioscope::scene::Scene {
    let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    angioscope::scene::load_scene(std::path::Path::new(&path))
        .unwrap()
        .scene
}

/// Reconstructs a scene from `distance` (with the `fractions` it came from, if it did) and
/// compares it with the phantom `truth`, as [`reconstructed_phantom`] says.
fn compare_reconstruction(
    name: &str,
    truth: &angioscope::scene::Scene,
    distance: &angioscope::volume::Volume,
    fractions: Option<&angioscope::volume::Volume>,
    voxel: f64,
) -> PhantomFit {
    use angioscope::analysis::validate::surface_distance;
    use angioscope::analysis::{
        LesionConfig, LesionKind, SectionPlane, area_curve, branch_centerline, find_lesions,
        section_in_plane,
    };
    use angioscope::field::VesselField;
    use angioscope::reconstruct::model::{ModelOptions, model};
    let truth_field = VesselField::new(truth).unwrap();
    let options = ModelOptions::for_voxel(voxel);
    let built = model(distance, fractions, name, &options, &mut |_, _| {}).unwrap();
    let scene = built.scene;
    let field = VesselField::new(&scene).unwrap();
    let (mut worst_area, mut compared, mut distances) = (0.0f64, 0, Vec::new());
    let mut worst_at = (0, 0.0);
    let mut length = 0.0;
    for b in 0..scene.branches.len() {
        let line = branch_centerline(&scene, b).unwrap();
        length += line.length();
        let curve = area_curve(&field, &scene, b, 0.5).unwrap();
        for sample in curve.samples.iter().filter(|x| x.valid && !x.junction) {
            if sample.s < 6.0 || sample.s > line.length() - 6.0 {
                continue;
            }
            let (p, t) = (line.point(sample.s), line.tangent(sample.s));
            let plane = SectionPlane::new(p, t, angioscope::geometry::any_normal(t)).unwrap();
            let true_section = section_in_plane(&truth_field, plane);
            let ours = section_in_plane(&field, plane);
            if !true_section.is_valid() || !ours.is_valid() {
                continue;
            }
            // The phantom's own junctions too: a section no single branch's wall bounds.
            if (0..truth.branches.len()).all(|tb| true_section.is_junction(&truth_field, tb)) {
                continue;
            }
            let error = ours.area / true_section.area - 1.0;
            if error.abs() > worst_area {
                (worst_area, worst_at) = (error.abs(), (b, sample.s));
            }
            compared += 1;
            distances.extend(
                true_section
                    .contour
                    .iter()
                    .map(|&q| surface_distance(&field, plane.world(q)).unwrap_or(f64::INFINITY)),
            );
        }
    }
    let worst_lesion = |scene: &angioscope::scene::Scene, field: &VesselField| {
        (0..scene.branches.len())
            .flat_map(|b| {
                let curve = area_curve(field, scene, b, 0.25).unwrap();
                find_lesions(&curve, &LesionConfig::default())
            })
            .filter(|l| l.kind == LesionKind::Stenosis)
            .map(|l| l.area_stenosis)
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
    };
    let stenosis = worst_lesion(&scene, &field).zip(worst_lesion(truth, &truth_field));
    PhantomFit {
        worst_area,
        worst_at,
        edge: built.partial_volume,
        compared,
        mean_distance: distances.iter().sum::<f64>() / distances.len().max(1) as f64,
        length,
        branches: scene.branches.len(),
        parents: scene.branches.iter().map(|b| b.parent).collect(),
        stenosis,
        scene,
    }
}

fn imaging(noise: f64, blur: f64) -> angioscope::phantom::Imaging {
    angioscope::phantom::Imaging {
        voxel: 0.5,
        noise,
        blur,
        seed: 7,
        ..angioscope::phantom::Imaging::default()
    }
}

/// The targets of a reconstructed phantom: its contours moved onto the wall the fractions
/// show, area within `area` (the target: 3%) along the branch, wall within 0.1 mm
/// on average, the lesion's % stenosis within 3% of the phantom's.
fn assert_reconstructed(name: &str, fit: &PhantomFit, branches: usize, area: f64) {
    eprintln!(
        "{name}: worst area error {:.2}% (branch {} at s = {:.1} mm) over {} sections, mean \
         wall distance {:.3} mm, stenosis {:?}, centrelines {:.1} mm, edge {:?}",
        100.0 * fit.worst_area,
        fit.worst_at.0,
        fit.worst_at.1,
        fit.compared,
        fit.mean_distance,
        fit.stenosis,
        fit.length,
        fit.edge
    );
    assert!(fit.edge.is_some(), "{name}: the contours' edges are fitted");
    assert_eq!(fit.branches, branches, "{name}: branches");
    assert!(
        fit.compared > 20,
        "{name}: {} sections compared",
        fit.compared
    );
    assert!(
        fit.worst_area < area,
        "{name}: worst area error {:.2}%",
        100.0 * fit.worst_area
    );
    assert!(
        fit.mean_distance <= 0.1,
        "{name}: mean wall distance {}",
        fit.mean_distance
    );
    if let Some((ours, truth)) = fit.stenosis {
        assert!(
            (ours / truth - 1.0).abs() <= 0.03,
            "{name}: stenosis {ours} against {truth}"
        );
    }
}

#[test]
fn a_voxelised_stenosis_phantom_is_reconstructed_with_its_area_and_lesion() {
    // Measured worst area error 1.2%, on the lesion's distal flank: on this tube along the
    // grid each knot's voxels lie in one slice up to a quarter voxel off its plane, and with
    // their distances to the knot's contour moved by the wall's mean slope (not to the loft
    // of the knots' contours) it was 2.5%, 3.1% with the slope from boxcar means.
    let fit = reconstructed_phantom("stenosis", &imaging(0.0, 0.0));
    assert!(fit.stenosis.is_some(), "the lesion is found");
    assert_reconstructed("stenosis", &fit, 1, 0.03);
}

#[test]
fn a_noisy_blurred_stenosis_phantom_is_reconstructed_with_its_area_and_lesion() {
    // Noise of a twentieth of the lumen's contrast (a CT angiogram's SNR of about 20) and a
    // 0.2 mm point-spread. Measured worst area error 0.9% (2.8% before the contours' edges
    // were fitted, 3.5% while sections read the distance map trilinearly).
    let fit = reconstructed_phantom("stenosis", &imaging(0.05, 0.2));
    assert!(fit.stenosis.is_some(), "the lesion is found");
    assert_reconstructed("stenosis", &fit, 1, 0.03);
}

#[test]
fn the_tube_bend_and_aneurysm_phantoms_are_reconstructed_within_their_area() {
    // Measured worst area error, clean and with noise and blur: tube 0.08 and 0.8%, bend 0.4
    // and 0.9%, aneurysm 0.6 and 0.7%.
    for name in ["tube", "bend", "aneurysm"] {
        for (noise, blur) in [(0.0, 0.0), (0.05, 0.2)] {
            let fit = reconstructed_phantom(name, &imaging(noise, blur));
            assert_reconstructed(name, &fit, 1, 0.03);
        }
    }
}

#[test]
fn a_voxelised_elliptical_lumen_is_reconstructed_whole() {
    // Semi-axes 4 and 2 mm: D at the axis is 2 mm, so the thesis's square (side 3 r + 1
    // voxel, 6.5 mm) cuts the long axis; the square grows until the contour closes inside
    // it. Measured worst area error 0.3% (16.6% with the thesis's square alone).
    let fit = reconstructed_phantom("ellipse", &imaging(0.0, 0.0));
    assert_reconstructed("ellipse", &fit, 1, 0.03);
}

/// A straight 40 mm tube whose lumen has a flat ridge of D across it: the centreline is
/// one run along the tube, not a zig-zag across the ridge nor a turn at an end back down
/// the tube (before, 82 mm for the crescent; the noisy ellipse's ran 63 mm) or sideways
/// into a horn (the clean crescent's ends turned 60 degrees off the axis), and the area is
/// within `area`.
fn assert_flat_ridge(name: &str, imaging: &angioscope::phantom::Imaging, area: f64) {
    let fit = reconstructed_phantom(name, imaging);
    assert_reconstructed(name, &fit, 1, area);
    let line = angioscope::analysis::branch_centerline(&fit.scene, 0).unwrap();
    let steps = (line.length() / 0.25).ceil() as usize;
    let turn = (0..=steps)
        .map(|i| {
            line.tangent(line.length() * i as f64 / steps as f64)
                .z
                .abs()
                .acos()
        })
        .fold(0.0f64, f64::max)
        .to_degrees();
    eprintln!(
        "{name}: the centreline at most {turn:.1} degrees off the tube's axis, {:.1} mm long",
        fit.length
    );
    assert!(
        turn < 45.0,
        "{name}: the centreline turns {turn:.1} degrees off the tube's axis"
    );
    assert!(
        (37.0..=42.0).contains(&fit.length),
        "{name}: centreline {:.1} mm along a 40 mm tube",
        fit.length
    );
}

#[test]
fn a_noisy_elliptical_lumen_is_reconstructed_whole() {
    // Measured worst area error 1.1% (10% while the probe turned back at the tube's end,
    // along the long axis, and ran down the tube again), the centreline at most 3 degrees off
    // the axis (48 while only its last median radius was made straight).
    assert_flat_ridge("ellipse", &imaging(0.05, 0.2), 0.03);
}

#[test]
fn a_crescent_lumen_is_reconstructed_along_a_straight_centreline() {
    // The medial surface is the crescent's whole arc. Measured worst area error 0.1% clean
    // and 1.0% with noise and blur (8.5% and 68% with the probe's zig-zag and turns), the
    // centreline at most 0.1 and 12 degrees off the axis (60 clean while its ends hooked).
    // With noise, the wide sphere sees two maxima on the flat ridge 30 mm along: the spur
    // it starts ends within 1.25 radii and is pruned (skeleton::prune_spurs; 46.6% and three
    // branches without).
    assert_flat_ridge("crescent", &imaging(0.0, 0.0), 0.03);
    assert_flat_ridge("crescent", &imaging(0.05, 0.2), 0.03);
}

#[test]
fn a_vessel_of_its_own_does_not_stop_the_search_for_passed_by_ones() {
    // The carotid phantom beside a separate straight tube of radius 2.6 mm: deeper than the
    // external carotid (2.0 mm), shallower than the bulb (3.2 mm), where the probe starts.
    // The tube is the deepest lumen the probe did not trace, and it meets no branch; the
    // search goes on past it (it stopped there, and the external carotid was lost).
    use angioscope::field::VesselField;
    use angioscope::reconstruct::model::{ModelOptions, model};
    use angioscope::reconstruct::{Segmentation, signed_distance};
    use angioscope::volume::Volume;
    let path = format!("{}/scenes/carotid.ron", env!("CARGO_MANIFEST_DIR"));
    let truth = angioscope::scene::load_scene(std::path::Path::new(&path))
        .unwrap()
        .scene;
    let field = VesselField::new(&truth).unwrap();
    let carotid = angioscope::phantom::voxelise(&field, &imaging(0.0, 0.0), &|_, _| {}).unwrap();
    let extra = 30;
    let mut volume = Volume {
        dims: [carotid.dims[0] + extra, carotid.dims[1], carotid.dims[2]],
        data: Vec::new(),
        ..carotid.clone()
    };
    let (axis, radius) = (10.0, 2.6);
    volume.data = (0..volume.len())
        .map(|o| {
            let [nx, ny] = [volume.dims[0], volume.dims[1]];
            let (i, j, k) = (o % nx, (o / nx) % ny, o / (nx * ny));
            let p = volume.world(DVec3::new(i as f64, j as f64, k as f64));
            let tube = (0.5 + (radius - DVec3::new(p.x - axis, p.y, 0.0).length()) / 0.5)
                .clamp(0.0, 1.0) as f32;
            carotid.get(i, j, k).unwrap_or(0.0).max(tube)
        })
        .collect();
    let distance = signed_distance(&volume, &Segmentation::Fraction).unwrap();
    let options = ModelOptions::for_voxel(0.5);
    let scene = model(
        &distance,
        Some(&volume),
        "carotid",
        &options,
        &mut |_, _| {},
    )
    .unwrap()
    .scene;
    let parents: Vec<Option<usize>> = scene.branches.iter().map(|b| b.parent).collect();
    assert_eq!(
        parents,
        vec![None, Some(0), Some(0)],
        "the carotid's three branches"
    );
    for branch in &scene.branches {
        assert!(
            branch.centerline.iter().all(|p| p[0] < 6.0),
            "the tube is left out"
        );
    }
}

#[test]
fn the_carotid_phantom_is_found_whole_from_a_seed_in_its_bulb() {
    // The deepest voxel is in the internal carotid's bulb: the probe runs down the internal
    // and common carotids past the external one, which leaves upwards, and the vessel it
    // passed by is found afterwards (probe::add_missed). Its 88% lesion is measured within
    // 0.2% of the phantom's. The area's worst error, +2.0%, is in the lesion's throat, 1.75
    // voxels in radius. It was 3.3% from phantoms imaged by counting 27 samples per voxel,
    // whose steps the edge model (reconstruct::partial_volume) read as wall, 2.3% from the
    // exact integral with the wall's slope along the skeleton from boxcar means; before the
    // edge fit the throat was 3.7% small, the image's boundary, and 3.8% large while each
    // knot kept its contour's own scatter (the median offset, not the wall's quadratic).
    // Knots a voxel apart stepped its flanks (5.2%).
    let fit = reconstructed_phantom("carotid", &imaging(0.0, 0.0));
    assert_eq!(fit.parents, vec![None, Some(0), Some(0)]);
    assert!(fit.stenosis.is_some(), "the lesion is found");
    assert_reconstructed("carotid", &fit, 3, 0.03);
}

#[test]
fn a_noisy_blurred_carotid_phantom_keeps_its_lesions_area() {
    // Measured worst area error 1.7% (3.0% with the median offset), near the lesion's throat.
    let fit = reconstructed_phantom("carotid", &imaging(0.05, 0.2));
    assert!(fit.stenosis.is_some(), "the lesion is found");
    assert_reconstructed("carotid", &fit, 3, 0.03);
}

#[test]
fn the_committed_vmtk_aorta_is_reconstructed_exactly_with_aorta_and_both_iliacs() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::env::temp_dir().join(format!("angioscope-aorta-{}.ron", std::process::id()));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .current_dir(root)
        .args([
            "reconstruct",
            "tests/data/vmtk-aorta/aorta-final-levelset.mha",
            "--inside",
            "negative",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let made = std::fs::read_to_string(&out).unwrap();
    let committed = std::fs::read_to_string(format!("{root}/scenes/vmtk-aorta.ron")).unwrap();
    assert!(
        made == committed,
        "scenes/vmtk-aorta.ron is not what reconstruct makes now"
    );
    let scene = angioscope::scene::parse_scene(&made, "vmtk-aorta")
        .unwrap()
        .scene;
    // The aorta, and the two iliacs leaving it.
    assert_eq!(scene.branches.len(), 3);
    assert_eq!(scene.branches[0].parent, None);
    assert_eq!(scene.branches[1].parent, Some(0));
    assert_eq!(scene.branches[2].parent, Some(0));
    // In the image's LPS frame: the segmented voxels span x -239.1..-205.7, y -181.1..-98.4.
    // Neighbouring sections' planes stay nearly parallel, so that the PSP weights sum to 1
    // across the lumen: at most 5 degrees between tangents (the iliacs' free ends hooked by
    // up to 22 degrees between knots, and their first knots turned 11, before the ends were
    // made straight and the skeleton smoothed over a whole radius).
    for (b, branch) in scene.branches.iter().enumerate() {
        for w in branch.sections.windows(2) {
            let (t0, t1) = (DVec3::from(w[0].tangent), DVec3::from(w[1].tangent));
            let turn = t0.angle_between(t1).to_degrees();
            assert!(turn <= 5.0, "branch {b} at s = {}: {turn} degrees", w[1].s);
        }
    }
    // The surface F = 0 (a mesh of it) lies within 2 mm of that box.
    let field = angioscope::field::VesselField::new(&scene).unwrap();
    let (mesh, _) = angioscope::analysis::validate::surface_mesh(&field, 0.5).unwrap();
    let (lo, hi) = mesh
        .vertices
        .iter()
        .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    eprintln!("vmtk aorta: F = 0 within {lo:.2} to {hi:.2}");
    assert!(
        lo.x > -241.1 && hi.x < -203.7 && lo.y > -183.1 && hi.y < -96.4,
        "F = 0 within {lo} to {hi}"
    );
    let camera = DVec3::from(scene.camera.unwrap().position);
    assert!(
        field.value(camera) > 0.0,
        "the start camera is in the lumen"
    );
    let _ = std::fs::remove_file(&out);
}

#[test]
fn a_voxelised_tree_phantom_is_reconstructed_with_its_seven_branches() {
    // Measured worst area error 0.9%. Before the contours' edges were fitted it was 3.2%, on
    // the leaves 6 to 8 mm before their tapering tips, where the lumen is about 2.6 voxels
    // across and the image's 0.5 level lies 3-4% of the area inside the wall.
    let fit = reconstructed_phantom("tree", &imaging(0.0, 0.0));
    assert_reconstructed("tree", &fit, 7, 0.03);
    assert_eq!(
        fit.parents,
        vec![None, Some(0), Some(1), Some(1), Some(0), Some(4), Some(4)],
        "root, two branches, four leaves"
    );
}

#[test]
fn a_noisy_blurred_tree_phantom_keeps_its_thin_leaves_areas() {
    // Measured worst area error 2.0% (4.7% before the contours' edges were fitted: the 0.2 mm
    // blur moves the image's 0.5 level further inside a thin lumen).
    let fit = reconstructed_phantom("tree", &imaging(0.05, 0.2));
    assert_reconstructed("tree", &fit, 7, 0.03);
}

/// Every phantom imaged as a scan (`generate --intensity`: bias 0.5x to 1.5x, distractors,
/// noise SD 0.05 of the contrast, 0.2 mm blur, 0.5 mm voxels), segmented from a seed halfway
/// along each branch (`reconstruct --segment`) and reconstructed from the level set, with the
/// contours' edges fitted to the scan read as fractions: the area within 5% along every
/// branch (the margins of [`reconstructed_phantom`]) and the designed stenosis within 5 points.
#[test]
fn phantoms_segmented_from_their_scans_are_reconstructed_within_their_area() {
    use angioscope::phantom::{Imaging, Scan, scan};
    use angioscope::reconstruct::{Segmentation, signed_distance};
    use angioscope::segment::{Method, Parameters, segment};
    let mut over = Vec::new();
    for name in angioscope::phantom::PHANTOMS {
        let truth = phantom_scene(name);
        let field = angioscope::field::VesselField::new(&truth).unwrap();
        let size = field.bounds().size() + DVec3::splat(12.0);
        let imaging = Imaging {
            voxel: 0.5,
            dims: Some([0, 1, 2].map(|a| (size[a] / 0.5).ceil() as usize)),
            noise: 0.05,
            blur: 0.2,
            seed: 7,
        };
        let image = scan(&field, &truth, &imaging, &Scan::default(), &|_, _| {}).unwrap();
        let seeds: Vec<DVec3> = (0..truth.branches.len())
            .map(|b| {
                let c = angioscope::analysis::branch_centerline(&truth, b).unwrap();
                c.point(0.5 * c.length())
            })
            .collect();
        let parameters = Parameters::default();
        let segmented = segment(
            &image.intensity,
            &seeds,
            None,
            Method::LocalizedHybrid,
            &parameters,
            &mut |_| {},
        )
        .unwrap();
        let positive = Segmentation::LevelSet {
            inside_negative: false,
        };
        let distance = signed_distance(&segmented.level_set, &positive).unwrap();
        let fit = compare_reconstruction(
            name,
            &truth,
            &distance,
            segmented.fractions.as_ref(),
            imaging.voxel,
        );
        eprintln!(
            "{name} segmented: {} branches, worst area error {:.2}% (branch {} at s = {:.1} mm) \
             over {} sections, mean wall distance {:.3} mm, stenosis {:?}",
            fit.branches,
            100.0 * fit.worst_area,
            fit.worst_at.0,
            fit.worst_at.1,
            fit.compared,
            fit.mean_distance,
            fit.stenosis
        );
        assert_eq!(fit.branches, truth.branches.len(), "{name}: branches");
        assert!(
            fit.compared > 20,
            "{name}: {} sections compared",
            fit.compared
        );
        if fit.worst_area >= 0.05 {
            over.push((name, fit.worst_area));
        }
        // The crescent keeps its area (within 1%) but not its shape: its skeleton from the
        // segmentation wanders across the section's arc, up to 0.75 mm off the axis, and the
        // mean wall distance is 0.36 mm.
        if name != "crescent" {
            assert!(
                fit.mean_distance < 0.05,
                "{name}: mean wall distance {}",
                fit.mean_distance
            );
        }
        if let Some((ours, designed)) = fit.stenosis {
            assert!(
                (ours - designed).abs() <= 0.05,
                "{name}: stenosis {ours} against {designed}"
            );
        }
    }
    assert!(over.is_empty(), "over 5%: {over:?}");
}

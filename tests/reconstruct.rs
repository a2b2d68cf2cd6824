//! Reconstruction from images (`src/reconstruct`): the probing sphere's skeleton on analytic
//! distance fields of known axes.

use angioscope::geometry::Frame;
use angioscope::reconstruct::contour::section_contour;
use angioscope::reconstruct::probe::{ProbeOptions, probe_skeleton, smooth};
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
    for end in [points[0], *points.last().unwrap()] {
        assert!(
            end.distance(a).min(end.distance(b)) < 2.0,
            "an end at {end}"
        );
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

/// `scene`'s lumen as an image would see it: each voxel of `voxel` mm holds the fraction of
/// it inside (partial volume, from 3 x 3 x 3 samples) less one half, a level set positive
/// inside, on a grid covering the field's bounds and a margin of three voxels.
fn voxelised(scene: &angioscope::scene::Scene, voxel: f64) -> angioscope::reconstruct::Volume {
    let field = angioscope::field::VesselField::new(scene).unwrap();
    let b = field.bounds();
    let origin = b.min - DVec3::splat(3.0 * voxel);
    let size = b.max - b.min + DVec3::splat(6.0 * voxel);
    let dims = [0, 1, 2].map(|k| (size[k] / voxel).ceil() as usize + 1);
    let mut data = Vec::with_capacity(dims[0] * dims[1] * dims[2]);
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let p = origin + DVec3::new(i as f64, j as f64, k as f64) * voxel;
                let mut inside = 0;
                for q in 0..27 {
                    let o = DVec3::new((q % 3) as f64, ((q / 3) % 3) as f64, (q / 9) as f64);
                    if field.value(p + (o - DVec3::ONE) * (voxel / 3.0)) > 0.0 {
                        inside += 1;
                    }
                }
                data.push(inside as f32 / 27.0 - 0.5);
            }
        }
    }
    angioscope::reconstruct::Volume {
        dims,
        spacing: DVec3::splat(voxel),
        origin,
        direction: glam::DMat3::IDENTITY,
        data,
    }
}

#[test]
fn a_voxelised_stenosis_phantom_is_reconstructed_with_its_area() {
    use angioscope::analysis::area_curve;
    use angioscope::reconstruct::model::{ModelOptions, model};
    use angioscope::reconstruct::{Segmentation, signed_distance};
    let truth_scene = {
        let path = format!("{}/scenes/stenosis.ron", env!("CARGO_MANIFEST_DIR"));
        angioscope::scene::load_scene(std::path::Path::new(&path))
            .unwrap()
            .scene
    };
    let truth: Vec<(f64, f64)> = std::fs::read_to_string(format!(
        "{}/scenes/stenosis.truth.csv",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
    .lines()
    .skip(1)
    .map(|l| {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        (v[1], v[2])
    })
    .collect();
    let true_line: Vec<DVec3> = truth_scene.branches[0]
        .centerline
        .iter()
        .map(|&p| DVec3::from(p))
        .collect();
    let true_line = angioscope::geometry::Centerline::new(&true_line).unwrap();
    let mask = voxelised(&truth_scene, 0.5);
    let distance = signed_distance(
        &mask,
        &Segmentation::LevelSet {
            inside_negative: false,
        },
    )
    .unwrap();
    let (scene, _) = model(
        &distance,
        "stenosis",
        String::new(),
        &ModelOptions::for_voxel(0.5),
        &mut |_, _| {},
    )
    .unwrap();
    assert_eq!(scene.branches.len(), 1, "one vessel, one branch");
    let field = angioscope::field::VesselField::new(&scene).unwrap();
    let curve = area_curve(&field, &scene, 0, 0.5).unwrap();
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for sample in curve.samples.iter().filter(|s| s.valid) {
        let p = angioscope::analysis::branch_centerline(&scene, 0)
            .unwrap()
            .point(sample.s);
        let (s, off) = true_line.nearest(p);
        // Away from the ends, where the caps of the phantom and of the model differ.
        if off > 0.5 || s < 6.0 || s > true_line.length() - 6.0 {
            continue;
        }
        let k = ((s / 0.25).round() as usize).min(truth.len() - 1);
        let error = sample.area / truth[k].1 - 1.0;
        worst = worst.max(error.abs());
        compared += 1;
    }
    assert!(compared > 20, "{compared} samples compared");
    eprintln!(
        "stenosis phantom at 0.5 mm: worst area error {:.2}% over {compared} samples",
        100.0 * worst
    );
    assert!(worst < 0.03, "worst area error {:.2}%", 100.0 * worst);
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
    let field = angioscope::field::VesselField::new(&scene).unwrap();
    let b = field.bounds();
    assert!(b.min.x > -245.0 && b.max.x < -200.0 && b.min.y > -185.0 && b.max.y < -95.0);
    let camera = DVec3::from(scene.camera.unwrap().position);
    assert!(
        field.value(camera) > 0.0,
        "the start camera is in the lumen"
    );
    let _ = std::fs::remove_file(&out);
}

//! Segmentation from the raw scan (docs/segmentation.md): the localized hybrid level set on
//! the real MR angiogram of the abdominal aorta against vmtk's own level set of it.

use angioscope::io::volume::read_volume;
use angioscope::segment::{Method, Parameters, Segmented, segment};
use angioscope::volume::Volume;
use glam::DVec3;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/vmtk-aorta");

/// Seeds on the aorta and on each iliac: points 24 knots along each branch's centreline of
/// scenes/vmtk-aorta.ron.
const AORTA_SEEDS: [[f64; 3]; 3] = [
    [-221.545, -162.386, 22.504],
    [-214.600, -122.191, 26.928],
    [-229.355, -122.355, 24.654],
];

/// The Dice coefficient of `a` and `b` over the voxels where `within` holds.
fn dice(a: &[bool], b: &[bool], within: &[bool]) -> f64 {
    let (mut both, mut total) = (0usize, 0usize);
    for ((&a, &b), &w) in a.iter().zip(b).zip(within) {
        if w {
            both += usize::from(a && b);
            total += usize::from(a) + usize::from(b);
        }
    }
    2.0 * both as f64 / total.max(1) as f64
}

/// The voxels of `reference`'s bounding box (of its `inside` voxels) grown by `grow` voxels.
fn bounding_box(volume: &Volume, inside: &[bool], grow: usize) -> Vec<bool> {
    let [nx, ny, nz] = volume.dims;
    let ijk = |v: usize| [v % nx, (v / nx) % ny, v / (nx * ny)];
    let mut lo = [usize::MAX; 3];
    let mut hi = [0; 3];
    for v in (0..inside.len()).filter(|&v| inside[v]) {
        let p = ijk(v);
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let dims = [nx, ny, nz];
    (0..inside.len())
        .map(|v| {
            let p = ijk(v);
            (0..3).all(|a| p[a] + grow >= lo[a] && p[a] <= (hi[a] + grow).min(dims[a] - 1))
        })
        .collect()
}

fn segment_aorta(method: Method) -> (Volume, Segmented) {
    let image = read_volume(format!("{DATA}/aorta.mha").as_ref()).expect("aorta.mha reads");
    let seeds: Vec<DVec3> = AORTA_SEEDS.iter().map(|&p| DVec3::from_array(p)).collect();
    let segmented = segment(
        &image,
        &seeds,
        None,
        method,
        &Parameters::default(),
        &mut |_| {},
    )
    .expect("the aorta segments");
    (image, segmented)
}

#[test]
fn aorta_matches_vmtk_inside_its_box() {
    let (_, segmented) = segment_aorta(Method::LocalizedHybrid);
    let reference = read_volume(format!("{DATA}/aorta-final-levelset.mha").as_ref())
        .expect("the reference reads");
    let truth: Vec<bool> = reference.data.iter().map(|&v| v < 0.0).collect();
    let ours: Vec<bool> = segmented.level_set.data.iter().map(|&v| v > 0.0).collect();
    let exact = dice(&ours, &truth, &bounding_box(&reference, &truth, 0));
    let grown_box = bounding_box(&reference, &truth, 2);
    let grown = dice(&ours, &truth, &grown_box);
    eprintln!(
        "aorta: Dice {exact:.4} in vmtk's box, {grown:.4} in it grown by 2 voxels; {} \
         iterations, converged {}, {:.0} mm3 in all",
        segmented.iterations, segmented.converged, segmented.volume
    );
    assert!(segmented.converged);
    assert_eq!(segmented.components.kept, 1, "{:?}", segmented.components);
    let both = ours.iter().zip(&truth).filter(|&(&a, &b)| a && b).count();
    let recall = both as f64 / truth.iter().filter(|&&t| t).count() as f64;
    eprintln!("aorta: {:.2}% of vmtk's voxels inside ours", 100.0 * recall);
    assert!(recall >= 0.98, "recall {recall}");
    assert!(exact >= 0.95, "Dice {exact} in vmtk's box");
    // vmtk's segmentation stops at its box, where the vessels go on: the grown box's margin
    // holds the aorta's and both iliacs' continuations (docs/segmentation.md, "Measured").
    assert!(
        grown >= 0.92,
        "Dice {grown} in vmtk's box grown by 2 voxels"
    );
}

/// A phantom imaged as a scan with the issue's troubles (bias 0.5x to 1.5x, distractors, noise
/// SD 0.05 of the contrast, 0.2 mm blur, 0.5 mm voxels, 6 mm of background around the tree
/// so that the distractors have room), with a seed halfway along each branch.
fn phantom_scan(name: &str) -> (angioscope::phantom::ScanImage, Vec<DVec3>) {
    use angioscope::phantom::{Imaging, Sampling, Scan, build, design, scan};
    let phantom = build(&design(name).unwrap(), &Sampling::default()).unwrap();
    let field = angioscope::field::VesselField::new(&phantom.scene).unwrap();
    let size = field.bounds().size() + DVec3::splat(12.0);
    let dims = [0, 1, 2].map(|a| (size[a] / 0.5).ceil() as usize);
    let imaging = Imaging {
        voxel: 0.5,
        dims: Some(dims),
        noise: 0.05,
        blur: 0.2,
        seed: 7,
    };
    let image = scan(
        &field,
        &phantom.scene,
        &imaging,
        &Scan::default(),
        &|_, _| {},
    )
    .unwrap();
    assert!(
        !image.distractors.is_empty(),
        "{name}: no distractor placed"
    );
    let seeds = (0..phantom.scene.branches.len())
        .map(|b| {
            let c = angioscope::analysis::area::branch_centerline(&phantom.scene, b).unwrap();
            c.point(0.5 * c.length())
        })
        .collect();
    (image, seeds)
}

/// Dice against the truth (fraction > 0.5) of `method` on `image`, at most `iterations`.
fn phantom_dice(
    image: &angioscope::phantom::ScanImage,
    seeds: &[DVec3],
    method: Method,
    iterations: usize,
) -> (f64, Segmented) {
    let truth: Vec<bool> = image.fraction.data.iter().map(|&f| f > 0.5).collect();
    let all = vec![true; truth.len()];
    let parameters = Parameters {
        max_iterations: iterations,
        ..Parameters::default()
    };
    let s = segment(
        &image.intensity,
        seeds,
        None,
        method,
        &parameters,
        &mut |_| {},
    )
    .unwrap();
    let ours: Vec<bool> = s.level_set.data.iter().map(|&v| v > 0.0).collect();
    (dice(&ours, &truth, &all), s)
}

/// The localized model on all eight phantoms imaged as scans, beside the two baselines of
/// docs/segmentation.md on the same images: the hybrid model at the best of three thresholds
/// (an oracle: 40%, 50% and 60% of the way from the background to the seeds), and Chan-Vese.
#[test]
fn localized_model_follows_every_phantom_through_its_bias_field() {
    eprintln!("phantom   localized  hybrid(oracle)  chan-vese");
    for name in angioscope::phantom::PHANTOMS {
        let (image, seeds) = phantom_scan(name);
        let (local, s) = phantom_dice(&image, &seeds, Method::LocalizedHybrid, 400);
        let n = s.normalisation.clone();
        let hybrid = [0.4, 0.5, 0.6]
            .map(|t| {
                let threshold = n.background + t * (n.vessel - n.background);
                phantom_dice(&image, &seeds, Method::Hybrid { threshold }, 100).0
            })
            .into_iter()
            .fold(0.0, f64::max);
        let (chan_vese, _) = phantom_dice(&image, &seeds, Method::ChanVese, 100);
        eprintln!("{name:9} {local:.4}     {hybrid:.4}          {chan_vese:.4}");
        assert!(
            s.converged,
            "{name}: not converged in {} iterations",
            s.iterations
        );
        assert!(
            s.components.seeds_lost.is_empty(),
            "{name}: {:?}",
            s.components
        );
        assert!(local >= 0.95, "{name}: Dice {local}");
        let leaked = s
            .level_set
            .data
            .iter()
            .zip(&image.distractor.data)
            .filter(|&(&v, &d)| v > 0.0 && d > 0.0)
            .count();
        assert_eq!(
            leaked, 0,
            "{name}: {leaked} voxels of the distractors segmented"
        );
        assert!(
            local > hybrid,
            "{name}: localized {local} <= hybrid {hybrid}"
        );
    }
}

/// A 24^3 image of 1 mm voxels with a bright ball of radius 6 mm at its centre.
fn ball_image() -> Volume {
    let n = 24;
    let centre = DVec3::splat(11.5);
    let data = (0..n * n * n)
        .map(|v| {
            let p = DVec3::new((v % n) as f64, ((v / n) % n) as f64, (v / (n * n)) as f64);
            let r = p.distance(centre);
            (0.2 + 0.8 * (0.5 - (r - 6.0) / 1.5).clamp(0.0, 1.0)) as f32
        })
        .collect();
    Volume {
        dims: [n; 3],
        spacing: DVec3::ONE,
        origin: DVec3::ZERO,
        direction: glam::DMat3::IDENTITY,
        data,
    }
}

fn refusal(image: &Volume, seeds: &[DVec3], roi: Option<angioscope::segment::Roi>) -> String {
    let parameters = Parameters::default();
    match segment(
        image,
        seeds,
        roi,
        Method::LocalizedHybrid,
        &parameters,
        &mut |_| {},
    ) {
        Ok(_) => panic!("segmented"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_ball_segments_to_its_half_level() {
    let image = ball_image();
    let s = segment(
        &image,
        &[DVec3::splat(11.5)],
        None,
        Method::LocalizedHybrid,
        &Parameters::default(),
        &mut |_| {},
    )
    .unwrap();
    assert!(s.converged);
    // The ball's edge is linear over 1.5 mm, its half level at r = 6 mm: on an edge this wide
    // and this curved the fitting model alone put the wall at 6.12 mm, and the last stage
    // brings it to the half level (6.016 mm when this was written).
    let radius = (0.75 * s.volume / std::f64::consts::PI).cbrt();
    eprintln!("ball: radius {radius:.3} mm by volume");
    assert!((radius - 6.0).abs() < 0.05, "radius {radius}");
    // phi is the signed distance near the wall: its value 2 mm outside the wall.
    let outside = s
        .level_set
        .sample(DVec3::new(11.5, 11.5, 11.5 + 8.0))
        .unwrap();
    assert!((outside + 2.0).abs() < 0.4, "phi 2 mm outside: {outside}");
}

#[test]
fn bad_seeds_and_images_are_refused_with_what_is_wrong() {
    let image = ball_image();
    let m = refusal(&image, &[DVec3::new(11.5, 11.5, 40.0)], None);
    assert!(
        m.contains("seed 1") && m.contains("outside the image") && m.contains("23.00"),
        "{m}"
    );
    let m = refusal(
        &image,
        &[DVec3::splat(11.5), DVec3::new(1.0, 1.0, 1.0)],
        None,
    );
    assert!(m.contains("seed 2") && m.contains("not in a vessel"), "{m}");
    let m = refusal(&image, &[], None);
    assert!(m.contains("no seed"), "{m}");
    let constant = Volume {
        data: vec![3.0; image.len()],
        ..image.clone()
    };
    let m = refusal(&constant, &[DVec3::splat(11.5)], None);
    assert!(m.contains("constant"), "{m}");
    let nan = Volume {
        data: vec![f32::NAN; image.len()],
        ..image.clone()
    };
    let m = refusal(&nan, &[DVec3::splat(11.5)], None);
    assert!(m.contains("NaN"), "{m}");
    let roi = angioscope::segment::Roi {
        min: DVec3::ZERO,
        max: DVec3::splat(5.0),
    };
    let m = refusal(&image, &[DVec3::splat(11.5)], Some(roi));
    assert!(
        m.contains("seed 1") && m.contains("region of interest"),
        "{m}"
    );
}

#[test]
fn a_region_of_interest_bounds_the_segmentation() {
    let image = ball_image();
    let roi = angioscope::segment::Roi {
        min: DVec3::splat(0.0),
        max: DVec3::new(23.0, 23.0, 11.5),
    };
    let s = segment(
        &image,
        &[DVec3::new(11.5, 11.5, 9.0)],
        Some(roi),
        Method::LocalizedHybrid,
        &Parameters::default(),
        &mut |_| {},
    )
    .unwrap();
    let [n, _, _] = image.dims;
    let beyond = s
        .level_set
        .data
        .iter()
        .enumerate()
        .filter(|&(v, &p)| p > 0.0 && v / (n * n) >= 12)
        .count();
    assert_eq!(beyond, 0);
    let expected = 2.0 / 3.0 * std::f64::consts::PI * 216.0;
    assert!(
        (s.volume - expected).abs() < 0.1 * expected,
        "{} mm3",
        s.volume
    );
}

#[test]
fn seeds_files_come_back_in_lps() {
    use angioscope::segment::seeds::{csv_points, markups};
    let ras = r#"{"markups": [{"type": "Fiducial", "coordinateSystem": "RAS",
        "controlPoints": [{"position": [1.0, 2.0, 3.0]}, {"position": [-4.0, 5.0, 6.5]}]}]}"#;
    let points: Vec<DVec3> = markups(ras).unwrap().into_iter().map(|(p, _)| p).collect();
    assert_eq!(
        points,
        vec![DVec3::new(-1.0, -2.0, 3.0), DVec3::new(4.0, -5.0, 6.5)]
    );
    let lps = ras.replace("RAS", "LPS");
    assert_eq!(markups(&lps).unwrap()[0].0, DVec3::new(1.0, 2.0, 3.0));
    let labelled = ras.replace(
        r#""position": [1.0"#,
        r#""label": "aorta", "position": [1.0"#,
    );
    assert_eq!(markups(&labelled).unwrap()[0].1, "aorta");
    let m = markups(&ras.replace("RAS", "IJK")).unwrap_err();
    assert!(m.contains("IJK"), "{m}");
    assert!(markups("{}").unwrap_err().contains("markups"));
    let table = csv_points("x,y,z\n1,2,3\n\n# a comment\n4, 5, 6, left iliac\n").unwrap();
    assert_eq!(
        table,
        vec![
            (DVec3::new(1.0, 2.0, 3.0), String::new()),
            (DVec3::new(4.0, 5.0, 6.0), "left iliac".to_string())
        ]
    );
    let m = csv_points("1,2,3\n1,2\n").unwrap_err();
    assert!(m.contains("line 2"), "{m}");
}

/// The coarse means kept between iterations are the means a fresh fit computes: only the
/// cells whose voxels' phi was written are recomputed, and no other changed.
#[test]
fn kept_coarse_means_match_a_fresh_fit() {
    use angioscope::segment::band::{Grid, LevelSet};
    use angioscope::segment::local::LocalFit;
    let image = ball_image();
    let grid = Grid::of(&image);
    let region: Vec<bool> = (0..image.len())
        .map(|v| image.data[v] > 0.9 && grid.ijk(v)[2] > 8)
        .collect();
    let mut level = LevelSet::from_region(grid, &region, 3.0, None);
    let intensity: Vec<f32> = image.data.iter().map(|v| 50.0 + 150.0 * v).collect();
    let mut kept = LocalFit::new(grid, &intensity, 2.0);
    kept.fits(&mut level, &intensity, 1.0);
    let force: Vec<f32> = level
        .band
        .iter()
        .map(|&v| 3000.0 * (intensity[v] - 120.0))
        .collect();
    level.region_step(&force, &Parameters::default());
    level.reinitialise();
    let again = kept.fits(&mut level, &intensity, 1.0);
    level.take_touched();
    let fresh = LocalFit::new(grid, &intensity, 2.0).fits(&mut level, &intensity, 1.0);
    let mut compared = 0;
    for v in 0..image.len() {
        let ijk = grid.ijk(v);
        let (a, b) = (again.at(ijk), fresh.at(ijk));
        for (x, y) in a.iter().zip(&b) {
            assert!(
                (x - y).abs() <= 1e-3 * y.abs().max(1.0),
                "voxel {ijk:?}: {a:?} vs {b:?}"
            );
        }
        compared += 1;
    }
    assert_eq!(compared, image.len());
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

    /// No image, seed or region of interest makes the segmentation panic: tiny and flat grids,
    /// NaN and infinite voxels, seeds anywhere.
    #[test]
    fn no_input_makes_segment_panic(
        dims in proptest::array::uniform3(1usize..7),
        values in proptest::collection::vec(
            proptest::prop_oneof![
                8 => -10.0f32..10.0,
                1 => proptest::strategy::Just(f32::NAN),
                1 => proptest::strategy::Just(f32::INFINITY),
            ],
            216,
        ),
        seed in proptest::array::uniform3(-0.2f64..1.2),
        roi in proptest::option::of(proptest::array::uniform3(0.0f64..6.0)),
        blob in 0.0f64..3.0,
    ) {
        let n = dims.iter().product::<usize>();
        let mut image = Volume {
            dims,
            spacing: DVec3::new(0.5, 1.0, 2.0),
            origin: DVec3::ZERO,
            direction: glam::DMat3::IDENTITY,
            data: values[..n].to_vec(),
        };
        // The seed anywhere in the grid's box and a little beyond, with a bright blob of
        // `blob` mm around it, so that many cases get past the checks.
        let extent = (DVec3::new(dims[0] as f64, dims[1] as f64, dims[2] as f64) - 1.0) * image.spacing;
        let seed_at = DVec3::from_array(seed) * extent;
        for v in 0..n {
            let ijk = DVec3::new((v % dims[0]) as f64, ((v / dims[0]) % dims[1]) as f64, (v / (dims[0] * dims[1])) as f64);
            if image.world(ijk).distance(seed_at) < blob {
                image.data[v] += 40.0;
            }
        }
        let roi = roi.map(|max| angioscope::segment::Roi { min: DVec3::ZERO, max: DVec3::from_array(max) });
        let parameters = Parameters { max_iterations: 20, ..Parameters::default() };
        for method in [Method::LocalizedHybrid, Method::ChanVese, Method::Hybrid { threshold: 1.0 }] {
            if let Ok(s) = segment(&image, &[seed_at], roi, method, &parameters, &mut |_| {}) {
                proptest::prop_assert_eq!(s.level_set.data.len(), n);
                proptest::prop_assert!(s.level_set.data.iter().all(|v| v.is_finite()));
            }
        }
    }
}

//! Phantoms as images (`angioscope::phantom::voxelise`): the tube's volume, the exact cube
//! fraction, the fast path against every voxel's definition, blur and noise, bad parameters, and the MetaImage
//! writer's round trip. Phantoms as scans (`angioscope::phantom::scan`): their seed, their truth,
//! the bias field's range, the distractors' gap to the lumen, bad parameters, and `generate
//! --intensity`.

use std::path::{Path, PathBuf};

use angioscope::field::VesselField;
use angioscope::io::volume::read_volume;
use angioscope::io::volume::write_metaimage;
use angioscope::phantom::{
    Imaging, ImagingError, MAX_DISTRACTORS, Scan, ScanError, ScanImage, cube_fraction, scan,
    voxelise,
};
use angioscope::scene::{Scene, load_scene};
use angioscope::volume::Volume;
use glam::{DMat3, DQuat, DVec3, EulerRot, Vec3Swizzles};

fn scene(name: &str) -> Scene {
    let path = format!("{}/scenes/{name}.ron", env!("CARGO_MANIFEST_DIR"));
    load_scene(Path::new(&path)).unwrap().scene
}

fn field(name: &str) -> VesselField {
    VesselField::new(&scene(name)).unwrap()
}

fn image(field: &VesselField, imaging: &Imaging) -> Volume {
    voxelise(field, imaging, &|_, _| {}).unwrap()
}

fn at(voxel: f64) -> Imaging {
    Imaging {
        voxel,
        ..Imaging::default()
    }
}

/// The lumen's volume the image holds: the sum of the inside fractions, mm^3.
fn lumen_volume(v: &Volume) -> f64 {
    let cell = v.spacing.element_product();
    v.data.iter().map(|&x| f64::from(x)).sum::<f64>() * cell
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "angioscope-phantom-image-{}-{name}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_voxelised_tube_holds_its_volume() {
    let tube = scene("tube");
    let field = VesselField::new(&tube).unwrap();
    let centreline: Vec<DVec3> = tube.branches[0]
        .centerline
        .iter()
        .map(|&p| DVec3::from(p))
        .collect();
    let length = angioscope::geometry::Centerline::new(&centreline)
        .unwrap()
        .length();
    assert_eq!((centreline[0], length), (DVec3::ZERO, 40.0), "along z");
    let area = 9.0 * std::f64::consts::PI;
    let v = image(&field, &at(0.5));

    // Away from the ends (5 mm), the slices of voxels whose extent lies within: A = 9 pi.
    let (mut middle, mut slices) = (0.0, 0);
    let slice = v.dims[0] * v.dims[1];
    for k in 0..v.dims[2] {
        let z = v.world(DVec3::new(0.0, 0.0, k as f64)).z;
        if z - 0.25 >= 5.0 && z + 0.25 <= length - 5.0 {
            slices += 1;
            middle += v.data[k * slice..(k + 1) * slice]
                .iter()
                .map(|&x| f64::from(x))
                .sum::<f64>()
                * 0.125;
        }
    }
    let truth = area * 0.5 * slices as f64;
    eprintln!(
        "tube at 0.5 mm, {slices} middle slices: {middle:.2} mm^3 against 9 pi L = {truth:.2} \
         ({:+.3}%)",
        100.0 * (middle / truth - 1.0)
    );
    assert!(slices >= 58);
    assert!((middle / truth - 1.0).abs() < 0.01);

    // The whole lumen, caps included (the phantom's lumen runs on past the centreline's ends,
    // closing over the last sections' falloff), against F > 0 counted on a 0.125 mm lattice.
    let whole = lumen_volume(&v);
    let b = field.bounds();
    let h = 0.125;
    let n = (b.size() / h).ceil().as_uvec3();
    let mut inside = 0usize;
    for k in 0..n.z {
        for j in 0..n.y {
            for i in 0..n.x {
                let p = b.min + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * h;
                inside += usize::from(field.value(p) > 0.0);
            }
        }
    }
    let fine = inside as f64 * h * h * h;
    eprintln!(
        "whole tube: {whole:.2} mm^3; F > 0 on the fine lattice {fine:.2} mm^3; 9 pi L {:.2}",
        area * length
    );
    assert!((whole / fine - 1.0).abs() < 0.01);

    // Fractions: the axis is wholly inside, the corners wholly outside.
    let centre = v.index_of(DVec3::new(0.0, 0.0, 20.0)).round();
    let centre = v.get(centre.x as usize, centre.y as usize, centre.z as usize);
    assert_eq!(centre, Some(1.0));
    assert_eq!(v.data[0], 0.0);
    // dims None: the bounds and three voxels each side.
    assert_eq!(v.origin, b.min - DVec3::splat(1.5));
    assert!(v.world(DVec3::new(v.dims[0] as f64 - 1.0, 0.0, 0.0)).x >= b.max.x + 1.5);
}

/// Every voxel's fraction by its definition: its 27 subcells, each cut by F's tangent plane
/// at its centre.
fn brute_force(field: &VesselField, v: &Volume) -> Vec<f32> {
    let voxel = v.spacing.x;
    let mut data = Vec::with_capacity(v.len());
    for k in 0..v.dims[2] {
        for j in 0..v.dims[1] {
            for i in 0..v.dims[0] {
                let p = v.origin + DVec3::new(i as f64, j as f64, k as f64) * voxel;
                let mut sum = 0.0;
                for q in 0..27 {
                    let o = DVec3::new((q % 3) as f64, ((q / 3) % 3) as f64, (q / 9) as f64);
                    let (f, g) = field.value_grad(p + (o - DVec3::ONE) * (voxel / 3.0));
                    sum += cube_fraction(f, g, voxel / 3.0);
                }
                data.push((sum / 27.0) as f32);
            }
        }
    }
    data
}

#[test]
fn the_fast_path_equals_the_definition_on_every_voxel() {
    for (name, imaging) in [
        ("tube", at(0.5)),
        ("tree", at(1.5)),
        ("stenosis", at(0.5)),
        (
            "stenosis",
            Imaging {
                voxel: 0.35,
                dims: Some([27, 23, 45]),
                ..Imaging::default()
            },
        ),
    ] {
        let field = field(name);
        let v = image(&field, &imaging);
        let slow = brute_force(&field, &v);
        let differing = v.data.iter().zip(&slow).filter(|(a, b)| a != b).count();
        let worst = v
            .data
            .iter()
            .zip(&slow)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        let partial = slow.iter().filter(|&&x| x > 0.0 && x < 1.0).count();
        eprintln!(
            "{name}: {} voxels, {partial} partial, {differing} differ, by {worst:e} at most",
            v.len()
        );
        assert!(partial > 100, "{name}: the grid crosses the wall");
        assert_eq!(differing, 0, "{name}");
    }
}

/// The fraction of the cube of edge `side` where `value + gradient . x` > 0, integrated
/// exactly (a clamped ramp) along the axis the gradient is steepest along and over the
/// other two by the midpoint rule on n x n points.
fn cube_fraction_by_quadrature(value: f64, gradient: DVec3, side: f64, n: usize) -> f64 {
    let gradient = match gradient.abs().max_position() {
        0 => gradient.yzx(),
        1 => gradient.zxy(),
        _ => gradient,
    };
    let h = side / n as f64;
    let mut sum = 0.0;
    for j in 0..n {
        for i in 0..n {
            let x = -0.5 * side + (i as f64 + 0.5) * h;
            let y = -0.5 * side + (j as f64 + 0.5) * h;
            let at = value + gradient.x * x + gradient.y * y;
            let rise = gradient.z.abs() * side;
            sum += if rise > 0.0 {
                (at / rise + 0.5).clamp(0.0, 1.0)
            } else if at > 0.0 {
                1.0
            } else {
                0.0
            };
        }
    }
    sum / (n * n) as f64
}

#[test]
fn a_cube_cut_by_a_plane_has_its_exact_fraction_inside() {
    let mut worst = 0.0f64;
    let mut state = 17u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut gradients = vec![
        DVec3::X,
        DVec3::new(0.0, -2.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(1.0, 1e-9, 0.0),
        DVec3::new(1.0, 1e-3, 1e-6),
        DVec3::new(1.0, 0.3, 1e-5),
        DVec3::new(-3.0, 1e-4, 2e-4),
    ];
    for _ in 0..40 {
        gradients.push(DVec3::new(next(), next(), next()) * 2.0 - DVec3::ONE);
    }
    for g in gradients {
        for t in [-0.6, -0.45, -0.3, -0.1, 0.0, 0.05, 0.2, 0.35, 0.5, 0.7] {
            let value = t * g.abs().element_sum() * 0.4 * 2.0;
            let exact = cube_fraction(value, g, 0.4);
            let numeric = cube_fraction_by_quadrature(value, g, 0.4, 400);
            worst = worst.max((exact - numeric).abs());
            assert!(
                (exact - numeric).abs() < 5e-6,
                "gradient {g}, value {value}: {exact} against {numeric}"
            );
            let flipped = cube_fraction(-value, g, 0.4);
            assert!(
                (exact + flipped - 1.0).abs() < 1e-12,
                "{g}, {value}: symmetric"
            );
        }
    }
    eprintln!("cube fractions within {worst:e} of the quadrature");
    assert_eq!(cube_fraction(1.0, DVec3::ZERO, 0.4), 1.0);
    assert_eq!(cube_fraction(-1.0, DVec3::ZERO, 0.4), 0.0);
    assert!((cube_fraction(0.1, DVec3::X, 0.4) - 0.75).abs() < 1e-15);
    assert_eq!(cube_fraction(f64::NAN, DVec3::X, 0.4), 0.0);
    assert_eq!(cube_fraction(0.1, DVec3::new(f64::NAN, 0.0, 1.0), 0.4), 0.0);
}

#[test]
fn a_fixed_grid_is_centred_on_the_phantom() {
    let field = field("tube");
    let v = image(
        &field,
        &Imaging {
            voxel: 0.4,
            dims: Some([30, 31, 120]),
            ..Imaging::default()
        },
    );
    assert_eq!(v.dims, [30, 31, 120]);
    assert_eq!(v.data.len(), 30 * 31 * 120);
    let middle = v.world(DVec3::new(14.5, 15.0, 59.5));
    assert!(middle.distance(field.bounds().center()) < 1e-12);
    let fit = angioscope::phantom::voxel_to_fit(&field, [512, 512, 200]);
    assert_eq!(fit, field.bounds().size().z / 200.0);
}

#[test]
fn blur_keeps_the_mass() {
    let field = field("tube");
    // Margins of at least 4 mm all round: the blur's 2 mm reach stays in the grid.
    let grid = Imaging {
        voxel: 0.5,
        dims: Some([32, 32, 106]),
        ..Imaging::default()
    };
    let sharp = image(&field, &grid);
    let blurred = image(&field, &Imaging { blur: 0.5, ..grid });
    let (before, after) = (lumen_volume(&sharp), lumen_volume(&blurred));
    eprintln!("mass {before:.6} -> {after:.6} mm^3");
    assert!((after / before - 1.0).abs() < 1e-6);
    let changed = sharp
        .data
        .iter()
        .zip(&blurred.data)
        .filter(|(a, b)| (*a - *b).abs() > 0.01)
        .count();
    assert!(changed > 1000, "{changed} voxels changed");
    // The background is constant: it stays so. The lumen's core, 3 mm from the wall, stays
    // but for the kernel's corners (2.8 mm away, weight 1e-7).
    assert_eq!(blurred.data[0], 0.0);
    let core = blurred.index_of(DVec3::new(0.0, 0.0, 20.0)).round();
    let core = blurred.get(core.x as usize, core.y as usize, core.z as usize);
    assert!((core.unwrap() - 1.0).abs() < 1e-6, "{core:?}");
}

#[test]
fn noise_has_its_standard_deviation_and_its_seed() {
    let field = field("tube");
    let clean = image(&field, &at(0.5));
    let noisy = |sd: f64, seed: u64| {
        image(
            &field,
            &Imaging {
                noise: sd,
                seed,
                ..at(0.5)
            },
        )
    };
    let a = noisy(0.2, 7);
    let n = clean.len() as f64;
    let diff: Vec<f64> = a
        .data
        .iter()
        .zip(&clean.data)
        .map(|(x, y)| f64::from(*x) - f64::from(*y))
        .collect();
    let mean = diff.iter().sum::<f64>() / n;
    let sd = (diff.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    eprintln!("noise 0.2 over {n} voxels: mean {mean:.5}, sd {sd:.5}");
    assert!((sd / 0.2 - 1.0).abs() < 0.05, "sd {sd}");
    assert!(mean.abs() < 0.01, "mean {mean}");
    assert_eq!(a, noisy(0.2, 7), "the same seed, the same noise");
    let b = noisy(0.2, 8);
    let same = a.data.iter().zip(&b.data).filter(|(x, y)| x == y).count();
    assert!(same < 100, "{same} voxels alike under another seed");
}

#[test]
fn progress_reaches_every_pass() {
    let field = field("tube");
    let last = std::sync::Mutex::new((0, 0));
    let v = voxelise(
        &field,
        &Imaging {
            blur: 0.3,
            noise: 0.1,
            ..at(0.5)
        },
        &|done, total| {
            let mut l = last.lock().unwrap();
            assert!(done <= total);
            *l = (l.0.max(done), total);
        },
    )
    .unwrap();
    assert_eq!(*last.lock().unwrap(), (5 * v.len(), 5 * v.len()));
}

#[test]
fn impossible_parameters_are_errors() {
    let field = field("tube");
    let err = |imaging: Imaging| voxelise(&field, &imaging, &|_, _| {}).unwrap_err();
    for voxel in [0.0, -0.5, f64::NAN, f64::INFINITY] {
        assert!(matches!(err(at(voxel)), ImagingError::Voxel(_)), "{voxel}");
    }
    assert!(matches!(err(at(1e-4)), ImagingError::TooLarge { .. }));
    let dims = |dims: [usize; 3]| Imaging {
        dims: Some(dims),
        ..at(0.5)
    };
    assert!(matches!(
        err(dims([0, 10, 10])),
        ImagingError::EmptyAxis { .. }
    ));
    assert!(matches!(
        err(dims([2000, 2000, 2000])),
        ImagingError::TooLarge { .. }
    ));
    assert!(matches!(
        err(dims([usize::MAX, usize::MAX, 2])),
        ImagingError::TooLarge { .. }
    ));
    let vast = Imaging {
        voxel: 1e308,
        ..dims([4, 4, 4])
    };
    assert!(matches!(err(vast), ImagingError::Voxel(_)));
    assert!(angioscope::phantom::voxel_to_fit(&field, [0, 4, 4]).is_nan());
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        let noise = err(Imaging {
            noise: bad,
            ..at(0.5)
        });
        assert!(matches!(noise, ImagingError::Noise(_)), "{bad}");
        let blur = err(Imaging {
            blur: bad,
            ..at(0.5)
        });
        assert!(matches!(blur, ImagingError::Blur(_)), "{bad}");
    }
    let mut empty = scene("tube");
    empty.branches.clear();
    let empty = VesselField::new(&empty).unwrap();
    let e = voxelise(&empty, &at(0.5), &|_, _| {}).unwrap_err();
    assert!(matches!(e, ImagingError::EmptyField));
    assert!(angioscope::phantom::voxel_to_fit(&empty, [4, 4, 4]).is_nan());
    assert!(e.to_string().contains("nothing to image"));
}

#[test]
fn metaimage_round_trip_is_bit_exact() {
    let dir = scratch("mha");
    let field = field("tube");
    let phantom = image(
        &field,
        &Imaging {
            noise: 0.1,
            blur: 0.3,
            seed: 3,
            ..at(0.5)
        },
    );
    let path = dir.join("tube.mha");
    write_metaimage(&phantom, &path).unwrap();
    let back = read_volume(&path).unwrap();
    assert_eq!(back.dims, phantom.dims);
    assert_eq!(back.spacing, phantom.spacing);
    assert_eq!(back.origin, phantom.origin);
    assert_eq!(back.direction, phantom.direction);
    let bits = |v: &Volume| v.data.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
    assert_eq!(bits(&back), bits(&phantom));

    // An oblique grid: a signed permutation comes back exactly, a general rotation to
    // rounding (the reader normalises the direction's columns again).
    let data: Vec<f32> = (0..60).map(|n| n as f32 * 0.37 - 3.1).collect();
    let grid = |direction: DMat3| Volume {
        dims: [5, 4, 3],
        spacing: DVec3::new(0.7, 1.3, 2.1),
        origin: DVec3::new(10.5, -20.25, 1.0 / 3.0),
        direction,
        data: data.clone(),
    };
    let permuted = grid(DMat3::from_cols(DVec3::NEG_Y, DVec3::Z, DVec3::NEG_X));
    write_metaimage(&permuted, &path).unwrap();
    assert_eq!(read_volume(&path).unwrap(), permuted);
    let rotated = grid(DMat3::from_quat(DQuat::from_euler(
        EulerRot::ZYX,
        0.4,
        -0.3,
        0.7,
    )));
    write_metaimage(&rotated, &path).unwrap();
    let back = read_volume(&path).unwrap();
    assert_eq!((back.dims, back.origin), (rotated.dims, rotated.origin));
    assert_eq!(bits(&back), bits(&rotated));
    assert!((back.spacing - rotated.spacing).abs().max_element() < 1e-15);
    assert!(back.direction.abs_diff_eq(rotated.direction, 1e-15));

    // What no reader would take is refused, and nothing is written.
    let refused = dir.join("refused.mha");
    let short = Volume {
        data: vec![0.0; 59],
        ..permuted.clone()
    };
    let flat = Volume {
        spacing: DVec3::new(0.7, 0.0, 2.1),
        ..permuted.clone()
    };
    let lost = Volume {
        origin: DVec3::new(f64::NAN, 0.0, 0.0),
        ..permuted
    };
    for bad in [short, flat, lost] {
        let e = write_metaimage(&bad, &refused).unwrap_err();
        assert!(e.to_string().contains("refused.mha: cannot write"), "{e}");
        assert!(!refused.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn generate_writes_the_volume_too() {
    let dir = scratch("cli");
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_angioscope"))
            .args(args)
            .output()
            .unwrap()
    };
    let scene_path = dir.join("tube.ron");
    let volume_path = dir.join("tube.mha");
    let (scene_arg, volume_arg) = (scene_path.to_str().unwrap(), volume_path.to_str().unwrap());
    let out = run(&[
        "generate", "tube", "-o", scene_arg, "--volume", volume_arg, "--blur", "0.3", "--noise",
        "0.05", "--seed", "9",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("voxels of 0.5000 mm"));
    let written = read_volume(&volume_path).unwrap();
    let made = image(
        &VesselField::new(&load_scene(&scene_path).unwrap().scene).unwrap(),
        &Imaging {
            blur: 0.3,
            noise: 0.05,
            seed: 9,
            ..at(0.5)
        },
    );
    assert_eq!(written, made);

    // Bad imaging parameters: exit 1, and neither the scene nor the volume is written.
    let (bad_scene, bad_volume) = (dir.join("bad.ron"), dir.join("bad.mha"));
    let (bad_scene_arg, bad_volume_arg) =
        (bad_scene.to_str().unwrap(), bad_volume.to_str().unwrap());
    for bad in [["--voxel", "-1"], ["--noise", "-0.1"], ["--blur", "nan"]] {
        let out = run(&[
            "generate",
            "tube",
            "-o",
            bad_scene_arg,
            "--volume",
            bad_volume_arg,
            bad[0],
            bad[1],
        ]);
        assert_eq!(out.status.code(), Some(1), "{bad:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("cannot image the phantom"));
        assert!(!bad_scene.exists() && !bad_volume.exists());
    }
    // Imaging options need --volume; the volume must be .mha.
    assert_eq!(
        run(&["generate", "tube", "-o", bad_scene_arg, "--noise", "0.1"])
            .status
            .code(),
        Some(2)
    );
    let mhd = dir.join("bad.mhd");
    let out = run(&[
        "generate",
        "tube",
        "-o",
        bad_scene_arg,
        "--volume",
        mhd.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(!bad_scene.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_fractions_are_each_voxels_share_of_the_lumen() {
    // Against F > 0 counted on 24 x 24 x 24 points of each of 300 of the carotid phantom's
    // partial voxels at 0.5 mm (that count is itself good to about 1e-3). Measured: 0.0013 on
    // average, 0.018 at worst; a count of 27 samples per voxel was 0.028 out on average and
    // 0.15 at worst.
    let field = field("carotid");
    let v = image(&field, &at(0.5));
    let voxel = v.spacing.x;
    let partial: Vec<usize> = (0..v.len())
        .filter(|&n| v.data[n] > 0.0 && v.data[n] < 1.0)
        .collect();
    let picked: Vec<usize> = partial
        .iter()
        .step_by(partial.len() / 300)
        .copied()
        .collect();
    let (nx, ny) = (v.dims[0], v.dims[1]);
    let fine = 24;
    let (mut worst, mut total) = (0.0f64, 0.0);
    for &n in &picked {
        let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
        let centre = v.origin + DVec3::new(i as f64, j as f64, k as f64) * voxel;
        let mut inside = 0usize;
        for q in 0..fine * fine * fine {
            let o = DVec3::new(
                (q % fine) as f64,
                ((q / fine) % fine) as f64,
                (q / (fine * fine)) as f64,
            );
            let p = centre + ((o + 0.5) / fine as f64 - 0.5) * voxel;
            inside += usize::from(field.value(p) > 0.0);
        }
        let share = inside as f64 / (fine * fine * fine) as f64;
        let error = (f64::from(v.data[n]) - share).abs();
        worst = worst.max(error);
        total += error;
    }
    let mean = total / picked.len() as f64;
    eprintln!(
        "{} partial voxels: fractions within {mean:.5} of the fine count on average, {worst:.5} \
         at worst",
        picked.len()
    );
    assert!(picked.len() >= 300);
    assert!(mean < 0.003 && worst < 0.03, "mean {mean}, worst {worst}");
}

fn scanned(name: &str, imaging: &Imaging, wanted: &Scan) -> ScanImage {
    let scene = scene(name);
    let field = VesselField::new(&scene).unwrap();
    scan(&field, &scene, imaging, wanted, &|_, _| {}).unwrap()
}

/// The carotid phantom at 0.5 mm as a scan of `imaging`'s blur, noise and seed.
fn carotid_scan(imaging: Imaging, wanted: &Scan) -> ScanImage {
    scanned(
        "carotid",
        &Imaging {
            voxel: 0.5,
            ..imaging
        },
        wanted,
    )
}

#[test]
fn a_scan_is_made_again_from_its_seed_and_differs_under_another() {
    let imaging = |seed: u64| Imaging {
        noise: 0.05,
        blur: 0.2,
        seed,
        ..Imaging::default()
    };
    let a = carotid_scan(imaging(3), &Scan::default());
    assert_eq!(a, carotid_scan(imaging(3), &Scan::default()));
    let b = carotid_scan(imaging(4), &Scan::default());
    let same = a
        .intensity
        .data
        .iter()
        .zip(&b.intensity.data)
        .filter(|(x, y)| x == y)
        .count();
    assert!(same < 100, "{same} voxels alike under another seed");
    assert_eq!(a.fraction, b.fraction, "the truth has no seed");
    assert_ne!(a.distractors, b.distractors);
    assert_ne!(a.distractor, b.distractor);

    // The noise is a Gaussian of SD noise (lumen - background) over the noise-free scan.
    let quiet = carotid_scan(
        Imaging {
            noise: 0.0,
            ..imaging(3)
        },
        &Scan::default(),
    );
    let diff: Vec<f64> = a
        .intensity
        .data
        .iter()
        .zip(&quiet.intensity.data)
        .map(|(x, y)| f64::from(*x) - f64::from(*y))
        .collect();
    let n = diff.len() as f64;
    let mean = diff.iter().sum::<f64>() / n;
    let sd = (diff.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    eprintln!("scan noise 0.05 x 0.8 over {n} voxels: mean {mean:.5}, sd {sd:.5}");
    assert!(
        (sd / 0.04 - 1.0).abs() < 0.05 && mean.abs() < 0.002,
        "sd {sd}, mean {mean}"
    );
}

#[test]
fn the_scans_truth_is_the_sharp_fraction_image_on_the_same_grid() {
    let imaging = Imaging {
        noise: 0.1,
        blur: 0.3,
        seed: 5,
        ..at(0.5)
    };
    let image = carotid_scan(imaging, &Scan::default());
    let field = field("carotid");
    assert_eq!(image.fraction, self::image(&field, &at(0.5)));
    let fractions = self::image(&field, &imaging);
    for v in [&image.intensity, &image.distractor] {
        assert_eq!(
            (v.dims, v.spacing, v.origin, v.direction),
            (
                fractions.dims,
                fractions.spacing,
                fractions.origin,
                fractions.direction
            )
        );
    }
}

#[test]
fn the_bias_spans_its_range_and_the_levels_are_kept() {
    let sharp = Imaging::default();
    let image = carotid_scan(sharp, &Scan::default());
    let ratios = |level: f64, pick: &dyn Fn(usize) -> bool| {
        (0..image.intensity.len())
            .filter(|&n| pick(n))
            .map(|n| f64::from(image.intensity.data[n]) / level)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
                (lo.min(r), hi.max(r))
            })
    };
    let (fraction, distractor) = (&image.fraction.data, &image.distractor.data);
    let background = ratios(0.2, &|n| fraction[n] == 0.0 && distractor[n] == 0.0);
    let lumen = ratios(1.0, &|n| fraction[n] == 1.0);
    eprintln!("bias over the background {background:?}, over the lumen {lumen:?}");
    assert!((background.0 - 0.5).abs() < 1e-6 && (background.1 - 1.5).abs() < 1e-6);
    assert!(lumen.0 >= 0.5 - 1e-6 && lumen.1 <= 1.5 + 1e-6);
    assert!(
        lumen.1 - lumen.0 > 0.5,
        "the lumen's brightness drifts: {lumen:?}"
    );

    // No bias: the levels themselves, and a distractor's core at its level.
    let flat = carotid_scan(
        sharp,
        &Scan {
            bias: [1.0, 1.0],
            ..Scan::default()
        },
    );
    for (n, &value) in flat.intensity.data.iter().enumerate() {
        let level = 0.2 + 0.8 * f64::from(fraction[n]) + 1.1 * f64::from(distractor[n]);
        assert!(
            (f64::from(value) - level).abs() < 1e-6,
            "voxel {n}: {value} against {level}"
        );
    }
    assert!(distractor.contains(&1.0));
}

/// The Chebyshev distance, in voxels, from voxel `n` of `v` to the nearest voxel where
/// `lumen` holds within `reach`; `reach + 1` where none is.
fn distance_to(v: &Volume, n: usize, reach: usize, lumen: &dyn Fn(usize) -> bool) -> usize {
    let [nx, ny, nz] = v.dims;
    let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
    let span = |c: usize, size: usize| c.saturating_sub(reach)..(c + reach + 1).min(size);
    let mut best = reach + 1;
    for kk in span(k, nz) {
        for jj in span(j, ny) {
            for ii in span(i, nx) {
                if lumen(v.offset(ii, jj, kk)) {
                    let d = i.abs_diff(ii).max(j.abs_diff(jj)).max(k.abs_diff(kk));
                    best = best.min(d);
                }
            }
        }
    }
    best
}

/// The 26-connected components of the voxels of `v` above 0, as lists of voxels.
fn components(v: &Volume) -> Vec<Vec<usize>> {
    let mut seen = vec![false; v.len()];
    let mut found = Vec::new();
    for start in 0..v.len() {
        if seen[start] || v.data[start] <= 0.0 {
            continue;
        }
        seen[start] = true;
        let (mut stack, mut component) = (vec![start], Vec::new());
        while let Some(n) = stack.pop() {
            component.push(n);
            let [nx, ny, nz] = v.dims;
            let (i, j, k) = (n % nx, (n / nx) % ny, n / (nx * ny));
            let span = |c: usize, size: usize| c.saturating_sub(1)..(c + 2).min(size);
            for kk in span(k, nz) {
                for jj in span(j, ny) {
                    for ii in span(i, nx) {
                        let m = v.offset(ii, jj, kk);
                        if !seen[m] && v.data[m] > 0.0 {
                            seen[m] = true;
                            stack.push(m);
                        }
                    }
                }
            }
        }
        found.push(component);
    }
    found
}

#[test]
fn every_distractor_comes_within_two_voxels_of_the_lumen_and_touches_nothing() {
    let image = carotid_scan(
        Imaging {
            seed: 11,
            ..Imaging::default()
        },
        &Scan::default(),
    );
    // 130 mm of centreline, one distractor per 15 mm: 9, all placed.
    assert_eq!((image.requested, image.distractors.len()), (9, 9));
    let fraction = &image.fraction;
    let lumen = |n: usize| fraction.data[n] > 0.0;
    let blobs = components(&image.distractor);
    assert_eq!(
        blobs.len(),
        9,
        "one component a distractor: none touches another"
    );
    for (b, blob) in blobs.iter().enumerate() {
        let nearest = blob
            .iter()
            .map(|&n| distance_to(fraction, n, 2, &lumen))
            .min()
            .unwrap();
        eprintln!(
            "distractor {b}: {} voxels, {nearest} voxels from the lumen",
            blob.len()
        );
        assert_eq!(
            nearest, 2,
            "distractor {b}: one voxel of background between"
        );
    }
    for d in &image.distractors {
        let index = fraction.index_of(d.centre).round().as_uvec3();
        let n = fraction.offset(index.x as usize, index.y as usize, index.z as usize);
        assert!(d.contains(d.centre) && image.distractor.data[n] > 0.0);
        let least = d.semi_axes.min_element();
        assert!((1.5..=4.0).contains(&least) && d.semi_axes.max_element() <= 4.0);
    }

    // The tube's own grid has no room beside the vessel: none is placed, and none is invented.
    let tube = scanned("tube", &Imaging::default(), &Scan::default());
    assert_eq!((tube.requested, tube.distractors.len()), (4, 0));
    assert!(tube.distractor.data.iter().all(|&g| g == 0.0));
    // A larger grid has room; the count asked for is placed.
    let roomy = Imaging {
        dims: Some([48, 48, 100]),
        ..Imaging::default()
    };
    let wanted = Scan {
        distractors: Some(6),
        ..Scan::default()
    };
    assert_eq!(scanned("tube", &roomy, &wanted).distractors.len(), 6);
}

#[test]
fn scan_progress_reaches_every_pass() {
    let scene = scene("tube");
    let field = VesselField::new(&scene).unwrap();
    let last = std::sync::Mutex::new((0, 0));
    let imaging = Imaging {
        blur: 0.3,
        noise: 0.1,
        ..at(0.5)
    };
    let image = scan(
        &field,
        &scene,
        &imaging,
        &Scan::default(),
        &|done, total| {
            let mut l = last.lock().unwrap();
            assert!(done <= total);
            *l = (l.0.max(done), total);
        },
    )
    .unwrap();
    let len = image.intensity.len();
    assert_eq!(*last.lock().unwrap(), (7 * len, 7 * len));
}

#[test]
fn impossible_scans_are_errors() {
    let scene = scene("tube");
    let field = VesselField::new(&scene).unwrap();
    let err = |imaging: Imaging, wanted: Scan| match scan(
        &field,
        &scene,
        &imaging,
        &wanted,
        &|_, _| {},
    ) {
        Ok(_) => panic!("{imaging:?} and {wanted:?} accepted"),
        Err(e) => e,
    };
    let with = |f: &dyn Fn(&mut Scan)| {
        let mut wanted = Scan::default();
        f(&mut wanted);
        err(at(0.5), wanted)
    };
    for (lumen, background) in [
        (0.2, 0.2),
        (0.2, 1.0),
        (f64::NAN, 0.0),
        (1.0, f64::NEG_INFINITY),
    ] {
        let e = with(&|s| (s.lumen, s.background) = (lumen, background));
        assert!(
            matches!(e, ScanError::Levels { .. }),
            "{lumen}, {background}: {e}"
        );
    }
    let e = with(&|s| s.distractor = f64::NAN);
    assert!(matches!(e, ScanError::DistractorLevel(_)), "{e}");
    for bias in [
        [0.0, 1.0],
        [-1.0, 1.0],
        [1.5, 0.5],
        [1.0, f64::INFINITY],
        [f64::NAN, 1.0],
    ] {
        let e = with(&|s| s.bias = bias);
        assert!(matches!(e, ScanError::Bias { .. }), "{bias:?}: {e}");
    }
    let e = with(&|s| s.distractors = Some(MAX_DISTRACTORS + 1));
    assert!(matches!(e, ScanError::TooManyDistractors(_)), "{e}");
    let e = with(&|s| s.lumen = 3e38);
    assert!(matches!(e, ScanError::Range(_)), "{e}");
    assert!(e.to_string().contains("32-bit"));
    let noisy = Imaging {
        noise: 5e38,
        ..at(0.5)
    };
    assert!(matches!(err(noisy, Scan::default()), ScanError::Range(_)));

    // The imaging's own checks, the noise and blur included though the truth has neither.
    for (imaging, what) in [
        (at(-1.0), "voxel"),
        (
            Imaging {
                noise: f64::NAN,
                ..at(0.5)
            },
            "noise",
        ),
        (
            Imaging {
                blur: -0.1,
                ..at(0.5)
            },
            "blur",
        ),
    ] {
        let e = err(imaging, Scan::default());
        assert!(matches!(e, ScanError::Imaging(_)), "{what}: {e}");
        assert!(e.to_string().contains(what), "{e}");
    }
    let mut empty = scene.clone();
    empty.branches.clear();
    let field = VesselField::new(&empty).unwrap();
    let e = scan(&field, &empty, &at(0.5), &Scan::default(), &|_, _| {}).unwrap_err();
    assert!(
        matches!(e, ScanError::Imaging(ImagingError::EmptyField)),
        "{e}"
    );
}

#[test]
fn generate_writes_a_scan_and_its_truth() {
    let dir = scratch("cli-scan");
    let scene_path = dir.join("tube.ron");
    let volume_path = dir.join("tube.mha");
    let (scene_arg, volume_arg) = (scene_path.to_str().unwrap(), volume_path.to_str().unwrap());
    let out = crate::common::angioscope(&[
        "generate",
        "tube",
        "-o",
        scene_arg,
        "--volume",
        volume_arg,
        "--intensity",
        "--dims",
        "40x40x100",
        "--voxel",
        "0.5",
        "--bias",
        "0.7,1.4",
        "--distractors",
        "3",
        "--blur",
        "0.3",
        "--noise",
        "0.05",
        "--seed",
        "9",
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let fraction_path = dir.join("tube.fraction.mha");
    for said in [
        "voxels of 0.5000 mm",
        "lumen 1, background 0.2, bias 0.7 to 1.4, 3 of 3 distractors at 1.3",
        "blur 0.3 mm, noise 0.05",
        fraction_path.to_str().unwrap(),
    ] {
        assert!(stdout.contains(said), "{said:?} not in {stdout}");
    }
    let scene = load_scene(&scene_path).unwrap().scene;
    let made = scan(
        &VesselField::new(&scene).unwrap(),
        &scene,
        &Imaging {
            voxel: 0.5,
            dims: Some([40, 40, 100]),
            blur: 0.3,
            noise: 0.05,
            seed: 9,
        },
        &Scan {
            bias: [0.7, 1.4],
            distractors: Some(3),
            ..Scan::default()
        },
        &|_, _| {},
    )
    .unwrap();
    assert_eq!(read_volume(&volume_path).unwrap(), made.intensity);
    assert_eq!(read_volume(&fraction_path).unwrap(), made.fraction);

    // A bias the scan refuses: exit 1, nothing written. The scan's options need --intensity,
    // and --intensity needs --volume.
    let (bad_scene, bad_volume) = (dir.join("bad.ron"), dir.join("bad.mha"));
    let (bad_scene_arg, bad_volume_arg) =
        (bad_scene.to_str().unwrap(), bad_volume.to_str().unwrap());
    let out = crate::common::angioscope(&[
        "generate",
        "tube",
        "-o",
        bad_scene_arg,
        "--volume",
        bad_volume_arg,
        "--intensity",
        "--bias",
        "0,1",
    ]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bias"));
    assert!(!bad_scene.exists() && !bad_volume.exists());
    assert!(!dir.join("bad.fraction.mha").exists());
    for usage in [
        &["--volume", bad_volume_arg, "--bias", "0.5,1.5"][..],
        &["--volume", bad_volume_arg, "--distractors", "3"],
        &["--intensity"],
        &["--volume", bad_volume_arg, "--intensity", "--bias", "1"],
    ] {
        let out = crate::common::angioscope(
            &[&["generate", "tube", "-o", bad_scene_arg][..], usage].concat(),
        );
        assert_eq!(out.status.code(), Some(2), "{usage:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

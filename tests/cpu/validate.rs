//! `analysis::validate` and `angioscope validate`: Hull's table 4.1 figures (section 4.3.5.2)
//! on the tube phantom (r = 3 mm, along z from 0 to 40 mm) against references with known
//! answers.

use std::path::{Path, PathBuf};
use std::process::Command;

use angioscope::analysis::validate::{
    dice, discrete_aumc, implicit_aumc, implicit_mean_curvature, scene_skeleton, skeleton_distance,
    summarise, surface_distances, surface_mesh,
};
use angioscope::field::VesselField;
use angioscope::geometry::TriangleMesh;
use angioscope::io::coordinates::CoordinateSystem::Lps;
use angioscope::io::mesh::stl::stl_bytes;
use angioscope::reconstruct::Segmentation;
use angioscope::scene::{Scene, load_scene, save_scene};
use angioscope::volume::Volume;
use glam::{DMat3, DVec3};

const R: f64 = 3.0;

fn tube() -> Scene {
    load_scene(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/tube.ron"
    )))
    .unwrap()
    .scene
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("angioscope-validate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// An open cylinder of radius `r` about the z axis from `z0` to `z1`, outward triangles.
fn cylinder(r: f64, z0: f64, z1: f64, around: usize, along: usize) -> TriangleMesh {
    let mut mesh = TriangleMesh::default();
    for k in 0..=along {
        let z = z0 + (z1 - z0) * k as f64 / along as f64;
        for i in 0..around {
            let a = std::f64::consts::TAU * i as f64 / around as f64;
            mesh.vertices.push(DVec3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    let id = |i: usize, k: usize| (k * around + i % around) as u32;
    for k in 0..along {
        for i in 0..around {
            let (a, b, c, d) = (id(i, k), id(i + 1, k), id(i + 1, k + 1), id(i, k + 1));
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([a, c, d]);
        }
    }
    mesh
}

/// A closed UV sphere of radius `r` about the origin.
fn sphere(r: f64, rings: usize, around: usize) -> TriangleMesh {
    let mut mesh = TriangleMesh::default();
    mesh.vertices.push(DVec3::new(0.0, 0.0, r));
    for k in 1..rings {
        let theta = std::f64::consts::PI * k as f64 / rings as f64;
        for i in 0..around {
            let phi = std::f64::consts::TAU * i as f64 / around as f64;
            mesh.vertices.push(
                r * DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ),
            );
        }
    }
    mesh.vertices.push(DVec3::new(0.0, 0.0, -r));
    let south = (mesh.vertices.len() - 1) as u32;
    let id = |k: usize, i: usize| (1 + (k - 1) * around + i % around) as u32;
    for i in 0..around {
        mesh.triangles.push([0, id(1, i), id(1, i + 1)]);
        mesh.triangles
            .push([south, id(rings - 1, i + 1), id(rings - 1, i)]);
    }
    for k in 1..rings - 1 {
        for i in 0..around {
            let (a, b, c, d) = (id(k, i), id(k + 1, i), id(k + 1, i + 1), id(k, i + 1));
            mesh.triangles.push([a, b, c]);
            mesh.triangles.push([a, c, d]);
        }
    }
    mesh
}

#[test]
fn implicit_curvature_of_a_sphere_and_a_cylinder() {
    let sphere_gradient = |p: DVec3| -p.normalize();
    for p in [
        DVec3::new(5.0, 0.0, 0.0),
        DVec3::new(1.0, -2.0, 2.0) * 5.0 / 3.0,
    ] {
        let k = implicit_mean_curvature(sphere_gradient, p).unwrap();
        assert!((k - 0.2).abs() < 1e-6, "sphere r = 5: {k}");
    }
    let cylinder_gradient = |p: DVec3| -DVec3::new(p.x, p.y, 0.0).normalize();
    let k = implicit_mean_curvature(cylinder_gradient, DVec3::new(0.0, 4.0, 7.0)).unwrap();
    assert!((k - 0.125).abs() < 1e-6, "cylinder r = 4: {k}");
    assert_eq!(implicit_mean_curvature(|_| DVec3::ZERO, DVec3::ONE), None);
}

#[test]
fn discrete_curvature_of_a_fine_sphere() {
    let r = 5.0;
    let aumc = discrete_aumc(&sphere(r, 120, 240)).unwrap();
    assert!((aumc * r - 1.0).abs() < 0.02, "sphere r = 5: {aumc} vs 0.2");
    // An open cylinder: its boundary vertices are left out, the rest give 1/(2r).
    let aumc = discrete_aumc(&cylinder(r, 0.0, 10.0, 200, 100)).unwrap();
    assert!(
        (aumc * 2.0 * r - 1.0).abs() < 0.02,
        "cylinder r = 5: {aumc} vs 0.1"
    );
}

#[test]
fn distances_from_an_offset_cylinder_are_the_offset() {
    let field = VesselField::new(&tube()).unwrap();
    let reference = cylinder(R + 0.2, 10.0, 30.0, 120, 80);
    let d = surface_distances(&field, &reference.vertices, || {});
    let s = summarise(&d).unwrap();
    assert_eq!(s.unprojected, 0);
    assert_eq!(s.measured, reference.vertices.len());
    assert!((s.mean - 0.2).abs() < 0.02, "mean {}", s.mean);
    assert!((s.median - 0.2).abs() < 0.02, "median {}", s.median);
    assert!(s.mean <= s.p95 && s.p95 <= s.max && s.max < 0.25, "{s:?}");
    // Inside the lumen too, and far away the vertices are counted as unprojected.
    let inner = cylinder(R - 0.5, 15.0, 25.0, 60, 10);
    let s = summarise(&surface_distances(&field, &inner.vertices, || {})).unwrap();
    assert!((s.mean - 0.5).abs() < 0.03, "inner mean {}", s.mean);
    let far = [DVec3::new(100.0, 0.0, 20.0), DVec3::new(R + 0.2, 0.0, 20.0)];
    let s = summarise(&surface_distances(&field, &far, || {})).unwrap();
    assert_eq!((s.measured, s.unprojected), (1, 1));
}

#[test]
fn aumc_of_the_tube_away_from_its_ends() {
    let field = VesselField::new(&tube()).unwrap();
    let (mut mesh, voxel) = surface_mesh(&field, 0.3).unwrap();
    assert_eq!(voxel, 0.3);
    let middle = |t: &[u32; 3]| {
        t.iter()
            .all(|&i| (10.0..=30.0).contains(&mesh.vertices[i as usize].z))
    };
    mesh.triangles = mesh.triangles.iter().copied().filter(middle).collect();
    let ours = implicit_aumc(|p| field.value_grad(p).1, &mesh).unwrap();
    assert!(
        (ours * 2.0 * R - 1.0).abs() < 0.05,
        "ours {ours} vs {}",
        0.5 / R
    );
    let discrete = discrete_aumc(&mesh).unwrap();
    assert!(
        (discrete * 2.0 * R - 1.0).abs() < 0.1,
        "discrete {discrete}"
    );
}

/// The scene voxelised: 1 where F > 0 at the voxel centre, on a grid of `h` mm from `origin`.
fn voxelised(field: &VesselField, h: f64, origin: DVec3) -> Volume {
    let b = field.bounds().padded(2.0);
    let dims = (b.size() / h).ceil().to_array().map(|n| n as usize);
    let mut volume = Volume {
        dims,
        spacing: DVec3::splat(h),
        origin,
        direction: DMat3::IDENTITY,
        data: Vec::new(),
    };
    volume.data = (0..volume.len())
        .map(|n| {
            let [nx, ny, _] = dims;
            let index = DVec3::new(
                (n % nx) as f64,
                ((n / nx) % ny) as f64,
                (n / (nx * ny)) as f64,
            );
            f32::from(u8::from(field.value(volume.world(index)) > 0.0))
        })
        .collect();
    volume
}

#[test]
fn dice_of_the_voxelised_scene_is_one_and_falls_when_shifted() {
    let field = VesselField::new(&tube()).unwrap();
    let h = 0.5;
    let origin = field.bounds().padded(2.0).min;
    let mut volume = voxelised(&field, h, origin);
    let same = dice(&field, &volume, &Segmentation::Mask).unwrap();
    assert_eq!(same.dice, Some(1.0));
    assert_eq!(same.reference, same.both);
    // Shifted by a voxel across the tube: two discs of radius R a distance h apart overlap
    // in Dice about 1 - 2h / (pi R) = 0.89.
    volume.origin.x += h;
    let shifted = dice(&field, &volume, &Segmentation::Mask)
        .unwrap()
        .dice
        .unwrap();
    assert!((0.85..0.93).contains(&shifted), "shifted {shifted}");
}

/// The tube moved to (120, 80, 0) + its old place, saved beside the tests' scratch files.
fn offset_tube(offset: DVec3) -> (Scene, PathBuf) {
    let mut scene = tube();
    let shift = |p: &mut [f64; 3]| *p = (DVec3::from(*p) + offset).to_array();
    for b in &mut scene.branches {
        b.centerline.iter_mut().for_each(shift);
        for s in &mut b.sections {
            shift(&mut s.center);
        }
    }
    let path = scratch("offset-tube.ron");
    save_scene(&scene, &path).unwrap();
    (scene, path)
}

/// ASCII `.vtp` polylines.
fn write_lines_vtp(path: &Path, lines: &[Vec<DVec3>]) {
    let points: Vec<DVec3> = lines.iter().flatten().copied().collect();
    let coordinates: Vec<String> = points
        .iter()
        .map(|p| format!("{} {} {}", p.x, p.y, p.z))
        .collect();
    let connectivity: Vec<String> = (0..points.len()).map(|i| i.to_string()).collect();
    let mut offsets = Vec::new();
    let mut end = 0;
    for line in lines {
        end += line.len();
        offsets.push(end.to_string());
    }
    let text = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\">\n<PolyData>\n\
         <Piece NumberOfPoints=\"{}\" NumberOfLines=\"{}\">\n<Points>\n\
         <DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>\n\
         </Points>\n<Lines>\n\
         <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">{}</DataArray>\n\
         <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">{}</DataArray>\n\
         </Lines>\n</Piece>\n</PolyData>\n</VTKFile>\n",
        points.len(),
        lines.len(),
        coordinates.join(" "),
        connectivity.join(" "),
        offsets.join(" ")
    );
    std::fs::write(path, text).unwrap();
}

/// `angioscope validate ARGS`, run in the project's root.
fn validate(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .arg("validate")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn validate_json(args: &[&str]) -> serde_json::Map<String, serde_json::Value> {
    let mut args = args.to_vec();
    args.push("--json");
    let out = validate(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let value: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    value.as_object().unwrap().clone()
}

fn number(json: &serde_json::Map<String, serde_json::Value>, key: &str) -> f64 {
    json[key].as_f64().unwrap()
}

#[test]
fn skeleton_distance_of_the_scene_itself_in_both_frames() {
    let offset = DVec3::new(120.0, 80.0, 0.0);
    let (scene, scene_path) = offset_tube(offset);
    let lines = scene_skeleton(&scene, 0.5).unwrap();
    let d = skeleton_distance(&lines, &scene_skeleton(&scene, 0.1).unwrap()).unwrap();
    assert!(d.mean < 1e-3 && d.max < 1e-2, "{d:?}");

    let scene_arg = scene_path.to_str().unwrap();
    let lps = scratch("centerline-lps.vtp");
    write_lines_vtp(&lps, &lines);
    let json = validate_json(&[scene_arg, "--against", lps.to_str().unwrap()]);
    assert!(
        number(&json, "mean") < 1e-3 && number(&json, "max") < 1e-2,
        "{json:?}"
    );

    let ras_lines: Vec<Vec<DVec3>> = lines
        .iter()
        .map(|l| {
            l.iter()
                .map(|&p| angioscope::io::coordinates::CoordinateSystem::Ras.point_to_lps(p))
                .collect()
        })
        .collect();
    let ras = scratch("centerline-ras.vtp");
    write_lines_vtp(&ras, &ras_lines);
    let path = ras.to_str().unwrap();
    let json = validate_json(&[scene_arg, "--against", path, "--reference-frame", "ras"]);
    assert!(number(&json, "mean") < 1e-3, "{json:?}");
    // Read as LPS, the RAS points are mirrored through the z axis, 2 |offset| away: no figure
    // would mean anything, and the message names the frame that fits.
    let out = validate(&[scene_arg, "--against", path]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("give --reference-frame ras"), "{err}");
}

#[test]
fn cli_json_against_a_surface_and_errors() {
    let reference = scratch("cylinder.stl");
    std::fs::write(
        &reference,
        stl_bytes(&cylinder(R + 0.2, 10.0, 30.0, 60, 40), Lps),
    )
    .unwrap();
    let reference = reference.to_str().unwrap();
    let json = validate_json(&["scenes/tube.ron", "--against", reference, "--voxel", "0.4"]);
    for key in ["mean", "median", "p95", "max", "aumc", "aumc_reference"] {
        assert!(json[key].is_f64(), "{key} in {json:?}");
    }
    assert!(!json.contains_key("dice"));
    assert!((number(&json, "mean") - 0.2).abs() < 0.02, "{json:?}");
    assert_eq!(number(&json, "unprojected"), 0.0);
    let reference_aumc = number(&json, "aumc_reference");
    assert!(
        (reference_aumc * 2.0 * (R + 0.2) - 1.0).abs() < 0.02,
        "{json:?}"
    );

    let missing = validate(&["scenes/tube.ron", "--against", "no-such-surface.stl"]);
    assert_eq!(missing.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("no-such-surface.stl"));
    let unknown = validate(&["scenes/tube.ron", "--against", "scenes/tube.truth.csv"]);
    assert_eq!(unknown.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("unknown reference format"));
}

/// `--curvature-map`: our surface and the reference, side by side (the tube against its own
/// exported mesh).
#[test]
fn validate_writes_both_surfaces_coloured_by_curvature_side_by_side() {
    let map = scratch("map.png");
    let dir = map.parent().unwrap().to_path_buf();
    let stl = dir.join("tube.stl");
    let exported = Command::new(env!("CARGO_BIN_EXE_angioscope"))
        .args([
            "export-mesh",
            "scenes/tube.ron",
            "--cpu",
            "--voxel",
            "0.5",
            "-o",
        ])
        .arg(&stl)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(
        exported.status.success(),
        "{}",
        String::from_utf8_lossy(&exported.stderr)
    );
    let out = validate(&[
        "scenes/tube.ron",
        "--against",
        stl.to_str().unwrap(),
        "--voxel",
        "0.5",
        "--curvature-map",
        map.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&map).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut rgba = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut rgba).unwrap();
    assert_eq!((info.width, info.height), (1280, 980));
    // Both panels hold the tube: coloured pixels along each panel's middle column.
    for panel in 0..2 {
        let x = 320 + 640 * panel;
        let coloured = (44..904)
            .filter(|&y| {
                let o = (y * 1280 + x) * 4;
                rgba[o..o + 3] != [255, 255, 255]
            })
            .count();
        assert!(coloured > 200, "panel {panel}: {coloured} pixels drawn");
    }

    let svg = validate(&[
        "scenes/tube.ron",
        "--against",
        stl.to_str().unwrap(),
        "--curvature-map",
        dir.join("map.svg").to_str().unwrap(),
    ]);
    assert_eq!(svg.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&svg.stderr).contains("name it .png"));
    let volume = validate(&[
        "scenes/tube.ron",
        "--against",
        "tests/data/vmtk-aorta/aorta-final-levelset.mha",
        "--curvature-map",
        map.to_str().unwrap(),
    ]);
    assert_eq!(volume.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&volume.stderr).contains("needs a surface reference"));
    assert!(!dir.join("map.svg").exists());
}

/// Real data: the committed reconstruction of vmtk's aorta against vmtk's own surface,
/// centerlines and level set (issue 6's targets: mean surface distance <= 0.25 mm, skeleton
/// within 1.0 mm mean; AUMC no higher than vmtk's surface's: measured 0.1181 against
/// 0.1189 per mm; Dice as measured).
#[test]
fn real_data_vmtk_aorta() {
    let data = "tests/data/vmtk-aorta";
    let against = |reference: &str, extra: [&str; 2]| {
        let path = format!("{data}/{reference}");
        let json = validate_json(&[
            "scenes/vmtk-aorta.ron",
            "--against",
            &path,
            extra[0],
            extra[1],
        ]);
        eprintln!("{reference}: {json:?}");
        json
    };
    let surface = against("aorta-surface.stl", ["--reference-frame", "ras"]);
    assert!(number(&surface, "mean") <= 0.25, "{surface:?}");
    assert_eq!(number(&surface, "unprojected"), 0.0, "{surface:?}");
    assert!(number(&surface, "p95") <= 0.5, "{surface:?}");
    assert!(
        number(&surface, "aumc") <= number(&surface, "aumc_reference"),
        "{surface:?}"
    );
    let centerline = against("aorta-centerline.vtp", ["--reference-frame", "ras"]);
    assert!(number(&centerline, "mean") <= 1.0, "{centerline:?}");
    let volume = against("aorta-final-levelset.mha", ["--inside", "negative"]);
    assert!(number(&volume, "dice") >= 0.9, "{volume:?}");
}

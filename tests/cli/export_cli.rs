//! `export-skeleton` (VTK PolyData and Slicer markups) and `export-mesh --frame`: what the
//! files hold read back with the project's own readers and parsed as their formats say, LPS
//! against RAS, and bad outputs refused before any work with nothing written.

use crate::common;

use std::path::{Path, PathBuf};

use angioscope::analysis::area::{area_curve, branch_centerline};
use angioscope::analysis::mesh::{edge_report, signed_volume};
use angioscope::field::VesselField;
use angioscope::geometry::TriangleMesh;
use angioscope::io::mesh::{PolyData, read_vtp, stl::read_stl};
use angioscope::scene::{Scene, load_scene};
use angioscope::segment::seeds::markups;
use base64::Engine as _;
use common::{angioscope, stderr};
use glam::DVec3;
use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    common::scratch("export", name)
}

fn scene_and_field(path: &str) -> (Scene, VesselField) {
    let scene = load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
        .unwrap()
        .scene;
    let field = VesselField::new(&scene).unwrap();
    (scene, field)
}

/// Runs `args`, asserting success; its stderr.
fn ok(args: &[&str]) -> String {
    let out = angioscope(args);
    let err = stderr(&out);
    assert!(out.status.success(), "{args:?}: {err}");
    err
}

fn ras(p: DVec3) -> DVec3 {
    DVec3::new(-p.x, -p.y, p.z)
}

/// Asserts that two point lists agree to 1e-12 mm: JSON numbers are printed exactly, but
/// serde_json's default parser may round the last bit.
fn assert_close(a: &[DVec3], b: &[DVec3], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (p, q) in a.iter().zip(b) {
        assert!(p.distance(*q) < 1e-12, "{what}: {p} against {q}");
    }
}

fn array<'a>(poly: &'a PolyData, name: &str) -> &'a [f64] {
    &poly
        .point_array(name)
        .unwrap_or_else(|| panic!("point array {name}"))
        .values
}

/// The `SPACE` string of a written `.vtp`'s field data, decoded from its base64.
fn vtp_space(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let tag = "<Array type=\"String\" Name=\"SPACE\" NumberOfTuples=\"1\" format=\"binary\">";
    let start = text.find(tag).expect("a SPACE field array") + tag.len();
    let end = start + text[start..].find("</Array>").unwrap();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(text[start..end].trim())
        .unwrap();
    assert_eq!(u64::from_le_bytes(bytes[..8].try_into().unwrap()), 4);
    assert_eq!(bytes[11], 0, "null-terminated");
    String::from_utf8(bytes[8..11].to_vec()).unwrap()
}

#[test]
fn the_skeleton_vtp_reads_back_with_the_area_curves_on_the_centrelines() {
    let dir = scratch("skeleton-vtp");
    let (scene, field) = scene_and_field("scenes/carotid.ron");
    let lps = dir.join("carotid.vtp");
    let ras_path = dir.join("carotid-ras.vtp");
    let err = ok(&[
        "export-skeleton",
        "scenes/carotid.ron",
        "-o",
        lps.to_str().unwrap(),
    ]);
    assert!(err.contains("points every 0.5 mm, LPS"), "{err}");
    ok(&[
        "export-skeleton",
        "scenes/carotid.ron",
        "-o",
        ras_path.to_str().unwrap(),
        "--frame",
        "ras",
    ]);
    let poly = read_vtp(&lps).unwrap();
    let back_ras = read_vtp(&ras_path).unwrap();
    assert_eq!(vtp_space(&lps), "LPS");
    assert_eq!(vtp_space(&ras_path), "RAS");
    assert!(poly.triangles.is_empty());
    assert_eq!(
        poly.lines.len(),
        scene.branches.len(),
        "one line per branch"
    );
    let n = poly.points.len();
    for name in [
        "s",
        "BranchId",
        "Area",
        "CEDiameter",
        "MaximumInscribedSphereRadius",
        "SectionValid",
        "Junction",
    ] {
        assert_eq!(array(&poly, name).len(), n, "{name}");
    }
    let (s, id, area) = (
        array(&poly, "s"),
        array(&poly, "BranchId"),
        array(&poly, "Area"),
    );
    let (diameter, radius) = (
        array(&poly, "CEDiameter"),
        array(&poly, "MaximumInscribedSphereRadius"),
    );
    let (valid, junction) = (array(&poly, "SectionValid"), array(&poly, "Junction"));
    let mut junctions = 0;
    for (b, line) in poly.lines.iter().enumerate() {
        let centerline = branch_centerline(&scene, b).unwrap();
        let curve = area_curve(&field, &scene, b, 0.5).unwrap();
        assert_eq!(line.len(), curve.samples.len(), "branch {b}");
        assert!(line.windows(2).all(|w| s[w[1] as usize] > s[w[0] as usize]));
        for (&i, sample) in line.iter().zip(&curve.samples) {
            let i = i as usize;
            assert_eq!(id[i], b as f64);
            assert_eq!(s[i], sample.s);
            assert_eq!(area[i], sample.area, "branch {b} s {}", sample.s);
            assert_eq!(diameter[i], sample.ce_diameter);
            assert!((radius[i] - (sample.area / std::f64::consts::PI).sqrt()).abs() < 1e-12);
            assert_eq!(valid[i], f64::from(u8::from(sample.valid)));
            assert_eq!(junction[i], f64::from(u8::from(sample.junction)));
            junctions += usize::from(sample.junction);
            let on = centerline.point(sample.s);
            assert!(
                poly.points[i].distance(on) < 1e-12,
                "{} off {on}",
                poly.points[i]
            );
            assert_eq!(back_ras.points[i], ras(poly.points[i]));
        }
        assert!((s[*line.last().unwrap() as usize] - centerline.length()).abs() < 1e-9);
    }
    assert!(
        junctions > 0,
        "the carotid's bifurcation has junction samples"
    );
    assert_eq!(back_ras.lines, poly.lines);
    assert_eq!(
        back_ras.point_data, poly.point_data,
        "only the points change"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The markups file's curves, checked against the schema's structure: its `@schema`, a
/// `markups` list of `Curve`s in `system`, mm, with numeric positions and a value per control
/// point in every measurement.
fn curves(path: &Path, system: &str) -> Vec<Value> {
    let json: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(
        json["@schema"],
        "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/\
         Resources/Schema/markups-schema-v1.0.3.json#"
    );
    let list = json["markups"].as_array().unwrap().clone();
    for curve in &list {
        assert_eq!(curve["type"], "Curve");
        assert_eq!(curve["coordinateSystem"], system);
        assert_eq!(curve["coordinateUnits"], "mm");
        assert!(curve["name"].as_str().is_some_and(|n| !n.is_empty()));
        let controls = curve["controlPoints"].as_array().unwrap();
        assert!(!controls.is_empty());
        for (k, c) in controls.iter().enumerate() {
            assert_eq!(c["id"], (k + 1).to_string());
            assert!(c["label"].is_string() && c["description"].is_string());
            assert_eq!(c["positionStatus"], "defined");
            let p = c["position"].as_array().unwrap();
            assert_eq!(p.len(), 3);
            assert!(p.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)));
        }
        let measurements = curve["measurements"].as_array().unwrap();
        let names: Vec<&str> = measurements
            .iter()
            .map(|m| m["name"].as_str().unwrap())
            .collect();
        assert_eq!(names, ["Area", "CEDiameter", "Radius"]);
        for m in measurements {
            let values = m["controlPointValues"].as_array().unwrap();
            assert_eq!(values.len(), controls.len());
            assert!(
                values
                    .iter()
                    .all(|x| x.as_f64().is_some_and(f64::is_finite))
            );
        }
    }
    list
}

fn positions(curve: &Value) -> Vec<DVec3> {
    curve["controlPoints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let p: Vec<f64> = c["position"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            DVec3::new(p[0], p[1], p[2])
        })
        .collect()
}

#[test]
fn the_skeleton_markups_are_slicer_curves_in_the_frame_they_state() {
    let dir = scratch("skeleton-markups");
    let (scene, field) = scene_and_field("scenes/carotid.ron");
    let lps = dir.join("carotid.mrk.json");
    let ras_path = dir.join("carotid-ras.mrk.json");
    let vtp = dir.join("carotid.vtp");
    for (out, frame) in [(&lps, "lps"), (&ras_path, "ras"), (&vtp, "lps")] {
        ok(&[
            "export-skeleton",
            "scenes/carotid.ron",
            "-o",
            out.to_str().unwrap(),
            "--frame",
            frame,
            "--step",
            "0.75",
        ]);
    }
    let lps_curves = curves(&lps, "LPS");
    let ras_curves = curves(&ras_path, "RAS");
    assert_eq!(
        lps_curves.len(),
        scene.branches.len(),
        "one curve per branch"
    );
    assert_eq!(ras_curves.len(), scene.branches.len());
    let poly = read_vtp(&vtp).unwrap();
    for (b, (l, r)) in lps_curves.iter().zip(&ras_curves).enumerate() {
        assert_eq!(l["name"], scene.branches[b].name.as_str());
        let (pl, pr) = (positions(l), positions(r));
        let turned: Vec<DVec3> = pl.iter().map(|&p| ras(p)).collect();
        assert_close(&pr, &turned, "RAS positions");
        let line: Vec<DVec3> = poly.lines[b]
            .iter()
            .map(|&i| poly.points[i as usize])
            .collect();
        assert_close(&pl, &line, "the VTP's points");
        let curve = area_curve(&field, &scene, b, 0.75).unwrap();
        let area: Vec<f64> = l["measurements"][0]["controlPointValues"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(area.len(), curve.samples.len());
        for (a, p) in area.iter().zip(&curve.samples) {
            assert!(
                (a - p.area).abs() <= 1e-12 * p.area,
                "branch {b}: Area is area_curve's"
            );
        }
        assert_eq!(l["measurements"], r["measurements"]);
    }
    // The project's own markups reader (segment's seeds) brings both back to the same LPS.
    let read = |p: &Path| -> Vec<glam::DVec3> {
        markups(&std::fs::read_to_string(p).unwrap())
            .unwrap()
            .into_iter()
            .map(|(p, _)| p)
            .collect()
    };
    assert_close(&read(&lps), &read(&ras_path), "read back in LPS");
    assert_close(&read(&lps), &poly.points, "read back against the VTP");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Vertices, normals and triangles of an OBJ file.
fn read_obj(path: &Path) -> (String, TriangleMesh) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut mesh = TriangleMesh::default();
    for line in text.lines() {
        let mut parts = line.split_whitespace();
        let tag = parts.next();
        let numbers: Vec<&str> = parts.collect();
        let xyz = || {
            let v: Vec<f64> = numbers.iter().map(|t| t.parse().unwrap()).collect();
            DVec3::new(v[0], v[1], v[2])
        };
        match tag {
            Some("v") => mesh.vertices.push(xyz()),
            Some("vn") => mesh.normals.push(xyz()),
            Some("f") => {
                let ids: Vec<u32> = numbers
                    .iter()
                    .map(|t| t.split("//").next().unwrap().parse::<u32>().unwrap() - 1)
                    .collect();
                mesh.triangles.push([ids[0], ids[1], ids[2]]);
            }
            _ => {}
        }
    }
    (text, mesh)
}

/// Header text, vertices (float64), normals (float32) and faces of a binary PLY.
fn read_ply(path: &Path) -> (String, TriangleMesh) {
    let bytes = std::fs::read(path).unwrap();
    let end = b"end_header\n";
    let body = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let head = String::from_utf8_lossy(&bytes[..body]).into_owned();
    let count = |element: &str| -> usize {
        let line = head
            .lines()
            .find(|l| l.starts_with(&format!("element {element} ")))
            .unwrap();
        line.rsplit(' ').next().unwrap().parse().unwrap()
    };
    let (n, faces) = (count("vertex"), count("face"));
    let mut at = body;
    let mut take = |k: usize| {
        let slice = &bytes[at..at + k];
        at += k;
        slice.to_vec()
    };
    let mut mesh = TriangleMesh::default();
    for _ in 0..n {
        let p: Vec<f64> = (0..3)
            .map(|_| f64::from_le_bytes(take(8).try_into().unwrap()))
            .collect();
        let v: Vec<f64> = (0..3)
            .map(|_| f32::from_le_bytes(take(4).try_into().unwrap()) as f64)
            .collect();
        mesh.vertices.push(DVec3::new(p[0], p[1], p[2]));
        mesh.normals.push(DVec3::new(v[0], v[1], v[2]));
    }
    for _ in 0..faces {
        assert_eq!(take(1), [3]);
        let t: Vec<u32> = (0..3)
            .map(|_| i32::from_le_bytes(take(4).try_into().unwrap()) as u32)
            .collect();
        mesh.triangles.push([t[0], t[1], t[2]]);
    }
    assert_eq!(at, bytes.len());
    (head, mesh)
}

/// The mesh a file holds, by its format, and its header text (the frame is written there).
fn read_mesh(path: &Path) -> (String, TriangleMesh) {
    match path.extension().unwrap().to_str().unwrap() {
        "stl" => {
            let bytes = std::fs::read(path).unwrap();
            let header = String::from_utf8_lossy(&bytes[..80]).into_owned();
            (header, read_stl(path).unwrap())
        }
        "ply" => read_ply(path),
        "obj" => read_obj(path),
        _ => {
            let poly = read_vtp(path).unwrap();
            let normals = poly.point_array("Normals").unwrap();
            assert_eq!(normals.components, 3);
            let mut mesh = poly.surface();
            mesh.normals = normals
                .values
                .chunks_exact(3)
                .map(|v| DVec3::new(v[0], v[1], v[2]))
                .collect();
            (format!("SPACE={}", vtp_space(path)), mesh)
        }
    }
}

#[test]
fn export_mesh_in_ras_is_the_lps_mesh_turned_about_z_in_every_format() {
    let dir = scratch("mesh-frames");
    for ext in ["stl", "ply", "obj", "vtp"] {
        let run = |frame: &str| {
            let out = dir.join(format!("tube-{frame}.{ext}"));
            let err = ok(&[
                "export-mesh",
                "scenes/tube.ron",
                "--cpu",
                "--voxel",
                "0.5",
                "--frame",
                frame,
                "-o",
                out.to_str().unwrap(),
            ]);
            assert!(
                err.contains(&format!("({})", frame.to_uppercase())),
                "{err}"
            );
            read_mesh(&out)
        };
        let (lps_header, lps) = run("lps");
        let (ras_header, ras_mesh) = run("ras");
        assert!(lps_header.contains("SPACE=LPS"), "{ext}: {lps_header}");
        assert!(ras_header.contains("SPACE=RAS"), "{ext}: {ras_header}");
        assert!(!lps.vertices.is_empty(), "{ext}");
        assert_eq!(
            ras_mesh.triangles, lps.triangles,
            "{ext}: the same triangles"
        );
        let turned: Vec<DVec3> = lps.vertices.iter().map(|&p| ras(p)).collect();
        assert_eq!(ras_mesh.vertices, turned, "{ext}: x and y negated, exactly");
        let normals: Vec<DVec3> = lps.normals.iter().map(|&n| ras(n)).collect();
        assert_eq!(ras_mesh.normals, normals, "{ext}: normals turned with them");
        assert!(edge_report(&ras_mesh).is_watertight(), "{ext}");
        let (v_lps, v_ras) = (signed_volume(&lps), signed_volume(&ras_mesh));
        assert!(
            v_ras > 0.0,
            "{ext}: RAS signed volume {v_ras}: still oriented outwards"
        );
        assert!(
            (v_ras / v_lps - 1.0).abs() < 1e-9,
            "{ext}: {v_ras} against {v_lps}"
        );
        // The normals still point outwards: against the triangles' own normals.
        if !ras_mesh.normals.is_empty() {
            let t = ras_mesh.triangles[0].map(|i| ras_mesh.vertices[i as usize]);
            let face = (t[1] - t[0]).cross(t[2] - t[0]);
            assert!(face.dot(ras_mesh.normals[ras_mesh.triangles[0][0] as usize]) > 0.0);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Runs `args` and asserts it exits 1 saying `says` with `dir` left empty.
fn refused_leaving_nothing(dir: &Path, args: &[&str], says: &str) {
    let out = angioscope(args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(err.contains(says), "{args:?}: expected {says:?} in: {err}");
    assert!(
        !err.contains("branches,") && !err.contains("field evaluation"),
        "{args:?}: refused only after working: {err}"
    );
    let left: Vec<_> = std::fs::read_dir(dir).unwrap().collect();
    assert!(left.is_empty(), "{args:?} left {left:?}");
}

#[test]
fn bad_outputs_are_refused_before_any_work_and_nothing_is_written() {
    let dir = scratch("bad");
    let at = |name: &str| dir.join(name).to_str().unwrap().to_owned();
    let skeleton = |out: &str| -> Vec<String> {
        ["export-skeleton", "scenes/carotid.ron", "-o", out]
            .map(String::from)
            .to_vec()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (skeleton(&at("c.json")), "name it .vtp or .mrk.json"),
        (skeleton(&at("c.vtk")), "name it .vtp or .mrk.json"),
        (skeleton(&at("missing/c.vtp")), "does not exist"),
        (skeleton(dir.to_str().unwrap()), "is a directory"),
        (skeleton("scenes/carotid.ron"), "name it .vtp or .mrk.json"),
        (
            [skeleton(&at("c.vtp")), vec!["--step".into(), "-1".into()]].concat(),
            "--step -1 must be a positive number",
        ),
        (
            [skeleton(&at("c.vtp")), vec!["--frame".into(), "xyz".into()]].concat(),
            "invalid value 'xyz'",
        ),
        (
            [
                "export-mesh",
                "scenes/tube.ron",
                "-o",
                &at("m.vtk"),
                "--cpu",
            ]
            .map(String::from)
            .to_vec(),
            "name it .stl, .ply, .obj or .vtp",
        ),
        (
            [
                "export-mesh",
                "scenes/tube.ron",
                "-o",
                &at("missing/m.vtp"),
                "--frame",
                "ras",
            ]
            .map(String::from)
            .to_vec(),
            "does not exist",
        ),
    ];
    for (args, says) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        if says.starts_with("invalid value") {
            let out = angioscope(&args);
            assert_eq!(out.status.code(), Some(2), "usage error: {}", stderr(&out));
            assert!(stderr(&out).contains(says), "{}", stderr(&out));
            assert!(std::fs::read_dir(&dir).unwrap().next().is_none());
        } else {
            refused_leaving_nothing(&dir, &args, says);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[cfg(target_os = "linux")]
#[test]
fn a_write_error_is_reported() {
    let full = angioscope(&["export-skeleton", "scenes/tube.ron", "-o", "/dev/full"]);
    let err = stderr(&full);
    assert_eq!(full.status.code(), Some(1), "{err}");
    assert!(err.contains("/dev/full: cannot write"), "{err}");
    assert!(!err.contains("wrote"), "{err}");
}

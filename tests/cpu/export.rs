//! What goes out to other programs: the VTK PolyData writer read back by the project's reader
//! (every array type, NaN, lines and triangles, the frame in the field data), the LPS to RAS
//! map keeping a mesh closed and oriented, and the sampled centrelines with their measures
//! (the circle-equivalent radius; invalid sections as 0 and flagged, never NaN, in JSON).

use std::path::Path;

use angioscope::analysis::SectionStatus;
use angioscope::analysis::area::area_curve;
use angioscope::analysis::mesh::{SampleGrid, edge_report, polygonise, signed_volume};
use angioscope::analysis::skeleton_export::markups::{MARKUPS_SCHEMA, skeleton_markups};
use angioscope::analysis::skeleton_export::vtp::skeleton_vtp_bytes;
use angioscope::analysis::skeleton_export::{BranchSkeleton, SkeletonPoint, skeleton_samples};
use angioscope::field::VesselField;
use angioscope::geometry::TriangleMesh;
use angioscope::io::coordinates::CoordinateSystem;
use angioscope::io::mesh::vtp::parse_vtp;
use angioscope::io::mesh::vtp_write::{OutArray, PolyDataOut, Values, mesh_vtp_bytes, vtp_bytes};
use angioscope::scene::load_scene;
use glam::DVec3;

/// A closed sphere of radius 3 with outward unit normals, polygonised.
fn sphere() -> TriangleMesh {
    let n = 15;
    let h = 0.5;
    let origin = DVec3::splat(-(n as f64 - 1.0) * h / 2.0) + DVec3::new(0.3, -0.2, 0.1);
    let grid = SampleGrid {
        dims: [n; 3],
        origin: origin + DVec3::new(1.0, 2.0, 0.0),
        spacing: DVec3::splat(h),
    };
    let values: Vec<f64> = (0..grid.len())
        .map(|i| 3.0 - (grid.point_at(i) - DVec3::new(1.0, 2.0, 0.0)).length())
        .collect();
    let mut mesh = polygonise(&values, &grid, 0.0).unwrap().mesh;
    mesh.normals = mesh
        .vertices
        .iter()
        .map(|&p| (p - DVec3::new(1.0, 2.0, 0.0)).normalize())
        .collect();
    mesh
}

#[test]
fn the_vtp_writer_is_read_back_exactly_by_the_reader() {
    let poly = PolyDataOut {
        points: vec![
            DVec3::new(0.1, -2.5, 1e-300),
            DVec3::new(1.0 / 3.0, 4.0, -5.0),
            DVec3::new(7.0, 8.0, 9.0),
            DVec3::new(-1.0, 0.0, 2.0f64.sqrt()),
        ],
        triangles: vec![[0, 1, 2], [2, 1, 3]],
        lines: vec![vec![0, 1], vec![2, 3, 0]],
        point_data: vec![
            OutArray {
                name: "f64",
                components: 1,
                values: Values::Float64(vec![f64::NAN, -0.0, 1e-12, f64::MAX]),
            },
            OutArray {
                name: "f32x2",
                components: 2,
                values: Values::Float32(vec![0.5, -1.5, 3.25, 1e-7, 0.0, 2.0, -8.0, 1.0]),
            },
            OutArray {
                name: "i32",
                components: 1,
                values: Values::Int32(vec![-7, 0, i32::MAX, i32::MIN]),
            },
            OutArray {
                name: "i64",
                components: 1,
                values: Values::Int64(vec![-1, 1 << 40, 3, 4]),
            },
            OutArray {
                name: "u8",
                components: 1,
                values: Values::UInt8(vec![0, 1, 255, 3]),
            },
        ],
        normals: None,
        space: CoordinateSystem::Ras,
    };
    let bytes = vtp_bytes(&poly);
    let text = String::from_utf8(bytes.clone()).unwrap();
    assert!(text.starts_with(
        "<?xml version=\"1.0\"?>\n<!-- angioscope, world mm, SPACE=RAS -->\n<VTKFile \
         type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">"
    ));
    assert!(text.contains("<Array type=\"String\" Name=\"SPACE\""));
    let back = parse_vtp(&bytes, Path::new("written.vtp")).unwrap();
    assert_eq!(back.points, poly.points);
    assert_eq!(back.triangles, poly.triangles);
    assert_eq!(back.lines, poly.lines);
    let values = |name: &str| back.point_array(name).unwrap().values.clone();
    let f = values("f64");
    assert!(f[0].is_nan());
    assert_eq!(f[1].to_bits(), (-0.0f64).to_bits());
    assert_eq!(&f[2..], [1e-12, f64::MAX]);
    assert_eq!(back.point_array("f32x2").unwrap().components, 2);
    assert_eq!(
        values("f32x2"),
        [0.5f32, -1.5, 3.25, 1e-7, 0.0, 2.0, -8.0, 1.0].map(f64::from)
    );
    assert_eq!(values("i32"), [-7.0, 0.0, i32::MAX as f64, i32::MIN as f64]);
    assert_eq!(values("i64"), [-1.0, (1u64 << 40) as f64, 3.0, 4.0]);
    assert_eq!(values("u8"), [0.0, 1.0, 255.0, 3.0]);

    // An array of the wrong length is left out rather than written malformed.
    let mut wrong = poly.clone();
    wrong.point_data = vec![OutArray {
        name: "short",
        components: 1,
        values: Values::Float64(vec![1.0]),
    }];
    let back = parse_vtp(&vtp_bytes(&wrong), Path::new("wrong.vtp")).unwrap();
    assert!(back.point_array("short").is_none());
    assert_eq!(back.points.len(), 4);
}

#[test]
fn ras_turns_a_mesh_about_z_keeping_it_closed_and_outward() {
    let mesh = sphere();
    let lps_volume = signed_volume(&mesh);
    assert!(lps_volume > 100.0, "{lps_volume}");
    let ras = CoordinateSystem::Ras.mesh_from_lps(&mesh);
    assert_eq!(CoordinateSystem::Lps.mesh_from_lps(&mesh), mesh);
    assert_eq!(ras.triangles, mesh.triangles);
    for (a, b) in ras.vertices.iter().zip(&mesh.vertices) {
        assert_eq!(*a, DVec3::new(-b.x, -b.y, b.z));
    }
    assert!(edge_report(&ras).is_watertight());
    assert_eq!(
        signed_volume(&ras),
        lps_volume,
        "a rotation: the same signed volume"
    );
    // Back again: the map is its own inverse.
    assert_eq!(CoordinateSystem::Ras.mesh_from_lps(&ras), mesh);

    let back = parse_vtp(
        &mesh_vtp_bytes(&mesh, CoordinateSystem::Ras),
        Path::new("sphere.vtp"),
    )
    .unwrap();
    assert_eq!(back.points, ras.vertices);
    assert_eq!(back.triangles, ras.triangles);
    let normals = back.point_array("Normals").unwrap();
    assert_eq!(normals.components, 3);
    for (n, expected) in normals.values.chunks_exact(3).zip(&ras.normals) {
        assert!(DVec3::new(n[0], n[1], n[2]).distance(*expected) < 1e-7);
    }
    assert!(signed_volume(&back.surface()) > 0.0);
}

#[test]
fn skeleton_samples_are_the_area_curves_on_the_centrelines() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/stenosis.ron");
    let scene = load_scene(&path).unwrap().scene;
    let field = VesselField::new(&scene).unwrap();
    let branches = skeleton_samples(&field, &scene, 0.5).unwrap();
    assert_eq!(branches.len(), scene.branches.len());
    for b in &branches {
        let curve = area_curve(&field, &scene, b.branch, 0.5).unwrap();
        assert_eq!(b.name, curve.name);
        assert_eq!(b.points.len(), curve.samples.len());
        for (p, q) in b.points.iter().zip(&curve.samples) {
            assert_eq!(
                (p.s, p.area, p.valid, p.junction),
                (q.s, q.area, q.valid, q.junction)
            );
            assert!((p.radius - (q.area / std::f64::consts::PI).sqrt()).abs() < 1e-12);
            assert!((2.0 * p.radius - p.ce_diameter).abs() < 1e-12);
        }
        assert!(b.points.iter().filter(|p| p.valid).count() > b.points.len() / 2);
    }
    assert!(skeleton_samples(&field, &scene, 0.0).is_err());
}

/// One branch with a valid sample, a junction and one outside the lumen.
fn mixed_branch() -> BranchSkeleton {
    let point = |s: f64, area: f64, status: SectionStatus, junction: bool| {
        let radius = (area / std::f64::consts::PI).sqrt();
        SkeletonPoint {
            s,
            point: DVec3::new(1.0, 2.0, s),
            area,
            ce_diameter: 2.0 * radius,
            radius,
            valid: status == SectionStatus::Valid,
            status,
            junction,
        }
    };
    BranchSkeleton {
        branch: 4,
        name: String::new(),
        points: vec![
            point(0.0, 12.5, SectionStatus::Valid, false),
            point(0.5, 30.0, SectionStatus::Valid, true),
            point(1.0, 0.0, SectionStatus::OutsideLumen, false),
        ],
    }
}

#[test]
fn markups_hold_no_nan_and_say_which_sections_were_not_measured() {
    let branch = mixed_branch();
    let doc = skeleton_markups(std::slice::from_ref(&branch), CoordinateSystem::Ras);
    assert_eq!(doc["@schema"], MARKUPS_SCHEMA);
    let curve = &doc["markups"][0];
    assert_eq!(curve["type"], "Curve");
    assert_eq!(
        curve["name"], "branch 4",
        "an unnamed branch is named by its index"
    );
    assert_eq!(curve["coordinateSystem"], "RAS");
    let controls = curve["controlPoints"].as_array().unwrap();
    assert_eq!(controls.len(), 3);
    assert_eq!(
        controls[0]["position"],
        serde_json::json!([-1.0, -2.0, 0.0])
    );
    assert_eq!(controls[0]["label"], "branch 4-1");
    let descriptions: Vec<&str> = controls
        .iter()
        .map(|c| c["description"].as_str().unwrap())
        .collect();
    assert_eq!(
        descriptions,
        [
            "s = 0 mm; valid",
            "s = 0.5 mm; junction",
            "s = 1 mm; outside the lumen"
        ]
    );
    let area = &curve["measurements"][0];
    assert_eq!(area["name"], "Area");
    assert_eq!(area["units"], "mm2");
    assert_eq!(
        area["controlPointValues"],
        serde_json::json!([12.5, 30.0, 0.0])
    );
    let text = serde_json::to_string(&doc).unwrap();
    assert!(!text.contains("null") && !text.contains("NaN"), "{text}");

    let back = parse_vtp(
        &skeleton_vtp_bytes(&[branch], CoordinateSystem::Lps),
        Path::new("mixed.vtp"),
    )
    .unwrap();
    assert_eq!(back.lines, [vec![0, 1, 2]]);
    let values = |name: &str| back.point_array(name).unwrap().values.clone();
    assert_eq!(values("BranchId"), [4.0; 3]);
    assert_eq!(values("Area"), [12.5, 30.0, 0.0]);
    assert_eq!(values("SectionValid"), [1.0, 1.0, 0.0]);
    assert_eq!(values("Junction"), [0.0, 1.0, 0.0]);
    assert_eq!(back.points[2], DVec3::new(1.0, 2.0, 1.0));
}

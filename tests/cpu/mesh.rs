//! Meshes: polygonisation (closed, oriented, the right topology and volume, on analytic fields
//! and on random ones), STL, VTP, PLY and OBJ files, and `angioscope export-mesh` (CPU and GPU
//! giving the same mesh).

use crate::common;

use std::io::Write as _;
use std::path::{Path, PathBuf};

use angioscope::analysis::mesh::{
    GridError, SampleGrid, bounding_box, components, edge_report, euler_characteristic, polygonise,
    signed_volume,
};
use angioscope::analysis::{SectionPlane, section_in_plane};
use angioscope::field::VesselField;
use angioscope::geometry::mesh::{TriangleMesh, face_normal};
use angioscope::io::coordinates::CoordinateSystem::Lps;
use angioscope::io::mesh::{
    obj::obj_text,
    ply::ply_bytes,
    stl::{parse_stl, read_stl, stl_bytes},
    vtp::{parse_vtp, read_vtp},
};
use angioscope::scene::load_scene;
use base64::Engine as _;
use common::{angioscope, stderr};
use glam::DVec3;

const PI: f64 = std::f64::consts::PI;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/vmtk-aorta")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("angioscope-mesh-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A cubic grid of spacing `h` covering [-extent, extent]^3 plus two samples, and `f` on it.
fn sample(extent: f64, h: f64, f: impl Fn(DVec3) -> f64) -> (SampleGrid, Vec<f64>) {
    let n = (2.0 * extent / h).ceil() as usize + 5;
    let grid = SampleGrid {
        dims: [n; 3],
        origin: DVec3::splat(-extent - 2.0 * h),
        spacing: DVec3::splat(h),
    };
    let values = (0..grid.len()).map(|i| f(grid.point_at(i))).collect();
    (grid, values)
}

fn assert_closed(mesh: &TriangleMesh, what: &str) {
    let report = edge_report(mesh);
    assert!(report.is_watertight(), "{what}: {report:?}");
}

#[test]
fn sphere_is_closed_oriented_genus_zero_with_the_right_volume() {
    let (r, h) = (5.0, 0.25);
    let (grid, values) = sample(r, h, |p| r - p.length());
    let surface = polygonise(&values, &grid, 0.0).unwrap();
    let mesh = &surface.mesh;
    assert!(mesh.normals.is_empty());
    assert_closed(mesh, "sphere");
    assert_eq!(euler_characteristic(mesh), 2);
    assert_eq!(components(mesh).len(), 1);
    let volume = signed_volume(mesh);
    let exact = 4.0 / 3.0 * PI * r * r * r;
    assert!(
        (volume / exact - 1.0).abs() < 0.01,
        "volume {volume} against {exact}"
    );
    // Every triangle faces away from the centre (outwards, towards F < 0).
    for t in &mesh.triangles {
        let corners = t.map(|i| mesh.vertices[i as usize]);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        assert!(face_normal(corners).dot(centroid) >= 0.0);
    }
    // Every vertex is the linear interpolation on its edge, and within the chord error of
    // linear interpolation along an edge of at most sqrt(3) h: 3 h^2 / (8 r).
    assert_eq!(surface.vertex_edges.len(), mesh.vertices.len());
    for (v, &[inside, outside]) in mesh.vertices.iter().zip(&surface.vertex_edges) {
        let (va, vb) = (values[inside], values[outside]);
        assert!(va > 0.0 && vb <= 0.0);
        let (pa, pb) = (grid.point_at(inside), grid.point_at(outside));
        assert!((pa - pb).abs().max_element() <= h * (1.0 + 1e-12));
        let expected = pa + (pb - pa) * (va / (va - vb));
        assert!(v.distance(expected) < 1e-9, "{v} against {expected}");
        assert!((v.length() - r).abs() <= 3.0 * h * h / (8.0 * r) + 1e-12);
    }
    let b = bounding_box(mesh);
    assert!((b.max - DVec3::splat(r)).abs().max_element() < h);
    assert!((b.min + DVec3::splat(r)).abs().max_element() < h);
}

#[test]
fn torus_has_euler_characteristic_zero() {
    let (big, small) = (6.0, 2.0);
    let (grid, values) = sample(big + small, 0.3, |p| {
        small - DVec3::new(p.truncate().length() - big, p.z, 0.0).length()
    });
    let mesh = polygonise(&values, &grid, 0.0).unwrap().mesh;
    assert_closed(&mesh, "torus");
    assert_eq!(euler_characteristic(&mesh), 0);
    let exact = 2.0 * PI * PI * big * small * small;
    assert!((signed_volume(&mesh) / exact - 1.0).abs() < 0.02);
}

#[test]
fn two_disjoint_spheres_are_two_closed_components() {
    let (a, b) = (DVec3::new(-4.0, 0.0, 0.0), DVec3::new(4.5, 0.5, 0.0));
    let (grid, values) = sample(8.0, 0.3, |p| (3.0 - p.distance(a)).max(2.5 - p.distance(b)));
    let mesh = polygonise(&values, &grid, 0.0).unwrap().mesh;
    assert_closed(&mesh, "two spheres");
    assert_eq!(euler_characteristic(&mesh), 4);
    let parts = components(&mesh);
    assert_eq!(parts.len(), 2);
    for (part, r) in parts.iter().zip([3.0f64, 2.5]) {
        assert_closed(part, "a sphere");
        assert_eq!(euler_characteristic(part), 2);
        let exact = 4.0 / 3.0 * PI * r.powi(3);
        assert!((signed_volume(part) / exact - 1.0).abs() < 0.02);
    }
}

/// splitmix64: reproducible pseudo-random numbers without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

#[test]
fn random_fields_always_give_closed_oriented_surfaces() {
    let mut rng = Rng(20261214);
    let mut triangles = 0;
    for trial in 0..300 {
        let n = 6;
        let grid = SampleGrid {
            dims: [n, n, n + trial % 3],
            origin: DVec3::new(1.0, -2.0, 0.5),
            spacing: DVec3::new(1.0, 0.7, 1.3),
        };
        // A third of the trials have values in {-1, 0, 1}: ties at the level exactly.
        let ties = trial % 3 == 0;
        let [nx, ny, nz] = grid.dims;
        let values: Vec<f64> = (0..grid.len())
            .map(|i| {
                let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
                let border =
                    x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1;
                let v = rng.uniform();
                if border {
                    -v.abs()
                } else if ties {
                    (1.5 * v).round()
                } else {
                    v
                }
            })
            .collect();
        let surface = polygonise(&values, &grid, 0.0).unwrap();
        let mesh = &surface.mesh;
        triangles += mesh.triangles.len();
        assert_closed(mesh, &format!("trial {trial}"));
        let chi = euler_characteristic(mesh);
        assert_eq!(chi % 2, 0, "trial {trial}: a closed orientable surface");
        if !ties && !mesh.triangles.is_empty() {
            assert!(
                signed_volume(mesh) > 0.0,
                "trial {trial}: oriented outwards"
            );
        }
        for parts in components(mesh) {
            assert_closed(&parts, &format!("trial {trial}, a component"));
        }
        // The same signs give the same triangles, whatever the magnitudes.
        let scaled: Vec<f64> = values.iter().map(|v| v * 3.0).collect();
        let again = polygonise(&scaled, &grid, 0.0).unwrap();
        assert_eq!(again.mesh.triangles, mesh.triangles);
        assert_eq!(again.vertex_edges, surface.vertex_edges);
    }
    assert!(
        triangles > 10_000,
        "the random fields make surfaces: {triangles}"
    );
}

#[test]
fn polygonise_refuses_values_that_do_not_match_the_grid() {
    let grid = SampleGrid {
        dims: [3, 3, 3],
        origin: DVec3::ZERO,
        spacing: DVec3::ONE,
    };
    assert!(matches!(
        polygonise(&[0.0; 26], &grid, 0.0),
        Err(GridError::Mismatch {
            values: 26,
            expected: 27,
            ..
        })
    ));
    let flat = SampleGrid {
        dims: [1, 5, 5],
        ..grid
    };
    assert!(
        polygonise(&[1.0; 25], &flat, 0.0)
            .unwrap()
            .mesh
            .triangles
            .is_empty()
    );
}

/// A sphere whose surface passes through no sample (a sample at the level gives coincident
/// vertices, which STL, indexed by position, would merge).
fn sphere_mesh() -> TriangleMesh {
    let (grid, values) = sample(3.2, 0.5, |p| 3.1 - p.length());
    polygonise(&values, &grid, 0.0).unwrap().mesh
}

#[test]
fn binary_stl_round_trips_and_a_solid_header_stays_binary() {
    let mesh = sphere_mesh();
    let bytes = stl_bytes(&mesh, Lps);
    assert_eq!(bytes.len(), 84 + 50 * mesh.triangles.len());
    let back = parse_stl(&bytes, Path::new("sphere.stl")).unwrap();
    // Vertices are created in order of first use, so indexing them again gives the same ids.
    assert_eq!(back.triangles, mesh.triangles);
    assert_eq!(back.vertices.len(), mesh.vertices.len());
    for (a, b) in back.vertices.iter().zip(&mesh.vertices) {
        assert!(a.distance(*b) < 1e-6);
    }
    assert_closed(&back, "STL read back");
    // Facet normals are the triangles' own.
    let facet = |k: usize| -> DVec3 {
        let at = 84 + 50 * k;
        let f =
            |i: usize| f32::from_le_bytes(bytes[at + 4 * i..at + 4 * i + 4].try_into().unwrap());
        DVec3::new(f(0) as f64, f(1) as f64, f(2) as f64)
    };
    let first = mesh.triangles[0].map(|i| mesh.vertices[i as usize]);
    assert!(facet(0).distance(face_normal(first).normalize()) < 1e-6);

    let mut solid = bytes.clone();
    solid[..20].copy_from_slice(b"solid binary header ");
    let again = parse_stl(&solid, Path::new("solid.stl")).unwrap();
    assert_eq!(again.triangles, mesh.triangles);

    let path = scratch("stl").join("sphere.stl");
    angioscope::io::mesh::stl::write_stl(&mesh, Lps, &path).unwrap();
    assert_eq!(read_stl(&path).unwrap().triangles, mesh.triangles);
}

#[test]
fn ascii_stl_is_read_with_shared_vertices_merged() {
    let corners = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    // Outward-facing faces of the unit corner tetrahedron.
    let faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]];
    for first_line in ["solid tetra", "solid", "  solid"] {
        let mut text = format!("{first_line}\n");
        for f in faces {
            text.push_str("  facet normal 0 0 0\n    outer loop\n");
            for v in f {
                let [x, y, z] = corners[v];
                text.push_str(&format!("      vertex {x:e} {y} {z}\n"));
            }
            text.push_str("    endloop\n  endfacet\n");
        }
        text.push_str("endsolid tetra\n");
        let path = scratch("ascii").join("tetra.stl");
        std::fs::write(&path, &text).unwrap();
        let mesh = read_stl(&path).unwrap();
        assert_eq!(mesh.vertices.len(), 4, "{first_line:?}");
        assert_eq!(mesh.triangles.len(), 4);
        assert_closed(&mesh, "tetrahedron");
        assert_eq!(euler_characteristic(&mesh), 2);
        assert!((signed_volume(&mesh) - 1.0 / 6.0).abs() < 1e-12);
    }
}

#[test]
fn bad_stl_files_are_errors_naming_the_file() {
    let good = stl_bytes(&sphere_mesh(), Lps);
    let mut wrong_count = good.clone();
    wrong_count[80..84].copy_from_slice(&1_000_000u32.to_le_bytes());
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty", Vec::new()),
        ("short", b"abc".to_vec()),
        ("truncated", good[..good.len() - 7].to_vec()),
        ("wrong-count", wrong_count),
        (
            "ascii-broken",
            b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n".to_vec(),
        ),
        (
            "ascii-nan",
            b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 nan\nvertex 0 0 0\n\
              vertex 0 0 0\nendloop\nendfacet\nendsolid\n"
                .to_vec(),
        ),
        ("ascii-unterminated", b"solid x\n".to_vec()),
    ];
    for (name, bytes) in cases {
        let path = PathBuf::from(format!("{name}.stl"));
        let err = parse_stl(&bytes, &path).expect_err(name).to_string();
        assert!(err.starts_with(&format!("{name}.stl: ")), "{err}");
    }
    let missing = read_stl(Path::new("no/such/file.stl"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("no/such/file.stl"), "{missing}");
}

#[test]
fn vmtk_aorta_surface_is_in_ras_millimetres() {
    let mesh = read_stl(&data("aorta-surface.stl")).unwrap();
    assert_eq!(mesh.triangles.len(), (646_684 - 84) / 50);
    let b = bounding_box(&mesh);
    let expected_min = DVec3::new(205.6, 97.7, 12.5);
    let expected_max = DVec3::new(239.9, 181.6, 35.4);
    assert!((b.min - expected_min).abs().max_element() < 0.1, "{b:?}");
    assert!((b.max - expected_max).abs().max_element() < 0.1, "{b:?}");
    // Shared vertices were merged: a triangulated surface has about half as many vertices
    // as triangles.
    assert!(mesh.vertices.len() * 3 < mesh.triangles.len() * 2);
}

#[test]
fn vmtk_aorta_centerline_has_two_lines_and_inscribed_radii() {
    let data_set = read_vtp(&data("aorta-centerline.vtp")).unwrap();
    assert_eq!(data_set.points.len(), 409);
    assert_eq!(data_set.lines.len(), 2);
    assert!(data_set.triangles.is_empty());
    let used: usize = data_set.lines.iter().map(Vec::len).sum();
    assert_eq!(used, 409);
    let radius = data_set
        .point_array("MaximumInscribedSphereRadius")
        .expect("the radius array");
    assert_eq!(radius.components, 1);
    assert_eq!(radius.values.len(), 409);
    let (lo, hi) = radius
        .values
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
    // The file's own RangeMin and RangeMax.
    assert!((lo - 2.7758680852).abs() < 1e-9 && (hi - 7.5780218521).abs() < 1e-9);
    assert!((2.0..15.0).contains(&lo) && (2.0..15.0).contains(&hi));
    // The centreline runs inside the surface's box (both RAS).
    let surface = bounding_box(&read_stl(&data("aorta-surface.stl")).unwrap());
    for p in &data_set.points {
        assert!(surface.padded(1.0).contains(*p), "{p}");
    }
}

/// A small PolyData: 5 points, a quad and a triangle, a strip of 4 points, a polyline, and
/// a point array of 2 components; each array through `encode(type, values)` as the text
/// and attributes of a DataArray.
struct Sample {
    points: Vec<f64>,
    connectivity: Vec<i64>,
    offsets: Vec<i64>,
    strip: Vec<i64>,
    line: Vec<i64>,
    pair: Vec<f64>,
}

fn sample_poly() -> Sample {
    Sample {
        points: vec![0., 0., 0., 1., 0., 0., 1., 1., 0., 0., 1., 0., 0.5, 0.5, 1.],
        connectivity: vec![0, 1, 2, 3, 0, 1, 4],
        offsets: vec![4, 7],
        strip: vec![0, 1, 3, 2],
        line: vec![4, 2, 0],
        pair: (0..10).map(|i| i as f64 * 0.5 - 1.0).collect(),
    }
}

/// Writes one DataArray element from its name, VTK type, components and values.
type ArrayWriter<'a> = dyn FnMut(&str, &str, usize, &[f64]) -> String + 'a;

/// Writes the sample with every array through `array(name, type, components, values)`, which
/// returns a whole `<DataArray .../>` element.
fn sample_vtp(root_attributes: &str, array: &mut ArrayWriter) -> Vec<u8> {
    let s = sample_poly();
    let ints = |v: &[i64]| v.iter().map(|&x| x as f64).collect::<Vec<_>>();
    let mut out = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" {root_attributes}>\n\
         <PolyData>\n<Piece NumberOfPoints=\"5\" NumberOfPolys=\"2\" NumberOfStrips=\"1\" \
         NumberOfLines=\"1\">\n<PointData>\n"
    );
    out += &array("Pair", "Float32", 2, &s.pair);
    out += "</PointData>\n<Points>\n";
    out += &array("Points", "Float64", 3, &s.points);
    out += "</Points>\n<Polys>\n";
    out += &array("connectivity", "Int64", 1, &ints(&s.connectivity));
    out += &array("offsets", "Int32", 1, &ints(&s.offsets));
    out += "</Polys>\n<Strips>\n";
    out += &array("connectivity", "UInt16", 1, &ints(&s.strip));
    out += &array("offsets", "UInt8", 1, &[4.0]);
    out += "</Strips>\n<Lines>\n";
    out += &array("connectivity", "Int8", 1, &ints(&s.line));
    out += &array("offsets", "UInt64", 1, &[3.0]);
    out += "</Lines>\n</Piece>\n</PolyData>\n</VTKFile>\n";
    out.into_bytes()
}

fn check_sample(bytes: &[u8], what: &str) {
    let data_set = parse_vtp(bytes, Path::new(what)).unwrap_or_else(|e| panic!("{e}"));
    let s = sample_poly();
    let points: Vec<f64> = data_set.points.iter().flat_map(|p| p.to_array()).collect();
    assert_eq!(points, s.points, "{what}");
    assert_eq!(
        data_set.triangles,
        vec![[0, 1, 2], [0, 2, 3], [0, 1, 4], [0, 1, 3], [3, 1, 2]],
        "{what}: the quad as a fan, the triangle, the strip"
    );
    assert_eq!(data_set.lines, vec![vec![4, 2, 0]], "{what}");
    let pair = data_set.point_array("Pair").expect(what);
    assert_eq!(pair.components, 2);
    assert_eq!(pair.values, s.pair, "{what}");
    assert_eq!(data_set.surface().triangles.len(), 5);
}

/// Little-endian bytes of `values` as VTK type `ty`.
fn le_bytes(ty: &str, values: &[f64]) -> Vec<u8> {
    values
        .iter()
        .flat_map(|&v| match ty {
            "Float32" => (v as f32).to_le_bytes().to_vec(),
            "Float64" => v.to_le_bytes().to_vec(),
            "Int8" => (v as i8).to_le_bytes().to_vec(),
            "UInt8" => (v as u8).to_le_bytes().to_vec(),
            "UInt16" => (v as u16).to_le_bytes().to_vec(),
            "Int32" => (v as i32).to_le_bytes().to_vec(),
            "Int64" => (v as i64).to_le_bytes().to_vec(),
            "UInt64" => (v as u64).to_le_bytes().to_vec(),
            other => panic!("{other}"),
        })
        .collect()
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn header(size: usize, wide: bool) -> Vec<u8> {
    if wide {
        (size as u64).to_le_bytes().to_vec()
    } else {
        (size as u32).to_le_bytes().to_vec()
    }
}

/// The zlib layout: header [n, blocksize, lastblocksize, csizes..] and the blocks.
fn zlib_blocks(raw: &[u8], block: usize, wide: bool) -> (Vec<u8>, Vec<u8>) {
    let chunks: Vec<&[u8]> = raw.chunks(block).collect();
    let compressed: Vec<Vec<u8>> = chunks
        .iter()
        .map(|c| {
            let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
            z.write_all(c).unwrap();
            z.finish().unwrap()
        })
        .collect();
    let last = if raw.len().is_multiple_of(block) {
        0
    } else {
        raw.len() % block
    };
    let mut head = header(chunks.len(), wide);
    head.extend(header(block, wide));
    head.extend(header(last, wide));
    for c in &compressed {
        head.extend(header(c.len(), wide));
    }
    (head, compressed.concat())
}

fn element(name: &str, ty: &str, components: usize, attributes: &str, text: &str) -> String {
    format!(
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{components}\" \
         {attributes}>{text}</DataArray>\n"
    )
}

#[test]
fn vtp_ascii_binary_compressed_and_appended_all_read_the_same() {
    let ascii = sample_vtp("byte_order=\"LittleEndian\"", &mut |name, ty, c, values| {
        let text: Vec<String> = values.iter().map(|v| v.to_string()).collect();
        element(
            name,
            ty,
            c,
            "format=\"ascii\"",
            &format!("\n  {}\n", text.join(" ")),
        )
    });
    check_sample(&ascii, "ascii");

    for wide in [false, true] {
        let header_type = if wide { "UInt64" } else { "UInt32" };
        for separate in [false, true] {
            let bytes = sample_vtp(
                &format!("byte_order=\"LittleEndian\" header_type=\"{header_type}\""),
                &mut |name, ty, c, values| {
                    let raw = le_bytes(ty, values);
                    let head = header(raw.len(), wide);
                    let text = if separate {
                        format!("{}{}", b64(&head), b64(&raw))
                    } else {
                        b64(&[head, raw].concat())
                    };
                    element(name, ty, c, "format=\"binary\"", &text)
                },
            );
            check_sample(
                &bytes,
                &format!("binary {header_type}, separate {separate}"),
            );

            let compressed = sample_vtp(
                &format!(
                    "byte_order=\"LittleEndian\" header_type=\"{header_type}\" \
                     compressor=\"vtkZLibDataCompressor\""
                ),
                &mut |name, ty, c, values| {
                    // Blocks of 16 bytes: several, the last one partial for most arrays.
                    let (head, blocks) = zlib_blocks(&le_bytes(ty, values), 16, wide);
                    let text = if separate {
                        format!("{}\n   {}", b64(&head), b64(&blocks))
                    } else {
                        b64(&[head, blocks].concat())
                    };
                    element(name, ty, c, "format=\"binary\"", &text)
                },
            );
            check_sample(
                &compressed,
                &format!("zlib {header_type}, separate {separate}"),
            );
        }
    }

    // Big-endian binary.
    let big = sample_vtp("byte_order=\"BigEndian\"", &mut |name, ty, c, values| {
        let size = le_bytes(ty, &values[..1]).len();
        let mut raw = le_bytes(ty, values);
        raw.chunks_mut(size).for_each(<[u8]>::reverse);
        let head = (raw.len() as u32).to_be_bytes().to_vec();
        element(
            name,
            ty,
            c,
            "format=\"binary\"",
            &b64(&[head, raw].concat()),
        )
    });
    check_sample(&big, "big-endian");

    // Appended, raw (with bytes that are not UTF-8, as raw data has) and base64.
    for encoding in ["raw", "base64"] {
        let mut section: Vec<u8> = Vec::new();
        let mut text = String::new();
        let mut bytes = sample_vtp(
            "header_type=\"UInt32\" compressor=\"vtkZLibDataCompressor\"",
            &mut |name, ty, c, values| {
                let (head, blocks) = zlib_blocks(&le_bytes(ty, values), 24, false);
                let offset = if encoding == "raw" {
                    let at = section.len();
                    section.extend(&head);
                    section.extend(&blocks);
                    at
                } else {
                    let at = text.len();
                    text += &b64(&head);
                    text += &b64(&blocks);
                    at
                };
                format!(
                    "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{c}\" \
                     format=\"appended\" offset=\"{offset}\"/>\n"
                )
            },
        );
        let closing = bytes.len() - b"</VTKFile>\n".len();
        bytes.truncate(closing);
        bytes.extend(format!("<AppendedData encoding=\"{encoding}\">\n   _").as_bytes());
        if encoding == "raw" {
            section.extend([0xff, 0xfe, b'<']);
            bytes.extend(&section);
        } else {
            bytes.extend(text.as_bytes());
        }
        bytes.extend(b"\n</AppendedData>\n</VTKFile>\n");
        check_sample(&bytes, &format!("appended {encoding}"));
    }
}

#[test]
fn bad_vtp_files_are_errors_not_panics() {
    let valid = String::from_utf8(sample_vtp(
        "byte_order=\"LittleEndian\"",
        &mut |name, ty, c, values| {
            let raw = le_bytes(ty, values);
            let text = format!("{}{}", b64(&header(raw.len(), false)), b64(&raw));
            element(name, ty, c, "format=\"binary\"", &text)
        },
    ))
    .unwrap();
    check_sample(valid.as_bytes(), "valid");
    let ascii = |points: &str, connectivity: &str| {
        format!(
            "<VTKFile type=\"PolyData\"><PolyData><Piece NumberOfPoints=\"3\" NumberOfPolys=\"1\">\
             <Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">{points}\
             </DataArray></Points><Polys>\
             <DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\
             {connectivity}</DataArray>\
             <DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">3</DataArray>\
             </Polys></Piece></PolyData></VTKFile>"
        )
    };
    assert!(
        parse_vtp(
            ascii("0 0 0 1 0 0 0 1 0", "0 1 2").as_bytes(),
            Path::new("ok")
        )
        .is_ok()
    );
    let zlib_root = valid.replace(
        "byte_order=\"LittleEndian\"",
        "byte_order=\"LittleEndian\" compressor=\"vtkZLibDataCompressor\"",
    );
    let cases: Vec<(&str, String)> = vec![
        ("empty", String::new()),
        ("not-xml", "hello <".into()),
        ("unclosed", valid[..valid.len() / 2].to_string()),
        (
            "image-data",
            valid.replace("type=\"PolyData\"", "type=\"ImageData\""),
        ),
        (
            "bad-base64",
            valid.replacen("format=\"binary\">", "format=\"binary\">!!", 1),
        ),
        (
            "short-data",
            valid.replacen("NumberOfPoints=\"5\"", "NumberOfPoints=\"6\"", 1),
        ),
        (
            "no-points",
            valid.replacen("NumberOfPolys=\"2\"", "NumberOfPolys=\"3\"", 1),
        ),
        ("not-compressed", zlib_root),
        (
            "lz4",
            valid.replace(
                "byte_order=\"LittleEndian\"",
                "compressor=\"vtkLZ4DataCompressor\"",
            ),
        ),
        (
            "header",
            valid.replace("byte_order=\"LittleEndian\"", "header_type=\"Int8\""),
        ),
        ("index", ascii("0 0 0 1 0 0 0 1 0", "0 1 3")),
        ("negative", ascii("0 0 0 1 0 0 0 1 0", "0 -1 2")),
        ("count", ascii("0 0 0 1 0 0 0 1", "0 1 2")),
        ("number", ascii("0 0 0 1 0 0 0 1 x", "0 1 2")),
        ("infinite", ascii("0 0 0 1 0 0 0 1 inf", "0 1 2")),
        ("fraction", ascii("0 0 0 1 0 0 0 1 0", "0 1 1.5")),
        (
            "appended-missing",
            valid.replacen("format=\"binary\">", "format=\"appended\" offset=\"0\">", 1),
        ),
    ];
    for (name, text) in cases {
        let err = parse_vtp(text.as_bytes(), Path::new(name))
            .expect_err(name)
            .to_string();
        assert!(err.starts_with(&format!("{name}: ")), "{err}");
    }
    // Every truncation of a compressed file is an error or (cut in trailing text) the file.
    let compressed = sample_vtp(
        "compressor=\"vtkZLibDataCompressor\"",
        &mut |name, ty, c, values| {
            let (head, blocks) = zlib_blocks(&le_bytes(ty, values), 16, false);
            element(
                name,
                ty,
                c,
                "format=\"binary\"",
                &format!("{}{}", b64(&head), b64(&blocks)),
            )
        },
    );
    for cut in (0..compressed.len()).step_by(7) {
        let _ = parse_vtp(&compressed[..cut], Path::new("cut"));
    }
}

// --- export-mesh ---------------------------------------------------------------------------

/// Vertices and `f` lines of an OBJ file.
fn read_obj(path: &Path) -> (Vec<DVec3>, Vec<DVec3>, Vec<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut vertices = Vec::new();
    let mut normals = Vec::new();
    let mut faces = Vec::new();
    for line in text.lines() {
        let mut parts = line.split_whitespace();
        let xyz = |parts: std::str::SplitWhitespace| {
            let v: Vec<f64> = parts.map(|t| t.parse().unwrap()).collect();
            DVec3::new(v[0], v[1], v[2])
        };
        match parts.next() {
            Some("v") => vertices.push(xyz(parts)),
            Some("vn") => normals.push(xyz(parts)),
            Some("f") => faces.push(line.to_string()),
            _ => {}
        }
    }
    (vertices, normals, faces)
}

/// The tube's volume by integrating its cross-section area (the area tool's contour, its
/// relative error about 2e-4) along the axis between the ends where F(0, 0, z) = 0.
fn tube_volume(field: &VesselField) -> f64 {
    let end = |inside: f64, outside: f64| {
        let (mut a, mut b) = (inside, outside);
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if field.value(DVec3::new(0.0, 0.0, m)) > 0.0 {
                a = m
            } else {
                b = m
            }
        }
        a
    };
    let (z0, z1) = (end(20.0, -3.0), end(20.0, 43.0));
    let steps = 800;
    let dz = (z1 - z0) / steps as f64;
    let area = |z: f64| {
        let plane = SectionPlane::new(DVec3::new(0.0, 0.0, z), DVec3::Z, DVec3::X).unwrap();
        section_in_plane(field, plane).area
    };
    // Midpoints: the ends, where the area falls to 0, are never sampled.
    (0..steps)
        .map(|i| area(z0 + (i as f64 + 0.5) * dz) * dz)
        .sum()
}

#[test]
fn export_mesh_of_the_tube_is_closed_on_the_surface_in_every_format() {
    let dir = scratch("export");
    let scene = load_scene(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/tube.ron"
    )))
    .unwrap()
    .scene;
    let field = VesselField::new(&scene).unwrap();
    let mut outputs = Vec::new();
    for ext in ["stl", "ply", "obj"] {
        let out = dir.join(format!("tube.{ext}"));
        let run = angioscope(&[
            "export-mesh",
            "scenes/tube.ron",
            "--cpu",
            "--voxel",
            "0.5",
            "-o",
            out.to_str().unwrap(),
        ]);
        let err = stderr(&run);
        assert!(run.status.success(), "{err}");
        for line in [
            "field evaluation",
            "polygonisation",
            "refinement",
            "writing",
            "CPU, float64",
            "Euler characteristic 2: watertight and consistently oriented",
        ] {
            assert!(err.contains(line), "{line:?} in {err}");
        }
        outputs.push(out);
    }
    let stl = read_stl(&outputs[0]).unwrap();
    assert_closed(&stl, "the tube's STL");
    assert_eq!(euler_characteristic(&stl), 2);
    assert_eq!(components(&stl).len(), 1);

    let (vertices, normals, faces) = read_obj(&outputs[2]);
    assert_eq!(vertices.len(), stl.vertices.len());
    assert_eq!(normals.len(), vertices.len());
    assert_eq!(faces.len(), stl.triangles.len());
    for (p, n) in vertices.iter().zip(&normals) {
        let (f, g) = field.value_grad(*p);
        assert!(f.abs() < 1e-6, "F = {f} at {p}");
        assert!(n.distance(-g.normalize()) < 1e-9, "outward normal at {p}");
    }
    let text = std::fs::read_to_string(&outputs[2]).unwrap();
    assert_eq!(
        text.lines().count(),
        2 + 2 * vertices.len() + faces.len(),
        "two comments, v and vn per vertex, f per triangle"
    );

    let ply = std::fs::read(&outputs[1]).unwrap();
    let end = b"end_header\n";
    let body = ply.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    let head = String::from_utf8_lossy(&ply[..body]);
    assert!(head.starts_with("ply\nformat binary_little_endian 1.0\n"));
    assert!(head.contains(&format!("element vertex {}\n", vertices.len())));
    assert!(head.contains(&format!("element face {}\n", faces.len())));
    assert_eq!(
        ply.len() - body,
        vertices.len() * (24 + 12) + faces.len() * 13
    );
    let first = DVec3::from_array(std::array::from_fn(|i| {
        f64::from_le_bytes(ply[body + 8 * i..body + 8 * i + 8].try_into().unwrap())
    }));
    assert_eq!(first, vertices[0], "PLY keeps float64 vertices");

    let mesh = TriangleMesh {
        vertices,
        triangles: stl.triangles.clone(),
        normals: Vec::new(),
    };
    let expected = tube_volume(&field);
    let volume = signed_volume(&mesh);
    assert!(
        (volume / expected - 1.0).abs() < 0.005,
        "mesh volume {volume} against {expected} by cross-sections"
    );
    assert_eq!(
        obj_text(&stl, Lps)
            .lines()
            .filter(|l| l.starts_with("f "))
            .count(),
        faces.len()
    );
    assert!(ply_bytes(&stl, Lps).starts_with(b"ply\n"));
}

#[test]
fn export_mesh_on_the_gpu_gives_the_cpu_mesh() {
    let dir = scratch("parity");
    let run = |cpu: bool| {
        let out = dir.join(format!("tube-{cpu}.obj"));
        let mut args = vec!["export-mesh", "scenes/tube.ron", "--voxel", "0.4", "-o"];
        args.push(out.to_str().unwrap());
        if cpu {
            args.push("--cpu");
        }
        let run = angioscope(&args);
        let err = stderr(&run);
        assert!(run.status.success(), "{err}");
        (read_obj(&out), err)
    };
    let ((cpu_vertices, _, cpu_faces), _) = run(true);
    let ((gpu_vertices, _, gpu_faces), err) = run(false);
    assert!(
        err.contains("GPU, float32"),
        "this test needs a Vulkan adapter (./setup.sh installs lavapipe): {err}"
    );
    assert_eq!(gpu_faces, cpu_faces, "the same triangles");
    assert_eq!(gpu_vertices.len(), cpu_vertices.len());
    let worst = gpu_vertices
        .iter()
        .zip(&cpu_vertices)
        .map(|(a, b)| a.distance(*b))
        .fold(0.0, f64::max);
    assert!(worst < 1e-4, "vertices {worst} mm apart");
    // Exactly, in fact: the samples at the surface's edges are float64 on both paths.
    assert_eq!(worst, 0.0);
}

#[test]
fn export_mesh_refuses_bad_arguments() {
    let out = scratch("bad").join("x.stl");
    let out = out.to_str().unwrap();
    let format = angioscope(&["export-mesh", "scenes/tube.ron", "-o", "x.vtk", "--cpu"]);
    assert_eq!(format.status.code(), Some(1));
    assert!(stderr(&format).contains(".stl, .ply, .obj or .vtp"));
    let voxel = angioscope(&["export-mesh", "scenes/tube.ron", "-o", out, "--voxel", "-1"]);
    assert_eq!(voxel.status.code(), Some(1), "{}", stderr(&voxel));
    let huge = angioscope(&[
        "export-mesh",
        "scenes/tube.ron",
        "-o",
        out,
        "--voxel",
        "0.01",
    ]);
    assert_eq!(huge.status.code(), Some(1));
    assert!(stderr(&huge).contains("256^3"), "{}", stderr(&huge));
    assert!(!Path::new(out).exists());
}

#[test]
fn a_compressed_array_that_declares_more_than_its_bytes_can_hold_is_refused_unread() {
    // One block of 1 KiB of zeros whose header says it inflates to 775 MB: refused from the
    // header, before anything is inflated or allocated.
    let bomb = sample_vtp(
        "header_type=\"UInt32\" compressor=\"vtkZLibDataCompressor\"",
        &mut |name, ty, c, _| {
            let (_, block) = zlib_blocks(&vec![0u8; 1024], 1024, false);
            let declared = 775_000_000;
            let mut head = header(1, false);
            head.extend(header(declared, false));
            head.extend(header(declared, false));
            head.extend(header(block.len(), false));
            element(
                name,
                ty,
                c,
                "format=\"binary\"",
                &format!("{}{}", b64(&head), b64(&block)),
            )
        },
    );
    let err = parse_vtp(&bomb, Path::new("bomb.vtp"))
        .expect_err("a bomb")
        .to_string();
    assert!(err.contains("inflate to at most"), "{err}");
}

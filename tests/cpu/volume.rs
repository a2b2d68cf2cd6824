//! Reading image volumes: vmtk's real level set in its LPS place, round trips through every
//! format with an oblique, anisotropic grid, and clear errors (never a panic) on bad files.

use crate::common;

use std::io::Write;
use std::path::{Path, PathBuf};

use angioscope::io::volume::read_volume;
use angioscope::volume::Volume;
use flate2::Compression;
use flate2::write::{GzEncoder, ZlibEncoder};
use glam::{DMat3, DQuat, DVec3, EulerRot};

/// LPS from RAS and back.
const FLIP: DMat3 = DMat3::from_diagonal(DVec3::new(-1.0, -1.0, 1.0));

/// Byte orders.
const LE: bool = false;
const BE: bool = true;
/// Data as they are, or compressed (zlib for MetaImage, gzip for the others).
const PLAIN: bool = false;
const ZIPPED: bool = true;
/// NIfTI's transforms.
const SFORM: bool = true;
const QFORM: bool = false;
/// NRRD's frames.
const LPS: bool = false;
const RAS: bool = true;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("angioscope-volume-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small oblique grid: a rotation that is not symmetric, anisotropic spacing, an origin off
/// zero; values i + 4 j + 16 k - 30 (integers in -30..=33, exact in every type but unsigned
/// ones, which get them plus 30).
fn truth(direction: DMat3) -> Volume {
    let dims = [5, 4, 3];
    let data = (0..60)
        .map(|n| (n % 5 + 4 * ((n / 5) % 4) + 16 * (n / 20)) as f32 - 30.0)
        .collect();
    Volume {
        dims,
        spacing: DVec3::new(0.7, 1.3, 2.1),
        origin: DVec3::new(10.5, -20.25, 33.0),
        direction,
        data,
    }
}

fn rotation() -> DMat3 {
    DMat3::from_quat(DQuat::from_euler(EulerRot::ZYX, 0.4, -0.3, 0.7))
}

/// The voxel values of `v` stored as `ty` ("u8", "i16", ..., "f64"), in the byte order asked.
fn encode(v: &Volume, ty: &str, big_endian: bool) -> Vec<u8> {
    let mut out = Vec::new();
    for &x in &v.data {
        let unsigned = x + 30.0;
        let mut b = match ty {
            "u8" => vec![unsigned as u8],
            "i8" => vec![x as i8 as u8],
            "u16" => (unsigned as u16).to_le_bytes().to_vec(),
            "i16" => (x as i16).to_le_bytes().to_vec(),
            "u32" => (unsigned as u32).to_le_bytes().to_vec(),
            "i32" => (x as i32).to_le_bytes().to_vec(),
            "u64" => (unsigned as u64).to_le_bytes().to_vec(),
            "i64" => (x as i64).to_le_bytes().to_vec(),
            "f32" => x.to_le_bytes().to_vec(),
            "f64" => f64::from(x).to_le_bytes().to_vec(),
            _ => unreachable!("{ty}"),
        };
        if big_endian {
            b.reverse();
        }
        out.extend(b);
    }
    out
}

fn is_unsigned(ty: &str) -> bool {
    ty.starts_with('u')
}

fn zlib(bytes: &[u8]) -> Vec<u8> {
    let mut e = ZlibEncoder::new(Vec::new(), Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = GzEncoder::new(Vec::new(), Compression::default());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

fn join(v: DVec3) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

/// `v` as a MetaImage of `ty` values (ITK's convention: `TransformMatrix` lists the i, j, k
/// axes' directions in turn); its data after the header (`data_file` `None`: LOCAL) or in
/// `data_file` beside it.
fn write_metaimage(
    path: &Path,
    v: &Volume,
    ty: &str,
    big_endian: bool,
    compressed: bool,
    data_file: Option<&str>,
) {
    let met = match ty {
        "u8" => "MET_UCHAR",
        "i8" => "MET_CHAR",
        "u16" => "MET_USHORT",
        "i16" => "MET_SHORT",
        "u32" => "MET_UINT",
        "i32" => "MET_INT",
        "u64" => "MET_ULONG_LONG",
        "i64" => "MET_LONG_LONG",
        "f32" => "MET_FLOAT",
        "f64" => "MET_DOUBLE",
        _ => unreachable!(),
    };
    let raw = encode(v, ty, big_endian);
    let data = if compressed { zlib(&raw) } else { raw };
    let d = v.direction;
    let mut text = format!(
        "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = {}\n\
         CompressedData = {}\n",
        if big_endian { "True" } else { "False" },
        if compressed { "True" } else { "False" },
    );
    if compressed {
        text += &format!("CompressedDataSize = {}\n", data.len());
    }
    text += &format!(
        "TransformMatrix = {} {} {}\nOffset = {}\nCenterOfRotation = 0 0 0\n\
         AnatomicalOrientation = RAI\nElementSpacing = {}\nDimSize = {} {} {}\nElementType = {met}\n",
        join(d.x_axis),
        join(d.y_axis),
        join(d.z_axis),
        join(v.origin),
        join(v.spacing),
        v.dims[0],
        v.dims[1],
        v.dims[2],
    );
    let mut bytes = text.into_bytes();
    match data_file {
        None => {
            bytes.extend(b"ElementDataFile = LOCAL\n");
            bytes.extend(data);
        }
        Some(name) => {
            bytes.extend(format!("ElementDataFile = {name}\n").as_bytes());
            std::fs::write(path.with_file_name(name), data).unwrap();
        }
    }
    std::fs::write(path, bytes).unwrap();
}

/// `v` as NIfTI-1 of `ty` values in its RAS world (x and y of the LPS geometry negated), placed
/// by the sform (`sform`) or the qform alone.
fn write_nifti(path: &Path, v: &Volume, ty: &str, big_endian: bool, sform: bool, gzip: bool) {
    let (code, bitpix) = match ty {
        "u8" => (2, 8),
        "i8" => (256, 8),
        "i16" => (4, 16),
        "u16" => (512, 16),
        "i32" => (8, 32),
        "u32" => (768, 32),
        "i64" => (1024, 64),
        "u64" => (1280, 64),
        "f32" => (16, 32),
        "f64" => (64, 64),
        _ => unreachable!(),
    };
    let mut h = vec![0u8; 352];
    let be = big_endian;
    let put = |h: &mut Vec<u8>, at: usize, b: &[u8]| {
        let mut b = b.to_vec();
        if be {
            b.reverse();
        }
        h[at..at + b.len()].copy_from_slice(&b);
    };
    let put_f = |h: &mut Vec<u8>, at: usize, x: f64| put(h, at, &(x as f32).to_le_bytes());
    put(&mut h, 0, &348i32.to_le_bytes());
    let dim = [3, v.dims[0], v.dims[1], v.dims[2], 1, 1, 1, 1];
    for (c, &d) in dim.iter().enumerate() {
        put(&mut h, 40 + 2 * c, &(d as i16).to_le_bytes());
    }
    put(&mut h, 70, &(code as i16).to_le_bytes());
    put(&mut h, 72, &(bitpix as i16).to_le_bytes());
    put_f(&mut h, 108, 352.0);
    let axes = FLIP * v.direction * DMat3::from_diagonal(v.spacing);
    let origin = FLIP * v.origin;
    if is_unsigned(ty) {
        put_f(&mut h, 112, 1.0);
        put_f(&mut h, 116, -30.0);
    }
    let mut rotation = FLIP * v.direction;
    let qfac = if rotation.determinant() < 0.0 {
        rotation.z_axis = -rotation.z_axis;
        -1.0
    } else {
        1.0
    };
    let pixdim = [
        qfac,
        v.spacing.x,
        v.spacing.y,
        v.spacing.z,
        1.0,
        1.0,
        1.0,
        1.0,
    ];
    for (c, &p) in pixdim.iter().enumerate() {
        put_f(&mut h, 76 + 4 * c, p);
    }
    if sform {
        put(&mut h, 254, &1i16.to_le_bytes());
        for r in 0..3 {
            let row = [axes.x_axis[r], axes.y_axis[r], axes.z_axis[r], origin[r]];
            for (c, &x) in row.iter().enumerate() {
                put_f(&mut h, 280 + 16 * r + 4 * c, x);
            }
        }
    } else {
        put(&mut h, 252, &1i16.to_le_bytes());
        let mut q = DQuat::from_mat3(&rotation);
        if q.w < 0.0 {
            q = -q;
        }
        for (c, x) in [q.x, q.y, q.z, origin.x, origin.y, origin.z]
            .into_iter()
            .enumerate()
        {
            put_f(&mut h, 256 + 4 * c, x);
        }
    }
    h[344..348].copy_from_slice(b"n+1\0");
    h.extend(encode(v, ty, be));
    std::fs::write(path, if gzip { self::gzip(&h) } else { h }).unwrap();
}

/// `v` as NRRD of `ty` values, its geometry in RAS (`ras`) or LPS; the data attached
/// (`data_file` `None`) or in `data_file` beside the header.
fn write_nrrd(
    path: &Path,
    v: &Volume,
    ty: &str,
    big_endian: bool,
    gzip: bool,
    ras: bool,
    data_file: Option<&str>,
) {
    let type_name = match ty {
        "u8" => "uchar",
        "i8" => "signed char",
        "u16" => "unsigned short",
        "i16" => "short",
        "u32" => "uint",
        "i32" => "int32",
        "u64" => "unsigned long long int",
        "i64" => "int64",
        "f32" => "float",
        "f64" => "double",
        _ => unreachable!(),
    };
    let frame = if ras { FLIP } else { DMat3::IDENTITY };
    let axes = frame * v.direction * DMat3::from_diagonal(v.spacing);
    let vector = |a: DVec3| format!("({},{},{})", a.x, a.y, a.z);
    let raw = encode(v, ty, big_endian);
    let data = if gzip { self::gzip(&raw) } else { raw };
    let mut text = format!(
        "NRRD0004\n# written by the angioscope tests\ntype: {type_name}\ndimension: 3\nspace: {}\n\
         sizes: {} {} {}\nspace directions: {} {} {}\nkinds: domain domain domain\n\
         endian: {}\nencoding: {}\nspace origin: {}\nmeasurement frame:=ignored\n",
        if ras {
            "right-anterior-superior"
        } else {
            "left-posterior-superior"
        },
        v.dims[0],
        v.dims[1],
        v.dims[2],
        vector(axes.x_axis),
        vector(axes.y_axis),
        vector(axes.z_axis),
        if big_endian { "big" } else { "little" },
        if gzip { "gzip" } else { "raw" },
        vector(frame * v.origin),
    );
    let bytes = match data_file {
        None => {
            text += "\n";
            let mut b = text.into_bytes();
            b.extend(data);
            b
        }
        Some(name) => {
            text += &format!("data file: {name}\n");
            std::fs::write(path.with_file_name(name), data).unwrap();
            text.into_bytes()
        }
    };
    std::fs::write(path, bytes).unwrap();
}

/// `got` has `want`'s grid, world positions (within `tol` mm) and values (`ty` unsigned: + 30).
fn assert_same(got: &Volume, want: &Volume, ty: &str, tol: f64, what: &str) {
    assert_eq!(got.dims, want.dims, "{what}");
    for index in [
        DVec3::ZERO,
        DVec3::new(4.0, 0.0, 0.0),
        DVec3::new(0.0, 3.0, 0.0),
        DVec3::new(0.0, 0.0, 2.0),
        DVec3::new(4.0, 3.0, 2.0),
        DVec3::new(2.0, 1.0, 1.0),
    ] {
        let (g, w) = (got.world(index), want.world(index));
        assert!((g - w).length() < tol, "{what}: voxel {index}: {g} vs {w}");
    }
    let shift = if is_unsigned(ty) { 30.0 } else { 0.0 };
    let want_values: Vec<f32> = want.data.iter().map(|x| x + shift).collect();
    assert_eq!(got.data, want_values, "{what}");
}

fn level_set() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/vmtk-aorta/aorta-final-levelset.mha")
}

#[test]
fn vmtk_level_set_lies_where_the_aorta_is() {
    let v = read_volume(&level_set()).unwrap();
    assert_eq!(v.dims, [157, 393, 34]);
    assert!(
        (v.spacing - DVec3::new(0.878906, 0.878906, 1.50009))
            .abs()
            .max_element()
            < 1e-9
    );
    assert_eq!(
        v.direction,
        DMat3::from_diagonal(DVec3::new(-1.0, -1.0, 1.0))
    );
    assert_eq!(v.origin, DVec3::new(-156.445, -24.6094, 0.0));
    assert_eq!(v.data.len(), 157 * 393 * 34);
    let (mut lo, mut hi, mut inside) = (DVec3::INFINITY, DVec3::NEG_INFINITY, 0);
    for k in 0..v.dims[2] {
        for j in 0..v.dims[1] {
            for i in 0..v.dims[0] {
                if v.get(i, j, k).unwrap() < 0.0 {
                    inside += 1;
                    let p = v.world(DVec3::new(i as f64, j as f64, k as f64));
                    lo = lo.min(p);
                    hi = hi.max(p);
                }
            }
        }
    }
    assert_eq!(inside, 11_590);
    let near = |a: DVec3, b: DVec3| (a - b).abs().max_element() <= 0.1;
    assert!(
        near(lo, DVec3::new(-239.1, -181.1, 13.5)),
        "low corner {lo}"
    );
    assert!(
        near(hi, DVec3::new(-205.7, -98.4, 34.5)),
        "high corner {hi}"
    );
}

#[test]
fn metaimage_round_trips() {
    let dir = scratch("mha");
    let want = truth(rotation());
    let cases = [
        ("raw-f32.mha", "f32", LE, PLAIN, None),
        ("zlib-i16.mha", "i16", LE, ZIPPED, None),
        ("big-u16.mha", "u16", BE, PLAIN, None),
        ("big-zlib-f64.MHA", "f64", BE, ZIPPED, None),
        ("u8.mhd", "u8", LE, PLAIN, Some("u8.raw")),
        ("i8.mhd", "i8", LE, PLAIN, Some("i8.raw")),
        ("i32.mhd", "i32", BE, PLAIN, Some("i32.raw")),
        ("u32.mhd", "u32", LE, ZIPPED, Some("u32.zraw")),
        ("i64.mha", "i64", LE, PLAIN, None),
        ("u64.mha", "u64", BE, PLAIN, None),
    ];
    for (name, ty, big_endian, compressed, data_file) in cases {
        let path = dir.join(name);
        write_metaimage(&path, &want, ty, big_endian, compressed, data_file);
        let got = read_volume(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_same(&got, &want, ty, 1e-9, name);
    }
}

/// ITK's convention, checked on a hand-written header: the first three numbers of
/// `TransformMatrix` are the world direction of the i axis.
#[test]
fn metaimage_transform_matrix_lists_the_axes_directions() {
    let path = scratch("mha-matrix").join("axes.mha");
    let mut bytes = b"ObjectType = Image\nNDims = 3\nTransformMatrix = 0 1 0 0 0 1 1 0 0\n\
        Offset = 1 2 3\nElementSpacing = 2 3 4\nDimSize = 2 2 2\nElementType = MET_UCHAR\n\
        ElementDataFile = LOCAL\n"
        .to_vec();
    bytes.extend(0..8u8);
    std::fs::write(&path, bytes).unwrap();
    let v = read_volume(&path).unwrap();
    assert_eq!(
        v.world(DVec3::new(1.0, 0.0, 0.0)),
        DVec3::new(1.0, 4.0, 3.0)
    );
    assert_eq!(
        v.world(DVec3::new(0.0, 1.0, 0.0)),
        DVec3::new(1.0, 2.0, 6.0)
    );
    assert_eq!(
        v.world(DVec3::new(0.0, 0.0, 1.0)),
        DVec3::new(5.0, 2.0, 3.0)
    );
    assert_eq!(v.get(1, 0, 1), Some(5.0));
}

#[test]
fn nifti_round_trips() {
    let dir = scratch("nii");
    let rotated = truth(rotation());
    let reflected = truth(rotation() * DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0)));
    let cases = [
        ("sform-f32.nii", &rotated, "f32", LE, SFORM, PLAIN),
        ("sform-i16.nii.gz", &rotated, "i16", LE, SFORM, ZIPPED),
        ("qform-u8.nii", &rotated, "u8", LE, QFORM, PLAIN),
        ("qform-big-f64.NII.GZ", &rotated, "f64", BE, QFORM, ZIPPED),
        ("qfac-i32.nii", &reflected, "i32", LE, QFORM, PLAIN),
        ("big-sform-u16.nii", &reflected, "u16", BE, SFORM, PLAIN),
        ("i8.nii", &rotated, "i8", LE, SFORM, PLAIN),
        ("u32.nii", &rotated, "u32", LE, QFORM, PLAIN),
        ("i64.nii.gz", &rotated, "i64", BE, SFORM, ZIPPED),
        ("u64.nii", &rotated, "u64", LE, SFORM, PLAIN),
    ];
    for (name, want, ty, big_endian, sform, gzip) in cases {
        let path = dir.join(name);
        write_nifti(&path, want, ty, big_endian, sform, gzip);
        let got = read_volume(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        // The unsigned files hold values + 30 and scl_inter -30: the values read are the truth.
        assert_same(&got, want, "", 1e-4, name);
    }
}

/// A NIfTI sform is RAS: the world (LPS) position of a voxel is its RAS position with x and y
/// negated.
#[test]
fn nifti_ras_becomes_lps() {
    let path = scratch("nii-ras").join("ras.nii");
    let v = truth(DMat3::IDENTITY);
    write_nifti(&path, &v, "f32", LE, SFORM, PLAIN);
    let mut bytes = std::fs::read(&path).unwrap();
    let rows = [
        [0.0, -0.8, 0.0, 12.0],
        [0.9, 0.0, 0.0, -7.0],
        [0.0, 0.0, 1.5, 40.0f32],
    ];
    for (r, row) in rows.iter().enumerate() {
        for (c, x) in row.iter().enumerate() {
            let at = 280 + 16 * r + 4 * c;
            bytes[at..at + 4].copy_from_slice(&x.to_le_bytes());
        }
    }
    std::fs::write(&path, bytes).unwrap();
    let got = read_volume(&path).unwrap();
    // RAS of voxel (2, 3, 1): (-0.8 * 3 + 12, 0.9 * 2 - 7, 1.5 + 40) = (9.6, -5.2, 41.5).
    let p = got.world(DVec3::new(2.0, 3.0, 1.0));
    assert!((p - DVec3::new(-9.6, 5.2, 41.5)).length() < 1e-5, "{p}");
    assert!((got.spacing - DVec3::new(0.9, 0.8, 1.5)).length() < 1e-6);
    assert_eq!(got.get(2, 3, 1), Some(2.0 + 12.0 + 16.0 - 30.0));
}

/// Neither sform nor qform: pixdim scaling in RAS, so the LPS axes are -x, -y, z.
#[test]
fn nifti_without_transform_scales_by_pixdim() {
    let path = scratch("nii-plain").join("plain.nii");
    let v = truth(DMat3::IDENTITY);
    write_nifti(&path, &v, "f32", LE, QFORM, PLAIN);
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[252..254].copy_from_slice(&0i16.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();
    let got = read_volume(&path).unwrap();
    assert_eq!(
        got.direction,
        DMat3::from_diagonal(DVec3::new(-1.0, -1.0, 1.0))
    );
    assert_eq!(got.origin, DVec3::ZERO);
    assert!((got.spacing - v.spacing).length() < 1e-6);
}

#[test]
fn nrrd_round_trips() {
    let dir = scratch("nrrd");
    let want = truth(rotation());
    let cases = [
        ("raw-f32.nrrd", "f32", LE, PLAIN, LPS, None),
        ("gzip-i16.nrrd", "i16", BE, ZIPPED, LPS, None),
        ("ras-u8.nrrd", "u8", LE, PLAIN, RAS, None),
        ("ras-gzip-f64.NRRD", "f64", LE, ZIPPED, RAS, None),
        ("raw-u16.nhdr", "u16", BE, PLAIN, LPS, Some("u16.raw")),
        ("gzip-i32.nhdr", "i32", LE, ZIPPED, RAS, Some("i32.raw.gz")),
        ("i8.nrrd", "i8", LE, PLAIN, LPS, None),
        ("u32.nrrd", "u32", LE, PLAIN, LPS, None),
        ("i64.nrrd", "i64", BE, PLAIN, LPS, None),
        ("u64.nhdr", "u64", LE, PLAIN, LPS, Some("u64.raw")),
    ];
    for (name, ty, big_endian, gzip, ras, data_file) in cases {
        let path = dir.join(name);
        write_nrrd(&path, &want, ty, big_endian, gzip, ras, data_file);
        let got = read_volume(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_same(&got, &want, ty, 1e-9, name);
    }
}

/// The older NRRD geometry: `spacings` and no directions, the grid's axes the LPS axes.
#[test]
fn nrrd_spacings_without_directions() {
    let path = scratch("nrrd-spacings").join("spacings.nrrd");
    let mut bytes = b"NRRD0001\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nspacings: 0.5 0.25 3\n\
        encoding: raw\n\n"
        .to_vec();
    bytes.extend(0..8u8);
    std::fs::write(&path, bytes).unwrap();
    let v = read_volume(&path).unwrap();
    assert_eq!(v.direction, DMat3::IDENTITY);
    assert_eq!(v.spacing, DVec3::new(0.5, 0.25, 3.0));
    assert_eq!(v.world(DVec3::ONE), DVec3::new(0.5, 0.25, 3.0));
    assert_eq!(v.get(1, 1, 1), Some(7.0));
}

/// `HeaderSize` skips into a separate data file, or (-1) takes its last bytes.
#[test]
fn metaimage_header_size() {
    let dir = scratch("mha-header-size");
    for (size, junk) in [("16", 16), ("-1", 5)] {
        let path = dir.join(format!("skip{size}.mhd"));
        let header = format!(
            "NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\nHeaderSize = {size}\n\
             ElementDataFile = skip{size}.raw\n"
        );
        std::fs::write(&path, header).unwrap();
        let mut data = vec![0xff; junk];
        data.extend(0..8u8);
        std::fs::write(dir.join(format!("skip{size}.raw")), data).unwrap();
        let v = read_volume(&path).unwrap();
        assert_eq!(
            v.data,
            (0..8u8).map(f32::from).collect::<Vec<_>>(),
            "HeaderSize {size}"
        );
    }
}

/// `line skip` and `byte skip` skip into a detached data file; `byte skip: -1` takes its last
/// bytes.
#[test]
fn nrrd_skips() {
    let dir = scratch("nrrd-skips");
    for (skips, prefix) in [
        ("line skip: 2\nbyte skip: 3\n", &b"one\ntwo\nabc"[..]),
        ("byte skip: -1\n", &b"anything at all"[..]),
    ] {
        let path = dir.join("skips.nhdr");
        let header = format!(
            "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n{skips}\
             data file: skips.raw\n"
        );
        std::fs::write(&path, header).unwrap();
        let mut data = prefix.to_vec();
        data.extend(0..8u8);
        std::fs::write(dir.join("skips.raw"), data).unwrap();
        let v = read_volume(&path).unwrap();
        assert_eq!(
            v.data,
            (0..8u8).map(f32::from).collect::<Vec<_>>(),
            "{skips}"
        );
    }
}

/// Reads `path` expecting an error whose message has the file's name and each of `parts`.
fn assert_error(path: &Path, parts: &[&str]) {
    let e = read_volume(path)
        .expect_err(&path.display().to_string())
        .to_string();
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(e.contains(&*name), "'{e}' does not name {name}");
    for part in parts {
        assert!(e.contains(part), "'{e}' does not say '{part}'");
    }
}

/// A MetaImage header with `lines` replacing (or, when absent, added to) the good ones.
fn metaimage_with(path: &Path, lines: &[(&str, &str)], data: &[u8]) {
    let mut fields = vec![
        ("ObjectType", "Image".to_string()),
        ("NDims", "3".into()),
        ("ElementSpacing", "1 1 1".into()),
        ("DimSize", "2 3 4".into()),
        ("ElementType", "MET_FLOAT".into()),
    ];
    for (key, value) in lines {
        match fields.iter_mut().find(|(k, _)| k == key) {
            Some(f) => f.1 = value.to_string(),
            None => fields.push((key, value.to_string())),
        }
    }
    let mut text: String = fields.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
    if !lines.iter().any(|(k, _)| *k == "ElementDataFile") {
        text += "ElementDataFile = LOCAL\n";
    }
    let mut bytes = text.into_bytes();
    bytes.extend(data);
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn metaimage_errors_say_what_is_wrong() {
    let dir = scratch("mha-errors");
    let full = vec![0u8; 2 * 3 * 4 * 4];
    let path = dir.join("truncated.mha");
    metaimage_with(&path, &[], &full[..50]);
    assert_error(
        &path,
        &["the data is 50 bytes but 2x3x4 float32 voxels need 96"],
    );

    let path = dir.join("type.mha");
    metaimage_with(&path, &[("ElementType", "MET_FOO")], &full);
    assert_error(&path, &["type.mha:5:", "unknown element type 'MET_FOO'"]);

    let path = dir.join("dimsize.mha");
    metaimage_with(&path, &[("DimSize", "2 3")], &full);
    assert_error(
        &path,
        &["dimsize.mha:4:", "DimSize has 2 numbers but NDims is 3"],
    );

    let path = dir.join("ndims.mha");
    metaimage_with(&path, &[("NDims", "2")], &full);
    assert_error(&path, &[":2:", "only 3-D"]);

    let path = dir.join("missing.mhd");
    metaimage_with(&path, &[("ElementDataFile", "missing.raw")], &[]);
    assert_error(
        &path,
        &["missing.mhd:6:", "cannot read data file", "missing.raw"],
    );

    let path = dir.join("notzlib.mha");
    metaimage_with(&path, &[("CompressedData", "True")], &full);
    assert_error(&path, &["cannot decompress"]);

    let path = dir.join("shortzlib.mha");
    metaimage_with(&path, &[("CompressedData", "True")], &zlib(&full[..40]));
    assert_error(&path, &["decompressed, the data is 40 bytes"]);

    let path = dir.join("nan.mha");
    metaimage_with(&path, &[("ElementSpacing", "1 NaN 1")], &full);
    assert_error(&path, &[":3:", "'NaN' is not a finite number"]);

    let path = dir.join("zero.mha");
    metaimage_with(&path, &[("ElementSpacing", "1 0 1")], &full);
    assert_error(&path, &[":3:", "ElementSpacing must be positive"]);

    // A side of 1e300 mm is finite, but its square overflows: it was once read as a
    // singular TransformMatrix.
    let path = dir.join("vast.mha");
    metaimage_with(&path, &[("ElementSpacing", "1 1e300 1")], &full);
    assert_error(
        &path,
        &[":3:", "ElementSpacing must be positive and at most 1e6 mm"],
    );

    let path = dir.join("singular.mha");
    metaimage_with(&path, &[("TransformMatrix", "1 0 0 0 1 0 1 1 0")], &full);
    assert_error(&path, &["TransformMatrix", "singular"]);

    let path = dir.join("huge.mha");
    metaimage_with(
        &path,
        &[("DimSize", "4294967295 4294967295 4294967295")],
        &full,
    );
    assert_error(&path, &["more than 2^31 voxels"]);

    let path = dir.join("channels.mha");
    metaimage_with(&path, &[("ElementNumberOfChannels", "3")], &full);
    assert_error(&path, &["only one channel"]);

    let path = dir.join("noend.mha");
    std::fs::write(&path, "NDims = 3\nDimSize = 1 1 1\n").unwrap();
    assert_error(&path, &["no ElementDataFile"]);
}

#[test]
fn nifti_errors_say_what_is_wrong() {
    let dir = scratch("nii-errors");
    let v = truth(rotation());
    let good = dir.join("good.nii");
    write_nifti(&good, &v, "f32", LE, SFORM, PLAIN);
    let bytes = std::fs::read(&good).unwrap();

    let path = dir.join("truncated.nii");
    std::fs::write(&path, &bytes[..bytes.len() - 7]).unwrap();
    assert_error(
        &path,
        &["the data is 233 bytes but 5x4x3 float32 voxels need 240"],
    );

    let path = dir.join("short.nii");
    std::fs::write(&path, &bytes[..100]).unwrap();
    assert_error(&path, &["shorter than a NIfTI-1 header"]);

    let path = dir.join("notgzip.nii.gz");
    std::fs::write(&path, &bytes).unwrap();
    assert_error(&path, &["cannot decompress"]);

    let path = dir.join("complex.nii");
    let mut complex = bytes.clone();
    complex[70..72].copy_from_slice(&32i16.to_le_bytes());
    std::fs::write(&path, complex).unwrap();
    assert_error(&path, &["datatype 32 is complex"]);

    let path = dir.join("series.nii");
    let mut series = bytes.clone();
    series[40..42].copy_from_slice(&4i16.to_le_bytes());
    series[48..50].copy_from_slice(&7i16.to_le_bytes());
    std::fs::write(&path, series).unwrap();
    assert_error(&path, &["dim[4] is 7", "only one 3-D volume"]);

    let path = dir.join("singular.nii");
    let mut singular = bytes.clone();
    singular[280..328].fill(0);
    std::fs::write(&path, singular).unwrap();
    assert_error(&path, &["sform: axis 0 has zero length"]);
}

#[test]
fn nrrd_errors_say_what_is_wrong() {
    let dir = scratch("nrrd-errors");
    let header = |fields: &str| {
        format!("NRRD0004\ntype: float\ndimension: 3\nendian: little\n{fields}\n").into_bytes()
    };
    let write = |name: &str, fields: &str, data: &[u8]| {
        let path = dir.join(name);
        let mut bytes = header(fields);
        bytes.extend(data);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let full = vec![0u8; 2 * 3 * 4 * 4];
    let good = "sizes: 2 3 4\nencoding: raw\n";
    assert_error(
        &write("truncated.nrrd", good, &full[..10]),
        &["the data is 10 bytes but 2x3x4 float32 voxels need 96"],
    );
    assert_error(
        &write("sizes.nrrd", "sizes: 2 3\nencoding: raw\n", &full),
        &["sizes.nrrd:5:", "has 2 numbers but dimension is 3"],
    );
    let path = written(
        &dir.join("type.nrrd"),
        b"NRRD0004\ntype: quaternion\ndimension: 3\nsizes: 2 3 4\nencoding: raw\n\n",
    );
    assert_error(&path, &["type.nrrd:2:", "unknown type 'quaternion'"]);
    assert_error(
        &write("notgzip.nrrd", "sizes: 2 3 4\nencoding: gzip\n", &full),
        &["cannot decompress"],
    );
    assert_error(
        &write("missing.nhdr", &format!("{good}data file: gone.raw\n"), &[]),
        &["missing.nhdr:7:", "cannot read data file", "gone.raw"],
    );
    assert_error(
        &write(
            "none.nrrd",
            &format!("{good}space directions: none (1,0,0) (0,1,0)\n"),
            &full,
        ),
        &["'none'"],
    );
    assert_error(
        &write(
            "zero.nrrd",
            &format!("{good}space directions: (1,0,0) (0,0,0) (0,0,1)\n"),
            &full,
        ),
        &["zero.nrrd:7:", "space directions: axis 1 has zero length"],
    );
    assert_error(
        &write(
            "vast.nrrd",
            &format!("{good}space directions: (1,0,0) (0,1e300,0) (0,0,1)\n"),
            &full,
        ),
        &[
            "vast.nrrd:7:",
            "axis 1's voxel side is 1e300 mm, more than 1e6 mm",
        ],
    );
    assert_error(
        &write(
            "nan.nrrd",
            &format!("{good}space origin: (1,nan,0)\n"),
            &full,
        ),
        &["'nan' is not a finite number"],
    );
    assert_error(
        &write("ascii.nrrd", "sizes: 2 3 4\nencoding: ascii\n", &full),
        &["only raw and gzip"],
    );
    assert_error(
        &written(&dir.join("nothing.nrrd"), b"P6 garbage"),
        &["not a NRRD file"],
    );
}

/// `path`, holding `bytes`.
fn written(path: &Path, bytes: &[u8]) -> PathBuf {
    std::fs::write(path, bytes).unwrap();
    path.to_path_buf()
}

#[test]
fn empty_files_and_unknown_extensions() {
    let dir = scratch("empty");
    for name in [
        "empty.mha",
        "empty.mhd",
        "empty.nii",
        "empty.nii.gz",
        "empty.nrrd",
        "empty.nhdr",
    ] {
        assert_error(&written(&dir.join(name), b""), &["the file is empty"]);
    }
    assert_error(
        &written(&dir.join("volume.vtk"), b"x"),
        &["unknown volume format"],
    );
    assert_error(&dir.join("absent.mha"), &["No such file"]);
}

/// Garbage, and every cut and many corruptions of good files: errors or volumes, no panic.
#[test]
fn bad_bytes_never_panic() {
    let dir = scratch("garbage");
    let v = truth(rotation());
    let mut next = common::xorshift(0x2545_f491_4f6c_dd1du64);
    let good = |name: &str, write: &dyn Fn(&Path)| {
        let path = dir.join(name);
        write(&path);
        (name.to_string(), std::fs::read(&path).unwrap())
    };
    let sources = [
        good("a.mha", &|p| {
            write_metaimage(p, &v, "i16", LE, ZIPPED, None)
        }),
        good("b.nii", &|p| write_nifti(p, &v, "f32", BE, QFORM, PLAIN)),
        good("c.nii.gz", &|p| write_nifti(p, &v, "u8", LE, SFORM, ZIPPED)),
        good("d.nrrd", &|p| {
            write_nrrd(p, &v, "f64", LE, ZIPPED, RAS, None)
        }),
    ];
    // Each try is a new file: rewriting one in place is slow on some file systems.
    let mut tries = 0;
    let mut read = |name: &str, bytes: &[u8]| {
        tries += 1;
        let path = written(&dir.join(format!("bad-{tries}-{name}")), bytes);
        let read = read_volume(&path);
        std::fs::remove_file(&path).unwrap();
        read
    };
    for (name, good) in &sources {
        for cut in (0..good.len()).step_by(3) {
            let _ = read(name, &good[..cut]);
        }
        for _ in 0..300 {
            let mut bad = good.clone();
            for _ in 0..1 + next() % 4 {
                let at = (next() % bad.len() as u64) as usize;
                bad[at] = next() as u8;
            }
            let _ = read(name, &bad);
        }
        let garbage: Vec<u8> = (0..2000).map(|_| next() as u8).collect();
        assert!(
            read(name, &garbage).is_err(),
            "{name}: garbage read as a volume"
        );
    }
}

#[test]
fn every_written_format_reads_back_as_it_was() {
    use angioscope::io::volume::write_volume;
    let dir = scratch("written");
    for direction in [
        DMat3::IDENTITY,
        DMat3::from_diagonal(DVec3::new(-1.0, -1.0, 1.0)),
        rotation(),
    ] {
        let want = truth(direction);
        for name in ["v.mha", "v.nrrd", "v.nii", "v.nii.gz", "V.NII.GZ"] {
            let path = dir.join(name);
            write_volume(&want, &path).unwrap();
            let got = read_volume(&path).unwrap();
            // NIfTI's sform is float32: about 7 digits of the origin's 33 mm.
            let tol = if name.to_lowercase().contains("nii") {
                1e-5
            } else {
                1e-9
            };
            assert_same(&got, &want, "f32", tol, name);
            std::fs::remove_file(&path).unwrap();
        }
    }
    let mut empty = truth(DMat3::IDENTITY);
    empty.dims = [0, 4, 3];
    for name in ["bad.nrrd", "bad.nii.gz"] {
        let path = dir.join(name);
        let e = write_volume(&empty, &path).unwrap_err().to_string();
        assert!(
            e.contains("cannot write") && e.contains("empty axis"),
            "{e}"
        );
        assert!(!path.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

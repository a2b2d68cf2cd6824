//! NIfTI-1, single file (`n+1`): `.nii`, or `.nii.gz` gzip-compressed as a whole. Either
//! byte order, told by `sizeof_hdr` (348, or 348 byte-swapped).
//!
//! Geometry: the index-to-world map is the sform when `sform_code` > 0, else the qform when
//! `qform_code` > 0 (quaternion b, c, d with a = sqrt(1 - b² - c² - d²), the k axis flipped
//! when `pixdim[0]` < 0, `pixdim[1..=3]` the spacing), else `pixdim[1..=3]` scaling alone.
//! That map is into NIfTI's RAS world; the volume is brought to LPS by negating its x and y
//! rows (LPS = diag(-1, -1, 1) RAS), as ITK does. Values are `scl_slope` v + `scl_inter` when
//! `scl_slope` is finite and non-zero. One volume is read: a fourth or higher axis must
//! have size 1.

use std::path::Path;

use flate2::read::MultiGzDecoder;
use glam::{DMat3, DQuat, DVec3};

use super::{
    RAS_TO_LPS, ScalarType, Volume, VolumeError, axes_geometry, check_stream_end, check_writable,
    decode_voxels, decompress, gzip, little_endian, read_file, voxel_count,
};

/// The size of a NIfTI-1 header.
const HEADER: usize = 348;

/// The fields of a NIfTI-1 header that place and decode the voxels.
struct Header {
    big_endian: bool,
    dims: [usize; 3],
    ty: ScalarType,
    pixdim: [f32; 8],
    vox_offset: usize,
    scl_slope: f32,
    scl_inter: f32,
    qform_code: i16,
    sform_code: i16,
    quatern: [f32; 3],
    qoffset: [f32; 3],
    srow: [[f32; 4]; 3],
}

/// Reads the NIfTI-1 file (`.nii` or `.nii.gz`) at `path`.
pub fn read(path: &Path) -> Result<Volume, VolumeError> {
    let file = read_file(path)?;
    let err = |m: String| VolumeError::invalid(path, m);
    let gzipped = path
        .file_name()
        .is_some_and(|n| n.to_string_lossy().to_ascii_lowercase().ends_with(".gz"));
    let (header, bytes) = if gzipped {
        let mut decoder = MultiGzDecoder::new(&file[..]);
        let mut bytes = decompress(&mut decoder, HEADER, file.len()).map_err(err)?;
        let header = header(&bytes).map_err(err)?;
        let end = header.vox_offset + header.dims.iter().product::<usize>() * header.ty.size();
        bytes.extend(decompress(&mut decoder, end - HEADER, file.len()).map_err(err)?);
        check_stream_end(&mut decoder).map_err(err)?;
        (header, bytes)
    } else {
        (header(&file).map_err(err)?, file)
    };
    let values = bytes.get(header.vox_offset..).unwrap_or_default();
    let mut data = decode_voxels(values, header.dims, header.ty, header.big_endian).map_err(err)?;
    let (slope, inter) = (header.scl_slope, header.scl_inter);
    if slope.is_finite() && slope != 0.0 {
        let inter = if inter.is_finite() { inter } else { 0.0 };
        for v in &mut data {
            *v = (f64::from(*v) * f64::from(slope) + f64::from(inter)) as f32;
        }
    }
    let (transform, axes, origin) = ras_affine(&header).map_err(err)?;
    if !origin.is_finite() {
        return Err(err(format!("{transform}: the origin is not finite")));
    }
    let (spacing, direction) =
        axes_geometry(RAS_TO_LPS * axes).map_err(|m| err(format!("{transform}: {m}")))?;
    Ok(Volume {
        dims: header.dims,
        spacing,
        origin: RAS_TO_LPS * origin,
        direction,
        data,
    })
}

/// The header in the first [`HEADER`] bytes of `bytes`.
fn header(bytes: &[u8]) -> Result<Header, String> {
    if bytes.len() < HEADER {
        return Err(format!(
            "only {} bytes, shorter than a NIfTI-1 header ({HEADER} bytes)",
            bytes.len()
        ));
    }
    let word = |at: usize| [bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]];
    let big_endian = match (i32::from_le_bytes(word(0)), i32::from_be_bytes(word(0))) {
        (348, _) => false,
        (_, 348) => true,
        (540, _) | (_, 540) => return Err("a NIfTI-2 file; only NIfTI-1 is read".into()),
        (n, _) => return Err(format!("not NIfTI-1: sizeof_hdr is {n}, not 348")),
    };
    let i16_at = |at: usize| {
        let b = [bytes[at], bytes[at + 1]];
        if big_endian {
            i16::from_be_bytes(b)
        } else {
            i16::from_le_bytes(b)
        }
    };
    let f32_at = |at: usize| {
        if big_endian {
            f32::from_be_bytes(word(at))
        } else {
            f32::from_le_bytes(word(at))
        }
    };
    match &bytes[344..348] {
        b"n+1\0" => {}
        b"ni1\0" => {
            return Err(
                "a two-file NIfTI-1 header (.hdr/.img); only single .nii files are read".into(),
            );
        }
        _ => return Err("not NIfTI-1: no 'n+1' magic".into()),
    }
    let dim: [i16; 8] = std::array::from_fn(|n| i16_at(40 + 2 * n));
    let ndim = dim[0];
    if !(1..=7).contains(&ndim) {
        return Err(format!("dim[0] is {ndim}; it must be 1 to 7"));
    }
    if ndim < 3 {
        return Err(format!("a {ndim}-D image; only 3-D volumes are read"));
    }
    if let Some(n) = (4..=ndim as usize).find(|&n| dim[n] != 1) {
        return Err(format!(
            "dim[{n}] is {}; only one 3-D volume is read (every axis past the third must have size 1)",
            dim[n]
        ));
    }
    let mut dims = [0u64; 3];
    for (d, &n) in dims.iter_mut().zip(&dim[1..4]) {
        *d = u64::try_from(n)
            .map_err(|_| format!("dim[1..=3] is {:?}; sizes must be positive", &dim[1..4]))?;
    }
    voxel_count(dims)?;
    let datatype = i16_at(70);
    let ty = match datatype {
        2 => ScalarType::U8,
        4 => ScalarType::I16,
        8 => ScalarType::I32,
        16 => ScalarType::F32,
        64 => ScalarType::F64,
        256 => ScalarType::I8,
        512 => ScalarType::U16,
        768 => ScalarType::U32,
        1024 => ScalarType::I64,
        1280 => ScalarType::U64,
        32 | 1792 | 2048 => {
            return Err(format!(
                "datatype {datatype} is complex; only real scalars are read"
            ));
        }
        128 | 2304 => return Err(format!("datatype {datatype} is RGB; only scalars are read")),
        1536 => return Err("datatype 1536 (float128) is not read".into()),
        _ => return Err(format!("unknown datatype {datatype}")),
    };
    let vox_offset = f32_at(108);
    if !(vox_offset.is_finite() && vox_offset >= HEADER as f32 && vox_offset < 1e12) {
        return Err(format!(
            "vox_offset is {vox_offset}; it must be at least {HEADER}"
        ));
    }
    Ok(Header {
        big_endian,
        dims: dims.map(|d| d as usize),
        ty,
        pixdim: std::array::from_fn(|n| f32_at(76 + 4 * n)),
        vox_offset: vox_offset as usize,
        scl_slope: f32_at(112),
        scl_inter: f32_at(116),
        qform_code: i16_at(252),
        sform_code: i16_at(254),
        quatern: std::array::from_fn(|n| f32_at(256 + 4 * n)),
        qoffset: std::array::from_fn(|n| f32_at(268 + 4 * n)),
        srow: std::array::from_fn(|r| std::array::from_fn(|c| f32_at(280 + 16 * r + 4 * c))),
    })
}

/// The index-to-world (RAS) map: the transform it comes from ("sform", "qform" or "pixdim"),
/// its axes (column c the world step along axis c) and the world position of voxel (0, 0, 0).
fn ras_affine(h: &Header) -> Result<(&'static str, DMat3, DVec3), String> {
    if h.sform_code > 0 {
        let s = h.srow.map(|row| row.map(f64::from));
        let axes = DMat3::from_cols(
            DVec3::new(s[0][0], s[1][0], s[2][0]),
            DVec3::new(s[0][1], s[1][1], s[2][1]),
            DVec3::new(s[0][2], s[1][2], s[2][2]),
        );
        return Ok(("sform", axes, DVec3::new(s[0][3], s[1][3], s[2][3])));
    }
    let pixdim = DVec3::new(
        f64::from(h.pixdim[1]),
        f64::from(h.pixdim[2]),
        f64::from(h.pixdim[3]),
    );
    if !(pixdim.is_finite() && pixdim.cmpgt(DVec3::ZERO).all()) {
        return Err(format!(
            "pixdim[1..=3] is {} {} {}; spacing must be positive",
            pixdim.x, pixdim.y, pixdim.z
        ));
    }
    if h.qform_code <= 0 {
        return Ok(("pixdim", DMat3::from_diagonal(pixdim), DVec3::ZERO));
    }
    let [b, c, d] = h.quatern.map(f64::from);
    if !(b.is_finite() && c.is_finite() && d.is_finite()) {
        return Err("the qform quaternion is not finite".into());
    }
    let rest = 1.0 - (b * b + c * c + d * d);
    let rotation = if rest < 1e-7 {
        let n = (b * b + c * c + d * d).sqrt();
        DQuat::from_xyzw(b / n, c / n, d / n, 0.0)
    } else {
        DQuat::from_xyzw(b, c, d, rest.sqrt())
    };
    let qfac = if h.pixdim[0] < 0.0 { -1.0 } else { 1.0 };
    let axes =
        DMat3::from_quat(rotation) * DMat3::from_diagonal(pixdim * DVec3::new(1.0, 1.0, qfac));
    let origin = DVec3::from_array(h.qoffset.map(f64::from));
    Ok(("qform", axes, origin))
}

/// Writes `volume` to `path` as a single-file NIfTI-1 of float32 (`.nii`, or gzip-compressed as
/// a whole for `.nii.gz`), atomically: its geometry as the sform (code 1, scanner), the LPS map
/// brought to NIfTI's RAS by negating its x and y rows, mm units, no scaling. The sform's
/// float32 keeps about 7 digits of the origin. Refused before anything is written as
/// [`super::write_metaimage`] refuses, and where a size exceeds NIfTI-1's 32,767.
pub fn write_nifti(volume: &Volume, path: &Path) -> Result<(), VolumeError> {
    check_writable(volume, path)?;
    if let Some(&d) = volume.dims.iter().find(|&&d| d > i16::MAX as usize) {
        return Err(VolumeError::invalid(
            path,
            format!("cannot write: NIfTI-1 holds at most 32767 voxels an axis, not {d}"),
        ));
    }
    let io = |cause| VolumeError::Io {
        path: path.to_path_buf(),
        action: "write",
        cause,
    };
    const VOX_OFFSET: usize = HEADER + 4;
    let mut header = vec![0u8; VOX_OFFSET];
    let mut put = |at: usize, bytes: &[u8]| header[at..at + bytes.len()].copy_from_slice(bytes);
    put(0, &(HEADER as i32).to_le_bytes());
    let dims = [
        3,
        volume.dims[0],
        volume.dims[1],
        volume.dims[2],
        1,
        1,
        1,
        1,
    ];
    for (n, d) in dims.iter().enumerate() {
        put(40 + 2 * n, &(*d as i16).to_le_bytes());
    }
    put(70, &16i16.to_le_bytes());
    put(72, &32i16.to_le_bytes());
    let pixdim = [1.0, volume.spacing.x, volume.spacing.y, volume.spacing.z];
    for (n, p) in pixdim.iter().enumerate() {
        put(76 + 4 * n, &(*p as f32).to_le_bytes());
    }
    put(108, &(VOX_OFFSET as f32).to_le_bytes());
    put(123, &[2]);
    put(254, &1i16.to_le_bytes());
    let axes = RAS_TO_LPS * volume.direction * DMat3::from_diagonal(volume.spacing);
    let origin = RAS_TO_LPS * volume.origin;
    for r in 0..3 {
        let row = [axes.col(0)[r], axes.col(1)[r], axes.col(2)[r], origin[r]];
        for (c, v) in row.iter().enumerate() {
            put(280 + 16 * r + 4 * c, &(*v as f32).to_le_bytes());
        }
    }
    put(344, b"n+1\0");
    header.extend(little_endian(volume));
    let gzipped = path.to_string_lossy().to_ascii_lowercase().ends_with(".gz");
    let bytes = if gzipped {
        gzip(&header).map_err(io)?
    } else {
        header
    };
    crate::io::files::write_atomically(path, &bytes).map_err(io)
}

//! Parsers of command-line values, for every subcommand: each says in its error what it
//! expected.

use angioscope::render::Camera;
use glam::DVec3;

/// `--series UID`, for the commands that read an image.
#[derive(clap::Args)]
pub struct SeriesArg {
    /// Of a DICOM directory holding several series, the one to read (its
    /// SeriesInstanceUID; without it such a directory is refused with the list of its series).
    #[arg(long, value_name = "UID")]
    pub series: Option<String>,
}

/// `X,Y,Z`, three finite numbers.
pub fn parse_point(text: &str) -> Result<DVec3, String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("'{x}': {e}")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Ok(DVec3::new(x, y, z)),
        [_, _, _] => Err(format!(
            "'{text}' is not a point X,Y,Z (not a finite point: NaN or infinite)"
        )),
        _ => Err(format!(
            "'{text}' is not a point X,Y,Z ({} coordinates, not 3)",
            v.len()
        )),
    }
}

/// `X0,Y0,Z0:X1,Y1,Z1`, a box by two corners (in either order).
pub fn parse_box(text: &str) -> Result<(DVec3, DVec3), String> {
    let Some((a, b)) = text.split_once(':') else {
        return Err(format!("'{text}' is not a box X0,Y0,Z0:X1,Y1,Z1"));
    };
    let (a, b) = (parse_point(a)?, parse_point(b)?);
    Ok((a.min(b), a.max(b)))
}

/// `X,Y,Z:LX,LY,LZ` into a camera.
pub fn parse_camera(text: &str) -> Result<Camera, String> {
    let (position, look_at) = text
        .split_once(':')
        .ok_or("expected X,Y,Z:LX,LY,LZ (position, then the point looked at)")?;
    let camera = Camera::new(parse_point(position)?, parse_point(look_at)?);
    if camera.basis().is_none() {
        return Err("the position and the look-at point coincide".into());
    }
    Ok(camera)
}

/// `WxH` into (width, height), each 1..=8192.
pub fn parse_size(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or("expected WxH, e.g. 640x360")?;
    let parse = |s: &str| -> Result<u32, String> {
        let v: u32 = s.trim().parse().map_err(|e| format!("'{s}': {e}"))?;
        if (1..=8192).contains(&v) {
            Ok(v)
        } else {
            Err(format!("{v} pixels is outside 1..=8192"))
        }
    };
    Ok((parse(w)?, parse(h)?))
}

/// `AZ,EL`, degrees, the elevation clamped to 89 either way.
pub fn parse_orbit(text: &str) -> Result<(f64, f64), String> {
    let (a, e) = text.split_once(',').ok_or("expected AZ,EL in degrees")?;
    let parse = |s: &str| -> Result<f64, String> {
        let v: f64 = s.trim().parse().map_err(|e| format!("'{s}': {e}"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("'{s}' is not finite"))
        }
    };
    Ok((parse(a)?, parse(e)?.clamp(-89.0, 89.0)))
}

/// `NXxNYxNZ`, three positive voxel counts.
pub fn parse_dims(text: &str) -> Result<[usize; 3], String> {
    let counts = text
        .split(['x', 'X'])
        .map(|n| n.trim().parse::<usize>().ok().filter(|&n| n > 0))
        .collect::<Option<Vec<usize>>>();
    match counts.as_deref() {
        Some(&[nx, ny, nz]) => Ok([nx, ny, nz]),
        _ => Err(format!(
            "'{text}' is not NXxNYxNZ (three positive counts, e.g. 512x512x200)"
        )),
    }
}

/// `LO,HI`, two numbers.
pub fn parse_range(text: &str) -> Result<[f64; 2], String> {
    let numbers = text
        .split(',')
        .map(|n| n.trim().parse::<f64>().ok())
        .collect::<Option<Vec<f64>>>();
    match numbers.as_deref() {
        Some(&[lo, hi]) => Ok([lo, hi]),
        _ => Err(format!("'{text}' is not LO,HI (two numbers, e.g. 0.5,1.5)")),
    }
}

//! Parsers of command-line values shared by the subcommands.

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
        _ => Err(format!("'{text}' is not a point X,Y,Z")),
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

//! Seed points from files: 3D Slicer's markups (`.mrk.json`, where users already click seeds)
//! and plain CSV tables. Every point comes back in world mm in LPS, the frame of MetaImage,
//! NRRD and this project's scenes.

use std::path::Path;

use glam::DVec3;

/// Why a seeds file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SeedsError {
    #[error("{file}: cannot read: {source}")]
    Read {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: {what}")]
    Format { file: String, what: String },
    #[error("{file}: holds no point")]
    Empty { file: String },
}

/// The points of a `.mrk.json` markups file or a `.csv` table (by extension).
pub fn read_seeds(path: &Path) -> Result<Vec<DVec3>, SeedsError> {
    Ok(read_labelled_points(path)?
        .into_iter()
        .map(|(p, _)| p)
        .collect())
}

/// The points of a `.mrk.json` markups file (each control point's `label`) or a `.csv` table
/// (`x,y,z,label`, the label optional), with their labels ("" where none is given).
pub fn read_labelled_points(path: &Path) -> Result<Vec<(DVec3, String)>, SeedsError> {
    let file = path.display().to_string();
    let text = crate::io::files::read_text(path, 1).map_err(|source| SeedsError::Read {
        file: file.clone(),
        source,
    })?;
    let name = path.to_string_lossy().to_lowercase();
    let points = if name.ends_with(".json") {
        markups(&text)
    } else {
        csv_points(&text)
    }
    .map_err(|what| SeedsError::Format {
        file: file.clone(),
        what,
    })?;
    if points.is_empty() {
        return Err(SeedsError::Empty { file });
    }
    Ok(points)
}

/// The control points of every markup in a Slicer markups JSON file, brought to LPS from its
/// `coordinateSystem` (RAS, the default of Slicer's older files, or LPS), with their labels.
pub fn markups(text: &str) -> Result<Vec<(DVec3, String)>, String> {
    let json: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("not JSON: {e}"))?;
    let list = json
        .get("markups")
        .and_then(|m| m.as_array())
        .ok_or("no \"markups\" list: not a Slicer markups file")?;
    let mut points = Vec::new();
    for (m, markup) in list.iter().enumerate() {
        let system = markup
            .get("coordinateSystem")
            .and_then(|s| s.as_str())
            .unwrap_or("RAS");
        let flip = match system {
            "LPS" => DVec3::ONE,
            "RAS" => DVec3::new(-1.0, -1.0, 1.0),
            other => {
                return Err(format!(
                    "markup {m}: coordinate system {other:?} (expected \"LPS\" or \"RAS\")"
                ));
            }
        };
        if let Some(units) = markup.get("coordinateUnits").and_then(|u| u.as_str())
            && units != "mm"
        {
            return Err(format!("markup {m}: units {units:?} (expected \"mm\")"));
        }
        let controls = markup
            .get("controlPoints")
            .and_then(|c| c.as_array())
            .ok_or_else(|| format!("markup {m}: no \"controlPoints\" list"))?;
        for (c, control) in controls.iter().enumerate() {
            let position = control
                .get("position")
                .and_then(|p| p.as_array())
                .and_then(|p| {
                    let v: Option<Vec<f64>> = p.iter().map(|x| x.as_f64()).collect();
                    v
                })
                .filter(|p| p.len() == 3 && p.iter().all(|x| x.is_finite()))
                .ok_or_else(|| {
                    format!("markup {m}, control point {c}: no \"position\" of three numbers")
                })?;
            let label = control.get("label").and_then(|l| l.as_str()).unwrap_or("");
            points.push((
                DVec3::new(position[0], position[1], position[2]) * flip,
                label.trim().to_string(),
            ));
        }
    }
    Ok(points)
}

/// Points from a CSV table: one `x,y,z` (LPS, mm) a line, with an optional fourth column, the
/// point's label; a first line that is not numbers is a header and skipped, blank lines and
/// `#` comments too.
pub fn csv_points(text: &str) -> Result<Vec<(DVec3, String)>, String> {
    let mut points = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let columns: Vec<&str> = line.splitn(4, ',').collect();
        let values: Result<Vec<f64>, _> = columns
            .iter()
            .take(3)
            .map(|x| x.trim().parse::<f64>())
            .collect();
        match values {
            Ok(v) if v.len() == 3 && v.iter().all(|x| x.is_finite()) => {
                let label = columns.get(3).map_or("", |l| l.trim().trim_matches('"'));
                points.push((DVec3::new(v[0], v[1], v[2]), label.to_string()));
            }
            Err(_) if points.is_empty() && n == 0 => {}
            _ => return Err(format!("line {}: {line:?} is not x,y,z[,label]", n + 1)),
        }
    }
    Ok(points)
}

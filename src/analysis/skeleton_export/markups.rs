//! Branch centrelines as 3D Slicer markups JSON (schema v1.0.3): one `Curve` per branch, its
//! samples as control points in the stated `coordinateSystem` (`LPS` or `RAS`), millimetres,
//! and the cross-section measures as static measurements with one value per control point
//! (`controlPointValues`), as SlicerVMTK's centreline curves carry their `Radius`: `Area`
//! (mm2), `CEDiameter` (mm) and `Radius` (mm, the circle-equivalent radius, see [`super`]).
//! A control point's `description` gives its s and whether its section is valid, a junction
//! or why it was not measured; the values there are 0 ([`super`]), never NaN, which JSON
//! cannot hold. Slicer's Markups module loads the file (drag and drop, or Add Data) and shows
//! the measurements in its control-point table.

use serde_json::{Value, json};

use super::{BranchSkeleton, SkeletonPoint};
use crate::io::coordinates::CoordinateSystem;

/// The schema Slicer's markups files name.
pub const MARKUPS_SCHEMA: &str = "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#";

/// The markups document of `branches` (positions in the frame `space`).
pub fn skeleton_markups(branches: &[BranchSkeleton], space: CoordinateSystem) -> Value {
    let curves: Vec<Value> = branches.iter().map(|b| curve(b, space)).collect();
    json!({ "@schema": MARKUPS_SCHEMA, "markups": curves })
}

/// The markups document as pretty-printed JSON text, ending in a newline.
pub fn skeleton_markups_text(branches: &[BranchSkeleton], space: CoordinateSystem) -> String {
    // Serialising a `Value` with string keys cannot fail; the empty object is never written.
    let mut text = serde_json::to_string_pretty(&skeleton_markups(branches, space))
        .unwrap_or_else(|_| String::from("{}"));
    text.push('\n');
    text
}

fn curve(branch: &BranchSkeleton, space: CoordinateSystem) -> Value {
    let name = if branch.name.is_empty() {
        format!("branch {}", branch.branch)
    } else {
        branch.name.clone()
    };
    let controls: Vec<Value> = branch
        .points
        .iter()
        .enumerate()
        .map(|(k, p)| {
            json!({
                "id": (k + 1).to_string(),
                "label": format!("{name}-{}", k + 1),
                "description": description(p),
                "position": space.point_from_lps(p.point).to_array(),
                "positionStatus": "defined",
            })
        })
        .collect();
    let values = |value: fn(&SkeletonPoint) -> f64| -> Vec<f64> {
        branch.points.iter().map(value).collect()
    };
    json!({
        "type": "Curve",
        "coordinateSystem": space.name(),
        "coordinateUnits": "mm",
        "name": name,
        "description": format!("angioscope: branch {} centreline", branch.branch),
        "locked": true,
        "fixedNumberOfControlPoints": false,
        "labelFormat": "%N-%d",
        "lastUsedControlPointNumber": branch.points.len(),
        "controlPoints": controls,
        "measurements": [
            measurement("Area", "mm2", "cross-section area", values(|p| p.area)),
            measurement(
                "CEDiameter",
                "mm",
                "circle-equivalent diameter 2 sqrt(A / pi)",
                values(|p| p.ce_diameter),
            ),
            measurement(
                "Radius",
                "mm",
                "circle-equivalent radius sqrt(A / pi)",
                values(|p| p.radius),
            ),
        ],
    })
}

fn measurement(name: &str, units: &str, description: &str, values: Vec<f64>) -> Value {
    json!({
        "name": name,
        "enabled": true,
        "units": units,
        "description": description,
        "printFormat": "%5.3f %s",
        "controlPointValues": values,
    })
}

/// `s = 12.5 mm; valid` (or `junction`, or why the section was not measured).
fn description(p: &SkeletonPoint) -> String {
    let state = if !p.valid {
        p.status.to_string()
    } else if p.junction {
        "junction".to_string()
    } else {
        "valid".to_string()
    };
    format!("s = {} mm; {state}", p.s)
}

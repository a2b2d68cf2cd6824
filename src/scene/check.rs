//! The checks a reader makes on a deserialised scene (`docs/scene-format.md`, "Checks a reader
//! makes"), in this order: format; finite numbers everywhere; field parameters; at least one
//! branch; every branch's parent and centreline; then every branch's sections. The first
//! failure is the error.
//! Comparisons after the finiteness check may assume finite inputs (a length that overflows to
//! infinity still fails its check).
//!
//! Decisions where the format leaves room:
//! - centreline: at least 2 points and no two *consecutive* points equal (exactly), since the
//!   interpolating spline needs distinct consecutive knots; this implies >= 2 distinct points.
//! - sections: `s` strictly increasing, since the sections are knots of a spline in `s`.
//! - every branch has at least one section (a branch without one has no field).
//! - a polygon's simplicity and orientation are judged with f64 predicates, exactly as written.
//! - a clockwise polygon is reversed in place (vertex order reversed) with a warning.

use glam::{DVec2, DVec3};

use super::error::Place;
use super::types::{Branch, Scene, Section};
use crate::geometry::polygon::{SimplicityDefect, signed_area, simplicity_defect};

/// The one format version this reader understands.
pub const SUPPORTED_FORMAT: u32 = 1;
/// The largest size of any number in a scene, mm (a kilometre): coordinates, arc lengths,
/// smoothing, extents. Far beyond any vessel, and far enough from f64's range that the field's
/// sums of squares and support boxes stay finite and exact to well under a micrometre.
pub const MAX_LENGTH: f64 = 1e6;
/// The smallest length that carries meaning, mm (a nanometre): consecutive centreline points,
/// smoothing and falloff may not be closer or smaller, since the spline's and the kernel's
/// divisions by them would overflow.
pub const MIN_LENGTH: f64 = 1e-6;
/// Allowed deviation of `|tangent|` and `|normal|` from 1.
pub const UNIT_TOLERANCE: f64 = 1e-3;
/// Largest allowed `|tangent . normal|`.
pub const ORTHOGONALITY_TOLERANCE: f64 = 1e-3;

/// One error or warning: what it is about, where in the text (a path for
/// [`super::locate::ValuePositions::locate`]), and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    pub path: String,
    pub place: Place,
    pub problem: String,
}

/// Checks `scene`, reversing clockwise polygons. Returns the warnings, or the first error.
pub fn check(scene: &mut Scene) -> Result<Vec<Finding>, Finding> {
    check_format(scene.format)?;
    check_finite(scene)?;
    check_field(scene)?;
    if scene.branches.is_empty() {
        return Err(Finding {
            path: "branches".into(),
            place: Place::Scene,
            problem: "has no branches; a scene needs at least 1".into(),
        });
    }
    for index in 0..scene.branches.len() {
        check_parent(&scene.branches, index)?;
        check_centerline(&scene.branches[index], index)?;
    }
    let mut warnings = Vec::new();
    for (index, branch) in scene.branches.iter_mut().enumerate() {
        check_sections(branch, index, &mut warnings)?;
    }
    Ok(warnings)
}

/// Rejects any format but [`SUPPORTED_FORMAT`].
pub fn check_format(format: u32) -> Result<(), Finding> {
    if format == SUPPORTED_FORMAT {
        return Ok(());
    }
    Err(Finding {
        path: "format".into(),
        place: Place::Scene,
        problem: format!(
            "format {format} is not supported; this reader supports format {SUPPORTED_FORMAT}"
        ),
    })
}

fn branch_place(branch: &Branch, index: usize) -> Place {
    Place::Branch {
        index,
        name: branch.name.clone(),
    }
}

fn section_place(branch: &Branch, branch_index: usize, section: &Section, index: usize) -> Place {
    Place::Section {
        branch: branch_index,
        branch_name: branch.name.clone(),
        index,
        s: section.s,
    }
}

/// Every f64 of a section, with its path relative to the section.
fn section_numbers(section: &Section) -> Vec<(String, f64)> {
    let mut numbers = vec![("s".to_owned(), section.s)];
    for (name, v) in [
        ("center", section.center),
        ("tangent", section.tangent),
        ("normal", section.normal),
    ] {
        numbers.extend(
            v.iter()
                .enumerate()
                .map(|(k, &x)| (format!("{name}[{k}]"), x)),
        );
    }
    for (i, vertex) in section.polygon.iter().enumerate() {
        numbers.extend(
            vertex
                .iter()
                .enumerate()
                .map(|(k, &x)| (format!("polygon[{i}][{k}]"), x)),
        );
    }
    numbers.push(("smoothing".into(), section.smoothing));
    numbers.push(("extent[0]".into(), section.extent.0));
    numbers.push(("extent[1]".into(), section.extent.1));
    numbers.push(("falloff".into(), section.falloff));
    numbers
}

/// `x` as a message shows it: in Rust's shortest form where that is short, else in
/// scientific notation to three digits (`1e300`, `9.95e-14`, not 300 digits).
fn short(x: f64) -> String {
    if x == 0.0 || (1e-4..1e6).contains(&x.abs()) || !x.is_finite() {
        format!("{x}")
    } else {
        let text = format!("{x:.2e}");
        let (mantissa, exponent) = text.split_once('e').unwrap_or((&text, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        format!("{mantissa}e{exponent}")
    }
}

/// The first number that is not finite or exceeds `bound` in size ([`MAX_LENGTH`] for lengths
/// and coordinates, infinity for the field's dimensionless parameters).
fn first_out_of_range(
    numbers: impl IntoIterator<Item = (String, f64)>,
    prefix: &str,
    place: impl Fn() -> Place,
    bound: f64,
) -> Result<(), Finding> {
    match numbers
        .into_iter()
        .find(|(_, x)| !(x.is_finite() && x.abs() <= bound))
    {
        None => Ok(()),
        Some((name, x)) => Err(Finding {
            path: format!("{prefix}{name}"),
            place: place(),
            problem: if x.is_finite() {
                format!(
                    "{name} is {}, larger than {MAX_LENGTH:e} mm (a kilometre) in size; \
                     scenes are in mm",
                    short(x)
                )
            } else {
                format!("{name} is {x}, must be a finite number")
            },
        }),
    }
}

fn check_finite(scene: &Scene) -> Result<(), Finding> {
    let field = [
        ("level".to_owned(), scene.field.level),
        ("blend".to_owned(), scene.field.blend),
    ];
    first_out_of_range(field, "field.", || Place::Field, f64::INFINITY)?;
    for (b, branch) in scene.branches.iter().enumerate() {
        let points = branch.centerline.iter().enumerate().flat_map(|(i, p)| {
            p.iter()
                .enumerate()
                .map(move |(k, &x)| (format!("centerline[{i}][{k}]"), x))
        });
        first_out_of_range(
            points,
            &format!("branches[{b}]."),
            || branch_place(branch, b),
            MAX_LENGTH,
        )?;
        for (i, section) in branch.sections.iter().enumerate() {
            first_out_of_range(
                section_numbers(section),
                &format!("branches[{b}].sections[{i}]."),
                || section_place(branch, b, section, i),
                MAX_LENGTH,
            )?;
        }
    }
    if let Some(camera) = &scene.camera {
        let numbers = [("position", camera.position), ("look_at", camera.look_at)]
            .into_iter()
            .flat_map(|(name, v)| {
                v.into_iter()
                    .enumerate()
                    .map(move |(k, x)| (format!("{name}[{k}]"), x))
            });
        first_out_of_range(numbers, "camera.", || Place::Camera, MAX_LENGTH)?;
    }
    Ok(())
}

fn check_field(scene: &Scene) -> Result<(), Finding> {
    let field = &scene.field;
    let fail = |name: &str, problem: String| Finding {
        path: format!("field.{name}"),
        place: Place::Field,
        problem,
    };
    if !(1..=4).contains(&field.smoothness) {
        return Err(fail(
            "smoothness",
            format!("smoothness is {}, must be 1..=4", field.smoothness),
        ));
    }
    if field.level <= 0.0 || field.level >= 1.0 {
        return Err(fail(
            "level",
            format!("level is {}, must be in (0, 1)", field.level),
        ));
    }
    if field.blend < 0.0 || field.blend > field.level {
        return Err(fail(
            "blend",
            format!(
                "blend is {}, must be in [0, level] = [0, {}]",
                field.blend, field.level
            ),
        ));
    }
    Ok(())
}

/// The parent must exist, not be the branch itself, and not be one of its descendants.
fn check_parent(branches: &[Branch], index: usize) -> Result<(), Finding> {
    let branch = &branches[index];
    let Some(parent) = branch.parent else {
        return Ok(());
    };
    let fail = |problem: String| Finding {
        path: format!("branches[{index}].parent"),
        place: branch_place(branch, index),
        problem,
    };
    if parent >= branches.len() {
        return Err(fail(format!(
            "parent {parent} does not exist; the scene has {} branches",
            branches.len()
        )));
    }
    if parent == index {
        return Err(fail(format!("parent {parent} is the branch itself")));
    }
    // Follow the ancestors; a chain longer than the branch count holds a cycle elsewhere,
    // which that cycle's own branches report.
    let mut chain = vec![index, parent];
    let mut current = parent;
    while chain.len() <= branches.len() + 1 {
        match branches[current].parent {
            Some(next) if next == index => {
                chain.push(next);
                let chain: Vec<String> = chain.iter().map(|k| k.to_string()).collect();
                return Err(fail(format!(
                    "parent {parent} is a descendant of this branch (cycle {})",
                    chain.join(" -> ")
                )));
            }
            Some(next) if next < branches.len() => {
                chain.push(next);
                current = next;
            }
            _ => return Ok(()),
        }
    }
    Ok(())
}

fn check_centerline(branch: &Branch, index: usize) -> Result<(), Finding> {
    let fail = |path: String, problem: String| Finding {
        path: format!("branches[{index}].{path}"),
        place: branch_place(branch, index),
        problem,
    };
    let points = &branch.centerline;
    if points.len() < 2 {
        return Err(fail(
            "centerline".into(),
            format!(
                "centerline has {} point(s), needs at least 2 distinct points",
                points.len()
            ),
        ));
    }
    let apart = |k: usize| DVec3::from(points[k]).distance(DVec3::from(points[k - 1]));
    if let Some(k) = (1..points.len()).find(|&k| apart(k) < MIN_LENGTH) {
        let [x, y, z] = points[k];
        return Err(fail(
            format!("centerline[{k}]"),
            format!(
                "centerline points {} and {k} are {} mm apart (at {}, {}, {}); consecutive \
                 points must be at least {MIN_LENGTH:e} mm apart",
                k - 1,
                short(apart(k)),
                short(x),
                short(y),
                short(z)
            ),
        ));
    }
    Ok(())
}

fn check_sections(
    branch: &mut Branch,
    index: usize,
    warnings: &mut Vec<Finding>,
) -> Result<(), Finding> {
    if branch.sections.is_empty() {
        return Err(Finding {
            path: format!("branches[{index}].sections"),
            place: branch_place(branch, index),
            problem: "has no sections; a branch needs at least 1".into(),
        });
    }
    for i in 0..branch.sections.len() {
        let place = section_place(branch, index, &branch.sections[i], i);
        let prefix = format!("branches[{index}].sections[{i}]");
        let previous_s = i.checked_sub(1).map(|p| branch.sections[p].s);
        let section = &mut branch.sections[i];
        if let Some(warning) = check_section(section, previous_s, &prefix, &place)? {
            warnings.push(warning);
        }
    }
    Ok(())
}

/// The most vertices a section's polygon may have. A vessel's contour needs tens to hundreds;
/// the bound keeps the simplicity test (a sweep, quadratic only for comb-like polygons) and
/// the field's per-edge work bounded on any file.
pub const MAX_POLYGON_VERTICES: usize = 10_000;

/// Checks one section; reverses a clockwise polygon and returns the warning saying so.
fn check_section(
    section: &mut Section,
    previous_s: Option<f64>,
    prefix: &str,
    place: &Place,
) -> Result<Option<Finding>, Finding> {
    let finding = |name: &str, problem: String| Finding {
        path: format!("{prefix}.{name}"),
        place: place.clone(),
        problem,
    };
    if let Some(previous) = previous_s
        && section.s <= previous
    {
        return Err(finding(
            "s",
            format!(
                "s = {} is not greater than the previous section's s = {previous}; \
                 sections must be in strictly increasing order of s",
                section.s
            ),
        ));
    }
    let tangent = DVec3::from_array(section.tangent);
    let normal = DVec3::from_array(section.normal);
    for (name, v) in [("tangent", tangent), ("normal", normal)] {
        let length = v.length();
        if (length - 1.0).abs() > UNIT_TOLERANCE {
            return Err(finding(
                name,
                format!("{name} has length {length:.4}, must be 1 +- {UNIT_TOLERANCE:e}"),
            ));
        }
    }
    let dot = tangent.dot(normal);
    if dot.abs() > ORTHOGONALITY_TOLERANCE {
        return Err(finding(
            "normal",
            format!(
                "normal is not orthogonal to tangent: tangent . normal = {dot:.4}, \
                 must be within +- {ORTHOGONALITY_TOLERANCE:e}"
            ),
        ));
    }
    if section.polygon.len() > MAX_POLYGON_VERTICES {
        return Err(finding(
            "polygon",
            format!(
                "polygon has {} vertices, more than the {MAX_POLYGON_VERTICES} a section may have",
                section.polygon.len()
            ),
        ));
    }
    let polygon: Vec<DVec2> = section
        .polygon
        .iter()
        .map(|&v| DVec2::from_array(v))
        .collect();
    match simplicity_defect(&polygon) {
        None => {}
        Some(SimplicityDefect::TooFewVertices) => {
            return Err(finding(
                "polygon",
                format!(
                    "polygon has {} vertices, needs at least 3",
                    section.polygon.len()
                ),
            ));
        }
        Some(SimplicityDefect::RepeatedVertex(a, b)) => {
            return Err(finding(
                &format!("polygon[{b}]"),
                format!("polygon is not simple: vertices {a} and {b} are equal"),
            ));
        }
        Some(SimplicityDefect::EdgesIntersect(a, b)) => {
            return Err(finding(
                &format!("polygon[{b}]"),
                format!(
                    "polygon is not simple: edge {a} (from vertex {a}) and edge {b} \
                     (from vertex {b}) intersect"
                ),
            ));
        }
    }
    let area = signed_area(&polygon);
    if area == 0.0 {
        return Err(finding("polygon", "polygon has zero area".into()));
    }
    if section.smoothing < MIN_LENGTH {
        return Err(finding(
            "smoothing",
            format!(
                "smoothing is {}, must be at least {MIN_LENGTH:e} mm",
                short(section.smoothing)
            ),
        ));
    }
    if section.falloff < MIN_LENGTH {
        return Err(finding(
            "falloff",
            format!(
                "falloff is {}, must be at least {MIN_LENGTH:e} mm",
                short(section.falloff)
            ),
        ));
    }
    let (a, b) = section.extent;
    if a >= b {
        return Err(finding(
            "extent",
            format!("extent is ({a}, {b}), must have a < b"),
        ));
    }
    if area < 0.0 {
        section.polygon.reverse();
        return Ok(Some(finding(
            "polygon",
            format!("polygon is clockwise (area {area}); reversed to counter-clockwise"),
        )));
    }
    Ok(None)
}

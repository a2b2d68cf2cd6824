//! A SimVascular project's paths and contour groups as a SIS scene, in millimetres.
//!
//! Each contour group becomes one branch (SimVascular lofts each group into a solid of its
//! own). Its centreline is the C^2 spline through its path's path points; each contour
//! becomes one section, in the path's frame at the contour's path point: centred there, the
//! path's tangent T as the section's tangent, SimVascular's rotation vector (orthogonalised
//! against T) as its normal N. The contour's points are projected onto that plane (through
//! the path point, normal to T) as (u, v) = (N, B) coordinates, and the section's polygon is
//! fitted in place exactly as reconstruction fits the contours it finds in images
//! ([`crate::fit::fit_sections`]): the branch's F = 0 curve in each
//! contour's plane passes through the contour. Each section's weight reaches halfway to its
//! neighbours along the path (as far again beyond an end one), so consecutive sections
//! abut; its smoothing is a fraction of the contour's hydraulic radius 2A/P.
//!
//! Pairing: a group names its path by `path_name` (the path file's stem) and `path_id` (the
//! `<path id>`); the name decides, then the id. A group with neither is paired with the path
//! given at its own position; so is one whose name or id several of the given paths share,
//! where the path at its position is one of them (else the first of them). A group whose
//! path is not given at all is drawn on the path points its contours carry (each contour
//! holds a copy of the path point it lies on): the centreline then runs through those
//! points. A contour is placed at its path's point of the same id, which must be where the
//! contour's copy says (to 1e-6 of the coordinates): else the group was drawn on another
//! path, and that is an error. A contour that crosses itself in its plane, or encloses no
//! area there, is left out and reported.
//!
//! Parents: in the order the groups are given, a branch whose centreline starts inside the
//! lumen of the branches before it (F > 0 there) is the child of the one whose own field is
//! largest there.

use glam::{DVec2, DVec3};

use crate::field::{Kernel, VesselField};
use crate::fit::{Knot, Layout, fit_sections};
use crate::geometry::frames::orthonormalise;
use crate::geometry::polygon::{SimplicityDefect, perimeter, signed_area, simplicity_defect};
use crate::geometry::{Centerline, Frame};
use crate::io::simvascular::{Contour, ContourGroup, Path, SimVascularError};
use crate::scene::{Branch, Field, Scene};

/// The length unit of a project's coordinates; scenes are in millimetres.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    Millimetres,
    Centimetres,
}

impl Units {
    /// Millimetres per unit.
    pub fn scale(self) -> f64 {
        match self {
            Units::Millimetres => 1.0,
            Units::Centimetres => 10.0,
        }
    }

    pub fn symbol(self) -> &'static str {
        match self {
            Units::Millimetres => "mm",
            Units::Centimetres => "cm",
        }
    }
}

/// A path file read: what messages call it, its name (the file's stem), its content.
pub struct PathFile {
    pub file: String,
    pub name: String,
    pub path: Path,
}

/// A contour-group file read: what messages call it, and its content.
pub struct GroupFile {
    pub file: String,
    pub group: ContourGroup,
}

/// How contours become sections.
#[derive(Clone, Copy, Debug)]
pub struct ImportOptions {
    pub field: Field,
    /// Section smoothing delta_i as a fraction of the contour's hydraulic radius 2A/P.
    pub smoothing: f64,
    /// Fitted polygon's edge length as a multiple of the smoothing (16 to 64 vertices).
    pub edge: f64,
    /// Falloff delta_t as a fraction of the distance to the nearer neighbouring contour.
    pub falloff: f64,
}

impl Default for ImportOptions {
    /// The reconstruction's field (m = 2, h = 0.45, blend 0.2) and the phantoms' sampling:
    /// smoothing 0.15 of the radius, edges of 1.5 smoothings, falloff 0.9.
    fn default() -> ImportOptions {
        ImportOptions {
            field: Field {
                smoothness: 2,
                level: 0.45,
                blend: 0.2,
            },
            smoothing: 0.15,
            edge: 1.5,
            falloff: 0.9,
        }
    }
}

/// How a group found its path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pairing {
    /// The path file whose stem is the group's `path_name`.
    ByName(usize),
    /// The path whose `id` is the group's `path_id`.
    ById(usize),
    /// The path given at the group's position: the group names no path, or a path that
    /// several given ones match.
    ByOrder(usize),
    /// No given path: the path points its contours carry.
    OwnPathPoints,
}

impl Pairing {
    /// The index of the path file used, if any.
    pub fn path(self) -> Option<usize> {
        match self {
            Pairing::ByName(p) | Pairing::ById(p) | Pairing::ByOrder(p) => Some(p),
            Pairing::OwnPathPoints => None,
        }
    }
}

/// What became of one contour group.
#[derive(Clone, Debug)]
pub struct ImportedBranch {
    pub pairing: Pairing,
    /// Centreline length, mm.
    pub length: f64,
    /// Smallest and largest hydraulic radius 2A/P of its contours, mm.
    pub radius: (f64, f64),
    /// Largest distance, mm, from a contour point to the branch's F = 0 surface (first
    /// order, |F| / |grad F| of the branch alone): how closely the fit meets the contours.
    pub worst_fit: f64,
    /// Contours that make no section, each its line and why: one that crosses itself in
    /// its plane, or encloses no area there, bounds no lumen.
    pub left_out: Vec<(usize, String)>,
}

/// The scene and a report per branch (group), in the order the groups were given.
pub struct Imported {
    pub scene: Scene,
    pub branches: Vec<ImportedBranch>,
    /// Indices of the paths no group is drawn on (they become nothing).
    pub unused_paths: Vec<usize>,
}

fn error(file: &str, line: Option<usize>, message: impl Into<String>) -> SimVascularError {
    SimVascularError {
        file: file.into(),
        line,
        message: message.into(),
    }
}

/// The path each group is drawn on (see the module's pairing rules).
pub fn pair(paths: &[PathFile], groups: &[GroupFile]) -> Vec<Pairing> {
    groups
        .iter()
        .enumerate()
        .map(|(g, gf)| {
            let group = &gf.group;
            let matching = |f: &dyn Fn(&PathFile) -> bool| -> Vec<usize> {
                (0..paths.len()).filter(|&p| f(&paths[p])).collect()
            };
            let by_name = group
                .path_name
                .as_ref()
                .map_or(Vec::new(), |n| matching(&|p: &PathFile| &p.name == n));
            let by_id = group.path_id.as_ref().map_or(Vec::new(), |id| {
                matching(&|p: &PathFile| p.path.id.as_ref() == Some(id))
            });
            let at_position = (g < paths.len()).then_some(Pairing::ByOrder(g));
            // Several paths match: the one at the group's position if it is one of them.
            let ambiguous = |several: &[usize], g: usize, how: fn(usize) -> Pairing| {
                if several.contains(&g) {
                    Pairing::ByOrder(g)
                } else {
                    how(several[0])
                }
            };
            match (by_name.as_slice(), by_id.as_slice()) {
                ([p], _) => Pairing::ByName(*p),
                ([], [p]) => Pairing::ById(*p),
                ([], []) if group.path_name.is_none() && group.path_id.is_none() => {
                    at_position.unwrap_or(Pairing::OwnPathPoints)
                }
                ([], []) => Pairing::OwnPathPoints,
                ([], several) => ambiguous(several, g, Pairing::ById),
                (several, _) => ambiguous(several, g, Pairing::ByName),
            }
        })
        .collect()
}

/// One point of the curve a branch is drawn on: position, unit tangent, rotation (mm).
#[derive(Clone, Copy)]
struct Station {
    pos: DVec3,
    tangent: DVec3,
    rotation: DVec3,
}

/// The scene of `groups` drawn on `paths` (coordinates in `units`), named `name`, with
/// `notes`. Errors name the file and line: a contour on a path point the path lacks or at
/// a place the path does not pass, two contours on one path point, a contour that encloses
/// no area in its plane, a group too short to draw a centreline through.
pub fn import(
    paths: &[PathFile],
    groups: &[GroupFile],
    units: Units,
    options: &ImportOptions,
    name: &str,
    notes: String,
) -> Result<Imported, SimVascularError> {
    let kernel = Kernel::new(options.field.smoothness).ok_or_else(|| {
        error(
            name,
            None,
            format!("smoothness {} is not 1 to 4", options.field.smoothness),
        )
    })?;
    let pairings = pair(paths, groups);
    let mut branches = Vec::with_capacity(groups.len());
    let mut reports = Vec::with_capacity(groups.len());
    for (gf, &pairing) in groups.iter().zip(&pairings) {
        let (branch, report) = import_group(gf, pairing, paths, units, options, &kernel)?;
        branches.push(branch);
        reports.push(report);
    }
    let mut scene = Scene {
        format: 1,
        name: name.into(),
        field: options.field,
        branches: Vec::new(),
        camera: None,
        notes: Some(notes),
    };
    for mut branch in branches {
        if !scene.branches.is_empty() {
            let field = VesselField::new(&scene).map_err(|e| error(name, None, e.to_string()))?;
            let start = DVec3::from(branch.centerline[0]);
            if field.value(start) > 0.0 {
                branch.parent = (0..scene.branches.len()).max_by(|&a, &b| {
                    field
                        .branch_value(a, start)
                        .total_cmp(&field.branch_value(b, start))
                });
            }
        }
        scene.branches.push(branch);
    }
    let unused_paths = (0..paths.len())
        .filter(|&p| !pairings.iter().any(|g| g.path() == Some(p)))
        .collect();
    Ok(Imported {
        scene,
        branches: reports,
        unused_paths,
    })
}

/// The branch of one group and its report.
fn import_group(
    gf: &GroupFile,
    pairing: Pairing,
    paths: &[PathFile],
    units: Units,
    options: &ImportOptions,
    kernel: &Kernel,
) -> Result<(Branch, ImportedBranch), SimVascularError> {
    let scale = units.scale();
    let file = gf.file.as_str();
    let group = &gf.group;
    let station = |[pos, tangent, rotation]: [DVec3; 3]| Station {
        pos: pos * scale,
        tangent: tangent.normalize(),
        rotation,
    };
    // (station index, contour) in order along the branch.
    let mut placed: Vec<(usize, &Contour)> = Vec::new();
    let (stations, curve_file): (Vec<Station>, &str) = match pairing.path() {
        Some(p) => {
            let pf = &paths[p];
            let path = &pf.path;
            let stations: Vec<Station> = (0..path.points.len())
                .map(|i| station([path.points[i], path.tangents[i], path.rotations[i]]))
                .collect();
            for c in &group.contours {
                let Some(s) = stations.get(c.path_point) else {
                    return Err(error(
                        file,
                        Some(c.line),
                        format!(
                            "the contour is on path point {}, but {} has {} path points (0 to {})",
                            c.path_point,
                            pf.file,
                            stations.len(),
                            stations.len() - 1
                        ),
                    ));
                };
                let own = c.at[0] * scale;
                let tolerance = 1e-6 * (1.0 + s.pos.abs().max_element());
                if own.distance(s.pos) > tolerance {
                    return Err(error(
                        file,
                        Some(c.line),
                        format!(
                            "the contour's path point {} is at ({}), but {}'s path point {} is at \
                             ({}) mm: the group was drawn on another path",
                            c.path_point,
                            xyz(own),
                            pf.file,
                            c.path_point,
                            xyz(s.pos)
                        ),
                    ));
                }
                placed.push((c.path_point, c));
            }
            (stations, pf.file.as_str())
        }
        None => {
            let mut order: Vec<&Contour> = group.contours.iter().collect();
            order.sort_by_key(|c| c.path_point);
            let mut stations = Vec::with_capacity(order.len());
            for c in order {
                if placed
                    .last()
                    .is_none_or(|(_, last)| last.path_point != c.path_point)
                {
                    stations.push(station(c.at));
                }
                placed.push((stations.len() - 1, c));
            }
            if stations.len() < 2 {
                return Err(error(
                    file,
                    Some(group.line),
                    format!(
                        "{}, which is not among the given paths, and its contours are on {} \
                         path point: too few to draw a centreline through; give the group's \
                         .pth file",
                        describe_path(group),
                        stations.len()
                    ),
                ));
            }
            (stations, file)
        }
    };
    placed.sort_by_key(|&(i, _)| i);
    if let Some(w) = placed.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(error(
            file,
            Some(w[1].1.line),
            format!(
                "this contour and the one at line {} are both on path point {}; a path point \
                 takes one contour",
                w[0].1.line, w[1].1.path_point
            ),
        ));
    }
    let points: Vec<DVec3> = stations.iter().map(|s| s.pos).collect();
    let centerline = Centerline::new(&points)
        .map_err(|e| error(curve_file, None, format!("the path's centreline: {e}")))?;
    let arc = centerline.point_arc_lengths();
    let mut knots = Vec::with_capacity(placed.len());
    let mut radius = (f64::INFINITY, 0.0f64);
    let mut left_out = Vec::new();
    let mut used = Vec::with_capacity(placed.len());
    for &(i, c) in &placed {
        let st = stations[i];
        let frame = Frame {
            point: st.pos,
            tangent: st.tangent,
            normal: orthonormalise(st.rotation, st.tangent),
        };
        let binormal = frame.binormal();
        let contour: Vec<DVec2> = c
            .points
            .iter()
            .map(|&p| {
                let q = p * scale - frame.point;
                DVec2::new(q.dot(frame.normal), q.dot(binormal))
            })
            .collect();
        let crossing = match simplicity_defect(&contour) {
            Some(SimplicityDefect::EdgesIntersect(a, b)) => {
                Some(format!("its edges {a} and {b} cross"))
            }
            Some(SimplicityDefect::RepeatedVertex(a, b)) => {
                Some(format!("its points {a} and {b} meet"))
            }
            Some(SimplicityDefect::TooFewVertices) | None => None,
        };
        if let Some(why) = crossing {
            left_out.push((
                c.line,
                format!(
                    "the contour on path point {} crosses itself in its plane ({why}): it \
                     bounds no lumen",
                    c.path_point
                ),
            ));
            continue;
        }
        let area = signed_area(&contour).abs();
        let around = perimeter(&contour);
        let hydraulic = 2.0 * area / around;
        if !(hydraulic > 0.0 && hydraulic.is_finite()) {
            left_out.push((
                c.line,
                format!(
                    "the contour on path point {} encloses no area in its plane (through its \
                     path point, normal to the path's tangent)",
                    c.path_point
                ),
            ));
            continue;
        }
        used.push((i, c));
        radius = (radius.0.min(hydraulic), radius.1.max(hydraulic));
        knots.push(Knot::new(
            frame,
            arc[i],
            contour,
            options.smoothing * hydraulic,
            options.edge,
            kernel,
            options.field.level,
        ));
    }
    if knots.is_empty() {
        return Err(error(
            file,
            Some(group.line),
            format!(
                "none of the group's {} contours bounds a lumen: {}",
                placed.len(),
                left_out
                    .iter()
                    .map(|(line, why)| format!("line {line}: {why}"))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ));
    }
    let placed = used;
    let s: Vec<f64> = knots.iter().map(|k| k.s).collect();
    let n = s.len();
    for (k, knot) in knots.iter_mut().enumerate() {
        let before = (k > 0).then(|| s[k] - s[k - 1]);
        let after = (k + 1 < n).then(|| s[k + 1] - s[k]);
        let (before, after) = match (before, after) {
            (Some(b), Some(a)) => (b, a),
            (Some(b), None) => (b, b),
            (None, Some(a)) => (a, a),
            (None, None) => (radius.1, radius.1),
        };
        knot.extent = Some((-0.5 * before, 0.5 * after));
    }
    let layout = Layout {
        field: options.field,
        spacing: (s[n - 1] - s[0]) / (n.max(2) - 1) as f64,
        falloff: options.falloff,
        strict: false,
    };
    let sections = fit_sections(&knots, &layout).map_err(|(at, e)| {
        let line = placed
            .iter()
            .zip(&s)
            .find(|(_, s)| **s == at)
            .map(|((_, c), _)| c.line);
        error(file, line, format!("the contour's section: {e}"))
    })?;
    for ((_, c), section) in placed.iter().zip(&sections) {
        let polygon: Vec<DVec2> = section.polygon.iter().map(|&v| DVec2::from(v)).collect();
        if simplicity_defect(&polygon).is_some() {
            return Err(error(
                file,
                Some(c.line),
                format!(
                    "the polygon fitted to this contour crosses itself: the contour has a \
                     feature narrower than the section's smoothing ({:.3} mm)",
                    section.smoothing
                ),
            ));
        }
    }
    let branch = Branch {
        name: branch_name(gf),
        parent: None,
        centerline: points.iter().map(|&p| p.into()).collect(),
        sections,
    };
    let worst_fit = worst_fit(&branch, &placed, &knots, scale, options.field)
        .map_err(|e| error(file, None, e))?;
    let report = ImportedBranch {
        pairing,
        length: centerline.length(),
        radius,
        worst_fit,
        left_out,
    };
    Ok((branch, report))
}

/// The largest first-order distance from a contour point (projected onto its plane) to the
/// F = 0 surface of `branch` alone.
fn worst_fit(
    branch: &Branch,
    placed: &[(usize, &Contour)],
    knots: &[Knot],
    scale: f64,
    field: Field,
) -> Result<f64, String> {
    let scene = Scene {
        format: 1,
        name: String::new(),
        field,
        branches: vec![branch.clone()],
        camera: None,
        notes: None,
    };
    let f = VesselField::new(&scene).map_err(|e| e.to_string())?;
    let mut worst: f64 = 0.0;
    for ((_, c), knot) in placed.iter().zip(knots) {
        let t = knot.frame.tangent;
        for &p in &c.points {
            let q = p * scale;
            let on_plane = q - t * (q - knot.frame.point).dot(t);
            let (value, grad) = f.value_grad(on_plane);
            worst = worst.max(value.abs() / grad.length().max(1e-12));
        }
    }
    Ok(worst)
}

/// The branch's name: the group file's stem.
fn branch_name(gf: &GroupFile) -> String {
    std::path::Path::new(&gf.file)
        .file_stem()
        .map_or_else(|| gf.file.clone(), |s| s.to_string_lossy().into_owned())
}

/// "names path \"aorta\" (id 1)", or that it names none.
pub fn describe_path(group: &ContourGroup) -> String {
    match (&group.path_name, &group.path_id) {
        (Some(n), Some(id)) => format!("the group names path \"{n}\" (id {id})"),
        (Some(n), None) => format!("the group names path \"{n}\""),
        (None, Some(id)) => format!("the group names path id {id}"),
        (None, None) => "the group names no path".into(),
    }
}

fn xyz(p: DVec3) -> String {
    format!("{:.6}, {:.6}, {:.6}", p.x, p.y, p.z)
}

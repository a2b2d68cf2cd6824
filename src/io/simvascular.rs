//! SimVascular's path (`.pth`) and contour-group (`.ctgr`) files, XML, as SimVascular 2
//! writes them (`<format version="1.0" />`):
//!
//! - a path: `<path id=..>` with, in each `<timestep>`, a `<path_element>` of
//!   `<control_points>` (the points the user placed) and `<path_points>`, the dense curve
//!   through them: each `<path_point id=..>` a `<pos>`, a unit `<tangent>` and a unit
//!   `<rotation>` orthogonal to it (the in-plane axis SimVascular's reslice views start from),
//!   each as `x`, `y`, `z` attributes;
//! - a contour group: `<contourgroup path_name=.. path_id=..>` naming the path it was drawn
//!   on, with, in each `<timestep>`, `<contour>`s: each the `<path_point>` it lies on (a copy
//!   of the path's point, same id), its `<control_points>` and `<contour_points>`, the
//!   closed lumen boundary in world coordinates in the plane through that path point normal
//!   to its tangent.
//!
//! Coordinates are read as written, in the project's units (which the files do not state).
//! Only the first timestep is read (SimVascular's projects have one). Control points,
//! lofting parameters and the other attributes are not read. A file that is not
//! well-formed, lacks an element or attribute these need, or holds a number that is not a
//! finite decimal is an error naming the file and the line. Nothing is allocated from a
//! count the file declares (`calculation_number` and the like are not trusted): every list
//! grows only with elements actually read, so memory stays proportional to the file.

use std::path::Path as FilePath;

use glam::DVec3;
use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};

/// Bytes of memory a file's text and what is read from it take per byte of the file, for
/// [`crate::io::files::read_input`]'s budget check: the text, and the points (24 bytes of
/// coordinates for at least 30 bytes of XML each).
const PER_BYTE: u64 = 3;

/// A SimVascular path: its dense path points, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Path {
    /// The `id` attribute of `<path>`, as written; contour groups name it as `path_id`.
    pub id: Option<String>,
    pub points: Vec<DVec3>,
    /// Unit tangents, one per point.
    pub tangents: Vec<DVec3>,
    /// SimVascular's rotation vectors, one per point, as written (unit, orthogonal to the
    /// tangent, in the files SimVascular writes).
    pub rotations: Vec<DVec3>,
}

/// One contour of a group: the path point it lies on and the lumen's boundary there.
#[derive(Clone, Debug, PartialEq)]
pub struct Contour {
    /// The `id` of the path point the contour's plane goes through.
    pub path_point: usize,
    /// That path point as the contour group copies it: position, tangent, rotation.
    pub at: [DVec3; 3],
    /// The closed boundary, world coordinates in the file's units (first point not repeated).
    pub points: Vec<DVec3>,
    /// Line of the `<contour>` element, for messages.
    pub line: usize,
}

/// A SimVascular contour group: the contours of one vessel, drawn on one path.
#[derive(Clone, Debug, PartialEq)]
pub struct ContourGroup {
    /// `path_name` of `<contourgroup>`: the path's name (its file's stem).
    pub path_name: Option<String>,
    /// `path_id` of `<contourgroup>`: the path's `id`.
    pub path_id: Option<String>,
    /// In the file's order.
    pub contours: Vec<Contour>,
    /// Line of the `<contourgroup>` element.
    pub line: usize,
}

/// Why a SimVascular file could not be read or imported: the file, the line where known, what is wrong.
#[derive(Debug, thiserror::Error)]
#[error("{file}{}: {message}", line.map_or(String::new(), |l| format!(":{l}")))]
pub struct SimVascularError {
    pub file: String,
    pub line: Option<usize>,
    pub message: String,
}

/// Reads a `.pth` file.
pub fn read_path(path: &FilePath) -> Result<Path, SimVascularError> {
    parse_path(&read(path)?, &path.display().to_string())
}

/// Reads a `.ctgr` file.
pub fn read_contour_group(path: &FilePath) -> Result<ContourGroup, SimVascularError> {
    parse_contour_group(&read(path)?, &path.display().to_string())
}

fn read(path: &FilePath) -> Result<String, SimVascularError> {
    crate::io::files::read_text(path, PER_BYTE).map_err(|e| SimVascularError {
        file: path.display().to_string(),
        line: None,
        message: e.to_string(),
    })
}

/// An error at a line of `file`.
fn at(file: &str, line: usize, message: impl Into<String>) -> SimVascularError {
    SimVascularError {
        file: file.into(),
        line: Some(line),
        message: message.into(),
    }
}

/// One start (or empty) tag: its name, attributes and line.
struct Tag {
    name: String,
    attributes: Vec<(String, String)>,
    line: usize,
}

impl Tag {
    fn attribute(&self, key: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
    }

    /// A required attribute.
    fn required(&self, key: &str, file: &str) -> Result<&str, SimVascularError> {
        self.attribute(key).ok_or_else(|| {
            at(
                file,
                self.line,
                format!("<{}> has no {key} attribute", self.name),
            )
        })
    }

    /// A required attribute that is an index (0, 1, ...).
    fn index(&self, key: &str, file: &str) -> Result<usize, SimVascularError> {
        let v = self.required(key, file)?;
        v.trim().parse().map_err(|_| {
            at(
                file,
                self.line,
                format!("<{}> {key}=\"{v}\" is not an index", self.name),
            )
        })
    }

    /// The point of the `x`, `y`, `z` attributes: finite decimals.
    fn point(&self, file: &str) -> Result<DVec3, SimVascularError> {
        let mut xyz = [0.0f64; 3];
        for (value, key) in xyz.iter_mut().zip(["x", "y", "z"]) {
            let v = self.required(key, file)?;
            *value = v.trim().parse().map_err(|_| {
                at(
                    file,
                    self.line,
                    format!("<{}> {key}=\"{v}\" is not a number", self.name),
                )
            })?;
            if !value.is_finite() {
                return Err(at(
                    file,
                    self.line,
                    format!("<{}> {key}=\"{v}\" is not finite", self.name),
                ));
            }
        }
        Ok(DVec3::from(xyz))
    }
}

/// What the XML walk hands on: an element opening or closing (an empty element opens and
/// closes at once).
enum Step {
    Open(Tag),
    Close(String),
}

/// Walks `text`'s elements, calling `visit` with each step and the names of the elements
/// open around it (outermost first). Errors for XML that is not well-formed, with its line,
/// and for a file that ends inside an element.
fn walk(
    text: &str,
    file: &str,
    mut visit: impl FnMut(Step, &[String]) -> Result<(), SimVascularError>,
) -> Result<(), SimVascularError> {
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    let mut lines = LineCounter::default();
    let mut open: Vec<(String, usize)> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    loop {
        let start = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| {
            let line = lines.line(text, reader.error_position() as usize);
            // Every `Unclosed..` syntax error is the input ending inside something.
            let ended = matches!(&e, quick_xml::Error::Syntax(s) if format!("{s:?}").starts_with("Unclosed"));
            let hint = if ended { ": is it truncated?" } else { "" };
            at(file, line, format!("not well-formed XML: {e}{hint}"))
        })?;
        let line = lines.line(text, start);
        let (start_tag, empty) = match event {
            Event::Start(s) => (s, false),
            Event::Empty(s) => (s, true),
            Event::End(_) => {
                if let (Some((name, _)), Some(_)) = (open.pop(), names.pop()) {
                    visit(Step::Close(name), &names)?;
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let tag = tag(&start_tag, line, file)?;
        let name = tag.name.clone();
        visit(Step::Open(tag), &names)?;
        if empty {
            visit(Step::Close(name), &names)?;
        } else {
            open.push((name.clone(), line));
            names.push(name);
        }
    }
    match open.last() {
        Some((name, line)) => Err(at(
            file,
            lines.line(text, text.len()),
            format!("the file ends inside <{name}> (opened at line {line}): is it truncated?"),
        )),
        None => Ok(()),
    }
}

/// Line numbers of byte offsets, for offsets that only grow (or repeat).
#[derive(Default)]
struct LineCounter {
    offset: usize,
    line: usize,
}

impl LineCounter {
    fn line(&mut self, text: &str, offset: usize) -> usize {
        let offset = offset.min(text.len());
        if offset < self.offset {
            let before = text.as_bytes()[..offset].iter();
            return 1 + before.filter(|&&b| b == b'\n').count();
        }
        let between = text.as_bytes()[self.offset..offset].iter();
        self.line += between.filter(|&&b| b == b'\n').count();
        self.offset = offset;
        self.line + 1
    }
}

fn tag(start: &BytesStart, line: usize, file: &str) -> Result<Tag, SimVascularError> {
    let name = String::from_utf8_lossy(start.name().as_ref()).into_owned();
    let mut attributes = Vec::new();
    for a in start.attributes() {
        let a = a.map_err(|e| at(file, line, format!("<{name}>: bad attribute: {e}")))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|e| at(file, line, format!("<{name}> {key}: {e}")))?
            .into_owned();
        attributes.push((key, value));
    }
    Ok(Tag {
        name,
        attributes,
        line,
    })
}

/// A path point being read: its tag's line and id, and its three vectors as they come.
struct PointBuilder {
    line: usize,
    id: usize,
    pos: Option<DVec3>,
    tangent: Option<DVec3>,
    rotation: Option<DVec3>,
}

impl PointBuilder {
    fn new(tag: &Tag, file: &str) -> Result<PointBuilder, SimVascularError> {
        Ok(PointBuilder {
            line: tag.line,
            id: tag.index("id", file)?,
            pos: None,
            tangent: None,
            rotation: None,
        })
    }

    /// Takes a `<pos>`, `<tangent>` or `<rotation>` child; ignores other tags.
    fn take(&mut self, tag: &Tag, file: &str) -> Result<(), SimVascularError> {
        let slot = match tag.name.as_str() {
            "pos" => &mut self.pos,
            "tangent" => &mut self.tangent,
            "rotation" => &mut self.rotation,
            _ => return Ok(()),
        };
        if slot.is_some() {
            return Err(at(
                file,
                tag.line,
                format!(
                    "<path_point id=\"{}\"> has a second <{}>",
                    self.id, tag.name
                ),
            ));
        }
        *slot = Some(tag.point(file)?);
        Ok(())
    }

    /// Position, tangent and rotation; an error for one missing or a zero direction.
    fn finish(self, file: &str) -> Result<(usize, [DVec3; 3]), SimVascularError> {
        let mut out = [DVec3::ZERO; 3];
        for (slot, (value, name)) in out.iter_mut().zip([
            (self.pos, "pos"),
            (self.tangent, "tangent"),
            (self.rotation, "rotation"),
        ]) {
            *slot = value.ok_or_else(|| {
                at(
                    file,
                    self.line,
                    format!("<path_point id=\"{}\"> has no <{name}>", self.id),
                )
            })?;
        }
        if out[1].length() == 0.0 {
            return Err(at(
                file,
                self.line,
                format!("<path_point id=\"{}\"> has a zero tangent", self.id),
            ));
        }
        Ok((self.id, out))
    }
}

/// Parses the text of a `.pth` file; `file` names it in errors.
pub fn parse_path(text: &str, file: &str) -> Result<Path, SimVascularError> {
    let mut path = Path {
        id: None,
        points: Vec::new(),
        tangents: Vec::new(),
        rotations: Vec::new(),
    };
    let mut root = false;
    let mut timesteps = 0usize;
    let mut point: Option<PointBuilder> = None;
    walk(text, file, |step, within| {
        match step {
            Step::Open(tag) => {
                if within.is_empty() && tag.name == "path" {
                    root = true;
                    path.id = tag.attribute("id").map(str::to_owned);
                } else if tag.name == "timestep" {
                    timesteps += 1;
                } else if timesteps <= 1
                    && tag.name == "path_point"
                    && within.iter().any(|n| n == "path_points")
                {
                    if point.is_some() {
                        return Err(at(file, tag.line, "a <path_point> inside another"));
                    }
                    point = Some(PointBuilder::new(&tag, file)?);
                } else if let Some(p) = point.as_mut() {
                    p.take(&tag, file)?;
                }
            }
            Step::Close(name) => {
                if name == "path_point"
                    && let Some(p) = point.take()
                {
                    let line = p.line;
                    let (id, [pos, tangent, rotation]) = p.finish(file)?;
                    if id != path.points.len() {
                        return Err(at(
                            file,
                            line,
                            format!(
                                "<path_point id=\"{id}\"> where id {} was expected (path points are numbered 0, 1, ... in order)",
                                path.points.len()
                            ),
                        ));
                    }
                    path.points.push(pos);
                    path.tangents.push(tangent.normalize());
                    path.rotations.push(rotation);
                }
            }
        }
        Ok(())
    })?;
    if !root {
        return Err(at(
            file,
            1,
            "no <path> element: not a SimVascular path file",
        ));
    }
    if path.points.len() < 2 {
        return Err(SimVascularError {
            file: file.into(),
            line: None,
            message: format!(
                "the path has {} path points; at least 2 are needed",
                path.points.len()
            ),
        });
    }
    Ok(path)
}

/// A contour being read.
struct ContourBuilder {
    line: usize,
    id: String,
    path_point: Option<(usize, [DVec3; 3])>,
    points: Vec<DVec3>,
}

/// Parses the text of a `.ctgr` file; `file` names it in errors. Every contour needs its
/// `<path_point>` and at least 3 distinct contour points.
pub fn parse_contour_group(text: &str, file: &str) -> Result<ContourGroup, SimVascularError> {
    let mut group: Option<ContourGroup> = None;
    let mut timesteps = 0usize;
    let mut contour: Option<ContourBuilder> = None;
    let mut point: Option<PointBuilder> = None;
    walk(text, file, |step, within| {
        match step {
            Step::Open(tag) => {
                if within.is_empty() && tag.name == "contourgroup" {
                    group = Some(ContourGroup {
                        path_name: tag.attribute("path_name").map(str::to_owned),
                        path_id: tag.attribute("path_id").map(str::to_owned),
                        contours: Vec::new(),
                        line: tag.line,
                    });
                } else if tag.name == "timestep" {
                    timesteps += 1;
                } else if timesteps > 1 {
                    // A later timestep: not read.
                } else if tag.name == "contour" {
                    if contour.is_some() {
                        return Err(at(file, tag.line, "a <contour> inside another"));
                    }
                    contour = Some(ContourBuilder {
                        line: tag.line,
                        id: tag.attribute("id").unwrap_or("?").to_owned(),
                        path_point: None,
                        points: Vec::new(),
                    });
                } else if let Some(c) = contour.as_mut() {
                    if tag.name == "path_point" && within.last().is_some_and(|n| n == "contour") {
                        if c.path_point.is_some() || point.is_some() {
                            return Err(at(
                                file,
                                tag.line,
                                format!("<contour id=\"{}\"> has a second <path_point>", c.id),
                            ));
                        }
                        point = Some(PointBuilder::new(&tag, file)?);
                    } else if let Some(p) = point.as_mut() {
                        p.take(&tag, file)?;
                    } else if tag.name == "point"
                        && within.last().is_some_and(|n| n == "contour_points")
                    {
                        c.points.push(tag.point(file)?);
                    }
                }
            }
            Step::Close(name) => match name.as_str() {
                "path_point" => {
                    if let (Some(p), Some(c)) = (point.take(), contour.as_mut()) {
                        c.path_point = Some(p.finish(file)?);
                    }
                }
                "contour" => {
                    if let Some(c) = contour.take() {
                        let Some((path_point, at_point)) = c.path_point else {
                            return Err(at(
                                file,
                                c.line,
                                format!(
                                    "<contour id=\"{}\"> has no <path_point>: it is on no path",
                                    c.id
                                ),
                            ));
                        };
                        let mut points = c.points;
                        points.dedup();
                        while points.len() > 1 && points.first() == points.last() {
                            points.pop();
                        }
                        if points.len() < 3 {
                            return Err(at(
                                file,
                                c.line,
                                format!(
                                    "<contour id=\"{}\"> has {} distinct contour points; at least 3 are needed",
                                    c.id,
                                    points.len()
                                ),
                            ));
                        }
                        if let Some(g) = group.as_mut() {
                            g.contours.push(Contour {
                                path_point,
                                at: at_point,
                                points,
                                line: c.line,
                            });
                        }
                    }
                }
                _ => {}
            },
        }
        Ok(())
    })?;
    let group = group.ok_or_else(|| {
        at(
            file,
            1,
            "no <contourgroup> element: not a SimVascular contour-group file",
        )
    })?;
    if group.contours.is_empty() {
        return Err(at(file, group.line, "the contour group has no contours"));
    }
    Ok(group)
}

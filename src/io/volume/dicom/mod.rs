//! DICOM series: a directory of slice files (recursively), one file, or a list of files,
//! single- or multi-frame, read through dicom-rs (`dicom-object` parses the files,
//! `dicom-pixeldata` decodes the pixel data in every transfer syntax its pure-Rust codecs
//! cover: [`check_decodable`] says which). The parsing of DICOM is that crate's; what is this
//! module's is the geometry, and the checks that keep a corrupted file from panicking or
//! exhausting memory in it ([`check_lengths`]; the RLE and JPEG fragments checked before
//! they are decoded).
//!
//! Geometry (DICOM PS3.3 C.7.6.2, patient coordinates, which are LPS as ITK's): the i axis runs
//! along a row (ImageOrientationPatient's first vector), j down the columns (its second), k
//! along their cross product, the slice normal. Slices are sorted along the normal by
//! ImagePositionPatient; the k spacing is the distance between consecutive slices' positions
//! along the normal, and must be even. A series whose positions drift sideways (a CT gantry
//! tilt) or skip a slice is refused: either would put voxels where they are not. Values are
//! the modality's (RescaleSlope and RescaleIntercept applied).
//!
//! Files holding several series are refused with the list of them (UID, description, slice
//! count), unless one is chosen by its SeriesInstanceUID.

mod encapsulated;
mod lengths;

pub use encapsulated::check_decodable;
pub use lengths::check_lengths;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use dicom_dictionary_std::tags;
use dicom_object::{DefaultDicomObject, FileMetaTable, InMemDicomObject, OpenFileOptions};
use dicom_pixeldata::PixelDecoder;
use glam::{DMat3, DVec3};

use super::{Volume, VolumeError, name_inputs};

/// The most files a directory is searched for (a whole PACS export is not a series).
const MAX_FILES: usize = 100_000;

/// Relative tolerance of the slices' spacing: consecutive positions along the normal may
/// differ from the median step by this fraction (or 0.01 mm, whichever is more).
const SPACING_TOLERANCE: f64 = 0.01;

/// One series among the files read.
#[derive(Clone, Debug, PartialEq)]
struct Series {
    uid: String,
    description: String,
    /// Slice files (a multi-frame file counts once).
    files: Vec<PathBuf>,
}

/// One slice of the volume: a frame of a file, where it lies.
#[derive(Clone, Debug)]
struct Slice {
    file: PathBuf,
    frame: u32,
    position: DVec3,
}

/// What every slice of a series must share.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Plane {
    rows: usize,
    columns: usize,
    /// The row and column directions (unit).
    row: DVec3,
    column: DVec3,
    /// mm between columns (along a row) and between rows.
    spacing: [f64; 2],
}

/// Whether `path` is read as DICOM: a directory, a file named `.dcm` / `.dicom`, or any file
/// with DICOM's magic (slice files are often named `IM00001`, without an extension).
pub fn is_dicom(path: &Path) -> bool {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    path.is_dir() || name.ends_with(".dcm") || name.ends_with(".dicom") || has_magic(path)
}

/// Reads the series that `paths` hold: one directory (its DICOM files, recursively; other
/// files are passed over), one file, or several files, each of which must be a DICOM file
/// (DICM after the 128-byte preamble; a directory or any other file among them is refused,
/// naming it). The files are sorted and grouped by SeriesInstanceUID alike in every case;
/// `series` chooses one by its UID where they hold several, which are refused with their
/// list otherwise. Errors about the files as a whole name them as [`name_inputs`] does.
pub fn read_files(paths: &[PathBuf], series: Option<&str>) -> Result<Volume, VolumeError> {
    let origin = name_inputs(paths);
    let (files, passed_over) = gather(paths)?;
    let found = group(&origin, files, passed_over)?;
    let chosen = match (series, found.len()) {
        (Some(uid), _) => found.iter().find(|s| s.uid == uid).ok_or_else(|| {
            VolumeError::invalid(
                &origin,
                format!("holds no series {uid}; it holds:\n{}", list(&found)),
            )
        })?,
        (None, 1) => &found[0],
        (None, n) => {
            return Err(VolumeError::invalid(
                &origin,
                format!(
                    "holds {n} series; choose one with --series UID:\n{}",
                    list(&found)
                ),
            ));
        }
    };
    read_series(&origin, chosen)
}

/// The series a `list` of them prints, one a line.
fn list(found: &[Series]) -> String {
    found
        .iter()
        .map(|s| {
            let description = if s.description.is_empty() {
                "(no description)".to_string()
            } else {
                format!("\"{}\"", s.description)
            };
            format!("  {} {description}, {} files", s.uid, s.files.len())
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The files `paths` name, sorted, and how many of a directory's were passed over (no DICM
/// magic): a directory's, recursively; one file as it is (its reading says what it is not);
/// several files, each of which must be DICOM.
fn gather(paths: &[PathBuf]) -> Result<(Vec<PathBuf>, usize), VolumeError> {
    let mut files = Vec::new();
    let mut passed_over = 0;
    match paths {
        [] => return Err(VolumeError::invalid(&name_inputs(paths), "no file given")),
        [dir] if dir.is_dir() => {
            let mut found = Vec::new();
            collect_files(dir, &mut found)?;
            found.sort();
            let other;
            (files, other) = found.into_iter().partition(|file| has_magic(file));
            passed_over = other.len();
        }
        [file] => files.push(file.clone()),
        several => {
            for file in several {
                check_listed(file)?;
            }
            files = several.to_vec();
            files.sort();
            files.dedup();
        }
    }
    Ok((files, passed_over))
}

/// Refuses, of several files given, one that is not a DICOM file.
fn check_listed(file: &Path) -> Result<(), VolumeError> {
    let metadata = std::fs::metadata(file).map_err(|cause| VolumeError::Io {
        path: file.to_path_buf(),
        action: "read",
        cause,
    })?;
    let wrong = if metadata.is_dir() {
        "is a directory; give a series' directory alone, or its files"
    } else if !has_magic(file) {
        "is not a DICOM file (no DICM after the 128-byte preamble); several inputs must all be \
         files of one DICOM series"
    } else {
        return Ok(());
    };
    Err(VolumeError::invalid(file, wrong))
}

/// `files` grouped by SeriesInstanceUID; those without one, or without an image (Rows),
/// passed over, as DICOMDIR indexes and structured reports are.
fn group(
    origin: &Path,
    files: Vec<PathBuf>,
    mut passed_over: usize,
) -> Result<Vec<Series>, VolumeError> {
    let mut by_uid: BTreeMap<String, Series> = BTreeMap::new();
    for file in files {
        let header = open_header(&file)?;
        let Ok(uid) = text(&header, tags::SERIES_INSTANCE_UID) else {
            passed_over += 1;
            continue;
        };
        if header.element_opt(tags::ROWS).ok().flatten().is_none() {
            passed_over += 1;
            continue;
        }
        let description = text(&header, tags::SERIES_DESCRIPTION).unwrap_or_default();
        by_uid
            .entry(uid.clone())
            .or_insert_with(|| Series {
                uid,
                description,
                files: Vec::new(),
            })
            .files
            .push(file);
    }
    if by_uid.is_empty() {
        return Err(VolumeError::invalid(
            origin,
            format!("holds no DICOM image ({passed_over} other files)"),
        ));
    }
    Ok(by_uid.into_values().collect())
}

fn collect_files(dir: &Path, files: &mut Vec<PathBuf>) -> Result<(), VolumeError> {
    let entries = std::fs::read_dir(dir).map_err(|cause| VolumeError::Io {
        path: dir.to_path_buf(),
        action: "list",
        cause,
    })?;
    for entry in entries.flatten() {
        let path = entry.path();
        let Ok(kind) = entry.file_type() else {
            continue;
        };
        if kind.is_dir() {
            collect_files(&path, files)?;
        } else if kind.is_file() {
            files.push(path);
        }
        if files.len() > MAX_FILES {
            return Err(VolumeError::invalid(
                dir,
                format!("holds more than {MAX_FILES} files: give the series' own directory"),
            ));
        }
    }
    Ok(())
}

/// Whether the file is a regular file (a FIFO is not opened: that would wait for a writer)
/// with DICOM's "DICM" after its 128-byte preamble.
fn has_magic(file: &Path) -> bool {
    use std::io::Read;
    let mut head = [0u8; 132];
    std::fs::metadata(file).is_ok_and(|m| m.is_file())
        && std::fs::File::open(file)
            .and_then(|mut f| f.read_exact(&mut head))
            .is_ok_and(|()| &head[128..] == b"DICM")
}

/// The file (its meta group and data set) up to its pixel data, once [`check_lengths`] has
/// passed it.
fn open_header(file: &Path) -> Result<DefaultDicomObject, VolumeError> {
    let bytes = crate::io::files::read_input(file, 1).map_err(|cause| VolumeError::Io {
        path: file.to_path_buf(),
        action: "read",
        cause,
    })?;
    check_lengths(&bytes).map_err(|m| VolumeError::invalid(file, m))?;
    OpenFileOptions::new()
        .read_until(tags::PIXEL_DATA)
        .open_file(file)
        .map_err(|e| {
            // A transfer syntax dicom-rs does not know fails the whole file: say which.
            let unknown = FileMetaTable::from_reader(&bytes[128..])
                .ok()
                .and_then(|meta| check_decodable(meta.transfer_syntax()).err());
            let message = unknown.unwrap_or_else(|| format!("not a readable DICOM file: {e}"));
            VolumeError::invalid(file, message)
        })
}

/// The attribute `tag` of `object`, or what a message says of its absence.
fn element(
    object: &InMemDicomObject,
    tag: dicom_core::Tag,
) -> Result<&dicom_object::mem::InMemElement, String> {
    object
        .element_opt(tag)
        .ok()
        .flatten()
        .ok_or_else(|| format!("no {}", tag_name(tag)))
}

fn text(object: &InMemDicomObject, tag: dicom_core::Tag) -> Result<String, String> {
    let element = element(object, tag)?;
    element
        .to_str()
        .map(|s| s.trim().trim_end_matches('\0').to_string())
        .map_err(|e| format!("{}: {e}", tag_name(tag)))
}

fn numbers(
    object: &InMemDicomObject,
    tag: dicom_core::Tag,
    count: usize,
) -> Result<Vec<f64>, String> {
    let element = element(object, tag)?;
    let values = element
        .to_multi_float64()
        .map_err(|e| format!("{}: {e}", tag_name(tag)))?;
    if values.len() != count || values.iter().any(|v| !v.is_finite()) {
        return Err(format!(
            "{} holds {values:?}; it must be {count} finite numbers",
            tag_name(tag)
        ));
    }
    Ok(values)
}

fn integer(object: &InMemDicomObject, tag: dicom_core::Tag) -> Result<usize, String> {
    let element = element(object, tag)?;
    element
        .to_int::<u32>()
        .map(|v| v as usize)
        .map_err(|e| format!("{}: {e}", tag_name(tag)))
}

/// The attribute's keyword and tag, as a message names it.
fn tag_name(tag: dicom_core::Tag) -> String {
    use dicom_core::dictionary::DataDictionary;
    let name = dicom_dictionary_std::StandardDataDictionary
        .by_tag(tag)
        .map_or("", |e| e.alias);
    format!("{name} ({:04X},{:04X})", tag.group(), tag.element())
}

/// The first item of sequence `tag` in `object`, if any.
fn first_item(object: &InMemDicomObject, tag: dicom_core::Tag) -> Option<&InMemDicomObject> {
    object.element_opt(tag).ok().flatten()?.items()?.first()
}

/// An attribute from the functional groups of a multi-frame object: the frame's own group
/// first, then the shared one, then the data set's top level.
fn functional<'a>(
    object: &'a InMemDicomObject,
    frame_group: Option<&'a InMemDicomObject>,
    sequence: dicom_core::Tag,
) -> Option<&'a InMemDicomObject> {
    frame_group
        .and_then(|g| first_item(g, sequence))
        .or_else(|| {
            first_item(object, tags::SHARED_FUNCTIONAL_GROUPS_SEQUENCE)
                .and_then(|g| first_item(g, sequence))
        })
}

/// The plane and the slices (positions) of one file.
fn slices_of(file: &Path, object: &InMemDicomObject) -> Result<(Plane, Vec<Slice>), String> {
    let rows = integer(object, tags::ROWS)?;
    let columns = integer(object, tags::COLUMNS)?;
    let frames = integer(object, tags::NUMBER_OF_FRAMES).unwrap_or(1).max(1);
    let per_frame = object
        .element_opt(tags::PER_FRAME_FUNCTIONAL_GROUPS_SEQUENCE)
        .ok()
        .flatten()
        .and_then(|e| e.items());
    if per_frame.is_some_and(|items| items.len() != frames) {
        return Err(format!(
            "{frames} frames but {} per-frame functional groups",
            per_frame.map_or(0, <[_]>::len)
        ));
    }
    let mut plane = None;
    let mut slices = Vec::with_capacity(frames.min(1 << 16));
    for frame in 0..frames {
        let group = per_frame.map(|items| &items[frame]);
        let orientation_source =
            functional(object, group, tags::PLANE_ORIENTATION_SEQUENCE).unwrap_or(object);
        let measures = functional(object, group, tags::PIXEL_MEASURES_SEQUENCE).unwrap_or(object);
        let position_source =
            functional(object, group, tags::PLANE_POSITION_SEQUENCE).unwrap_or(object);
        let o = numbers(orientation_source, tags::IMAGE_ORIENTATION_PATIENT, 6)?;
        let s = numbers(measures, tags::PIXEL_SPACING, 2)?;
        let p = numbers(position_source, tags::IMAGE_POSITION_PATIENT, 3)?;
        let row = DVec3::new(o[0], o[1], o[2]);
        let column = DVec3::new(o[3], o[4], o[5]);
        if (row.length() - 1.0).abs() > 1e-3
            || (column.length() - 1.0).abs() > 1e-3
            || row.dot(column).abs() > 1e-3
        {
            return Err(format!(
                "ImageOrientationPatient {o:?} is not two orthogonal unit vectors"
            ));
        }
        if !(s[0] > 0.0 && s[1] > 0.0) {
            return Err(format!("PixelSpacing {s:?} must be positive"));
        }
        let this = Plane {
            rows,
            columns,
            row: row.normalize(),
            column: column.normalize(),
            spacing: [s[1], s[0]],
        };
        match plane {
            None => plane = Some(this),
            Some(first) if !same_plane(first, this) => {
                return Err(format!(
                    "frame {} lies in another plane than frame 1 (orientation or spacing)",
                    frame + 1
                ));
            }
            Some(_) => {}
        }
        slices.push(Slice {
            file: file.to_path_buf(),
            frame: frame as u32,
            position: DVec3::new(p[0], p[1], p[2]),
        });
    }
    let plane = plane.ok_or("no frame")?;
    if rows == 0 || columns == 0 {
        return Err(format!("the image is {columns}x{rows} pixels"));
    }
    Ok((plane, slices))
}

/// Checks the file's encapsulated pixel data, if any, for its decoder
/// ([`encapsulated::check_fragments`]).
fn check_pixel_data(object: &DefaultDicomObject) -> Result<(), String> {
    let Some(fragments) = object
        .element_opt(tags::PIXEL_DATA)
        .ok()
        .flatten()
        .and_then(|e| e.fragments())
    else {
        return Ok(());
    };
    let layout = encapsulated::Layout {
        rows: integer(object, tags::ROWS)?,
        columns: integer(object, tags::COLUMNS)?,
        samples: integer(object, tags::SAMPLES_PER_PIXEL).unwrap_or(1),
        bits: integer(object, tags::BITS_ALLOCATED)?,
    };
    encapsulated::check_fragments(object.meta().transfer_syntax(), fragments, layout)
}

fn same_plane(a: Plane, b: Plane) -> bool {
    a.rows == b.rows
        && a.columns == b.columns
        && a.row.abs_diff_eq(b.row, 1e-4)
        && a.column.abs_diff_eq(b.column, 1e-4)
        && (a.spacing[0] - b.spacing[0]).abs() <= 1e-4 * a.spacing[0]
        && (a.spacing[1] - b.spacing[1]).abs() <= 1e-4 * a.spacing[1]
}

/// The volume of one series: its slices' geometry checked, then their pixels decoded.
fn read_series(path: &Path, series: &Series) -> Result<Volume, VolumeError> {
    let mut plane: Option<(Plane, PathBuf)> = None;
    let mut slices = Vec::new();
    for file in &series.files {
        let header = open_header(file)?;
        check_decodable(header.meta().transfer_syntax())
            .map_err(|m| VolumeError::invalid(file, m))?;
        let (this, mut more) =
            slices_of(file, &header).map_err(|m| VolumeError::invalid(file, m))?;
        match &plane {
            None => plane = Some((this, file.clone())),
            Some((first, first_file)) if !same_plane(*first, this) => {
                return Err(VolumeError::invalid(
                    file,
                    format!(
                        "lies in another plane than {} (size, orientation or pixel spacing): \
                         not one series' slice",
                        first_file.display()
                    ),
                ));
            }
            Some(_) => {}
        }
        slices.append(&mut more);
    }
    let (plane, _) = plane.ok_or_else(|| VolumeError::invalid(path, "holds no slice"))?;
    let normal = plane.row.cross(plane.column);
    slices.sort_by(|a, b| a.position.dot(normal).total_cmp(&b.position.dot(normal)));
    let step = slice_step(path, &slices, normal)?;
    let count = plane.rows as u64 * plane.columns as u64 * slices.len() as u64;
    crate::budget::ensure(
        format!(
            "the {}x{}x{} series as floats",
            plane.columns,
            plane.rows,
            slices.len()
        ),
        count * 4,
    )
    .map_err(|e| VolumeError::invalid(path, e.to_string()))?;
    let mut data = Vec::with_capacity(count as usize);
    let mut decoded: Option<(PathBuf, dicom_pixeldata::DecodedPixelData<'static>)> = None;
    for slice in &slices {
        if decoded.as_ref().is_none_or(|(f, _)| *f != slice.file) {
            let object = OpenFileOptions::new()
                .open_file(&slice.file)
                .map_err(|e| VolumeError::invalid(&slice.file, format!("cannot read it: {e}")))?;
            check_pixel_data(&object).map_err(|m| VolumeError::invalid(&slice.file, m))?;
            let pixels = object
                .decode_pixel_data()
                .map_err(|e| VolumeError::invalid(&slice.file, format!("its pixel data: {e}")))?
                .to_owned();
            if pixels.samples_per_pixel() != 1 {
                return Err(VolumeError::invalid(
                    &slice.file,
                    format!(
                        "has {} samples a pixel; a scan has one",
                        pixels.samples_per_pixel()
                    ),
                ));
            }
            decoded = Some((slice.file.clone(), pixels));
        }
        let (_, pixels) = decoded.as_ref().expect("decoded just above");
        let frame: Vec<f32> = pixels.to_vec_frame(slice.frame).map_err(|e| {
            VolumeError::invalid(&slice.file, format!("frame {}: {e}", slice.frame + 1))
        })?;
        if frame.len() != plane.rows * plane.columns {
            return Err(VolumeError::invalid(
                &slice.file,
                format!(
                    "frame {} holds {} pixels, not {}x{}",
                    slice.frame + 1,
                    frame.len(),
                    plane.columns,
                    plane.rows
                ),
            ));
        }
        data.extend(frame);
    }
    Ok(Volume {
        dims: [plane.columns, plane.rows, slices.len()],
        spacing: DVec3::new(plane.spacing[0], plane.spacing[1], step),
        origin: slices[0].position,
        direction: DMat3::from_cols(plane.row, plane.column, normal),
        data,
    })
}

/// The distance between consecutive slices along `normal` (the mean, first to last), checked
/// to be even, with no slice missing, two at one place, or positions drifting sideways. One
/// slice: 1 mm.
fn slice_step(path: &Path, slices: &[Slice], normal: DVec3) -> Result<f64, VolumeError> {
    let at = |s: &Slice| s.position.dot(normal);
    let steps: Vec<f64> = slices.windows(2).map(|w| at(&w[1]) - at(&w[0])).collect();
    if steps.is_empty() {
        return Ok(1.0);
    }
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let describe = |s: &Slice| format!("{} (frame {})", s.file.display(), s.frame + 1);
    for (n, &step) in steps.iter().enumerate() {
        let (a, b) = (&slices[n], &slices[n + 1]);
        if step < 1e-3 {
            return Err(VolumeError::invalid(
                path,
                format!(
                    "two slices lie at {:.3} mm along the normal: {} and {}. Several \
                     acquisitions (echoes, phases, repeats) in one series are not read as one \
                     volume",
                    at(a),
                    describe(a),
                    describe(b)
                ),
            ));
        }
        if (step - median).abs() > (SPACING_TOLERANCE * median).max(0.01) {
            let message = if step > 1.5 * median {
                format!(
                    "a slice is missing: {step:.3} mm between {} and {}, where the series' \
                     slices are {median:.3} mm apart",
                    describe(a),
                    describe(b)
                )
            } else {
                format!(
                    "uneven slice spacing: {step:.3} mm between {} and {}, where the series' \
                     slices are {median:.3} mm apart; resample it to even spacing first",
                    describe(a),
                    describe(b)
                )
            };
            return Err(VolumeError::invalid(path, message));
        }
    }
    let first = slices[0].position;
    let last = &slices[slices.len() - 1];
    let along = last.position - first;
    let sideways = (along - along.dot(normal) * normal).length();
    if sideways > 0.01 + 1e-3 * along.length() {
        let degrees = sideways.atan2(along.dot(normal)).to_degrees();
        return Err(VolumeError::invalid(
            path,
            format!(
                "the slices' positions drift {sideways:.2} mm sideways over the series, a \
                 {degrees:.1} degree tilt of the stack against its slices (a CT gantry tilt): \
                 resample it to an orthogonal grid first"
            ),
        ));
    }
    Ok((at(last) - at(&slices[0])) / steps.len() as f64)
}

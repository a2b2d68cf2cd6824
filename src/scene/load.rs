//! Reading scene files: RON parsing, then every check of `docs/scene-format.md`
//! (see [`super::check`]), with errors that name the file, line and column.

use std::path::Path;

use serde::Deserialize;

use super::check::{Finding, check, check_format};
use super::error::SceneError;
use super::locate::ValuePositions;
use super::types::Scene;

/// A scene that passed every check, and the warnings reading it gave (one per clockwise
/// polygon that was reversed), each formatted like an error: `file:line:col: place: problem`.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    pub scene: Scene,
    pub warnings: Vec<String>,
}

/// Just the `format` of a scene text, read while ignoring everything else, so that a file of
/// another format is reported as such rather than by its first unknown field.
#[derive(Deserialize)]
#[serde(rename = "Scene")]
struct FormatOnly {
    format: u32,
}

/// Parses and checks the text of a scene file; `file` names it in errors and warnings.
///
/// Contract: returns `Ok` only for a scene that passes every check of `docs/scene-format.md`,
/// with clockwise polygons reversed to counter-clockwise (and a warning for each). Unknown,
/// missing or duplicate fields and RON syntax errors are [`SceneError::Syntax`] with ron's
/// position; a text of another `format` is [`SceneError::Invalid`] at the `format` value even
/// if the rest does not fit format 1. Never panics, whatever the text.
pub fn parse_scene(text: &str, file: &str) -> Result<Loaded, SceneError> {
    let mut scene: Scene = match ron::from_str(text) {
        Ok(scene) => scene,
        Err(error) => {
            if let Ok(FormatOnly { format }) = ron::from_str(text)
                && let Err(finding) = check_format(format)
            {
                return Err(invalid(finding, text, file));
            }
            return Err(SceneError::Syntax {
                file: file.to_owned(),
                line: error.span.start.line,
                col: error.span.start.col,
                message: error.code.to_string(),
            });
        }
    };
    match check(&mut scene) {
        Ok(findings) if findings.is_empty() => Ok(Loaded {
            scene,
            warnings: Vec::new(),
        }),
        Ok(findings) => {
            let positions = ValuePositions::scan(text);
            let warnings = findings
                .into_iter()
                .map(|finding| invalid_at(finding, &positions, file).to_string())
                .collect();
            Ok(Loaded { scene, warnings })
        }
        Err(finding) => Err(invalid(finding, text, file)),
    }
}

/// The memory reading a scene takes per byte of its file, for the memory budget
/// ([`crate::budget`]): the text, its parsed values and the position index of every value.
const SCENE_BYTES_PER_BYTE: u64 = 16;

/// Reads and checks the scene file at `path`, as [`parse_scene`]; errors name the path as given.
/// A file that is not regular, not UTF-8 or too large for the memory budget is refused before
/// it is parsed ([`crate::io::files::read_text`]).
pub fn load_scene(path: &Path) -> Result<Loaded, SceneError> {
    let file = path.display().to_string();
    // Parsing and checking a scene takes about ten times its text's size.
    match crate::io::files::read_text(path, SCENE_BYTES_PER_BYTE) {
        Ok(text) => parse_scene(&text, &file),
        Err(cause) => Err(SceneError::Io {
            file,
            action: "read",
            cause,
        }),
    }
}

fn invalid(finding: Finding, text: &str, file: &str) -> SceneError {
    invalid_at(finding, &ValuePositions::scan(text), file)
}

fn invalid_at(finding: Finding, positions: &ValuePositions, file: &str) -> SceneError {
    let at = positions.locate(&finding.path);
    SceneError::Invalid {
        file: file.to_owned(),
        line: at.line,
        col: at.col,
        place: finding.place,
        problem: finding.problem,
    }
}

//! Errors of reading and writing scene files.

use std::fmt;

/// The part of a scene a semantic error or warning is about.
#[derive(Clone, Debug, PartialEq)]
pub enum Place {
    /// The scene as a whole (`format`, `branches`).
    Scene,
    /// The global `field` parameters.
    Field,
    /// The `camera` start pose.
    Camera,
    /// A branch, by index and name.
    Branch { index: usize, name: String },
    /// A section, by its branch's index and name, its index, and its arc length `s`.
    Section {
        branch: usize,
        branch_name: String,
        index: usize,
        s: f64,
    },
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Scene => f.write_str("scene"),
            Place::Field => f.write_str("field"),
            Place::Camera => f.write_str("camera"),
            Place::Branch { index, name } => write!(f, "branch {index} {name:?}"),
            Place::Section {
                branch,
                branch_name,
                index,
                s,
            } => write!(
                f,
                "branch {branch} {branch_name:?}, section {index} (s = {s})"
            ),
        }
    }
}

/// Why a scene file could not be read or written. Every variant names the file; those about
/// its text also give the line and column (from 1, columns in chars).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read or written.
    #[error("{file}: cannot {action}: {cause}")]
    Io {
        file: String,
        action: &'static str,
        /// Not a `source`: the message already includes it.
        cause: std::io::Error,
    },
    /// The text is not RON, or does not have the shape of a format-1 scene (unknown, missing or
    /// duplicate field, wrong type, out-of-range integer); position and message from ron.
    #[error("{file}:{line}:{col}: {message}")]
    Syntax {
        file: String,
        line: usize,
        col: usize,
        message: String,
    },
    /// The scene breaks a check of `docs/scene-format.md`; the position is that of the
    /// offending value (or of its nearest enclosing value).
    #[error("{file}:{line}:{col}: {place}: {problem}")]
    Invalid {
        file: String,
        line: usize,
        col: usize,
        place: Place,
        problem: String,
    },
}

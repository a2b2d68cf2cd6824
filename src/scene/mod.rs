//! Scenes: the format-1 data types, reading with every check of `docs/scene-format.md`, writing.
//!
//! - [`parse_scene`] / [`load_scene`]: RON text or file to a checked [`Scene`] plus warnings.
//! - [`write_scene`] / [`save_scene`]: a [`Scene`] to pretty RON text, or atomically to a file.
//! - [`rename_branches`]: a scene text with branches renamed, every other byte kept.
//! - [`SceneError`]: every error names the file, and line:col where the text is at fault.

mod check;
mod error;
mod load;
mod locate;
mod rename;
mod save;
mod types;

pub use check::{
    MAX_LENGTH, MAX_POLYGON_VERTICES, MIN_LENGTH, ORTHOGONALITY_TOLERANCE, SUPPORTED_FORMAT,
    UNIT_TOLERANCE,
};
pub use error::{Place, SceneError};
pub use load::{Loaded, load_scene, parse_scene};
pub use rename::{RenameError, branch_index, rename_branches};
pub use save::{save_scene, write_scene};
pub use types::{Branch, CameraStart, Field, Scene, Section, Vec2, Vec3};

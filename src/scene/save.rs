//! Writing scene files.

use std::path::Path;

use crate::io::files::write_atomically;

use super::error::SceneError;
use super::types::Scene;

/// The scene as pretty RON with struct names, in the layout of the example in
/// `docs/scene-format.md`. For a scene that passes the checks, [`super::parse_scene`] of the
/// result gives back an equal scene (floats are written in Rust's shortest round-trip form).
pub fn write_scene(scene: &Scene) -> String {
    let config = ron::ser::PrettyConfig::new().struct_names(true);
    // Serialising plain structs of numbers, strings, options and vectors into a String has no
    // way to fail: no maps with non-string keys, no custom Serialize impls, no I/O.
    ron::ser::to_string_pretty(scene, config).expect("a Scene always serialises to RON")
}

/// Writes [`write_scene`] of `scene` to `path` atomically ([`crate::io::files::write_atomically`]):
/// `path` holds either its old content or the whole new one. The scene is written as given,
/// unchecked.
pub fn save_scene(scene: &Scene, path: &Path) -> Result<(), SceneError> {
    write_atomically(path, write_scene(scene).as_bytes()).map_err(|cause| SceneError::Io {
        file: path.display().to_string(),
        action: "write",
        cause,
    })
}

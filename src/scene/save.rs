//! Writing scene files.

use std::io::Write;
use std::path::{Path, PathBuf};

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

/// Writes [`write_scene`] of `scene` to `path` atomically: into a temporary file in the same
/// directory, flushed to disk, then renamed over `path`, so that `path` holds either its old
/// content or the whole new one, never a part. The scene is written as given, unchecked.
pub fn save_scene(scene: &Scene, path: &Path) -> Result<(), SceneError> {
    let text = write_scene(scene);
    let temporary = temporary_path(path);
    let io_error = |action, source| SceneError::Io {
        file: path.display().to_string(),
        action,
        source,
    };
    let written = std::fs::File::create(&temporary).and_then(|mut file| {
        file.write_all(text.as_bytes())?;
        file.sync_all()
    });
    if let Err(source) = written {
        // The temporary file may not exist; nothing more to do if removing it fails.
        let _ = std::fs::remove_file(&temporary);
        return Err(io_error("write", source));
    }
    std::fs::rename(&temporary, path).map_err(|source| {
        let _ = std::fs::remove_file(&temporary);
        io_error("replace", source)
    })
}

/// `dir/.name.tmp-<pid>` next to `dir/name`: same directory (so the rename stays within one
/// file system), hidden, and distinct per process.
fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene.ron".into());
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

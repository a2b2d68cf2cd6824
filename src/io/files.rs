//! Files a command reads and writes, so that no input is ever lost and no output half-written.
//!
//! Every command checks its outputs with [`check_outputs`] before it computes anything: an
//! output may not be one of the command's inputs (compared by file identity, so a second name,
//! a hard link or a symbolic link to an input is caught too), two outputs may not be one file,
//! each must end in an extension of what is written into it, and its folder must exist. Then
//! [`write_atomically`] writes each: a regular file (or a new one) through a temporary file
//! beside it renamed over it, so it holds its old content or the whole new one; anything else
//! (a device such as `/dev/null`, a FIFO) in place, since renaming over it would replace the
//! node itself with a regular file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The bytes of the input file at `path`, read whole. Refused before anything is read: what is
/// not a regular file (a FIFO would block until a writer comes, a device such as `/dev/zero`
/// never ends), and a file larger than `per_byte` times its size fits in the memory budget
/// ([`crate::budget`]; `per_byte` is what reading it takes per byte of the file, e.g. a scene
/// parsed into its types). Exactly the file's length is read.
pub fn read_input(path: &Path, per_byte: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    // Looked at before it is opened: opening a FIFO to read waits for a writer.
    let metadata = std::fs::metadata(path)?;
    if !metadata.is_file() {
        let what = if metadata.is_dir() {
            "a directory"
        } else {
            "not a regular file (a device, FIFO or socket)"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("is {what}; inputs must be files"),
        ));
    }
    let file = std::fs::File::open(path)?;
    let length = file.metadata()?.len();
    crate::budget::ensure("reading it", length.saturating_mul(per_byte))
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::OutOfMemory, e.to_string()))?;
    let mut bytes = Vec::with_capacity(length as usize);
    file.take(length).read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// The text file at `path`, read by [`read_input`]: UTF-8, a leading byte-order mark (as
/// Windows editors write) dropped.
pub fn read_text(path: &Path, per_byte: u64) -> std::io::Result<String> {
    let bytes = read_input(path, per_byte)?;
    let text = String::from_utf8(bytes).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "is not UTF-8 text (byte {} is not)",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(rest) => rest.to_owned(),
        None => text,
    })
}

/// What a command is about to write, checked by [`check_outputs`].
#[derive(Clone, Copy, Debug)]
pub struct Output<'a> {
    /// The option that names it in messages (`-o`, `--csv`), or what it is (`the truth table`).
    pub flag: &'a str,
    pub path: &'a Path,
    /// The extensions it may have, lower case, without the dot; empty for any.
    pub extensions: &'a [&'a str],
}

/// Why an output was refused.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error(
        "{flag} {path}: this is the input {input}; writing it would replace the file being read \
         (choose another output name)"
    )]
    IsInput {
        flag: String,
        path: String,
        input: String,
    },
    #[error("{flag} {path} and {other} {other_path} are the same file; give each output its own")]
    SameFile {
        flag: String,
        path: String,
        other: String,
        other_path: String,
    },
    #[error("{flag} {path}: {what} is written here; name it {expected}")]
    Extension {
        flag: String,
        path: String,
        what: String,
        expected: String,
    },
    #[error("{flag} {path}: the folder {folder} does not exist")]
    NoFolder {
        flag: String,
        path: String,
        folder: String,
    },
    #[error("{flag} {path}: is a directory, not a file")]
    Directory { flag: String, path: String },
}

/// Refuses, before any work is done, outputs that would lose data or could not be written:
/// an output that is one of `inputs` (by file identity), two outputs that are one file, a
/// file's extension not among the output's [`Output::extensions`], an existing directory, a
/// folder that does not exist. The path `-` (standard output) passes, and so does an existing
/// device or FIFO (`/dev/null`) whatever its name: it is written in place.
pub fn check_outputs(inputs: &[&Path], outputs: &[Output<'_>]) -> Result<(), OutputError> {
    let input_ids: Vec<_> = inputs.iter().map(|p| (p, identity(p))).collect();
    let mut seen: Vec<(&Output<'_>, Identity)> = Vec::with_capacity(outputs.len());
    for output in outputs {
        if output.path.as_os_str() == "-" {
            continue;
        }
        let id = identity(output.path);
        match id {
            Identity::Existing {
                kind: Kind::Directory,
                ..
            } => {
                return Err(OutputError::Directory {
                    flag: output.flag.into(),
                    path: output.path.display().to_string(),
                });
            }
            Identity::Existing {
                kind: Kind::Other, ..
            } => {}
            _ => check_extension(output)?,
        }
        if let Identity::Absent(None) = id {
            let folder = match output.path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.display().to_string(),
                _ => ".".into(),
            };
            return Err(OutputError::NoFolder {
                flag: output.flag.into(),
                path: output.path.display().to_string(),
                folder,
            });
        }
        if let Some((input, _)) = input_ids.iter().find(|(_, i)| i.same(&id)) {
            return Err(OutputError::IsInput {
                flag: output.flag.into(),
                path: output.path.display().to_string(),
                input: input.display().to_string(),
            });
        }
        if let Some((other, _)) = seen.iter().find(|(_, i)| i.same(&id)) {
            return Err(OutputError::SameFile {
                flag: other.flag.into(),
                path: other.path.display().to_string(),
                other: output.flag.into(),
                other_path: output.path.display().to_string(),
            });
        }
        seen.push((output, id));
    }
    Ok(())
}

/// Whether `output`'s file name ends in one of its extensions (which may have a dot of their
/// own, as `nii.gz`), in any case.
fn check_extension(output: &Output<'_>) -> Result<(), OutputError> {
    let name = output
        .path
        .file_name()
        .map(|n| n.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if output
        .extensions
        .iter()
        .any(|e| name.ends_with(&format!(".{e}")))
    {
        return Ok(());
    }
    let names: Vec<String> = output.extensions.iter().map(|e| format!(".{e}")).collect();
    let expected = match names.split_last() {
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
        None => return Ok(()),
    };
    Err(OutputError::Extension {
        flag: output.flag.into(),
        path: output.path.display().to_string(),
        what: describe(output.extensions),
        expected,
    })
}

/// What a file of these extensions holds, for messages.
fn describe(extensions: &[&str]) -> String {
    let kind = |e: &str| match e {
        "ron" => "a scene (RON)",
        "csv" => "CSV",
        "png" => "a PNG image",
        "svg" => "an SVG image",
        "mha" | "nrrd" | "nii" | "nii.gz" => "a volume",
        "stl" | "ply" | "obj" => "a mesh",
        "vtp" => "VTK PolyData",
        "mrk.json" => "Slicer markups",
        "mp4" | "webm" => "a video",
        _ => "this kind of file",
    };
    let mut kinds: Vec<&str> = extensions.iter().map(|e| kind(e)).collect();
    kinds.dedup();
    kinds.join(" or ")
}

/// Which file a path names, for comparing paths that may be spelled differently.
#[derive(Debug)]
enum Identity {
    /// An existing file: its device and inode (Unix), else its canonical path.
    Existing { key: FileKey, kind: Kind },
    /// A path that does not exist: its canonical folder joined with its name, or `None`
    /// when the folder does not exist either.
    Absent(Option<PathBuf>),
}

/// Device and inode on Unix, where they tell hard links apart; elsewhere the canonical path.
#[cfg(unix)]
type FileKey = (u64, u64);
#[cfg(not(unix))]
type FileKey = PathBuf;

impl Identity {
    fn same(&self, other: &Identity) -> bool {
        match (self, other) {
            (Identity::Existing { key: a, .. }, Identity::Existing { key: b, .. }) => a == b,
            (Identity::Absent(Some(a)), Identity::Absent(Some(b))) => a == b,
            _ => false,
        }
    }
}

/// What an existing path is, by the rules of [`write_atomically`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    File,
    Directory,
    /// A device, FIFO or socket.
    Other,
}

fn identity(path: &Path) -> Identity {
    match std::fs::metadata(path) {
        Ok(metadata) => Identity::Existing {
            key: file_key(path, &metadata),
            kind: if metadata.is_file() {
                Kind::File
            } else if metadata.is_dir() {
                Kind::Directory
            } else {
                Kind::Other
            },
        },
        Err(_) => {
            let folder = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            let canonical = std::fs::canonicalize(folder)
                .ok()
                .filter(|f| f.is_dir())
                .zip(path.file_name())
                .map(|(f, name)| f.join(name));
            Identity::Absent(canonical)
        }
    }
}

#[cfg(unix)]
fn file_key(_path: &Path, metadata: &std::fs::Metadata) -> FileKey {
    use std::os::unix::fs::MetadataExt;
    (metadata.dev(), metadata.ino())
}

#[cfg(not(unix))]
fn file_key(path: &Path, _metadata: &std::fs::Metadata) -> FileKey {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

/// Writes `bytes` to `path` so that nothing is ever half-written. A regular file, or a path
/// that does not exist yet, is written into a temporary file in the same folder, flushed to
/// disk and renamed over it: `path` then holds either its old content or the whole new one,
/// and keeps its permissions; through a symbolic link, the file it points to is replaced and
/// the link kept. Anything else that exists (a device such as `/dev/null`, a FIFO) is written
/// in place, and every write error (`/dev/full`'s "no space") is reported. A directory is
/// refused. The temporary file is removed on failure.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory",
        )),
        Ok(m) if !m.is_file() => {
            let mut file = std::fs::OpenOptions::new().write(true).open(path)?;
            file.write_all(bytes)?;
            file.flush()
        }
        existing => {
            let target = match existing {
                Ok(_) => std::fs::canonicalize(path)?,
                Err(_) => path.to_path_buf(),
            };
            let temporary = temporary_path(&target);
            let written = std::fs::File::create(&temporary)
                .and_then(|mut file| {
                    file.write_all(bytes)?;
                    if let Ok(m) = &existing {
                        file.set_permissions(m.permissions())?;
                    }
                    file.sync_all()
                })
                .and_then(|()| std::fs::rename(&temporary, &target));
            if written.is_err() {
                // The temporary file may not exist; nothing more to do if removing it fails.
                let _ = std::fs::remove_file(&temporary);
            }
            written
        }
    }
}

/// Moves the finished file `staged` (written beside `target`, see [`temporary_path`]) to
/// `target` by the rules of [`write_atomically`]: renamed over a regular file or a new path,
/// copied into anything else, and removed afterwards either way.
pub fn commit(staged: &Path, target: &Path) -> std::io::Result<()> {
    let moved = match std::fs::metadata(target) {
        Ok(m) if m.is_dir() => Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory",
        )),
        Ok(m) if !m.is_file() => std::fs::read(staged).and_then(|b| write_atomically(target, &b)),
        Ok(_) => std::fs::canonicalize(target).and_then(|t| std::fs::rename(staged, t)),
        Err(_) => std::fs::rename(staged, target),
    };
    // Gone already when it was renamed; a failure to remove it loses nothing.
    let _ = std::fs::remove_file(staged);
    moved
}

/// `dir/.name.tmp-<pid>` next to `dir/name`: same directory (so the rename stays within one
/// file system), hidden, and distinct per process.
pub fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

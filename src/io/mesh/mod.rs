//! Mesh files: STL ([`stl`]), VTK XML PolyData ([`vtp`] reads, [`vtp_write`] writes), PLY
//! ([`ply`]) and OBJ ([`obj`]). Every writer takes the mesh in LPS and writes it in the frame
//! asked for, saying which ([`crate::io::coordinates`]); every reader refuses, with the file
//! and what is wrong ([`MeshError`]), a mesh whose triangles point past its vertices.

pub mod obj;
pub mod ply;
pub mod stl;
pub mod vtp;
pub mod vtp_write;

use std::path::{Path, PathBuf};

pub use vtp::{PointArray, PolyData, read_vtp};

/// A mesh file that could not be read or written: the file, and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("{}: {cause}", path.display())]
    Io {
        path: PathBuf,
        /// Not a `source`: the message already includes it, and would say it twice.
        cause: std::io::Error,
    },
    #[error("{}: {message}", path.display())]
    Format { path: PathBuf, message: String },
}

impl MeshError {
    /// A format error in `path`.
    pub fn format(path: &Path, message: impl Into<String>) -> MeshError {
        MeshError::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, cause: std::io::Error) -> MeshError {
        MeshError::Io {
            path: path.to_path_buf(),
            cause,
        }
    }
}

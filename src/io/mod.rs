//! File formats: the bytes angioscope reads and writes, each format's reader and writer in one
//! place, and how every file is read and written ([`files`]: inputs read whole within the
//! memory budget, outputs checked before anything is computed and written whole or not at
//! all).
//!
//! - [`volume`]: images, MetaImage, NIfTI-1, NRRD (3D Slicer's segmentations too) and DICOM;
//! - [`mesh`]: surfaces and polylines, STL, VTK PolyData, PLY and OBJ, written in the frame
//!   [`coordinates`] names (LPS or RAS);
//! - [`simvascular`]: SimVascular's paths and contour groups;
//! - [`png`]: images out, frames and plots.
//!
//! What the files hold in memory lives below this module, each type with its own operations
//! ([`crate::volume::Volume`], [`crate::geometry::TriangleMesh`]); what is made of a file's
//! contents lives above it, in the module that makes it ([`crate::import`] a scene of
//! SimVascular's paths, [`crate::reconstruct`] a scene of an image,
//! [`crate::analysis::skeleton_export`] the centreline samples it writes through
//! [`mesh::vtp_write`]). Scene files are angioscope's own format and [`crate::scene`]'s.

pub mod coordinates;
pub mod files;
pub mod mesh;
pub mod png;
pub mod simvascular;
pub mod volume;

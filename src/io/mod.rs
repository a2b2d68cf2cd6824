//! File formats: the bytes angioscope reads and writes, each format's reader and writer in one
//! place, and the way every file is read and written ([`files`]: inputs read without loss,
//! outputs written whole or not at all).

pub mod coordinates;
pub mod files;
pub mod mesh;
pub mod png;
pub mod simvascular;
pub mod volume;

//! Models from other programs' vessel descriptions: [`crate::io::simvascular`] reads
//! SimVascular's paths (`.pth`) and contour groups (`.ctgr`), [`project`] makes a scene of
//! them, each contour fitted as reconstruction fits the contours it finds in images.

pub mod project;

//! The library on the CPU: the field against its golden values and properties, scenes and
//! their checks, geometry, analysis (area, lesions, meshes, validation), navigation, the
//! explorer's logic, phantoms and reconstruction, and the modules' layering. One test binary,
//! so that one link serves them all and libtest runs them side by side.

#[path = "../common/mod.rs"]
mod common;

mod accel;
mod adaptive_mesh;
mod area;
mod collision;
mod curvature_map;
mod dicom;
mod distance;
mod explorer;
mod export;
mod field_properties;
mod fit;
mod geometry;
mod golden;
mod layering;
mod mesh;
mod navigation;
mod partial_volume;
mod phantom_image;
mod phantom_truth;
mod phantoms;
mod reconstruct;
mod scene_load;
mod segment;
mod simvascular;
mod validate;
mod volume;

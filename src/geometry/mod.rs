//! Geometry the field and its tools stand on.

pub mod polygon;

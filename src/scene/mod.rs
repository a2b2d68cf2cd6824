//! Scenes: the format-1 data types, reading with every check of `docs/scene-format.md`, writing.

mod locate;
mod types;

pub use locate::Position;
pub use types::{Branch, CameraStart, Field, Scene, Section, Vec2, Vec3};

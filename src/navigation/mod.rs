//! Navigation in the lumen: collision by the field ([`collision`]).

pub mod collision;

pub use collision::{Sweep, move_camera, sweep};

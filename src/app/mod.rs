//! The explorer, the program users open: its state and logic ([`Explorer`], free of windows
//! and GPUs), input ([`input`]) and scripts ([`script`]), the egui panels ([`ui`]) and the
//! window that puts them on screen ([`window`], in three parts: the window and its surface,
//! the compositor, the session of the explorer it runs).

pub mod blit;
mod compositor;
pub mod explorer;
mod gamepads;
pub mod input;
pub mod recorder;
pub mod refine;
pub mod script;
mod session;
mod surface;
pub mod ui;
pub mod window;

pub use explorer::{Explorer, RenderScale};
pub use input::{Command, InputEvent, InputState, Key};
pub use recorder::{RecordSettings, Recorder};
pub use script::{Script, ScriptError};
pub use window::{Ending, ViewOptions, run};

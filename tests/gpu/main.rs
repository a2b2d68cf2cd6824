//! The GPU code on a real Vulkan adapter (lavapipe on machines without a GPU): the WGSL field
//! against the float64 one, the rendered views, recordings, and the explorer's window under
//! Xvfb.

#[path = "../common/mod.rs"]
mod common;

mod gpu_parity;
mod hinted;
mod record;
mod reference;
mod render;
mod shared;
mod tint;
mod window;

//! One renderer per committed scene for the whole test binary: building one (the grid, the
//! hint mesh, the pipelines) takes seconds on lavapipe, and many tests draw the same scenes.
//! A test holds the renderer's lock while it draws, since a draw writes its uniforms; tests
//! that change a renderer (its tint, its route) build their own.

use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard, OnceLock};

use crate::common;

use angioscope::field::VesselField;
use angioscope::render::{Gpu, Renderer};
use angioscope::scene::Scene;

pub struct Shared {
    pub gpu: Gpu,
    pub scene: Scene,
    pub field: VesselField,
    renderer: Mutex<Renderer>,
}

impl Shared {
    /// The renderer, locked (a test that failed while holding it leaves it usable).
    pub fn renderer(&self) -> MutexGuard<'_, Renderer> {
        self.renderer.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The committed scene `name` with its field and renderer, built on first use.
pub fn shared(name: &str) -> &'static Shared {
    static BUILT: OnceLock<Mutex<HashMap<String, &'static Shared>>> = OnceLock::new();
    let mut built = BUILT
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    built.entry(name.to_string()).or_insert_with(|| {
        let scene = common::scene(name);
        let field = VesselField::new(&scene).unwrap();
        let gpu = Gpu::headless().unwrap();
        let renderer = Mutex::new(Renderer::new(&gpu, &field, &scene).unwrap());
        Box::leak(Box::new(Shared {
            gpu,
            scene,
            field,
            renderer,
        }))
    })
}

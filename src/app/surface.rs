//! The explorer's window and the wgpu surface that shows it: opened together with the GPU
//! that can draw into it, resized with the window, and the swapchain image each frame is
//! presented in.

use std::sync::Arc;

use anyhow::{Context as _, Result, anyhow};
use winit::dpi::PhysicalSize;
use winit::error::ExternalError;
use winit::event_loop::ActiveEventLoop;
use winit::window::{CursorGrabMode, Window};

use crate::render::Gpu;

/// A window and its surface, configured at the window's size.
pub struct Surface {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
}

impl Surface {
    /// Opens a window titled `title` of inner size `size` (pixels), and the GPU that draws
    /// into it. The surface's format is a non-sRGB one where it offers any.
    pub fn open(
        event_loop: &ActiveEventLoop,
        title: &str,
        size: (u32, u32),
    ) -> Result<(Surface, Gpu)> {
        let attributes = Window::default_attributes()
            .with_title(title)
            .with_inner_size(PhysicalSize::new(size.0, size.1));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .context("cannot create the window")?,
        );
        let instance = wgpu::Instance::new(
            wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(window.clone())),
        );
        let surface = instance
            .create_surface(window.clone())
            .context("cannot draw into the window (no surface)")?;
        let gpu = Gpu::for_surface(&instance, &surface)?;
        let size = window.inner_size();
        let caps = surface.get_capabilities(&gpu.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| !f.is_srgb())
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| anyhow!("the window's surface offers no format on {}", gpu.name()))?;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let surface = Surface {
            window,
            surface,
            config,
        };
        Ok((surface, gpu))
    }

    pub fn window(&self) -> &Window {
        &self.window
    }

    /// The swapchain's format.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.config.format
    }

    /// The swapchain's size, pixels: the window's inner size, at least 1 x 1.
    pub fn size(&self) -> (u32, u32) {
        (self.config.width, self.config.height)
    }

    /// Follows the window to its new inner size.
    pub fn resize(&mut self, gpu: &Gpu, size: PhysicalSize<u32>) {
        self.config.width = size.width.max(1);
        self.config.height = size.height.max(1);
        self.surface.configure(&gpu.device, &self.config);
    }

    /// The swapchain image to draw this frame into; `None` skips showing the frame (an
    /// outdated or lost surface is configured again for the next one).
    pub fn next_image(&mut self, gpu: &Gpu) -> Option<wgpu::SurfaceTexture> {
        match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => Some(f),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&gpu.device, &self.config);
                None
            }
            _ => None,
        }
    }

    /// Shows `image`, drawn and submitted, in the window.
    pub fn present(&self, gpu: &Gpu, image: wgpu::SurfaceTexture) {
        self.window.pre_present_notify();
        gpu.queue.present(image);
    }

    /// Captures the cursor for looking around (locked to the window, else confined to it)
    /// or releases it; it is hidden while captured even where the grab fails.
    pub fn capture_cursor(&self, on: bool) -> Result<(), ExternalError> {
        let grab = if on {
            self.window
                .set_cursor_grab(CursorGrabMode::Locked)
                .or_else(|_| self.window.set_cursor_grab(CursorGrabMode::Confined))
        } else {
            self.window.set_cursor_grab(CursorGrabMode::None)
        };
        self.window.set_cursor_visible(!on);
        grab
    }
}

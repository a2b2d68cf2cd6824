//! The GPU device, headless or for a window.

use wgpu::{Adapter, Device, Queue};

/// No usable GPU adapter, or the device could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found ({0}). Install the GPU's Vulkan, Metal or DirectX 12 driver; on a \
         machine without a GPU, Mesa's lavapipe CPU Vulkan driver works (Debian/Ubuntu: \
         apt-get install mesa-vulkan-drivers libvulkan1, or run ./setup.sh)"
    )]
    NoAdapter(String),
    #[error("the GPU adapter {adapter} could not open a device: {reason}")]
    NoDevice { adapter: String, reason: String },
    #[error("the GPU did not finish its work: {0}")]
    Lost(String),
    #[error("invalid camera: {0}")]
    Camera(String),
    #[error("the GPU refused to {what}: {message}")]
    Refused { what: String, message: String },
}

/// An open GPU device and its queue.
pub struct Gpu {
    pub adapter: Adapter,
    pub device: Device,
    pub queue: Queue,
}

impl Gpu {
    /// A device with no window: for `render`, `bench`, tests. Takes the adapter wgpu
    /// prefers (a real GPU before a CPU one); `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` choose
    /// another, as wgpu documents.
    pub fn headless() -> Result<Gpu, GpuError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        Gpu::open(adapter)
    }

    /// A device that can draw to `surface`, from `instance`.
    pub fn for_surface(
        instance: &wgpu::Instance,
        surface: &wgpu::Surface<'_>,
    ) -> Result<Gpu, GpuError> {
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(surface),
            ..Default::default()
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        Gpu::open(adapter)
    }

    fn open(adapter: Adapter) -> Result<Gpu, GpuError> {
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("angioscope"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoDevice {
            adapter: adapter_name(&adapter),
            reason: e.to_string(),
        })?;
        Ok(Gpu {
            adapter,
            device,
            queue,
        })
    }

    /// Runs `f` with wgpu's validation and out-of-memory errors captured, so that a frame too
    /// large for the adapter, say, is an error that says so instead of a panic. `what` says
    /// what `f` does ("render a 8192x8192 frame").
    pub fn checked<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T, GpuError> {
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let value = f();
        let errors = [
            pollster::block_on(validation.pop()),
            pollster::block_on(memory.pop()),
        ];
        match errors.into_iter().flatten().next() {
            Some(e) => Err(GpuError::Refused {
                what: what.to_string(),
                message: e.to_string(),
            }),
            None => Ok(value),
        }
    }

    /// The adapter's name and driver, as benchmarks report it.
    pub fn name(&self) -> String {
        adapter_name(&self.adapter)
    }
}

fn adapter_name(adapter: &Adapter) -> String {
    let info = adapter.get_info();
    format!(
        "{} ({:?}, {} {})",
        info.name, info.backend, info.driver, info.driver_info
    )
}

//! A headless device: the first adapter the environment allows, with the optional features a
//! caller can use where the adapter has them.

/// Why no device could be had.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    #[error("no GPU adapter ({0}); for software rendering install Mesa's lavapipe and set WGPU_BACKEND=vulkan")]
    NoAdapter(String),
    #[error("the adapter {adapter} refused a device: {reason}")]
    RequestDevice { adapter: String, reason: String },
}

/// An adapter's device and queue, and what the adapter is.
pub struct HeadlessDevice {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

/// What to ask of the device.
#[derive(Debug, Clone, Copy)]
pub struct DeviceOptions {
    /// wgpu's validation and debug layers (slower; for tests that hunt API misuse).
    pub validation: bool,
    /// Features enabled where the adapter offers them, and silently left out where not (the
    /// generator's subgroup kernels, say; callers check `device.features()`).
    pub optional_features: wgpu::Features,
}

impl Default for DeviceOptions {
    /// No validation; subgroup operations where the adapter has them (the generator's GRU
    /// recurrence uses them; the renderer needs nothing optional).
    fn default() -> Self {
        Self {
            validation: false,
            optional_features: wgpu::Features::SUBGROUP,
        }
    }
}

/// Opens the first adapter the environment allows (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME` are
/// honoured, high performance preferred) and a device with the adapter's own limits, so that
/// one device serves both the generator (storage buffers) and the renderer (texture sizes).
pub fn headless_device(options: DeviceOptions) -> Result<HeadlessDevice, DeviceError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if options.validation {
        desc.flags |= wgpu::InstanceFlags::VALIDATION | wgpu::InstanceFlags::DEBUG;
    }
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .map_err(|e| DeviceError::NoAdapter(e.to_string()))?;
    let info = adapter.get_info();
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("gesticulate headless"),
        required_features: adapter.features() & options.optional_features,
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| DeviceError::RequestDevice {
        adapter: info.name.clone(),
        reason: e.to_string(),
    })?;
    Ok(HeadlessDevice {
        device,
        queue,
        info,
    })
}

//! A headless device for the CLI, benchmarks and tests (the web app brings its own).

use crate::error::GpuError;

/// An adapter's device and queue.
pub struct HeadlessDevice {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
}

/// Opens the first adapter the environment allows (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME` are
/// honoured), with validation layers when `validation` is set, and with subgroup operations
/// where the adapter has them (the GRU recurrence uses them, see `recurrent`).
pub fn headless_device(validation: bool) -> Result<HeadlessDevice, GpuError> {
    headless_device_with(validation, wgpu::Features::SUBGROUP)
}

/// [`headless_device`] asking for those of `optional_features` the adapter offers (none:
/// the generator's portable kernels only).
pub fn headless_device_with(
    validation: bool,
    optional_features: wgpu::Features,
) -> Result<HeadlessDevice, GpuError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if validation {
        desc.flags |= wgpu::InstanceFlags::VALIDATION | wgpu::InstanceFlags::DEBUG;
    }
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        ..Default::default()
    }))
    .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
    let info = adapter.get_info();
    let required_features = adapter.features() & optional_features;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("gesticulate headless"),
        required_features,
        ..Default::default()
    }))
    .map_err(|e| GpuError::RequestDevice {
        adapter: info.name.clone(),
        reason: e.to_string(),
    })?;
    Ok(HeadlessDevice {
        device,
        queue,
        info,
    })
}

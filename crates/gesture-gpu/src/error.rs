//! Errors of the GPU generator.

use gesture_model::ModelError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum GpuError {
    #[error("{0}; use the CPU generator instead")]
    Device(#[from] gpu_device::DeviceError),
    #[error("the GPU generator does not support this architecture: {0}")]
    Unsupported(String),
    #[error("reading results back from the GPU: {0}")]
    Readback(#[from] gpu_device::ReadbackError),
    #[error(transparent)]
    Model(#[from] ModelError),
}

//! Errors of the GPU generator.

use gesture_model::ModelError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum GpuError {
    #[error("no GPU adapter found ({0}); use the CPU generator instead")]
    NoAdapter(String),
    #[error("requesting a device from {adapter}: {reason}")]
    RequestDevice { adapter: String, reason: String },
    #[error("the GPU generator does not support this architecture: {0}")]
    Unsupported(String),
    #[error("reading results back from the GPU: {0}")]
    Readback(String),
    #[error(transparent)]
    Model(#[from] ModelError),
}

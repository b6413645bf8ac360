//! Errors of loading and running a model; each names the file, field or tensor at fault.

use thiserror::Error;

/// What went wrong loading a model or running it.
#[derive(Debug, Error)]
pub enum ModelError {
    /// The message carries the I/O error itself (not as a `source`), so that error chains
    /// printed cause by cause do not repeat it.
    #[error("cannot read {path}: {io}")]
    Io { path: String, io: std::io::Error },
    #[error("manifest is not valid JSON for this format: {0}")]
    ManifestJson(#[from] serde_json::Error),
    #[error("manifest field `{field}`: {reason}")]
    Manifest { field: String, reason: String },
    #[error("weights file sha256 is {actual}, the manifest expects {expected}")]
    Checksum { expected: String, actual: String },
    #[error("weights file is not a valid safetensors file: {0}")]
    Safetensors(String),
    #[error("tensor `{name}`: {reason}")]
    Tensor { name: String, reason: String },
    #[error("golden file: {0}")]
    Golden(String),
    #[error("generator backend: {0}")]
    Backend(String),
    #[error("input `{what}`: {reason}")]
    Input { what: String, reason: String },
}

impl ModelError {
    pub fn manifest(field: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Manifest {
            field: field.into(),
            reason: reason.into(),
        }
    }

    pub fn tensor(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Tensor {
            name: name.into(),
            reason: reason.into(),
        }
    }

    pub fn input(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Input {
            what: what.into(),
            reason: reason.into(),
        }
    }
}

//! A loaded model: the checked manifest plus its weights.

use std::path::Path;

use sha2::{Digest, Sha256};

use crate::error::ModelError;
use crate::manifest::Manifest;
use crate::weights::GeneratorWeights;

/// Manifest of the bundled default model (see its `provenance` for what it was trained on).
pub const BUNDLED_MANIFEST: &[u8] = include_bytes!("../assets/default.json");
/// Weights of the bundled default model.
pub const BUNDLED_WEIGHTS: &[u8] = include_bytes!("../assets/default.safetensors");

/// A generator ready to run: manifest and f32 weights that agree with each other.
#[derive(Debug, Clone)]
pub struct Model {
    pub manifest: Manifest,
    pub weights: GeneratorWeights,
}

/// Lower-case hex sha256 of `bytes`.
pub fn sha256_hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

impl Model {
    /// Checks manifest, checksum and every tensor, then builds the model.
    pub fn from_bytes(manifest_json: &[u8], weights: &[u8]) -> Result<Self, ModelError> {
        let manifest = Manifest::from_json(manifest_json)?;
        let actual = sha256_hex(weights);
        if !actual.eq_ignore_ascii_case(&manifest.weights_sha256) {
            return Err(ModelError::Checksum {
                expected: manifest.weights_sha256.clone(),
                actual,
            });
        }
        let weights =
            GeneratorWeights::from_safetensors(weights, &manifest.architecture, &manifest.dtype)?;
        Ok(Self { manifest, weights })
    }

    /// Loads `<name>.json` and the weights file it names (next to it).
    pub fn load(manifest_path: &Path) -> Result<Self, ModelError> {
        let read = |path: &Path| {
            std::fs::read(path).map_err(|io| ModelError::Io {
                path: path.display().to_string(),
                io,
            })
        };
        let manifest_json = read(manifest_path)?;
        let manifest = Manifest::from_json(&manifest_json)?;
        let file_name = Path::new(&manifest.weights_file);
        if file_name.components().count() != 1 {
            return Err(ModelError::manifest(
                "weights_file",
                "must be a plain file name next to the manifest",
            ));
        }
        let dir = manifest_path.parent().unwrap_or(Path::new("."));
        let weights = read(&dir.join(file_name))?;
        Self::from_bytes(&manifest_json, &weights)
    }

    /// The model bundled with this build.
    pub fn bundled() -> Result<Self, ModelError> {
        Self::from_bytes(BUNDLED_MANIFEST, BUNDLED_WEIGHTS)
    }
}

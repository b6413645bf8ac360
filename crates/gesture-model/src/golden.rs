//! The trainer's golden file: inputs, z and PyTorch's eval-mode outputs for a few chunks.
//!
//! Written by `gesticulate-train export` as `<name>.golden.safetensors` with tensors `audio`
//! (C, T, F), `z` (C, Z), `seed` (C, T, 36) and `output` (C, T, 36), all normalised f32, and the
//! sha256 of the weights it was computed with in the metadata.

use crate::error::ModelError;
use crate::generator::ChunkInput;
use crate::weights::read_tensors;

/// Golden chunks and the outputs PyTorch computed for them.
#[derive(Debug, Clone)]
pub struct Golden {
    pub weights_sha256: String,
    pub inputs: Vec<ChunkInput>,
    /// One `(T * 36)` output per chunk.
    pub outputs: Vec<Vec<f32>>,
}

impl Golden {
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, ModelError> {
        let (_, meta) = safetensors::SafeTensors::read_metadata(bytes)
            .map_err(|e| ModelError::Golden(e.to_string()))?;
        let weights_sha256 = meta
            .metadata()
            .as_ref()
            .and_then(|m| m.get("weights_sha256").cloned())
            .ok_or_else(|| ModelError::Golden("metadata lacks weights_sha256".into()))?;
        let mut tensors = read_tensors(bytes, "f32")?;
        let mut take = |name: &str, rank: usize| {
            let (shape, values) = tensors
                .remove(name)
                .ok_or_else(|| ModelError::Golden(format!("tensor {name} is missing")))?;
            if shape.len() != rank || shape[0] == 0 {
                return Err(ModelError::Golden(format!(
                    "tensor {name} has shape {shape:?}"
                )));
            }
            Ok((shape, values))
        };
        let (audio_shape, audio) = take("audio", 3)?;
        let (z_shape, z) = take("z", 2)?;
        let (_, seed) = take("seed", 3)?;
        let (_, output) = take("output", 3)?;
        let chunks = audio_shape[0];
        let split = |v: &[f32]| -> Result<Vec<Vec<f32>>, ModelError> {
            if !v.len().is_multiple_of(chunks) {
                return Err(ModelError::Golden(
                    "tensors disagree on the chunk count".into(),
                ));
            }
            Ok(v.chunks(v.len() / chunks).map(<[f32]>::to_vec).collect())
        };
        if z_shape[0] != chunks {
            return Err(ModelError::Golden("z disagrees on the chunk count".into()));
        }
        let inputs = split(&audio)?
            .into_iter()
            .zip(split(&z)?)
            .zip(split(&seed)?)
            .map(|((audio, z), seed)| ChunkInput { audio, z, seed })
            .collect();
        Ok(Self {
            weights_sha256,
            inputs,
            outputs: split(&output)?,
        })
    }
}

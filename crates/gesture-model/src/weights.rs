//! Generator weights from a safetensors file, checked against the manifest's architecture.
//!
//! Every tensor the generator needs must be present with the PyTorch name, the manifest's dtype
//! and the exact shape; extra tensors are an error too (they mean the file and the manifest
//! describe different models). Non-finite values are rejected, so a corrupt file fails at load
//! time rather than producing NaN motion. f16 weights are widened to f32 here.

use std::collections::BTreeMap;

use safetensors::{Dtype, SafeTensors};

use crate::error::ModelError;
use crate::manifest::Architecture;

/// A dense layer, `y = W x + b`, `W` row-major `out_dim x in_dim` (PyTorch's layout).
#[derive(Debug, Clone, PartialEq)]
pub struct Linear {
    pub out_dim: usize,
    pub in_dim: usize,
    pub weight: Vec<f32>,
    pub bias: Vec<f32>,
}

/// One direction of a GRU layer; gate rows in PyTorch's order r, z, n.
#[derive(Debug, Clone, PartialEq)]
pub struct GruDirection {
    /// `3H x input`, row-major.
    pub w_ih: Vec<f32>,
    /// `3H x H`, row-major.
    pub w_hh: Vec<f32>,
    pub b_ih: Vec<f32>,
    pub b_hh: Vec<f32>,
}

/// A bidirectional GRU layer whose two directions are summed.
#[derive(Debug, Clone, PartialEq)]
pub struct BiGru {
    pub input: usize,
    pub hidden: usize,
    pub forward: GruDirection,
    pub reverse: GruDirection,
}

/// LayerNorm over a whole `(frames, hidden)` block, with per-element affine parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerNorm {
    pub gamma: Vec<f32>,
    pub beta: Vec<f32>,
}

/// PyTorch's LayerNorm epsilon.
pub const LAYER_NORM_EPS: f32 = 1e-5;

/// All generator weights, in f32.
#[derive(Debug, Clone, PartialEq)]
pub struct GeneratorWeights {
    pub arch: Architecture,
    pub audio1: Linear,
    pub audio2: Linear,
    pub noise1: Linear,
    pub noise2: Linear,
    pub gru1: BiGru,
    pub norm1: LayerNorm,
    pub gru2: BiGru,
    pub norm2: LayerNorm,
    pub out1: Linear,
    pub out2: Linear,
}

/// Names and shapes of every tensor the architecture needs, in `state_dict` order.
pub fn expected_tensors(arch: &Architecture) -> Vec<(String, Vec<usize>)> {
    let mut out = Vec::new();
    let mut linear = |name: &str, o: usize, i: usize| {
        out.push((format!("{name}.weight"), vec![o, i]));
        out.push((format!("{name}.bias"), vec![o]));
    };
    linear("audio_net.0", arch.audio_hidden, arch.audio_dim);
    linear("audio_net.2", arch.audio_out, arch.audio_hidden);
    linear("noise_net.0", arch.noise_hidden, arch.noise_dim);
    linear("noise_net.2", arch.noise_out, arch.noise_hidden);
    linear("out_net.0", arch.out_hidden, arch.gru_hidden);
    linear("out_net.2", arch.pose_dim, arch.out_hidden);
    let h = arch.gru_hidden;
    for (layer, input) in [("gru1", arch.gru_input()), ("gru2", h)] {
        for suffix in ["", "_reverse"] {
            out.push((format!("{layer}.weight_ih_l0{suffix}"), vec![3 * h, input]));
            out.push((format!("{layer}.weight_hh_l0{suffix}"), vec![3 * h, h]));
            out.push((format!("{layer}.bias_ih_l0{suffix}"), vec![3 * h]));
            out.push((format!("{layer}.bias_hh_l0{suffix}"), vec![3 * h]));
        }
    }
    for norm in ["norm1", "norm2"] {
        out.push((format!("{norm}.weight"), vec![arch.chunk_frames, h]));
        out.push((format!("{norm}.bias"), vec![arch.chunk_frames, h]));
    }
    out
}

/// Widens IEEE 754 half-precision bits to f32 (exact: every f16 is an f32).
pub fn f16_to_f32(bits: u16) -> f32 {
    let sign = u32::from(bits >> 15) << 31;
    let exponent = u32::from((bits >> 10) & 0x1f);
    let mantissa = u32::from(bits & 0x3ff);
    let magnitude = match (exponent, mantissa) {
        (0, 0) => 0,
        // Subnormal: value = mantissa * 2^-24, exactly representable in f32.
        (0, m) => (m as f32 * (-24f32).exp2()).to_bits(),
        (0x1f, m) => 0x7f80_0000 | (m << 13),
        (e, m) => ((e + 127 - 15) << 23) | (m << 13),
    };
    f32::from_bits(sign | magnitude)
}

/// Tensors by name: shape and f32 values.
pub(crate) type TensorMap = BTreeMap<String, (Vec<usize>, Vec<f32>)>;

/// Tensors of a safetensors file by name, widened to f32, after dtype and finiteness checks.
pub(crate) fn read_tensors(bytes: &[u8], dtype: &str) -> Result<TensorMap, ModelError> {
    let file =
        SafeTensors::deserialize(bytes).map_err(|e| ModelError::Safetensors(e.to_string()))?;
    let want = match dtype {
        "f16" => Dtype::F16,
        _ => Dtype::F32,
    };
    let mut out = BTreeMap::new();
    for (name, view) in file.tensors() {
        if view.dtype() != want {
            return Err(ModelError::tensor(
                name,
                format!("dtype is {:?}, the manifest says {dtype}", view.dtype()),
            ));
        }
        let data = view.data();
        let values: Vec<f32> = match want {
            Dtype::F16 => data
                .chunks_exact(2)
                .map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]])))
                .collect(),
            _ => data
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
        };
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::tensor(
                name,
                format!("element {i} is not finite"),
            ));
        }
        out.insert(name, (view.shape().to_vec(), values));
    }
    Ok(out)
}

impl GeneratorWeights {
    /// Reads and checks the weights of `arch` from safetensors bytes stored as `dtype`.
    pub fn from_safetensors(
        bytes: &[u8],
        arch: &Architecture,
        dtype: &str,
    ) -> Result<Self, ModelError> {
        let mut tensors = read_tensors(bytes, dtype)?;
        let mut taken = BTreeMap::new();
        for (name, shape) in expected_tensors(arch) {
            let Some((actual, values)) = tensors.remove(&name) else {
                return Err(ModelError::tensor(name, "is missing from the weights file"));
            };
            if actual != shape {
                return Err(ModelError::tensor(
                    name,
                    format!("has shape {actual:?}, the architecture needs {shape:?}"),
                ));
            }
            taken.insert(name, values);
        }
        if let Some(extra) = tensors.keys().next() {
            return Err(ModelError::tensor(
                extra.clone(),
                "is not part of the generator (unexpected extra tensor)",
            ));
        }
        let mut take = |name: &str| taken.remove(name).unwrap_or_default();
        let mut linear = |name: &str, out_dim: usize, in_dim: usize| Linear {
            out_dim,
            in_dim,
            weight: take(&format!("{name}.weight")),
            bias: take(&format!("{name}.bias")),
        };
        let a = arch;
        let audio1 = linear("audio_net.0", a.audio_hidden, a.audio_dim);
        let audio2 = linear("audio_net.2", a.audio_out, a.audio_hidden);
        let noise1 = linear("noise_net.0", a.noise_hidden, a.noise_dim);
        let noise2 = linear("noise_net.2", a.noise_out, a.noise_hidden);
        let out1 = linear("out_net.0", a.out_hidden, a.gru_hidden);
        let out2 = linear("out_net.2", a.pose_dim, a.out_hidden);
        let mut take = |name: &str| taken.remove(name).unwrap_or_default();
        let mut direction = |layer: &str, suffix: &str| GruDirection {
            w_ih: take(&format!("{layer}.weight_ih_l0{suffix}")),
            w_hh: take(&format!("{layer}.weight_hh_l0{suffix}")),
            b_ih: take(&format!("{layer}.bias_ih_l0{suffix}")),
            b_hh: take(&format!("{layer}.bias_hh_l0{suffix}")),
        };
        let gru1 = BiGru {
            input: a.gru_input(),
            hidden: a.gru_hidden,
            forward: direction("gru1", ""),
            reverse: direction("gru1", "_reverse"),
        };
        let gru2 = BiGru {
            input: a.gru_hidden,
            hidden: a.gru_hidden,
            forward: direction("gru2", ""),
            reverse: direction("gru2", "_reverse"),
        };
        let mut take = |name: &str| taken.remove(name).unwrap_or_default();
        let norm1 = LayerNorm {
            gamma: take("norm1.weight"),
            beta: take("norm1.bias"),
        };
        let norm2 = LayerNorm {
            gamma: take("norm2.weight"),
            beta: take("norm2.bias"),
        };
        Ok(Self {
            arch: *arch,
            audio1,
            audio2,
            noise1,
            noise2,
            gru1,
            norm1,
            gru2,
            norm2,
            out1,
            out2,
        })
    }

    /// Number of parameters.
    pub fn parameter_count(&self) -> usize {
        expected_tensors(&self.arch)
            .iter()
            .map(|(_, shape)| shape.iter().product::<usize>())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f16_widening_is_exact() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x7bff), 65504.0);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert_eq!(f16_to_f32(0x3555), 0.333_251_95);
        assert!(f16_to_f32(0x7c00).is_infinite());
        assert!(f16_to_f32(0x7e00).is_nan());
        assert_eq!(f16_to_f32(0x8000).to_bits(), (-0.0f32).to_bits());
    }
}

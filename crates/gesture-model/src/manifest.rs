//! The `<name>.json` manifest that travels with a weights file (docs/DESIGN.md 7).
//!
//! Parsing is strict (`deny_unknown_fields`): a misspelt field is an error rather than a
//! silently ignored default. [`Manifest::validate`] then checks that the numbers agree with the
//! contract this crate implements (20 fps, 12 joints in model order, 36-D poses, the prosody
//! feature names, positive standard deviations, sane dimensions).

use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::skeleton::{MODEL_JOINTS, POSE_DIM, SKELETON};
use crate::MOTION_FPS;

/// The value of the `format` field.
pub const MANIFEST_FORMAT: &str = "gesticulate-model";
/// The manifest format version this crate reads.
pub const MANIFEST_VERSION: u32 = 1;
/// Audio feature names the prosody extractor provides, in its column order.
pub const KNOWN_FEATURES: [&str; 3] = ["power_db", "f0_semitone", "voiced_fraction"];
/// Upper bound of any architecture width, so a corrupt manifest cannot request huge buffers.
pub const MAX_WIDTH: usize = 4096;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    pub format_version: u32,
    pub weights_file: String,
    pub weights_sha256: String,
    /// Storage type of the weights: `f32` or `f16` (the generator always computes in f32).
    pub dtype: String,
    pub audio: AudioSpec,
    pub motion: MotionSpec,
    pub chunk: ChunkSpec,
    pub architecture: Architecture,
    pub provenance: Provenance,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AudioSpec {
    pub sample_rate_hz: u32,
    pub feature_hop_s: f64,
    pub fps: u32,
    pub feature_names: Vec<String>,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    pub fps: u32,
    pub representation: String,
    pub joints: Vec<JointSpec>,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    pub name: String,
    pub parent: String,
    pub rest_offset_cm: [f32; 3],
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChunkSpec {
    pub chunk_frames: usize,
    pub seed_frames: usize,
    /// Frames from one chunk's start to the next's (the trainer's `model.hop_frames`):
    /// `chunk_frames - seed_frames` (30) is the authors' grid, where chunks overlap by their
    /// seed frames only. A shorter hop shows only each chunk's earlier frames: a later chunk
    /// overwrites the rest from its own first generated frame on, so the frames a window's end
    /// generates with little audio after them are never shown.
    pub hop_frames: usize,
    /// How the frames where a chunk overlaps the one before are shown; absent in manifests
    /// written before the field existed, which all cross-fade.
    #[serde(default)]
    pub overlap: Overlap,
}

/// How synthesis shows the `seed_frames` frames where chunk `k > 0` overlaps chunk `k - 1`
/// (the trainer's `model.overlap`). It belongs to the model, not to the display: the trainer
/// writes the one it trained for, and a manifest names another only where that measured
/// better (the bundled one, trained with the cross-fade, is shown with the seed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Overlap {
    /// The previous chunk's frames fade out over the overlap: weights 0.8, 0.6, 0.4, 0.2 for
    /// 4 frames (docs/DESIGN.md 5).
    #[default]
    Crossfade,
    /// The previous chunk's frames themselves, which are this chunk's seed; this chunk's own
    /// first frames (its approximate copy of the seed) are not shown.
    Seed,
}

impl Overlap {
    /// Weight of the previous chunk at overlap frame `i` of `seed_frames`.
    pub fn previous_weight(self, i: usize, seed_frames: usize) -> f32 {
        match self {
            Overlap::Crossfade => 1.0 - (i + 1) as f32 / (seed_frames + 1) as f32,
            Overlap::Seed => 1.0,
        }
    }
}

/// Widths of the generator (docs/DESIGN.md 5); the trainer's `GeneratorConfig`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Architecture {
    pub audio_dim: usize,
    pub pose_dim: usize,
    pub noise_dim: usize,
    pub chunk_frames: usize,
    pub seed_frames: usize,
    pub audio_hidden: usize,
    pub audio_out: usize,
    pub noise_hidden: usize,
    pub noise_out: usize,
    pub gru_hidden: usize,
    pub out_hidden: usize,
    /// Training-only dropout rate; unused at inference.
    pub dropout: f64,
}

impl Architecture {
    /// Width of a GRU-1 input frame: audio, noise and seed pose concatenated.
    pub fn gru_input(&self) -> usize {
        self.audio_out + self.noise_out + self.pose_dim
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// `random-init` for an untrained placeholder, `trained` otherwise.
    pub kind: String,
    pub corpus: Option<String>,
    pub steps: u64,
    pub date: String,
    pub evaluation: serde_json::Map<String, serde_json::Value>,
    pub note: String,
}

impl Manifest {
    /// Parses and validates a manifest.
    pub fn from_json(bytes: &[u8]) -> Result<Self, ModelError> {
        let manifest: Manifest = serde_json::from_slice(bytes)?;
        manifest.validate()?;
        Ok(manifest)
    }

    /// Checks the manifest against the contract; the error names the first wrong field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field: &str, reason: String| Err(ModelError::manifest(field, reason));
        if self.format != MANIFEST_FORMAT {
            return bad(
                "format",
                format!("is {:?}, want {MANIFEST_FORMAT:?}", self.format),
            );
        }
        if self.format_version != MANIFEST_VERSION {
            return bad(
                "format_version",
                format!(
                    "is {}, this build reads version {MANIFEST_VERSION}",
                    self.format_version
                ),
            );
        }
        if self.dtype != "f32" && self.dtype != "f16" {
            return bad(
                "dtype",
                format!("is {:?}, want \"f32\" or \"f16\"", self.dtype),
            );
        }
        let sha_ok = self.weights_sha256.len() == 64
            && self.weights_sha256.bytes().all(|b| b.is_ascii_hexdigit());
        if !sha_ok {
            return bad("weights_sha256", "is not 64 hex digits".into());
        }
        let arch = &self.architecture;
        let widths = [
            ("architecture.audio_dim", arch.audio_dim),
            ("architecture.noise_dim", arch.noise_dim),
            ("architecture.audio_hidden", arch.audio_hidden),
            ("architecture.audio_out", arch.audio_out),
            ("architecture.noise_hidden", arch.noise_hidden),
            ("architecture.noise_out", arch.noise_out),
            ("architecture.gru_hidden", arch.gru_hidden),
            ("architecture.out_hidden", arch.out_hidden),
            ("architecture.chunk_frames", arch.chunk_frames),
        ];
        for (field, value) in widths {
            if value == 0 || value > MAX_WIDTH {
                return bad(field, format!("is {value}, want 1 ..= {MAX_WIDTH}"));
            }
        }
        if arch.pose_dim != POSE_DIM {
            return bad(
                "architecture.pose_dim",
                format!("is {}, want {POSE_DIM}", arch.pose_dim),
            );
        }
        let chunk = &self.chunk;
        if chunk.chunk_frames != arch.chunk_frames || chunk.seed_frames != arch.seed_frames {
            return bad(
                "chunk",
                "disagrees with architecture.chunk_frames/seed_frames".into(),
            );
        }
        if chunk.seed_frames == 0 || chunk.seed_frames >= chunk.chunk_frames {
            return bad("chunk.seed_frames", format!("is {}", chunk.seed_frames));
        }
        if chunk.hop_frames == 0 || chunk.hop_frames + chunk.seed_frames > chunk.chunk_frames {
            return bad(
                "chunk.hop_frames",
                format!(
                    "is {}, want 1 ..= chunk_frames - seed_frames = {}",
                    chunk.hop_frames,
                    chunk.chunk_frames - chunk.seed_frames
                ),
            );
        }
        if self.audio.fps != MOTION_FPS || self.motion.fps != MOTION_FPS {
            return bad("audio.fps / motion.fps", format!("want {MOTION_FPS}"));
        }
        let names = &self.audio.feature_names;
        if names.len() != arch.audio_dim {
            return bad(
                "audio.feature_names",
                format!("has {} names for audio_dim {}", names.len(), arch.audio_dim),
            );
        }
        for name in names {
            if !KNOWN_FEATURES.contains(&name.as_str()) {
                return bad(
                    "audio.feature_names",
                    format!("unknown feature {name:?}, known: {KNOWN_FEATURES:?}"),
                );
            }
        }
        check_stats("audio", &self.audio.mean, &self.audio.std, arch.audio_dim)?;
        check_stats("motion", &self.motion.mean, &self.motion.std, POSE_DIM)?;
        if self.motion.representation != "rotation_vector_rad" {
            return bad(
                "motion.representation",
                format!(
                    "is {:?}, want \"rotation_vector_rad\"",
                    self.motion.representation
                ),
            );
        }
        if self.motion.joints.len() != MODEL_JOINTS.len() {
            return bad(
                "motion.joints",
                format!("has {} joints, want 12", self.motion.joints.len()),
            );
        }
        for (j, spec) in self.motion.joints.iter().enumerate() {
            let joint = &SKELETON[j + 1];
            let parent = joint.parent.map_or("", |p| SKELETON[p].name);
            let offset_ok = spec
                .rest_offset_cm
                .iter()
                .zip(joint.offset_cm)
                .all(|(a, b)| (a - b).abs() < 1e-3);
            if spec.name != joint.name || spec.parent != parent || !offset_ok {
                return bad(
                    &format!("motion.joints[{j}]"),
                    format!(
                        "is {} (parent {}), want {} (parent {parent}) with the Takeuchi rest offset",
                        spec.name, spec.parent, joint.name
                    ),
                );
            }
        }
        Ok(())
    }

    /// Column indices of the model's features in the prosody extractor's frame layout.
    pub fn feature_columns(&self) -> Vec<usize> {
        self.audio
            .feature_names
            .iter()
            .filter_map(|n| KNOWN_FEATURES.iter().position(|k| k == n))
            .collect()
    }
}

fn check_stats(what: &str, mean: &[f32], std: &[f32], dim: usize) -> Result<(), ModelError> {
    if mean.len() != dim {
        return Err(ModelError::manifest(
            format!("{what}.mean"),
            format!("has {} values, want {dim}", mean.len()),
        ));
    }
    if std.len() != dim {
        return Err(ModelError::manifest(
            format!("{what}.std"),
            format!("has {} values, want {dim}", std.len()),
        ));
    }
    if let Some(i) = mean.iter().position(|m| !m.is_finite()) {
        return Err(ModelError::manifest(
            format!("{what}.mean[{i}]"),
            "is not finite",
        ));
    }
    if let Some(i) = std.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
        return Err(ModelError::manifest(
            format!("{what}.std[{i}]"),
            "must be finite and positive",
        ));
    }
    Ok(())
}

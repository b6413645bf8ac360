//! The CPU reference generator: docs/DESIGN.md 5 in plain f32 Rust, written for clarity.
//!
//! One chunk at a time, in exactly the order of the trainer's `Generator.forward`:
//! audio MLP and noise MLP (LeakyReLU 0.2 after each layer), concatenation with the seed poses,
//! two bidirectional GRU layers with the directions summed, each followed by a LayerNorm over
//! the whole `(frames, hidden)` block, and the output MLP. GRU gates follow PyTorch:
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 - z) ⊙ n + z ⊙ h`.
//! Everything is normalised units; de-normalisation is [`crate::synth`]'s job.

use crate::error::ModelError;
use crate::manifest::Architecture;
use crate::weights::{BiGru, GeneratorWeights, GruDirection, LayerNorm, Linear, LAYER_NORM_EPS};

/// LeakyReLU slope of every hidden layer.
pub const LEAKY_SLOPE: f32 = 0.2;

/// Normalised inputs of one chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkInput {
    /// `frames x audio_dim` normalised audio features.
    pub audio: Vec<f32>,
    /// `noise_dim` noise values.
    pub z: Vec<f32>,
    /// `frames x 36` normalised seed poses (zero after the seed frames).
    pub seed: Vec<f32>,
}

/// Normalised inputs of one chunk of a sequence, whose seed poses are the previous chunk's
/// output (see [`ChunkGenerator::generate_sequence`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceChunk {
    /// `frames x audio_dim` normalised audio features.
    pub audio: Vec<f32>,
    /// `noise_dim` noise values.
    pub z: Vec<f32>,
}

/// Anything that turns a batch of chunk inputs into normalised poses (CPU or GPU).
pub trait ChunkGenerator {
    /// One `frames x 36` output per input, in order.
    fn generate(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, ModelError>;

    /// Outputs of consecutive chunks of one sequence (a file): chunk 0 is seeded with
    /// `first_seed` (`frames x 36`, zero after the seed frames), chunk `k > 0` with chunk
    /// `k - 1`'s raw output frames `frames - seed_frames ..` ([`next_seed`]), as chunked
    /// synthesis does it. The default runs the chunks one at a time through
    /// [`ChunkGenerator::generate`]; a GPU generator can keep the whole chain on the device.
    fn generate_sequence(
        &mut self,
        first_seed: &[f32],
        chunks: &[SequenceChunk],
        seed_frames: usize,
    ) -> Result<Vec<Vec<f32>>, ModelError> {
        let mut seed = first_seed.to_vec();
        let mut outputs = Vec::with_capacity(chunks.len());
        for chunk in chunks {
            let input = ChunkInput {
                audio: chunk.audio.clone(),
                z: chunk.z.clone(),
                seed: seed.clone(),
            };
            let out = self
                .generate(std::slice::from_ref(&input))?
                .pop()
                .ok_or_else(|| ModelError::input("generator output", "is empty"))?;
            next_seed(&out, &mut seed, seed_frames);
            outputs.push(out);
        }
        Ok(outputs)
    }
}

/// The seed poses a chunk's output `out` (`frames x 36`) gives the next chunk: its last
/// `seed_frames` frames, raw (before any cross-fade), at the start of `seed` and zero after.
pub fn next_seed(out: &[f32], seed: &mut [f32], seed_frames: usize) {
    let pose_dim = crate::skeleton::POSE_DIM;
    let frames = out.len() / pose_dim;
    let start = frames.saturating_sub(seed_frames) * pose_dim;
    seed.fill(0.0);
    seed[..out.len() - start].copy_from_slice(&out[start..]);
}

/// The inputs the chunks of a sequence were given in a run that produced `outputs`: chunk 0
/// seeded with `first_seed`, chunk `k > 0` with [`next_seed`] of output `k - 1`, as
/// [`ChunkGenerator::generate_sequence`] chains them. Another generator run on these inputs
/// chunk by chunk computes the same sequence without inheriting the first run's rounding
/// through the chain, so two implementations can be compared per chunk.
pub fn chained_inputs(
    first_seed: &[f32],
    chunks: &[SequenceChunk],
    outputs: &[Vec<f32>],
    seed_frames: usize,
) -> Vec<ChunkInput> {
    let mut seed = first_seed.to_vec();
    chunks
        .iter()
        .zip(outputs)
        .map(|(chunk, out)| {
            let input = ChunkInput {
                audio: chunk.audio.clone(),
                z: chunk.z.clone(),
                seed: seed.clone(),
            };
            next_seed(out, &mut seed, seed_frames);
            input
        })
        .collect()
}

/// How far the chained outputs `chain` of one generator are from `reference` run chunk by
/// chunk on the same inputs ([`chained_inputs`]): an implementation's own error along a chain,
/// which a chain's sensitivity to rounding does not amplify.
pub fn chunk_by_chunk_difference(
    reference: &mut dyn ChunkGenerator,
    first_seed: &[f32],
    chunks: &[SequenceChunk],
    chain: &[Vec<f32>],
    seed_frames: usize,
) -> Result<f32, ModelError> {
    let inputs = chained_inputs(first_seed, chunks, chain, seed_frames);
    Ok(max_abs_difference(chain, &reference.generate(&inputs)?))
}

/// The largest elementwise difference between two generators' outputs for the same inputs
/// (normalised units); infinite when their shapes differ, so a comparison never passes by
/// comparing less.
pub fn max_abs_difference(a: &[Vec<f32>], b: &[Vec<f32>]) -> f32 {
    if a.len() != b.len() || a.iter().zip(b).any(|(x, y)| x.len() != y.len()) {
        return f32::INFINITY;
    }
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f32::max)
}

fn leaky(x: f32) -> f32 {
    if x >= 0.0 {
        x
    } else {
        LEAKY_SLOPE * x
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

impl Linear {
    /// `W x + b` for one vector.
    pub fn apply(&self, x: &[f32]) -> Vec<f32> {
        self.weight
            .chunks_exact(self.in_dim)
            .zip(&self.bias)
            .map(|(row, b)| dot(row, x) + b)
            .collect()
    }
}

impl GruDirection {
    /// Runs the recurrence over `frames` (each `input` wide) in the given time order.
    fn run(&self, frames: &[Vec<f32>], hidden: usize, reverse: bool) -> Vec<Vec<f32>> {
        let input = frames.first().map_or(0, Vec::len);
        let mut h = vec![0.0f32; hidden];
        let mut out = vec![Vec::new(); frames.len()];
        let order: Vec<usize> = if reverse {
            (0..frames.len()).rev().collect()
        } else {
            (0..frames.len()).collect()
        };
        for t in order {
            let x = &frames[t];
            let gi =
                |row: usize| dot(&self.w_ih[row * input..(row + 1) * input], x) + self.b_ih[row];
            let gh =
                |row: usize| dot(&self.w_hh[row * hidden..(row + 1) * hidden], &h) + self.b_hh[row];
            let next: Vec<f32> = (0..hidden)
                .map(|j| {
                    let r = sigmoid(gi(j) + gh(j));
                    let z = sigmoid(gi(hidden + j) + gh(hidden + j));
                    let n = (gi(2 * hidden + j) + r * gh(2 * hidden + j)).tanh();
                    (1.0 - z) * n + z * h[j]
                })
                .collect();
            h = next;
            out[t] = h.clone();
        }
        out
    }
}

impl BiGru {
    /// Both directions over the frames, summed.
    pub fn apply(&self, frames: &[Vec<f32>]) -> Vec<Vec<f32>> {
        let fwd = self.forward.run(frames, self.hidden, false);
        let rev = self.reverse.run(frames, self.hidden, true);
        fwd.iter()
            .zip(&rev)
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x + y).collect())
            .collect()
    }
}

impl LayerNorm {
    /// Normalises the whole block (all frames together), then applies the affine part.
    pub fn apply(&self, frames: &mut [Vec<f32>]) {
        let n = frames.iter().map(Vec::len).sum::<usize>() as f64;
        let mean = frames.iter().flatten().map(|&v| f64::from(v)).sum::<f64>() / n;
        let var = frames
            .iter()
            .flatten()
            .map(|&v| (f64::from(v) - mean).powi(2))
            .sum::<f64>()
            / n;
        let inv_std = 1.0 / (var + f64::from(LAYER_NORM_EPS)).sqrt();
        for (i, v) in frames.iter_mut().flatten().enumerate() {
            let normalised = ((f64::from(*v) - mean) * inv_std) as f32;
            *v = normalised * self.gamma[i] + self.beta[i];
        }
    }
}

/// The reference generator over a set of weights.
#[derive(Debug, Clone)]
pub struct CpuGenerator {
    pub weights: GeneratorWeights,
}

impl CpuGenerator {
    pub fn new(weights: GeneratorWeights) -> Self {
        Self { weights }
    }

    /// Checks the lengths and finiteness of one chunk's inputs.
    pub fn check_input(&self, input: &ChunkInput) -> Result<(), ModelError> {
        check_input(&self.weights.arch, input)
    }

    /// Normalised poses (`frames x 36`) for one chunk.
    pub fn forward(&self, input: &ChunkInput) -> Result<Vec<f32>, ModelError> {
        self.check_input(input)?;
        let w = &self.weights;
        let a = &w.arch;
        let noise = w.noise2.apply(
            &w.noise1
                .apply(&input.z)
                .into_iter()
                .map(leaky)
                .collect::<Vec<_>>(),
        );
        let noise: Vec<f32> = noise.into_iter().map(leaky).collect();
        let frames: Vec<Vec<f32>> = (0..a.chunk_frames)
            .map(|t| {
                let audio = &input.audio[t * a.audio_dim..(t + 1) * a.audio_dim];
                let hidden: Vec<f32> = w.audio1.apply(audio).into_iter().map(leaky).collect();
                let mut x: Vec<f32> = w.audio2.apply(&hidden).into_iter().map(leaky).collect();
                x.extend_from_slice(&noise);
                x.extend_from_slice(&input.seed[t * a.pose_dim..(t + 1) * a.pose_dim]);
                x
            })
            .collect();
        let mut h1 = w.gru1.apply(&frames);
        w.norm1.apply(&mut h1);
        let mut h2 = w.gru2.apply(&h1);
        w.norm2.apply(&mut h2);
        let mut out = Vec::with_capacity(a.chunk_frames * a.pose_dim);
        for h in &h2 {
            let hidden: Vec<f32> = w.out1.apply(h).into_iter().map(leaky).collect();
            out.extend(w.out2.apply(&hidden));
        }
        Ok(out)
    }
}

/// Checks the lengths and finiteness of one chunk's inputs against the architecture, and that
/// the seed poses are zero after the seed frames (docs/DESIGN.md 5: the model only ever sees seed
/// poses there, and the GPU generator folds the seed term into the first frames).
pub fn check_input(a: &Architecture, input: &ChunkInput) -> Result<(), ModelError> {
    check_parts(a, &input.audio, &input.z, &input.seed)
}

/// [`check_input`] on the three parts of a chunk's input, wherever they are stored.
pub fn check_parts(
    a: &Architecture,
    audio: &[f32],
    z: &[f32],
    seed: &[f32],
) -> Result<(), ModelError> {
    let fields = [
        ("audio", audio, a.chunk_frames * a.audio_dim),
        ("z", z, a.noise_dim),
        ("seed", seed, a.chunk_frames * a.pose_dim),
    ];
    for (what, values, len) in fields {
        if values.len() != len {
            return Err(ModelError::input(
                what,
                format!("has {} values, want {len}", values.len()),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::input(
                what,
                format!("element {i} is not finite"),
            ));
        }
    }
    let seeded = a.seed_frames * a.pose_dim;
    if let Some(i) = seed[seeded..].iter().position(|&v| v != 0.0) {
        return Err(ModelError::input(
            "seed",
            format!(
                "frame {} is not zero: seed poses belong in the first {} frames only",
                (seeded + i) / a.pose_dim,
                a.seed_frames
            ),
        ));
    }
    Ok(())
}

impl ChunkGenerator for CpuGenerator {
    fn generate(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, ModelError> {
        inputs.iter().map(|input| self.forward(input)).collect()
    }
}

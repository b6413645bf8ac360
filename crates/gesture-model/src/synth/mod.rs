//! Chunked synthesis of motion for any length of audio features (docs/DESIGN.md 5).
//!
//! Chunk `k` covers frames `k * hop .. k * hop + chunk_frames` (34 frames; the manifest's
//! `chunk.hop_frames`, 30 on the authors' grid, at most `chunk_frames - seed_frames`). Its seed
//! poses are the previous chunk's raw outputs at the frames where it starts, `hop .. hop +
//! seed_frames` of the previous chunk (its last 4 on the authors' grid), all zero (the
//! normalised mean pose) for the first chunk. The 4 overlapping frames are cross-faded with the
//! previous chunk's weights 0.8, 0.6, 0.4, 0.2, or, with [`Overlap::Seed`], are the previous
//! chunk's frames (and the first chunk, with no seed to show, holds its first generated frame
//! over its seed frames); from its first generated frame on, a chunk's own frames replace
//! whatever the previous chunk left there (with a hop shorter than 30, the previous chunk's
//! later frames). Past the end of the audio the last feature frame is repeated and the motion is
//! cut to the audio's length. Then the motion is de-normalised with
//! the manifest's statistics and optionally smoothed.
//!
//! One seed runs as one chained sequence ([`ChunkGenerator::generate_sequence`]: a GPU generator
//! keeps the chain of seeds on the device); several seeds for the same audio run as one batch
//! per chunk index, so a GPU generator sees `B = seeds.len()` chunks per call.
//! [`ChunkedSynthesis`] is the same algorithm as a state machine, one chunk at a time, for
//! generators that answer asynchronously; [`live::LiveSynthesis`] drives it for live input,
//! showing provisional estimates of the chunk being heard a few frames behind the audio.

mod chunked;
pub mod live;

pub use chunked::ChunkedSynthesis;
pub use live::{mean_abs_jerk, LiveSynthesis};

/// Smooth, speech-like prosody frames for the synthesis tests.
#[cfg(test)]
pub(crate) fn test_features(frames: usize) -> Vec<[f32; 3]> {
    (0..frames)
        .map(|i| {
            let t = i as f32 * 0.05;
            [-30.0 + 10.0 * (t * 3.0).sin(), 50.0 + 4.0 * t.cos(), 0.5]
        })
        .collect()
}

use glam::{Quat, Vec3};

use crate::error::ModelError;
use crate::filter::{lowpass_frames, CausalSmoother};
use crate::generator::{ChunkGenerator, ChunkInput, SequenceChunk};
use crate::manifest::{ChunkSpec, Manifest, Overlap};
use crate::noise::chunk_noise;
use crate::rotation::rotvec_to_quat;
use crate::skeleton::{JOINT_COUNT, POSE_DIM};
use crate::MOTION_FPS;

/// One motion frame: a rotation vector (radians) per model joint.
pub type Pose = [f32; POSE_DIM];

/// How generated motion is smoothed after de-normalisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Smoothing {
    None,
    /// Zero-phase Butterworth low-pass over the whole motion (files).
    ZeroPhase {
        cutoff_hz: f32,
    },
    /// Causal Butterworth low-pass, as live input gets it.
    Causal {
        cutoff_hz: f32,
    },
}

/// What happens to de-normalised motion: the energy scaling ([`crate::energy`]), then the
/// smoothing. A [`Smoothing`] alone means energy 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostProcess {
    pub energy: f32,
    pub smoothing: Smoothing,
}

impl From<Smoothing> for PostProcess {
    fn from(smoothing: Smoothing) -> Self {
        Self {
            energy: crate::energy::DEFAULT_ENERGY,
            smoothing,
        }
    }
}

/// Number of chunks needed for `frames` frames.
pub fn chunk_count(frames: usize, chunk_frames: usize, hop_frames: usize) -> usize {
    if frames <= chunk_frames {
        1
    } else {
        1 + (frames - chunk_frames).div_ceil(hop_frames)
    }
}

/// Places chunk `k`'s output (`chunk` frames, flat) into `timeline` at frame `k * hop`,
/// blending its first `seed_frames` frames with what the previous chunk left there as
/// `spec.overlap` says, and writes the next chunk's seed poses (this chunk's frames
/// `hop .. hop + seed_frames`, the rest zero) into `seed_poses`. `timeline` must already hold
/// `k * hop + chunk` frames.
pub fn place_chunk(
    timeline: &mut [[f32; POSE_DIM]],
    out: &[f32],
    seed_poses: &mut [f32],
    k: usize,
    spec: &ChunkSpec,
) {
    let (hop, seed_frames) = (spec.hop_frames, spec.seed_frames);
    for t in 0..out.len() / POSE_DIM {
        let dst = &mut timeline[k * hop + t];
        *dst = shown_pose(spec, k, t, out, dst);
    }
    seed_poses.fill(0.0);
    seed_poses[..seed_frames * POSE_DIM]
        .copy_from_slice(&out[hop * POSE_DIM..(hop + seed_frames) * POSE_DIM]);
}

/// Chunk `k`'s frame `t` as synthesis shows it, from the chunk's output `out` (flat) and
/// `previous`, what chunk `k - 1` left at that frame: over the overlap the two are blended as
/// `spec.overlap` says, and with [`Overlap::Seed`] the first chunk, which has no seed to show,
/// holds its first generated frame over its seed frames. The one rule for canonical chunks
/// ([`place_chunk`]) and the live path's provisional ones.
pub(crate) fn shown_pose(
    spec: &ChunkSpec,
    k: usize,
    t: usize,
    out: &[f32],
    previous: &Pose,
) -> Pose {
    let seed_frames = spec.seed_frames;
    let own_t = if spec.overlap == Overlap::Seed && k == 0 && t < seed_frames {
        seed_frames
    } else {
        t
    };
    let own = &out[own_t * POSE_DIM..][..POSE_DIM];
    let w_prev = if k > 0 && t < seed_frames {
        spec.overlap.previous_weight(t, seed_frames)
    } else {
        0.0
    };
    std::array::from_fn(|d| w_prev * previous[d] + (1.0 - w_prev) * own[d])
}

/// Selects the model's features from prosody frames (`[power_db, f0_semitone, voiced_fraction]`)
/// and normalises them with the manifest's mean/std: `frames x audio_dim` values.
pub fn normalise_features(
    manifest: &Manifest,
    frames: &[[f32; 3]],
) -> Result<Vec<f32>, ModelError> {
    let columns = manifest.feature_columns();
    let (mean, std) = (&manifest.audio.mean, &manifest.audio.std);
    let mut out = Vec::with_capacity(frames.len() * columns.len());
    for (t, frame) in frames.iter().enumerate() {
        for (i, &c) in columns.iter().enumerate() {
            let v = frame[c];
            if !v.is_finite() {
                return Err(ModelError::input(
                    "audio features",
                    format!(
                        "frame {t}, {} is not finite",
                        manifest.audio.feature_names[i]
                    ),
                ));
            }
            out.push((v - mean[i]) / std[i]);
        }
    }
    Ok(out)
}

/// Motion for `features` (20 fps prosody frames), one per seed in `seeds`, post-processed by
/// `post` (a [`Smoothing`] or a [`PostProcess`]).
pub fn synthesize(
    manifest: &Manifest,
    generator: &mut dyn ChunkGenerator,
    features: &[[f32; 3]],
    seeds: &[u64],
    post: impl Into<PostProcess>,
) -> Result<Vec<Vec<Pose>>, ModelError> {
    let post = post.into();
    crate::energy::check_energy(post.energy)?;
    let frames = features.len();
    if frames == 0 || seeds.is_empty() {
        return Ok(vec![Vec::new(); seeds.len()]);
    }
    let arch = &manifest.architecture;
    let (chunk, seed_frames, hop) = (
        arch.chunk_frames,
        arch.seed_frames,
        manifest.chunk.hop_frames,
    );
    let f = arch.audio_dim;
    let audio = normalise_features(manifest, features)?;
    let chunks = chunk_count(frames, chunk, hop);
    let mut timelines = vec![vec![[0.0f32; POSE_DIM]; (chunks - 1) * hop + chunk]; seeds.len()];
    let mut seed_poses = vec![vec![0.0f32; chunk * POSE_DIM]; seeds.len()];
    let window = |k: usize| -> Vec<f32> {
        (0..chunk)
            .flat_map(|t| {
                let src = (k * hop + t).min(frames - 1);
                audio[src * f..(src + 1) * f].iter().copied()
            })
            .collect()
    };
    let check = |outputs: &[Vec<f32>], want: usize| {
        if outputs.len() != want || outputs.iter().any(|o| o.len() != chunk * POSE_DIM) {
            return Err(ModelError::input("generator output", "has the wrong size"));
        }
        Ok(())
    };
    // A chained sequence seeds each chunk with the previous one's last frames, which are the
    // frames where the next chunk starts only on the authors' grid.
    let last_frames_seed = hop + seed_frames == chunk;
    if let (true, [seed]) = (last_frames_seed, seeds) {
        // One sequence: the generator gets the whole chain at once (a GPU keeps it on the
        // device); the seeds it derives are the ones `place_chunk` would write.
        let sequence: Vec<SequenceChunk> = (0..chunks)
            .map(|k| SequenceChunk {
                audio: window(k),
                z: chunk_noise(*seed, k as u64, arch.noise_dim),
            })
            .collect();
        let outputs = generator.generate_sequence(&seed_poses[0], &sequence, seed_frames)?;
        check(&outputs, chunks)?;
        for (k, out) in outputs.iter().enumerate() {
            place_chunk(
                &mut timelines[0],
                out,
                &mut seed_poses[0],
                k,
                &manifest.chunk,
            );
        }
    } else {
        for k in 0..chunks {
            let window = window(k);
            let inputs: Vec<ChunkInput> = seeds
                .iter()
                .zip(&seed_poses)
                .map(|(&seed, poses)| ChunkInput {
                    audio: window.clone(),
                    z: chunk_noise(seed, k as u64, arch.noise_dim),
                    seed: poses.clone(),
                })
                .collect();
            let outputs = generator.generate(&inputs)?;
            check(&outputs, seeds.len())?;
            for ((timeline, out), poses) in timelines.iter_mut().zip(&outputs).zip(&mut seed_poses)
            {
                place_chunk(timeline, out, poses, k, &manifest.chunk);
            }
        }
    }
    let (mean, std) = (&manifest.motion.mean, &manifest.motion.std);
    Ok(timelines
        .into_iter()
        .map(|mut timeline| {
            timeline.truncate(frames);
            for pose in &mut timeline {
                for ((v, m), s) in pose.iter_mut().zip(mean).zip(std) {
                    *v = *v * s + m;
                }
            }
            crate::energy::apply_energy(&mut timeline, post.energy);
            smooth(&mut timeline, post.smoothing);
            timeline
        })
        .collect())
}

fn smooth(motion: &mut [Pose], smoothing: Smoothing) {
    let rate_hz = MOTION_FPS as f32;
    match smoothing {
        Smoothing::None => {}
        Smoothing::ZeroPhase { cutoff_hz } => lowpass_frames(motion, cutoff_hz, rate_hz),
        Smoothing::Causal { cutoff_hz } => {
            let mut smoother = CausalSmoother::<POSE_DIM>::new(cutoff_hz, rate_hz);
            for pose in motion.iter_mut() {
                *pose = smoother.push(pose);
            }
        }
    }
}

/// The joint rotations of a pose as quaternions, in model joint order.
pub fn pose_quaternions(pose: &Pose) -> [Quat; JOINT_COUNT] {
    std::array::from_fn(|j| rotvec_to_quat(Vec3::from_slice(&pose[3 * j..3 * j + 3])))
}

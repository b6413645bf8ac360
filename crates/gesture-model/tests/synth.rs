//! Chunked synthesis: chunk windows, seed poses, noise, cross-fade, de-normalisation.

use std::path::PathBuf;

use gesture_model::manifest::Overlap;
use gesture_model::noise::chunk_noise;
use gesture_model::synth::{chunk_count, synthesize, Smoothing};
use gesture_model::{ChunkGenerator, ChunkInput, CpuGenerator, Model, ModelError};

fn tiny() -> Model {
    Model::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny.json"))
        .expect("tiny model loads")
}

/// A generator that records its inputs and outputs, per chunk `k`, the value `k + 1 + t / 100`
/// at frame `t` in every dimension.
#[derive(Default)]
struct Recorder {
    calls: Vec<Vec<ChunkInput>>,
}

impl ChunkGenerator for Recorder {
    fn generate(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, ModelError> {
        let k = self.calls.len() as f32;
        self.calls.push(inputs.to_vec());
        Ok(inputs
            .iter()
            .map(|_| {
                (0..34 * 36)
                    .map(|i| k + 1.0 + (i / 36) as f32 / 100.0)
                    .collect()
            })
            .collect())
    }
}

fn features(frames: usize) -> Vec<[f32; 3]> {
    (0..frames)
        .map(|t| [-30.0 + t as f32, 50.0 + (t % 7) as f32, (t % 2) as f32])
        .collect()
}

#[test]
fn chunking_follows_the_contract() {
    assert_eq!(chunk_count(1, 34, 30), 1);
    assert_eq!(chunk_count(34, 34, 30), 1);
    assert_eq!(chunk_count(35, 34, 30), 2);
    assert_eq!(chunk_count(64, 34, 30), 2);
    assert_eq!(chunk_count(65, 34, 30), 3);
    let weights: Vec<f32> = (0..4)
        .map(|i| Overlap::Crossfade.previous_weight(i, 4))
        .collect();
    for (w, want) in weights.iter().zip([0.8, 0.6, 0.4, 0.2]) {
        assert!((w - want).abs() < 1e-6);
    }
}

#[test]
fn chunks_get_windows_seeds_and_noise_and_are_cross_faded() {
    let model = tiny();
    let m = &model.manifest;
    let mut recorder = Recorder::default();
    let feats = features(70);
    let motions = synthesize(m, &mut recorder, &feats, &[5, 9], Smoothing::None).expect("runs");
    assert_eq!(recorder.calls.len(), 3, "70 frames take 3 chunks");
    for (k, call) in recorder.calls.iter().enumerate() {
        assert_eq!(call.len(), 2, "both seeds in one batch");
        for (input, seed) in call.iter().zip([5u64, 9]) {
            assert_eq!(input.z, chunk_noise(seed, k as u64, 20));
            // Audio window: frame k*30 + t, normalised, the last frame repeated past the end.
            for t in [0, 33] {
                let src = (k * 30 + t).min(69);
                let want = (feats[src][0] - m.audio.mean[0]) / m.audio.std[0];
                assert!(
                    (input.audio[t * 3] - want).abs() < 1e-6,
                    "chunk {k} frame {t}"
                );
            }
            // Seed: zeros for chunk 0, else the previous chunk's frames 30..34 (value k + 0.3x).
            for t in 0..34 {
                let want = if k > 0 && t < 4 {
                    k as f32 + (30 + t) as f32 / 100.0
                } else {
                    0.0
                };
                assert!(
                    (input.seed[t * 36 + 7] - want).abs() < 1e-6,
                    "chunk {k} seed frame {t}"
                );
            }
        }
    }
    let motion = &motions[0];
    assert_eq!(motion.len(), 70);
    let denorm = |v: f32| v * m.motion.std[7] + m.motion.mean[7];
    // Frame 31 is overlap frame 1 of chunk 1: 0.6 * chunk 0's frame 31 + 0.4 * chunk 1's frame 1.
    let want = 0.6 * (1.0 + 0.31) + 0.4 * (2.0 + 0.01);
    assert!((motion[31][7] - denorm(want)).abs() < 1e-5);
    // Frame 40 comes from chunk 1 alone.
    assert!((motion[40][7] - denorm(2.0 + 0.10)).abs() < 1e-5);
    assert_eq!(
        motions[0], motions[1],
        "the recorder ignores z, so both seeds agree"
    );
}

#[test]
fn a_model_trained_on_its_seed_shows_the_previous_chunk_over_the_overlap() {
    let mut model = tiny();
    assert_eq!(
        model.manifest.chunk.overlap,
        Overlap::Crossfade,
        "manifests without the field cross-fade"
    );
    model.manifest.chunk.overlap = Overlap::Seed;
    let m = &model.manifest;
    let mut recorder = Recorder::default();
    let motions = synthesize(m, &mut recorder, &features(70), &[5], Smoothing::None).expect("runs");
    let denorm = |v: f32| v * m.motion.std[7] + m.motion.mean[7];
    let shown: Vec<f32> = motions[0].iter().map(|pose| pose[7]).collect();
    // Overlap frames 30..34 are chunk 0's own (value 1 + t / 100), 34.. chunk 1's.
    for (t, v) in shown.iter().enumerate().take(34).skip(30) {
        let want = denorm(1.0 + t as f32 / 100.0);
        assert!((v - want).abs() < 1e-6, "frame {t}");
    }
    assert!((shown[34] - denorm(2.0 + 0.04)).abs() < 1e-6);
    // Chunk 0 has no seed to show: its seed frames hold its first generated frame (frame 4).
    for (t, v) in shown.iter().enumerate().take(4) {
        assert!((v - denorm(1.04)).abs() < 1e-6, "frame {t}");
    }
    assert!((shown[5] - denorm(1.05)).abs() < 1e-6);
}

#[test]
fn a_short_hop_seeds_from_where_the_next_chunk_starts_and_shows_each_chunk_from_its_seed_on() {
    let mut model = tiny();
    model.manifest.chunk.overlap = Overlap::Seed;
    model.manifest.chunk.hop_frames = 22;
    let m = &model.manifest;
    let mut recorder = Recorder::default();
    // 70 frames on a hop of 22: chunks at 0, 22, 44 (the last ends at 78).
    let motions = synthesize(m, &mut recorder, &features(70), &[5], Smoothing::None).expect("runs");
    assert_eq!(recorder.calls.len(), chunk_count(70, 34, 22));
    assert_eq!(recorder.calls.len(), 3);
    for (k, call) in recorder.calls.iter().enumerate().skip(1) {
        // Chunk k's seed is chunk k - 1's frames 22..26 (value k + 0.22 ..), not its last 4.
        for t in 0..4 {
            let want = k as f32 + (22 + t) as f32 / 100.0;
            assert!(
                (call[0].seed[t * 36 + 7] - want).abs() < 1e-6,
                "chunk {k} seed {t}"
            );
        }
    }
    let denorm = |v: f32| v * m.motion.std[7] + m.motion.mean[7];
    let shown: Vec<f32> = motions[0].iter().map(|pose| pose[7]).collect();
    // Frames 22..26 show chunk 0's frames (chunk 1's seed), 26.. chunk 1's own from its
    // frame 4 on, although chunk 0 generated frames up to 33.
    for (t, v) in shown.iter().enumerate().take(26).skip(22) {
        assert!(
            (v - denorm(1.0 + t as f32 / 100.0)).abs() < 1e-6,
            "frame {t}"
        );
    }
    assert!((shown[26] - denorm(2.0 + 0.04)).abs() < 1e-6);
    assert!(
        (shown[47] - denorm(2.0 + 0.25)).abs() < 1e-6,
        "chunk 1's seed for chunk 2"
    );
    assert!((shown[48] - denorm(3.0 + 0.04)).abs() < 1e-6);
    assert!((shown[69] - denorm(3.0 + 0.25)).abs() < 1e-6);
}

#[test]
fn seeds_reproduce_and_differ_with_the_reference_generator() {
    let model = tiny();
    let mut cpu = CpuGenerator::new(model.weights.clone());
    let feats = features(80);
    let smoothing = Smoothing::ZeroPhase { cutoff_hz: 2.5 };
    let a = synthesize(&model.manifest, &mut cpu, &feats, &[1, 2], smoothing).expect("runs");
    let b = synthesize(&model.manifest, &mut cpu, &feats, &[1], smoothing).expect("runs");
    assert_eq!(a[0], b[0], "same seed, same motion, whatever the batch");
    let diff = a[0]
        .iter()
        .flatten()
        .zip(a[1].iter().flatten())
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    assert!(diff > 1e-3, "different seeds gave the same motion");
    assert!(a[0].iter().flatten().all(|v| v.is_finite()));
}

#[test]
fn non_finite_features_are_an_error_not_a_panic() {
    let model = tiny();
    let mut cpu = CpuGenerator::new(model.weights.clone());
    let mut feats = features(10);
    feats[3][1] = f32::NAN;
    let err = synthesize(&model.manifest, &mut cpu, &feats, &[0], Smoothing::None);
    assert!(matches!(err, Err(ModelError::Input { .. })));
    let empty = synthesize(&model.manifest, &mut cpu, &[], &[0], Smoothing::None).expect("ok");
    assert!(empty[0].is_empty());
}

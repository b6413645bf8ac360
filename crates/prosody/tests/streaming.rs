//! Streaming and batch extraction give identical frames on the same samples, for any push sizes.

use prosody::wav::read_mono;
use prosody::{
    expected_frames, extract_model_frames, extract_pitch_frames, ModelFrame, PitchFrame,
    ProsodyConfig, StreamingExtractor, StreamingModelExtractor,
};

fn speech(name: &str) -> Option<(Vec<f32>, u32)> {
    let path = test_support::shared_asset(format!("speech/{name}"))?;
    let audio = read_mono(&path, 600.0).expect("shared speech clip decodes");
    Some((audio.samples, audio.sample_rate_hz))
}

/// Deterministic pseudo-random push sizes from 1 to `max` samples.
fn push_sizes(seed: u64, max: usize) -> impl Iterator<Item = usize> {
    let mut state = seed;
    std::iter::repeat_with(move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        1 + (state >> 33) as usize % max
    })
}

fn stream_pitch(
    samples: &[f32],
    rate_hz: u32,
    sizes: impl Iterator<Item = usize>,
) -> Vec<PitchFrame> {
    let mut extractor =
        StreamingExtractor::new(rate_hz, &ProsodyConfig::default()).expect("valid rate");
    let mut out = Vec::new();
    let mut rest = samples;
    for n in sizes {
        if rest.is_empty() {
            break;
        }
        let (head, tail) = rest.split_at(n.min(rest.len()));
        extractor
            .push(head, &mut |f| out.push(f))
            .expect("finite samples");
        rest = tail;
    }
    extractor.finish(&mut |f| out.push(f));
    out
}

#[test]
fn streaming_equals_batch_on_real_speech_for_arbitrary_push_sizes() {
    let Some((samples, rate_hz)) = speech("reading_short.wav") else {
        return;
    };
    let batch = extract_pitch_frames(&samples, rate_hz, &ProsodyConfig::default()).expect("batch");
    assert_eq!(batch.len(), expected_frames(samples.len(), rate_hz));
    assert!(
        batch.iter().filter(|f| f.f0_hz.is_some()).count() > batch.len() / 5,
        "speech has voiced frames"
    );
    for (seed, max) in [(1, 1), (2, 7), (3, 128), (4, 1000), (5, 44_100)] {
        let streamed = stream_pitch(&samples, rate_hz, push_sizes(seed, max));
        assert_eq!(streamed, batch, "push sizes up to {max} (seed {seed})");
    }
    // An AudioWorklet's fixed 128-sample blocks.
    assert_eq!(
        stream_pitch(&samples, rate_hz, std::iter::repeat(128)),
        batch
    );
}

#[test]
fn streaming_equals_batch_after_resampling() {
    // The same speech upsampled (by simple repetition) to 48 kHz exercises the resampler path.
    let Some((samples, _)) = speech("arctic_a0007.wav") else {
        return;
    };
    let at_48k: Vec<f32> = samples.iter().flat_map(|&x| [x, x, x]).collect();
    let batch = extract_pitch_frames(&at_48k, 48_000, &ProsodyConfig::default()).expect("batch");
    let streamed = stream_pitch(&at_48k, 48_000, push_sizes(9, 300));
    assert_eq!(streamed, batch);
}

#[test]
fn model_frames_stream_equals_batch_and_average_five_frames() {
    let Some((samples, rate_hz)) = speech("arctic_a0009.wav") else {
        return;
    };
    let config = ProsodyConfig::default();
    let batch = extract_model_frames(&samples, rate_hz, &config).expect("batch");
    let mut extractor = StreamingModelExtractor::new(rate_hz, &config).expect("valid rate");
    let mut streamed: Vec<ModelFrame> = Vec::new();
    for chunk in samples.chunks(333) {
        extractor
            .push(chunk, &mut |m| streamed.push(m))
            .expect("finite");
    }
    extractor.finish(&mut |m| streamed.push(m));
    assert_eq!(streamed, batch);

    // Each model frame is the mean of its five 10 ms frames.
    let pitch = extract_pitch_frames(&samples, rate_hz, &config).expect("batch");
    assert_eq!(batch.len(), pitch.len().div_ceil(5));
    for (k, m) in batch.iter().enumerate() {
        let group = &pitch[5 * k..(5 * k + 5).min(pitch.len())];
        let power = group.iter().map(|f| f.power_db).sum::<f32>() / group.len() as f32;
        assert!((m.power_db - power).abs() < 1e-4);
        let voiced: Vec<f32> = group.iter().filter_map(|f| f.f0_semitone()).collect();
        assert!((m.voiced_fraction - voiced.len() as f32 / group.len() as f32).abs() < 1e-6);
        if !voiced.is_empty() {
            let mean = voiced.iter().sum::<f32>() / voiced.len() as f32;
            assert!((m.f0_semitone - mean).abs() < 1e-4);
        } else if k == 0 {
            assert_eq!(m.f0_semitone, config.initial_f0_semitone);
        } else {
            assert_eq!(
                m.f0_semitone,
                batch[k - 1].f0_semitone,
                "unvoiced frames hold the last F0"
            );
        }
        assert!((m.time_s() - k as f64 * 0.05).abs() < 1e-9);
    }
}

#[test]
fn a_block_with_nan_is_rejected_whole_and_the_stream_continues() {
    let mut extractor =
        StreamingExtractor::new(16_000, &ProsodyConfig::default()).expect("valid rate");
    let mut frames = Vec::new();
    let good = vec![0.1f32; 1600];
    extractor
        .push(&good, &mut |f| frames.push(f))
        .expect("finite");
    let mut bad = vec![0.1f32; 100];
    bad[42] = f32::NAN;
    let err = extractor
        .push(&bad, &mut |f| frames.push(f))
        .expect_err("NaN rejected");
    assert!(err.to_string().contains("sample 1642"), "{err}");
    extractor
        .push(&good, &mut |f| frames.push(f))
        .expect("finite");
    extractor.finish(&mut |f| frames.push(f));
    assert_eq!(frames.len(), 20, "the bad block was not consumed");
}

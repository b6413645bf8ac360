//! Speech prosody for Gesticulate: power and F0 every 10 ms, and the 20 fps model frames.
//!
//! Pure DSP: no GPU, no browser. One core ([`StreamingExtractor`]) serves both the batch API
//! (a whole buffer, [`extract_pitch_frames`] / [`extract_model_frames`]) and live streaming (push
//! any number of samples, receive finished frames), so both give identical frames on the same
//! samples. The trainer gets its features from this crate too (through the `gesticulate
//! features` command), so training and inference never disagree.
//!
//! Contract (docs/DESIGN.md section 3):
//! - audio at any rate from 8 kHz to 192 kHz is resampled to 16 kHz;
//! - every 10 ms: power in dB and F0 by normalised autocorrelation (Praat's method, 40 ms Hann
//!   window centred on the frame time), F0 as a MIDI note number `69 + 12 log2(F0 / 440 Hz)`;
//! - 50 ms model frame `k` averages 10 ms frames `5k ..= 5k + 4` into
//!   `[power_db, f0_semitone, voiced_fraction]` and pairs with motion frame `k` (time `k * 50 ms`).

mod config;
mod error;
mod model_frames;
pub mod pitch;
pub mod resample;
mod stream;
pub mod viterbi;
pub mod wav;

pub use config::ProsodyConfig;
pub use error::{ProsodyError, WavError, MAX_SAMPLE_RATE_HZ, MIN_SAMPLE_RATE_HZ};
pub use model_frames::{ModelFrame, ModelFrameAggregator, StreamingModelExtractor};
pub use stream::StreamingExtractor;

/// Internal analysis rate.
pub const ANALYSIS_RATE_HZ: u32 = 16_000;
/// Hop between 10 ms frames, in seconds.
pub const HOP_S: f64 = 0.01;
/// Hop between 10 ms frames, in 16 kHz samples.
pub const HOP_SAMPLES: usize = 160;
/// Frame rate of the model (and of motion).
pub const MODEL_FPS: u32 = 20;
/// 10 ms frames averaged into one 50 ms model frame.
pub const FRAMES_PER_MODEL_FRAME: usize = 5;
/// Names of the model-frame features, in the order of [`ModelFrame::to_array`].
pub const MODEL_FEATURE_NAMES: [&str; 3] = ["power_db", "f0_semitone", "voiced_fraction"];

/// One 10 ms analysis frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PitchFrame {
    /// Frame index `i`; the frame belongs to time `i * 10 ms`.
    pub index: u64,
    /// Power of the Hann-windowed 40 ms frame in dB (0 dB: a full-scale square wave).
    pub power_db: f32,
    /// F0 in Hz, `None` when unvoiced.
    pub f0_hz: Option<f32>,
}

impl PitchFrame {
    /// Time of the frame centre, in seconds.
    pub fn time_s(&self) -> f64 {
        self.index as f64 * HOP_S
    }

    /// F0 as a MIDI note number, `None` when unvoiced.
    pub fn f0_semitone(&self) -> Option<f32> {
        self.f0_hz.map(hz_to_semitone)
    }
}

/// F0 in Hz to a MIDI note number: `69 + 12 log2(f / 440 Hz)`.
pub fn hz_to_semitone(f0_hz: f32) -> f32 {
    69.0 + 12.0 * (f0_hz / 440.0).log2()
}

/// A MIDI note number to Hz (inverse of [`hz_to_semitone`]).
pub fn semitone_to_hz(semitone: f32) -> f32 {
    440.0 * ((semitone - 69.0) / 12.0).exp2()
}

/// 10 ms frames of a whole buffer of mono audio.
pub fn extract_pitch_frames(
    samples: &[f32],
    sample_rate_hz: u32,
    config: &ProsodyConfig,
) -> Result<Vec<PitchFrame>, ProsodyError> {
    if samples.is_empty() {
        return Err(ProsodyError::Empty);
    }
    let mut extractor = StreamingExtractor::new(sample_rate_hz, config)?;
    let mut frames = Vec::with_capacity(expected_frames(samples.len(), sample_rate_hz));
    extractor.push(samples, &mut |f| frames.push(f))?;
    extractor.finish(&mut |f| frames.push(f));
    Ok(frames)
}

/// 50 ms model frames of a whole buffer of mono audio.
pub fn extract_model_frames(
    samples: &[f32],
    sample_rate_hz: u32,
    config: &ProsodyConfig,
) -> Result<Vec<ModelFrame>, ProsodyError> {
    if samples.is_empty() {
        return Err(ProsodyError::Empty);
    }
    let mut extractor = StreamingModelExtractor::new(sample_rate_hz, config)?;
    let mut frames = Vec::with_capacity(expected_frames(samples.len(), sample_rate_hz) / 5 + 1);
    extractor.push(samples, &mut |f| frames.push(f))?;
    extractor.finish(&mut |f| frames.push(f));
    Ok(frames)
}

/// Number of 10 ms frames a buffer of `len` samples gives: `ceil(duration / 10 ms)`.
pub fn expected_frames(len: usize, sample_rate_hz: u32) -> usize {
    let len_16k =
        (len as u64 * u64::from(ANALYSIS_RATE_HZ)).div_ceil(u64::from(sample_rate_hz.max(1)));
    len_16k.div_ceil(HOP_SAMPLES as u64) as usize
}

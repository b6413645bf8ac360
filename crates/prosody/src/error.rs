//! Typed errors of the prosody crate.

use thiserror::Error;

/// Lowest and highest input sample rates the extractor accepts.
pub const MIN_SAMPLE_RATE_HZ: u32 = 8_000;
/// See [`MIN_SAMPLE_RATE_HZ`].
pub const MAX_SAMPLE_RATE_HZ: u32 = 192_000;

/// What went wrong while turning audio into prosody frames.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ProsodyError {
    /// The input sample rate is outside the supported range.
    #[error(
        "sample rate {sample_rate_hz} Hz is not supported (expected {MIN_SAMPLE_RATE_HZ}..={MAX_SAMPLE_RATE_HZ} Hz)"
    )]
    UnsupportedSampleRate { sample_rate_hz: u32 },
    /// A sample is NaN or infinite.
    #[error("sample {index} is not a finite number ({value})")]
    NonFiniteSample { index: u64, value: f32 },
    /// The input holds no samples at all.
    #[error("the audio is empty (no samples)")]
    Empty,
    /// A configuration value is out of range.
    #[error("invalid prosody configuration: {0}")]
    InvalidConfig(String),
}

/// What went wrong while reading a WAV file.
#[derive(Debug, Error)]
pub enum WavError {
    /// The file could not be opened or read.
    /// The message carries the I/O error itself (not as a `source`), so that error chains
    /// printed cause by cause do not repeat it.
    #[error("cannot read {path}: {io}")]
    Io { path: String, io: std::io::Error },
    /// The bytes are not a WAV file hound can parse (bad header, wrong magic, unsupported chunk).
    #[error("not a readable WAV file: {0}")]
    NotWav(String),
    /// The sample format is not one of 8/16/24/32-bit PCM or 32-bit float.
    #[error("unsupported WAV sample format: {bits_per_sample}-bit {format}")]
    UnsupportedFormat {
        bits_per_sample: u16,
        format: &'static str,
    },
    /// The header declares zero channels.
    #[error("the WAV header declares zero channels")]
    NoChannels,
    /// The data chunk holds no samples.
    #[error("the WAV file holds no samples (zero length)")]
    Empty,
    /// The data chunk ends before the length its header declares.
    #[error(
        "the WAV file is truncated: header declares {declared} samples, only {read} could be read"
    )]
    Truncated { declared: u64, read: u64 },
    /// The file is longer than the caller's limit.
    #[error("the WAV file is too long: {duration_s:.1} s exceeds the limit of {limit_s:.1} s")]
    TooLong { duration_s: f64, limit_s: f64 },
    /// The audio itself is unusable (sample rate, non-finite samples).
    #[error(transparent)]
    Audio(#[from] ProsodyError),
}

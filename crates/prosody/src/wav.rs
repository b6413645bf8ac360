//! WAV input through hound: 8/16/24/32-bit PCM or 32-bit float, any channel count (averaged to
//! mono), 8 kHz to 192 kHz. Every failure is a [`WavError`] that names the problem.

use std::io::Read;
use std::path::Path;

use crate::error::{ProsodyError, WavError, MAX_SAMPLE_RATE_HZ, MIN_SAMPLE_RATE_HZ};

/// Mono audio decoded from a file.
#[derive(Debug, Clone, PartialEq)]
pub struct MonoAudio {
    /// Samples in `-1 ..= 1` (full scale).
    pub samples: Vec<f32>,
    /// Sample rate, in Hz.
    pub sample_rate_hz: u32,
}

impl MonoAudio {
    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.samples.len() as f64 / f64::from(self.sample_rate_hz)
    }
}

/// What the header of a WAV file says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WavInfo {
    /// Sample rate, in Hz.
    pub sample_rate_hz: u32,
    /// Interleaved channels.
    pub channels: u16,
    /// Bits per sample.
    pub bits_per_sample: u16,
    /// True for IEEE float samples, false for integer PCM.
    pub is_float: bool,
    /// Frames (samples per channel) declared by the header.
    pub frames: u64,
}

impl WavInfo {
    /// Declared duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.frames as f64 / f64::from(self.sample_rate_hz.max(1))
    }
}

/// A WAV stream being decoded block by block into mono `f32`.
pub struct WavDecoder<R: Read> {
    reader: hound::WavReader<R>,
    info: WavInfo,
    frames_read: u64,
}

impl<R: Read> std::fmt::Debug for WavDecoder<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("WavDecoder")
            .field("info", &self.info)
            .field("frames_read", &self.frames_read)
            .finish()
    }
}

impl WavDecoder<std::io::BufReader<std::fs::File>> {
    /// Opens a WAV file and checks its header.
    pub fn open(path: &Path) -> Result<Self, WavError> {
        let file = std::fs::File::open(path).map_err(|io| WavError::Io {
            path: path.display().to_string(),
            io,
        })?;
        Self::new(std::io::BufReader::new(file))
    }
}

impl<R: Read> WavDecoder<R> {
    /// Parses and checks the header of a WAV stream.
    pub fn new(reader: R) -> Result<Self, WavError> {
        let reader = hound::WavReader::new(reader).map_err(header_error)?;
        let spec = reader.spec();
        let info = WavInfo {
            sample_rate_hz: spec.sample_rate,
            channels: spec.channels,
            bits_per_sample: spec.bits_per_sample,
            is_float: spec.sample_format == hound::SampleFormat::Float,
            frames: u64::from(reader.duration()),
        };
        if info.channels == 0 {
            return Err(WavError::NoChannels);
        }
        let supported = if info.is_float {
            info.bits_per_sample == 32
        } else {
            matches!(info.bits_per_sample, 8 | 16 | 24 | 32)
        };
        if !supported {
            return Err(WavError::UnsupportedFormat {
                bits_per_sample: info.bits_per_sample,
                format: if info.is_float { "float" } else { "PCM" },
            });
        }
        if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&info.sample_rate_hz) {
            return Err(ProsodyError::UnsupportedSampleRate {
                sample_rate_hz: info.sample_rate_hz,
            }
            .into());
        }
        if info.frames == 0 {
            return Err(WavError::Empty);
        }
        Ok(Self {
            reader,
            info,
            frames_read: 0,
        })
    }

    /// The header's facts.
    pub fn info(&self) -> WavInfo {
        self.info
    }

    /// Decodes up to `out.len()` mono frames into `out`; returns how many (0 at the end).
    ///
    /// Fails with [`WavError::Truncated`] when the data ends before its declared length and with
    /// a non-finite-sample error on NaN or infinite float samples.
    pub fn read_block(&mut self, out: &mut [f32]) -> Result<usize, WavError> {
        let channels = usize::from(self.info.channels);
        let remaining = self.info.frames - self.frames_read;
        let want = (out.len() as u64).min(remaining) as usize;
        let scale = if self.info.is_float {
            1.0
        } else {
            1.0 / (1u64 << (self.info.bits_per_sample - 1)) as f32
        };
        let inv_channels = 1.0 / channels as f32;
        let is_float = self.info.is_float;
        let declared = self.info.frames * channels as u64;
        for (n, slot) in out[..want].iter_mut().enumerate() {
            let mut acc = 0.0f32;
            for c in 0..channels {
                let value = if is_float {
                    self.reader.samples::<f32>().next()
                } else {
                    self.reader
                        .samples::<i32>()
                        .next()
                        .map(|s| s.map(|v| v as f32))
                };
                let read = (self.frames_read + n as u64) * channels as u64 + c as u64;
                let v = match value {
                    Some(Ok(v)) => v,
                    Some(Err(hound::Error::IoError(_))) | None => {
                        return Err(WavError::Truncated { declared, read });
                    }
                    Some(Err(e)) => return Err(WavError::NotWav(e.to_string())),
                };
                if !v.is_finite() {
                    return Err(ProsodyError::NonFiniteSample {
                        index: self.frames_read + n as u64,
                        value: v,
                    }
                    .into());
                }
                acc += v;
            }
            *slot = acc * scale * inv_channels;
        }
        self.frames_read += want as u64;
        Ok(want)
    }
}

/// Reads a whole WAV file as mono, refusing files longer than `max_duration_s`.
pub fn read_mono(path: &Path, max_duration_s: f64) -> Result<MonoAudio, WavError> {
    let decoder = WavDecoder::open(path)?;
    decode_all(decoder, max_duration_s)
}

/// Reads a whole WAV stream (e.g. bytes in memory) as mono; see [`read_mono`].
pub fn read_mono_from(reader: impl Read, max_duration_s: f64) -> Result<MonoAudio, WavError> {
    decode_all(WavDecoder::new(reader)?, max_duration_s)
}

fn decode_all<R: Read>(
    mut decoder: WavDecoder<R>,
    max_duration_s: f64,
) -> Result<MonoAudio, WavError> {
    let info = decoder.info();
    if info.duration_s() > max_duration_s {
        return Err(WavError::TooLong {
            duration_s: info.duration_s(),
            limit_s: max_duration_s,
        });
    }
    let mut samples = vec![0.0f32; info.frames as usize];
    let mut filled = 0;
    while filled < samples.len() {
        let n = decoder.read_block(&mut samples[filled..])?;
        if n == 0 {
            break;
        }
        filled += n;
    }
    samples.truncate(filled);
    Ok(MonoAudio {
        samples,
        sample_rate_hz: info.sample_rate_hz,
    })
}

fn header_error(e: hound::Error) -> WavError {
    match e {
        hound::Error::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            WavError::NotWav("the file ends inside the WAV header".to_string())
        }
        hound::Error::IoError(io) => WavError::NotWav(io.to_string()),
        hound::Error::FormatError(what) => WavError::NotWav(what.to_string()),
        hound::Error::Unsupported => {
            WavError::NotWav("the WAV encoding is not supported (only PCM and float)".to_string())
        }
        other => WavError::NotWav(other.to_string()),
    }
}

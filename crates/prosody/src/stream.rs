//! The one extraction core, fed sample by sample; batch extraction is a single push.
//!
//! Pipeline: input rate -> [`Resampler`] -> 16 kHz ring -> every 160 samples a 40 ms frame to the
//! [`FrameAnalyzer`] -> fixed-lag [`PathSearch`] -> decided [`PitchFrame`]s.
//!
//! Frame timing: 10 ms frame `i` belongs to time `t_i = i * 10 ms`; its analysis window is
//! centred there and covers `[t_i - 20 ms, t_i + 20 ms)` (samples `160 i - 320 .. 160 i + 320` at
//! 16 kHz; audio before the start and after the end counts as silence). A stream of duration `D`
//! gives `ceil(D / 10 ms)` frames. Frame `i` is computed once the audio up to `t_i + 20 ms` has
//! arrived and decided `path_lag_frames` frames later.

use crate::config::ProsodyConfig;
use crate::error::{ProsodyError, MAX_SAMPLE_RATE_HZ, MIN_SAMPLE_RATE_HZ};
use crate::pitch::FrameAnalyzer;
use crate::resample::Resampler;
use crate::viterbi::{Decided, PathSearch};
use crate::{PitchFrame, HOP_SAMPLES};

/// Smallest reference peak (-20 dBFS). Praat judges quietness against the loudest sample of the
/// whole sound; a stream starts with only its first samples, so without a floor the background
/// noise before the first word would count as loud and its hum as voiced. With this floor, frames
/// whose peak is below about -48 dBFS lean unvoiced even before any speech has been heard.
const MIN_REFERENCE_PEAK: f32 = 0.1;

/// Streaming prosody extractor: push any number of samples, receive finished 10 ms frames.
///
/// Allocation-free after construction; suitable for an AudioWorklet or a worker. The loudness
/// reference that Praat takes from the whole sound (its "global peak") is here the running
/// maximum of the absolute 16 kHz signal so far, which only a stream can know.
#[derive(Debug)]
pub struct StreamingExtractor {
    input_rate_hz: u32,
    resampler: Resampler,
    core: Core,
    /// Input samples pushed (for error messages).
    inputs_seen: u64,
}

/// Everything after the resampler (a separate struct so the resampler's output callback can
/// borrow it while the resampler itself is borrowed).
#[derive(Debug)]
struct Core {
    analyzer: FrameAnalyzer,
    search: PathSearch,
    /// Ring of recent 16 kHz samples (power-of-two length).
    ring: Vec<f32>,
    mask: usize,
    frame: Vec<f32>,
    /// 16 kHz samples received.
    samples_16k: u64,
    /// Index of the next frame to analyse.
    next_frame: u64,
    reference_peak: f32,
}

impl StreamingExtractor {
    /// An extractor for audio at `input_rate_hz` (8 kHz to 192 kHz).
    pub fn new(input_rate_hz: u32, config: &ProsodyConfig) -> Result<Self, ProsodyError> {
        if !(MIN_SAMPLE_RATE_HZ..=MAX_SAMPLE_RATE_HZ).contains(&input_rate_hz) {
            return Err(ProsodyError::UnsupportedSampleRate {
                sample_rate_hz: input_rate_hz,
            });
        }
        config.validate()?;
        let analyzer = FrameAnalyzer::new(config);
        let ring_len = (analyzer.window_len() + HOP_SAMPLES).next_power_of_two();
        Ok(Self {
            input_rate_hz,
            resampler: Resampler::new(input_rate_hz),
            inputs_seen: 0,
            core: Core {
                frame: vec![0.0; analyzer.window_len()],
                analyzer,
                search: PathSearch::new(config),
                ring: vec![0.0; ring_len],
                mask: ring_len - 1,
                samples_16k: 0,
                next_frame: 0,
                reference_peak: MIN_REFERENCE_PEAK,
            },
        })
    }

    /// The input sample rate this extractor was built for.
    pub fn input_rate_hz(&self) -> u32 {
        self.input_rate_hz
    }

    /// Pushes samples; hands every frame they complete to `sink`, in order.
    ///
    /// Rejects the whole block (consuming none of it) if any sample is NaN or infinite.
    pub fn push(
        &mut self,
        samples: &[f32],
        sink: &mut impl FnMut(PitchFrame),
    ) -> Result<(), ProsodyError> {
        if let Some((i, &value)) = samples.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(ProsodyError::NonFiniteSample {
                index: self.inputs_seen + i as u64,
                value,
            });
        }
        self.inputs_seen += samples.len() as u64;
        let core = &mut self.core;
        for &x in samples {
            self.resampler.push(x, &mut |y| core.accept_16k(y, sink));
        }
        Ok(())
    }

    /// Ends the stream: emits the remaining frames (audio after the end counts as silence) and
    /// resets the extractor for a new stream.
    pub fn finish(&mut self, sink: &mut impl FnMut(PitchFrame)) {
        let core = &mut self.core;
        self.resampler.finish(&mut |y| core.accept_16k(y, sink));
        // Frames whose centre lies inside the audio, i.e. 160 i < samples_16k.
        let total_frames = core.samples_16k.div_ceil(HOP_SAMPLES as u64);
        while core.next_frame < total_frames {
            core.analyze_next(sink);
        }
        core.search.finish(&mut |d| sink(to_frame(d)));
        self.reset();
    }

    /// Drops all buffered audio and undecided frames, ready for a new stream.
    pub fn reset(&mut self) {
        self.resampler.reset();
        self.inputs_seen = 0;
        let core = &mut self.core;
        core.search.reset();
        core.ring.fill(0.0);
        core.samples_16k = 0;
        core.next_frame = 0;
        core.reference_peak = MIN_REFERENCE_PEAK;
    }
}

impl Core {
    #[inline]
    fn accept_16k(&mut self, y: f32, sink: &mut impl FnMut(PitchFrame)) {
        let slot = (self.samples_16k as usize) & self.mask;
        self.ring[slot] = y;
        self.samples_16k += 1;
        self.reference_peak = self.reference_peak.max(y.abs());
        let half = self.frame.len() as u64 / 2;
        // Frame i needs samples up to 160 i + half - 1.
        if self.next_frame * HOP_SAMPLES as u64 + half <= self.samples_16k {
            self.analyze_next(sink);
        }
    }

    /// Analyses frame `next_frame` from the ring (zeros outside the received audio).
    fn analyze_next(&mut self, sink: &mut impl FnMut(PitchFrame)) {
        let half = self.frame.len() as i64 / 2;
        let start = self.next_frame as i64 * HOP_SAMPLES as i64 - half;
        let available = self.samples_16k as i64;
        for (j, v) in self.frame.iter_mut().enumerate() {
            let k = start + j as i64;
            *v = if k >= 0 && k < available {
                self.ring[(k as usize) & self.mask]
            } else {
                0.0
            };
        }
        let candidates = self.analyzer.analyze(&self.frame, self.reference_peak);
        self.next_frame += 1;
        self.search.push(&candidates, &mut |d| sink(to_frame(d)));
    }
}

fn to_frame(d: Decided) -> PitchFrame {
    PitchFrame {
        index: d.index,
        power_db: d.power_db,
        f0_hz: d.f0_hz,
    }
}

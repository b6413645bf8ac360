//! 50 ms (20 fps) model frames from 10 ms frames.

use crate::config::ProsodyConfig;
use crate::error::ProsodyError;
use crate::stream::StreamingExtractor;
use crate::{PitchFrame, FRAMES_PER_MODEL_FRAME, MODEL_FPS};

/// One 50 ms frame of model input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelFrame {
    /// Frame index `k`; pairs with motion frame `k` at time `k * 50 ms`.
    pub index: u64,
    /// Mean power (dB) of 10 ms frames `5k ..= 5k + 4`.
    pub power_db: f32,
    /// Mean F0 (MIDI semitones) of the voiced ones among them; when none is voiced, the last
    /// voiced value (or the configured initial value before any voiced frame).
    pub f0_semitone: f32,
    /// Fraction of them that are voiced, in `0 ..= 1`.
    pub voiced_fraction: f32,
}

impl ModelFrame {
    /// Time of the motion frame this pairs with, in seconds.
    pub fn time_s(&self) -> f64 {
        self.index as f64 / f64::from(MODEL_FPS)
    }

    /// `[power_db, f0_semitone, voiced_fraction]`, the order of
    /// [`crate::MODEL_FEATURE_NAMES`].
    pub fn to_array(&self) -> [f32; 3] {
        [self.power_db, self.f0_semitone, self.voiced_fraction]
    }
}

/// Groups 10 ms frames five by five into model frames.
#[derive(Debug, Clone)]
pub struct ModelFrameAggregator {
    initial_f0_semitone: f32,
    last_f0_semitone: f32,
    count: usize,
    power_sum: f32,
    f0_sum: f32,
    voiced: usize,
    next_index: u64,
}

impl ModelFrameAggregator {
    /// An aggregator; `initial_f0_semitone` fills F0 before the first voiced frame.
    pub fn new(initial_f0_semitone: f32) -> Self {
        Self {
            initial_f0_semitone,
            last_f0_semitone: initial_f0_semitone,
            count: 0,
            power_sum: 0.0,
            f0_sum: 0.0,
            voiced: 0,
            next_index: 0,
        }
    }

    /// Adds the next 10 ms frame; returns a model frame when five have been collected.
    pub fn push(&mut self, frame: &PitchFrame) -> Option<ModelFrame> {
        self.count += 1;
        self.power_sum += frame.power_db;
        if let Some(st) = frame.f0_semitone() {
            self.f0_sum += st;
            self.voiced += 1;
        }
        (self.count == FRAMES_PER_MODEL_FRAME).then(|| self.emit())
    }

    /// Emits the last, partial model frame (if any frames are pending) and resets.
    pub fn finish(&mut self) -> Option<ModelFrame> {
        let last = (self.count > 0).then(|| self.emit());
        *self = Self::new(self.initial_f0_semitone);
        last
    }

    fn emit(&mut self) -> ModelFrame {
        let n = self.count as f32;
        if self.voiced > 0 {
            self.last_f0_semitone = self.f0_sum / self.voiced as f32;
        }
        let frame = ModelFrame {
            index: self.next_index,
            power_db: self.power_sum / n,
            f0_semitone: self.last_f0_semitone,
            voiced_fraction: self.voiced as f32 / n,
        };
        self.next_index += 1;
        self.count = 0;
        self.power_sum = 0.0;
        self.f0_sum = 0.0;
        self.voiced = 0;
        frame
    }
}

/// Streaming extractor of model frames: [`StreamingExtractor`] plus [`ModelFrameAggregator`].
#[derive(Debug)]
pub struct StreamingModelExtractor {
    extractor: StreamingExtractor,
    aggregator: ModelFrameAggregator,
}

impl StreamingModelExtractor {
    /// An extractor for audio at `input_rate_hz`.
    pub fn new(input_rate_hz: u32, config: &ProsodyConfig) -> Result<Self, ProsodyError> {
        Ok(Self {
            extractor: StreamingExtractor::new(input_rate_hz, config)?,
            aggregator: ModelFrameAggregator::new(config.initial_f0_semitone),
        })
    }

    /// Pushes samples; hands every model frame they complete to `sink`.
    pub fn push(
        &mut self,
        samples: &[f32],
        sink: &mut impl FnMut(ModelFrame),
    ) -> Result<(), ProsodyError> {
        let aggregator = &mut self.aggregator;
        self.extractor.push(samples, &mut |f| {
            if let Some(m) = aggregator.push(&f) {
                sink(m);
            }
        })
    }

    /// Ends the stream (see [`StreamingExtractor::finish`]); the last model frame may average
    /// fewer than five 10 ms frames.
    pub fn finish(&mut self, sink: &mut impl FnMut(ModelFrame)) {
        let aggregator = &mut self.aggregator;
        self.extractor.finish(&mut |f| {
            if let Some(m) = aggregator.push(&f) {
                sink(m);
            }
        });
        if let Some(m) = aggregator.finish() {
            sink(m);
        }
    }

    /// Drops all buffered audio, ready for a new stream.
    pub fn reset(&mut self) {
        self.extractor.reset();
        self.aggregator.finish();
    }
}

//! Parameters of the extractor, with the defaults the model is trained with.

use crate::error::ProsodyError;

/// Parameters of pitch and power analysis.
///
/// The pitch parameters follow Praat's autocorrelation method ("To Pitch (ac)", Boersma 1993)
/// so that our F0 agrees with the reference tool researchers use; the floor is lowered from
/// Praat's 75 Hz to 65 Hz so low male voices (and 70 Hz tones) are tracked, while the
/// analysis window stays at 40 ms.
#[derive(Debug, Clone, PartialEq)]
pub struct ProsodyConfig {
    /// Lowest F0 considered, in Hz.
    pub pitch_floor_hz: f32,
    /// Highest F0 considered, in Hz.
    pub pitch_ceiling_hz: f32,
    /// Length of the analysis window, in seconds (Hann window centred on the frame time).
    pub window_s: f32,
    /// Autocorrelation strength a voiced candidate must beat (Praat's voicing threshold).
    pub voicing_threshold: f32,
    /// Frames whose local peak is below this fraction of the reference peak lean unvoiced.
    pub silence_threshold: f32,
    /// Preference for higher-frequency candidates, per octave (against sub-harmonic errors).
    pub octave_cost: f32,
    /// Path cost per octave of F0 change between consecutive frames.
    pub octave_jump_cost: f32,
    /// Path cost of switching between voiced and unvoiced.
    pub voiced_unvoiced_cost: f32,
    /// Voiced candidates kept per frame.
    pub max_candidates: usize,
    /// Look-ahead of the fixed-lag Viterbi path search, in 10 ms frames. A frame's pitch is
    /// decided once this many later frames are known; this is the extractor's added latency.
    pub path_lag_frames: usize,
    /// F0 (MIDI semitones) reported for 50 ms frames before the first voiced frame; training and
    /// inference use the same default (50), so the model sees the same value in both.
    pub initial_f0_semitone: f32,
    /// Lowest power reported, in dB (digital silence would otherwise be -inf).
    pub power_floor_db: f32,
}

impl Default for ProsodyConfig {
    fn default() -> Self {
        Self {
            pitch_floor_hz: 65.0,
            pitch_ceiling_hz: 600.0,
            window_s: 0.04,
            voicing_threshold: 0.45,
            silence_threshold: 0.03,
            octave_cost: 0.01,
            octave_jump_cost: 0.35,
            voiced_unvoiced_cost: 0.14,
            max_candidates: 15,
            path_lag_frames: 10,
            initial_f0_semitone: 50.0,
            power_floor_db: -100.0,
        }
    }
}

impl ProsodyConfig {
    /// Checks that every value is usable, naming the first one that is not.
    pub fn validate(&self) -> Result<(), ProsodyError> {
        let bad = |what: &str| Err(ProsodyError::InvalidConfig(what.to_string()));
        if !(self.pitch_floor_hz.is_finite() && self.pitch_floor_hz >= 30.0) {
            return bad("pitch_floor_hz must be at least 30 Hz");
        }
        if !(self.pitch_ceiling_hz.is_finite()
            && self.pitch_ceiling_hz > self.pitch_floor_hz
            && self.pitch_ceiling_hz <= 2000.0)
        {
            return bad("pitch_ceiling_hz must lie between pitch_floor_hz and 2000 Hz");
        }
        if !(self.window_s.is_finite() && (0.01..=0.1).contains(&self.window_s)) {
            return bad("window_s must lie in 0.01..=0.1 s");
        }
        if self.window_s * 16_000.0 < 1.2 * (16_000.0 / self.pitch_floor_hz) {
            return bad("window_s is too short for pitch_floor_hz (need 1.2 periods)");
        }
        if !(1..=63).contains(&self.max_candidates) {
            return bad("max_candidates must lie in 1..=63");
        }
        if self.path_lag_frames > 1000 {
            return bad("path_lag_frames must be at most 1000");
        }
        for (name, v) in [
            ("voicing_threshold", self.voicing_threshold),
            ("silence_threshold", self.silence_threshold),
            ("octave_cost", self.octave_cost),
            ("octave_jump_cost", self.octave_jump_cost),
            ("voiced_unvoiced_cost", self.voiced_unvoiced_cost),
            ("initial_f0_semitone", self.initial_f0_semitone),
            ("power_floor_db", self.power_floor_db),
        ] {
            if !v.is_finite() {
                return Err(ProsodyError::InvalidConfig(format!(
                    "{name} must be finite"
                )));
            }
        }
        Ok(())
    }
}

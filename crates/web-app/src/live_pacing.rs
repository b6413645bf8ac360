//! The live mode's timing decisions, as pure functions the page (wasm32 only)
//! calls and native unit tests check: how often the generation worker re-runs the provisional
//! chunk ([`every_frames_for`]), when the page shows which live motion frame on the audio
//! clock ([`Schedule`]), and whether the frame being shown is speech, for the blend between
//! idle and live motion ([`speaking_at`]).

use std::collections::VecDeque;

use gesture_model::filter::{Biquad, DEFAULT_CUTOFF_HZ};
use gesture_model::synth::live::DEFAULT_LOOKAHEAD_FRAMES;
use gesture_model::MOTION_FPS;
use prosody::{ProsodyConfig, FRAMES_PER_MODEL_FRAME, HOP_S};

/// Share of real time the live generator runs may take; the hop H is chosen to stay below it.
pub const GENERATOR_BUDGET: f64 = 0.5;
/// Mean power (dB) below which a window of live frames with hardly any voicing is silence.
pub const SILENCE_POWER_DB: f32 = -50.0;
/// Model frames (0.5 s) whose mean decides whether the frame shown is speech.
pub const SPEAKING_WINDOW_FRAMES: usize = 10;
/// Margin on top of the structural delay for the worklet's blocks, message hops and the
/// generator's own time, at the start (the schedule raises it if frames come late).
pub const JITTER_MARGIN_S: f64 = 0.01;
/// How fast the target delay comes back down while frames arrive a whole frame early
/// (seconds per second of audio).
pub const EASE_BACK_PER_S: f64 = 0.05;
/// Frequency at which the smoother's group delay is counted (the band of the gestures).
pub const GESTURE_HZ: f64 = 1.0;

/// The smallest hop H (a provisional run every H new model frames) whose runs, at
/// `chunk_ms` each, take at most [`GENERATOR_BUDGET`] of real time.
pub fn every_frames_for(chunk_ms: f64) -> usize {
    let fps = f64::from(MOTION_FPS);
    let h = (fps * chunk_ms.max(0.0) / 1000.0 / GENERATOR_BUDGET).ceil();
    if h.is_finite() {
        (h as usize).clamp(1, 30)
    } else {
        30
    }
}

/// Seconds from a model frame's time to the moment its 20 fps features exist: the half
/// analysis window, the four later 10 ms frames averaged into it and the Viterbi look-ahead.
pub fn prosody_delay_s(config: &ProsodyConfig) -> f64 {
    f64::from(config.window_s) / 2.0
        + (FRAMES_PER_MODEL_FRAME - 1) as f64 * HOP_S
        + config.path_lag_frames as f64 * HOP_S
}

/// Seconds from a motion frame's time to the moment the worker can show it at the earliest:
/// its features, then [`DEFAULT_LOOKAHEAD_FRAMES`] more frames heard.
pub fn structural_delay_s() -> f64 {
    prosody_delay_s(&ProsodyConfig::default())
        + DEFAULT_LOOKAHEAD_FRAMES as f64 / f64::from(MOTION_FPS)
}

/// Group delay of the live smoother (the causal low-pass the worker applies) in the gestures'
/// band: motion on screen trails its frame time by this much more.
pub fn smoother_delay_s() -> f64 {
    Biquad::butterworth_lowpass(DEFAULT_CUTOFF_HZ, MOTION_FPS as f32)
        .group_delay_s(GESTURE_HZ, f64::from(MOTION_FPS))
}

/// Which live motion frame to show at an audio-clock time: the frame for `t - delay`. The
/// delay never goes below a floor: the structural delay plus one frame (the two frames
/// blended around a fractional position must both have arrived) plus H - 1 frames (frames
/// come in bursts of H when the worker re-runs its estimate every H frames). It starts a
/// margin above that floor (at the floor when H grows), is raised at once when frames turn
/// out late, and is lowered back towards the floor ([`EASE_BACK_PER_S`]) while they arrive a
/// whole frame early.
#[derive(Debug, Clone)]
pub struct Schedule {
    /// The floor for H = 1.
    base_s: f64,
    floor_s: f64,
    delay_s: f64,
    /// Audio seconds during which frames arrived with a whole frame to spare.
    early_s: f64,
    /// Times a frame was due before it arrived.
    late: u64,
}

impl Default for Schedule {
    fn default() -> Self {
        Self::new(
            structural_delay_s() + 1.0 / f64::from(MOTION_FPS),
            JITTER_MARGIN_S,
        )
    }
}

impl Schedule {
    /// A schedule that never shows frames less than `floor_s` after their time, starting
    /// `margin_s` above that.
    pub fn new(floor_s: f64, margin_s: f64) -> Self {
        Self {
            base_s: floor_s,
            floor_s,
            delay_s: floor_s + margin_s.max(0.0),
            early_s: 0.0,
            late: 0,
        }
    }

    /// The worker's hop H now: frames arrive up to H - 1 frames after the first of a burst.
    pub fn set_every_frames(&mut self, every_frames: usize) {
        let extra = every_frames.saturating_sub(1) as f64 / f64::from(MOTION_FPS);
        self.floor_s = self.base_s + extra;
        self.delay_s = self.delay_s.max(self.floor_s);
    }

    /// The target delay now, seconds.
    pub fn delay_s(&self) -> f64 {
        self.delay_s
    }

    /// How many times a frame was due before it had arrived.
    pub fn late_count(&self) -> u64 {
        self.late
    }

    /// The (fractional) frame to show at `t_s` seconds of the take's audio clock, `dt_s` after
    /// the previous call, when frames `0..available` have arrived.
    pub fn frame_at(&mut self, t_s: f64, dt_s: f64, available: usize) -> f64 {
        let fps = f64::from(MOTION_FPS);
        let want = (t_s - self.delay_s) * fps;
        // Blending frames k and k + 1 needs both.
        let newest = available as f64 - 1.0;
        if want.ceil() > newest && want > 0.0 {
            // Just enough that the blend's later frame is the newest one.
            let late_by = (want - newest).max(0.0) / fps;
            self.delay_s += late_by;
            self.late += 1;
            self.early_s = 0.0;
        } else if newest - want.ceil() >= 1.0 {
            self.early_s += dt_s.max(0.0);
            if self.early_s > 1.0 {
                // Give back a raise that is no longer needed.
                self.delay_s = (self.delay_s - EASE_BACK_PER_S * dt_s.max(0.0)).max(self.floor_s);
            }
        } else {
            self.early_s = 0.0;
        }
        ((t_s - self.delay_s) * fps).clamp(0.0, newest.max(0.0))
    }
}

/// Whether live motion should show at `frame`: whether the window of
/// [`SPEAKING_WINDOW_FRAMES`] features ending at the frame being shown is speech (some voicing
/// or power above [`SILENCE_POWER_DB`]). `features[i]` is frame `features_start + i`.
/// Frames outside what is kept count as silence.
pub fn speaking_at(features: &VecDeque<[f32; 3]>, features_start: usize, frame: usize) -> bool {
    let end = (frame + 1)
        .saturating_sub(features_start)
        .min(features.len());
    let begin = end.saturating_sub(SPEAKING_WINDOW_FRAMES);
    if end <= begin {
        return false;
    }
    let n = (end - begin) as f32;
    let (mut voiced, mut power) = (0.0f32, 0.0f32);
    for f in features.range(begin..end) {
        voiced += f[2];
        power += f[0];
    }
    voiced / n > 0.05 || power / n > SILENCE_POWER_DB
}

/// Unvoiced model frames (0.5 s) before a voiced one that make it a speech onset (as in
/// `gesticulate bench live`).
pub const ONSET_SILENCE_FRAMES: usize = 10;

/// Whether `frame` is a speech onset: voiced (half or more of its 10 ms frames), after
/// [`ONSET_SILENCE_FRAMES`] unvoiced frames, all of them among the kept `features`.
pub fn is_onset(features: &VecDeque<[f32; 3]>, features_start: usize, frame: usize) -> bool {
    let Some(i) = frame.checked_sub(features_start) else {
        return false;
    };
    if i < ONSET_SILENCE_FRAMES || i >= features.len() {
        return false;
    }
    features[i][2] >= 0.5
        && features
            .range(i - ONSET_SILENCE_FRAMES..i)
            .all(|f| f[2] < 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SILENT: [f32; 3] = [-70.0, 40.0, 0.0];
    const VOICED: [f32; 3] = [-20.0, 55.0, 1.0];

    fn frames(parts: &[([f32; 3], usize)]) -> VecDeque<[f32; 3]> {
        parts
            .iter()
            .flat_map(|&(f, n)| std::iter::repeat_n(f, n))
            .collect()
    }

    #[test]
    fn the_blend_follows_the_frame_shown_not_the_newest_features() {
        // An utterance ends at frame 40 and silence follows; the newest features (frame 69)
        // are silent while the frame on screen (35) is still speech: the gesture must go on.
        let f = frames(&[(SILENT, 20), (VOICED, 20), (SILENT, 30)]);
        assert!(
            speaking_at(&f, 0, 35),
            "the utterance's last frames keep their motion"
        );
        // The newest features are speech while the frame shown is still in the silence
        // before it: idle until the onset is on screen.
        let f = frames(&[(SILENT, 40), (VOICED, 5)]);
        assert!(
            !speaking_at(&f, 0, 38),
            "no motion before the onset is shown"
        );
        assert!(speaking_at(&f, 0, 40), "motion from the onset on");
        // Frames that scrolled out of what is kept, or not analysed yet, count as silence.
        assert!(!speaking_at(&f, 50, 10));
        assert!(speaking_at(&f, 10, 52));
    }

    #[test]
    fn onsets_follow_half_a_second_of_silence() {
        let f = frames(&[(SILENT, 12), (VOICED, 3), (SILENT, 4), (VOICED, 2)]);
        let onsets: Vec<usize> = (0..30).filter(|&k| is_onset(&f, 0, k)).collect();
        assert_eq!(onsets, vec![12]);
        assert_eq!(
            (0..40).filter(|&k| is_onset(&f, 5, k)).collect::<Vec<_>>(),
            vec![17]
        );
    }

    #[test]
    fn the_hop_keeps_the_generator_within_half_of_real_time() {
        assert_eq!(every_frames_for(2.0), 1);
        assert_eq!(every_frames_for(25.0), 1);
        assert_eq!(every_frames_for(26.0), 2);
        assert_eq!(every_frames_for(60.0), 3);
        assert_eq!(every_frames_for(f64::INFINITY), 30);
        for ms in [1.0, 10.0, 40.0, 100.0, 300.0] {
            let h = every_frames_for(ms);
            let busy = f64::from(MOTION_FPS) / h as f64 * ms / 1000.0;
            assert!(
                busy <= GENERATOR_BUDGET + 1e-9,
                "{ms} ms: H {h}, busy {busy}"
            );
            if h > 1 {
                let busier = f64::from(MOTION_FPS) / (h - 1) as f64 * ms / 1000.0;
                assert!(
                    busier > GENERATOR_BUDGET,
                    "{ms} ms: H {h} is not the smallest"
                );
            }
        }
    }

    #[test]
    fn structural_delay_is_the_prosody_lag_and_the_lookahead() {
        let d = structural_delay_s();
        assert!((d - (0.1 + 0.04 + 0.02 + 0.1)).abs() < 1e-9, "{d}");
        let s = smoother_delay_s();
        assert!(s > 0.05 && s < 0.15, "{s}");
    }

    #[test]
    fn the_schedule_waits_for_late_frames_and_comes_back_slowly() {
        let mut s = Schedule::default();
        let floor = s.delay_s();
        let fps = f64::from(MOTION_FPS);
        let dt = 1.0 / 60.0;
        // Frame k arrives at its time plus the structural delay and 20 ms of work.
        let arrived = |t: f64| ((t - structural_delay_s() - 0.02) * fps).floor() as usize + 1;
        // Frames arrive on time: the delay stays at the floor.
        let mut t = 1.0;
        while t < 3.0 {
            let available = arrived(t);
            let f = s.frame_at(t, dt, available);
            assert!(f <= available as f64 - 1.0);
            t += dt;
        }
        assert!((s.delay_s() - floor).abs() < 1e-9, "{}", s.delay_s());
        assert_eq!(s.late_count(), 0);
        assert!((floor - structural_delay_s() - 0.05 - JITTER_MARGIN_S).abs() < 1e-9);
        // A stall of 200 ms: the delay grows so the frame shown never passes the newest.
        let stalled = arrived(t);
        let stall_end = t + 0.2;
        while t < stall_end {
            let f = s.frame_at(t, dt, stalled);
            assert!(f <= stalled as f64 - 1.0);
            t += dt;
        }
        let raised = s.delay_s();
        assert!(raised > floor + 0.15, "{raised}");
        // On time again: back towards the floor, not below it.
        while t < 12.0 {
            s.frame_at(t, dt, arrived(t));
            t += dt;
        }
        assert!(
            s.delay_s() < raised && s.delay_s() >= floor,
            "{}",
            s.delay_s()
        );
        // A slower generator (a run every 3 frames) lifts the floor by two frames.
        let base = structural_delay_s() + 1.0 / fps;
        s.set_every_frames(3);
        assert!((s.delay_s() - (base + 0.1)).abs() < 1e-9, "{}", s.delay_s());
        s.set_every_frames(1);
        assert!(
            (s.delay_s() - (base + 0.1)).abs() < 1e-9,
            "lowered only by arriving early"
        );
    }
}

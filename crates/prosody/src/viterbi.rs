//! Fixed-lag Viterbi search for the F0 path, with Praat's costs.
//!
//! Praat chooses among each frame's candidates with a Viterbi search over the whole sound. A
//! live microphone has no "whole sound", so we decide frame `t` once frame `t + lag` is known,
//! by tracing back the best path ending there. Batch extraction runs the very same search, which
//! is what makes streaming and batch output identical. The default lag is 100 ms: on the
//! shared speech clips it decides 0.15% of model frames differently from a 200 ms lag, and F0
//! agreement with Praat stays within half a point on every clip, while live input waits
//! 100 ms less.
//!
//! Scores (higher is better), as in Praat's `Pitch_pathFinder`:
//! - voiced candidate: `strength - octave_cost * log2(ceiling / f)`;
//! - unvoiced: `voicing_threshold + max(0, 2 - intensity / (silence_threshold / (1 + voicing_threshold)))`;
//! - transition: `voiced_unvoiced_cost` on a voicing change, `octave_jump_cost * |log2(f1/f2)|`
//!   between voiced frames.

use crate::config::ProsodyConfig;
use crate::pitch::{FrameCandidates, MAX_CANDIDATES};

/// States per frame: the unvoiced state (index 0) and the voiced candidates.
const MAX_STATES: usize = MAX_CANDIDATES + 1;

/// One frame as stored in the search's ring.
#[derive(Debug, Clone, Copy)]
struct Slot {
    power_db: f32,
    states: usize,
    freq_hz: [f32; MAX_STATES],
    log2_freq: [f32; MAX_STATES],
    /// Best predecessor state of each state.
    back: [u8; MAX_STATES],
}

impl Default for Slot {
    fn default() -> Self {
        Self {
            power_db: 0.0,
            states: 1,
            freq_hz: [0.0; MAX_STATES],
            log2_freq: [0.0; MAX_STATES],
            back: [0; MAX_STATES],
        }
    }
}

/// A frame whose pitch has been decided.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decided {
    /// Index of the 10 ms frame.
    pub index: u64,
    /// Power in dB.
    pub power_db: f32,
    /// F0 in Hz, or `None` when unvoiced.
    pub f0_hz: Option<f32>,
}

/// The fixed-lag path search. Allocation-free after construction.
#[derive(Debug)]
pub struct PathSearch {
    lag: usize,
    voicing_threshold: f32,
    silence_threshold: f32,
    octave_cost: f32,
    octave_jump_cost: f32,
    voiced_unvoiced_cost: f32,
    log2_ceiling: f32,
    ring: Vec<Slot>,
    /// Accumulated score of each state of the newest frame.
    score: [f32; MAX_STATES],
    /// Frames pushed so far.
    pushed: u64,
    /// Frames decided (emitted) so far.
    decided: u64,
}

impl PathSearch {
    /// A search with the configuration's costs and lag.
    pub fn new(config: &ProsodyConfig) -> Self {
        Self {
            lag: config.path_lag_frames,
            voicing_threshold: config.voicing_threshold,
            silence_threshold: config.silence_threshold,
            octave_cost: config.octave_cost,
            octave_jump_cost: config.octave_jump_cost,
            voiced_unvoiced_cost: config.voiced_unvoiced_cost,
            log2_ceiling: config.pitch_ceiling_hz.log2(),
            ring: vec![Slot::default(); config.path_lag_frames + 1],
            score: [0.0; MAX_STATES],
            pushed: 0,
            decided: 0,
        }
    }

    /// Adds the next frame; hands the frame that became decided (if any) to `emit`.
    pub fn push(&mut self, frame: &FrameCandidates, emit: &mut impl FnMut(Decided)) {
        let states = frame.len + 1;
        let mut local = [0.0f32; MAX_STATES];
        let mut slot = Slot {
            power_db: frame.power_db,
            states,
            ..Slot::default()
        };
        let quiet =
            2.0 - frame.intensity / (self.silence_threshold / (1.0 + self.voicing_threshold));
        local[0] = self.voicing_threshold + quiet.max(0.0);
        for i in 0..frame.len {
            let f = frame.freq_hz[i];
            slot.freq_hz[i + 1] = f;
            slot.log2_freq[i + 1] = f.log2();
            local[i + 1] = frame.strength[i] - self.octave_cost * (self.log2_ceiling - f.log2());
        }

        let mut next = [f32::NEG_INFINITY; MAX_STATES];
        if self.pushed == 0 {
            next[..states].copy_from_slice(&local[..states]);
        } else {
            let prev = &self.ring[self.slot_of(self.pushed - 1)];
            for j in 0..states {
                let mut best = f32::NEG_INFINITY;
                let mut best_i = 0u8;
                for i in 0..prev.states {
                    let cost = self.transition_cost(prev, i, &slot, j);
                    let value = self.score[i] - cost;
                    if value > best {
                        best = value;
                        best_i = i as u8;
                    }
                }
                next[j] = best + local[j];
                slot.back[j] = best_i;
            }
        }
        // Keep scores bounded over hours of audio.
        let top = next[..states]
            .iter()
            .copied()
            .fold(f32::NEG_INFINITY, f32::max);
        for s in next[..states].iter_mut() {
            *s -= top;
        }
        self.score = next;
        let index = self.slot_of(self.pushed);
        self.ring[index] = slot;
        self.pushed += 1;

        if self.pushed > self.lag as u64 {
            let target = self.pushed - 1 - self.lag as u64;
            let state = self.trace_back(target);
            self.emit_frame(target, state, emit);
        }
    }

    /// Decides every remaining frame along the best final path and resets the search.
    pub fn finish(&mut self, emit: &mut impl FnMut(Decided)) {
        if self.pushed > self.decided {
            let newest = self.pushed - 1;
            let mut state = self.best_state();
            // Walk back from the newest frame to the oldest undecided one, collecting the states
            // (newest last) so the frames can then be emitted in time order.
            let mut states = [0u8; 1024];
            let count = (newest - self.decided + 1) as usize;
            for k in 0..count {
                let frame = newest - k as u64;
                states[count - 1 - k] = state as u8;
                if k + 1 < count {
                    state = self.ring[self.slot_of(frame)].back[state] as usize;
                }
            }
            for (k, &s) in states[..count].iter().enumerate() {
                let frame = self.decided;
                debug_assert_eq!(frame, newest + 1 - count as u64 + k as u64);
                self.emit_frame(frame, s as usize, emit);
            }
        }
        self.reset();
    }

    /// Forgets all frames.
    pub fn reset(&mut self) {
        self.pushed = 0;
        self.decided = 0;
        self.score = [0.0; MAX_STATES];
    }

    fn emit_frame(&mut self, frame: u64, state: usize, emit: &mut impl FnMut(Decided)) {
        let slot = &self.ring[self.slot_of(frame)];
        let f0_hz = (state > 0).then(|| slot.freq_hz[state]);
        self.decided = frame + 1;
        emit(Decided {
            index: frame,
            power_db: slot.power_db,
            f0_hz,
        });
    }

    fn best_state(&self) -> usize {
        let states = self.ring[self.slot_of(self.pushed - 1)].states;
        (0..states).fold(0, |best, j| {
            if self.score[j] > self.score[best] {
                j
            } else {
                best
            }
        })
    }

    /// The state of frame `target` on the best path ending at the newest frame.
    fn trace_back(&self, target: u64) -> usize {
        let mut state = self.best_state();
        let mut frame = self.pushed - 1;
        while frame > target {
            state = self.ring[self.slot_of(frame)].back[state] as usize;
            frame -= 1;
        }
        state
    }

    fn slot_of(&self, frame: u64) -> usize {
        (frame % self.ring.len() as u64) as usize
    }

    fn transition_cost(&self, prev: &Slot, i: usize, cur: &Slot, j: usize) -> f32 {
        match (i == 0, j == 0) {
            (true, true) => 0.0,
            (false, false) => self.octave_jump_cost * (prev.log2_freq[i] - cur.log2_freq[j]).abs(),
            _ => self.voiced_unvoiced_cost,
        }
    }
}

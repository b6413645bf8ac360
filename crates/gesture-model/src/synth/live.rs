//! Live synthesis with provisional chunks: motion a few frames behind the newest audio.
//!
//! [`ChunkedSynthesis`] can only finalise a chunk's frames once all 34 frames of its audio are
//! heard, so live motion would trail the voice by a whole hop (1.5 s). Here the chunks stay
//! on the same grid (34 frames every `chunk.hop_frames`, seeds from the previous canonical chunk), but every
//! `every_frames` new feature frames the chunk being heard is also run *provisionally*: with
//! the audio heard so far and the training mean (normalised 0) for the rest. The frames up to
//! `lookahead_frames` before the newest one are shown from the newest such estimate; a frame
//! once shown is never revised. When a chunk's audio is complete its canonical output replaces
//! the estimate, so the chunks handed on as seeds, the seeds' reproducibility and everything
//! after are exactly the file path's; only the shown frames are early estimates.
//!
//! A state machine like [`ChunkedSynthesis`], so asynchronous generators (the browser's GPU)
//! can drive it: ask [`LiveSynthesis::next_run`], run its inputs, hand the outputs to
//! [`LiveSynthesis::accept`], collect [`LiveSynthesis::take_shown`].
//! [`LiveSynthesis::push_and_run`] does all of it with a synchronous generator.

use super::{ChunkedSynthesis, Pose};
use crate::error::ModelError;
use crate::generator::{ChunkGenerator, ChunkInput};
use crate::manifest::Manifest;

/// Frames a shown frame trails the newest heard frame by default (100 ms at 20 fps).
pub const DEFAULT_LOOKAHEAD_FRAMES: usize = 2;

/// Share of a correction left after each shown frame. A newer estimate (or the canonical chunk)
/// seldom agrees exactly with the frames already shown from an older one; jumping to it would
/// add a step to the motion at every run. Instead the difference at the last shown frame is
/// carried into the new frames and halves with every frame.
pub const CORRECTION_DECAY_PER_FRAME: f32 = 0.5;

/// Mean absolute third difference (jerk) of every pose component, in units per frame cubed:
/// how much less smooth live motion is than the file path's.
pub fn mean_abs_jerk(motion: &[Pose]) -> f64 {
    let n = motion.len().saturating_sub(3);
    if n == 0 {
        return 0.0;
    }
    let total: f64 = motion
        .windows(4)
        .map(|w| {
            (0..w[0].len())
                .map(|d| {
                    let [a, b, c, e] = [0, 1, 2, 3].map(|i| f64::from(w[i][d]));
                    (e - 3.0 * c + 3.0 * b - a).abs()
                })
                .sum::<f64>()
        })
        .sum();
    total / (n * motion[0].len()) as f64
}

/// Which kind of generator run [`LiveSynthesis::next_run`] asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    /// A complete chunk: its output is final.
    Canonical,
    /// The chunk being heard, padded with the training mean: an estimate.
    Provisional,
}

/// One generator run: what it is, and its inputs (one chunk).
#[derive(Debug, Clone)]
pub struct LiveRun {
    pub kind: RunKind,
    pub inputs: Vec<ChunkInput>,
}

/// Live synthesis of one take (see the module docs).
#[derive(Debug, Clone)]
pub struct LiveSynthesis {
    chunked: ChunkedSynthesis,
    lookahead_frames: usize,
    every_frames: usize,
    /// Frames shown so far.
    shown: usize,
    /// Feature frames pushed since the newest provisional run.
    since_run: usize,
    /// The newest provisional output and the chunk it estimates.
    provisional: Option<(usize, Vec<f32>)>,
    /// The last frame shown, for the correction of the next ones.
    last_shown: Option<Pose>,
}

impl LiveSynthesis {
    /// Live synthesis with noise seed `seed`, frames shown `lookahead_frames` behind the newest
    /// audio, a provisional run every `every_frames` new frames (at least 1).
    pub fn new(
        manifest: &Manifest,
        seed: u64,
        lookahead_frames: usize,
        every_frames: usize,
    ) -> Self {
        Self {
            chunked: ChunkedSynthesis::new(manifest, &[seed]),
            lookahead_frames,
            every_frames: every_frames.max(1),
            shown: 0,
            since_run: 0,
            provisional: None,
            last_shown: None,
        }
    }

    /// The underlying canonical synthesis.
    pub fn chunked(&self) -> &ChunkedSynthesis {
        &self.chunked
    }

    /// New feature frames pushed between provisional runs.
    pub fn every_frames(&self) -> usize {
        self.every_frames
    }

    /// Changes how often the provisional chunk is re-run (for a generator that turns out
    /// slower or faster than expected).
    pub fn set_every_frames(&mut self, every_frames: usize) {
        self.every_frames = every_frames.max(1);
    }

    /// Changes the noise seed from the next chunk on ([`ChunkedSynthesis::reseed`]).
    pub fn reseed(&mut self, seed: u64) {
        if self.chunked.seeds().first() != Some(&seed) {
            self.chunked.reseed(0, seed);
            self.provisional = None;
        }
    }

    /// Frames shown so far.
    pub fn shown_frames(&self) -> usize {
        self.shown
    }

    /// Appends 20 fps prosody frames.
    pub fn push_features(&mut self, features: &[[f32; 3]]) -> Result<(), ModelError> {
        self.chunked.push_features(features)?;
        self.since_run += features.len();
        Ok(())
    }

    /// Frames that may be shown now: those `lookahead_frames` or more behind the newest.
    fn target(&self) -> usize {
        self.chunked
            .feature_frames()
            .saturating_sub(self.lookahead_frames)
    }

    /// Whether the newest provisional output estimates the chunk being heard and fewer than
    /// `every_frames` frames came since it: frames are shown from it, else a new run is due.
    fn provisional_is_fresh(&self) -> bool {
        self.since_run < self.every_frames
            && self
                .provisional
                .as_ref()
                .is_some_and(|(k, _)| *k == self.chunked.chunks_done())
    }

    /// The generator run needed next, if any: a complete chunk first; else, when frames past
    /// the canonical ones are due and the newest estimate is older than `every_frames` frames
    /// (or of another chunk), a provisional run of the chunk being heard.
    pub fn next_run(&self) -> Option<LiveRun> {
        if let Some(inputs) = self.chunked.next_inputs() {
            return Some(LiveRun {
                kind: RunKind::Canonical,
                inputs,
            });
        }
        let due = self.target() > self.shown.max(self.chunked.final_frames());
        if !due || self.provisional_is_fresh() {
            return None;
        }
        self.chunked.provisional_inputs().map(|inputs| LiveRun {
            kind: RunKind::Provisional,
            inputs,
        })
    }

    /// Takes the generator's outputs for a run from [`Self::next_run`].
    pub fn accept(&mut self, kind: RunKind, outputs: &[Vec<f32>]) -> Result<(), ModelError> {
        match kind {
            RunKind::Canonical => self.chunked.accept(outputs),
            RunKind::Provisional => {
                let out = outputs
                    .first()
                    .ok_or_else(|| ModelError::input("generator output", "is empty"))?;
                self.provisional = Some((self.chunked.chunks_done(), out.clone()));
                self.since_run = 0;
                Ok(())
            }
        }
    }

    /// The de-normalised frames that have become showable since the last call, each once:
    /// canonical frames where they are final, else the newest estimate's while it is fresh
    /// (frames wait for [`Self::next_run`]'s provisional run otherwise); each source's
    /// disagreement with the last frame shown fades in ([`CORRECTION_DECAY_PER_FRAME`]).
    pub fn take_shown(&mut self) -> Vec<Pose> {
        let target = self.target();
        let final_frames = self.chunked.final_frames();
        let mut out = Vec::new();
        // Each source is read from the last shown frame on, to measure its disagreement there.
        let back = usize::from(self.last_shown.is_some());
        if self.shown < final_frames {
            let to = final_frames.min(target);
            let frames = self.chunked.motion(0, self.shown - back, to);
            out.extend(self.blend_in(frames, back));
        }
        if self.shown < target && self.provisional_is_fresh() {
            if let Some((_, provisional)) = &self.provisional {
                let back = usize::from(self.last_shown.is_some());
                if let Ok(frames) =
                    self.chunked
                        .provisional_motion(0, provisional, self.shown - back, target)
                {
                    out.extend(self.blend_in(frames, back));
                }
            }
        }
        out
    }

    /// Shows `frames` (starting `back` frames before the next unshown one: 0 or 1), each
    /// moved by the source's disagreement with the last shown frame, fading.
    fn blend_in(&mut self, frames: Vec<Pose>, back: usize) -> Vec<Pose> {
        if frames.len() <= back {
            return Vec::new();
        }
        let mut correction = match (back, self.last_shown) {
            (1, Some(last)) => std::array::from_fn(|i| last[i] - frames[0][i]),
            _ => [0.0; crate::skeleton::POSE_DIM],
        };
        let shown: Vec<Pose> = frames[back..]
            .iter()
            .map(|frame| {
                correction
                    .iter_mut()
                    .for_each(|c| *c *= CORRECTION_DECAY_PER_FRAME);
                std::array::from_fn(|i| frame[i] + correction[i])
            })
            .collect();
        self.shown += shown.len();
        self.last_shown = shown.last().copied();
        shown
    }

    /// Pushes `features`, runs `generator` as often as needed and returns the newly shown
    /// frames.
    pub fn push_and_run(
        &mut self,
        features: &[[f32; 3]],
        generator: &mut dyn ChunkGenerator,
    ) -> Result<Vec<Pose>, ModelError> {
        self.push_features(features)?;
        let mut shown = Vec::new();
        loop {
            shown.extend(self.take_shown());
            let Some(run) = self.next_run() else { break };
            let outputs = generator.generate(&run.inputs)?;
            self.accept(run.kind, &outputs)?;
        }
        Ok(shown)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{synthesize, test_features as features, Smoothing};
    use crate::{FastGenerator, Model};

    #[test]
    fn shown_frames_trail_the_audio_by_the_lookahead_and_stay_near_the_file_path() {
        let model = Model::bundled().expect("bundled model loads");
        let mut generator = FastGenerator::new(&model.weights, 1).expect("generator");
        let feats = features(130);
        let want = synthesize(
            &model.manifest,
            &mut generator,
            &feats,
            &[5],
            Smoothing::None,
        )
        .expect("file synthesis")
        .remove(0);
        for lookahead in [0, 2, 4] {
            let mut live = LiveSynthesis::new(&model.manifest, 5, lookahead, 1);
            let mut shown = Vec::new();
            for (n, f) in feats.iter().enumerate() {
                shown.extend(
                    live.push_and_run(std::slice::from_ref(f), &mut generator)
                        .expect("live synthesis"),
                );
                assert_eq!(shown.len(), (n + 1).saturating_sub(lookahead), "frame {n}");
            }
            // Frames in the first part of each chunk are final from the canonical output; the
            // estimates elsewhere stay close to it (degrees of rotation-vector components).
            let mut sq = 0.0f64;
            for (a, b) in shown.iter().zip(&want) {
                for (x, y) in a.iter().zip(b) {
                    sq += f64::from((x - y).to_degrees()).powi(2);
                }
            }
            let rms = (sq / (shown.len() * 36) as f64).sqrt();
            eprintln!("lookahead {lookahead}: {rms:.3} degrees RMS from the file path");
            assert!(
                rms > 0.0 && rms < 5.0,
                "lookahead {lookahead}: {rms} degrees"
            );
            // The chunks handed on are the file path's: the canonical timeline is identical.
            let canonical = live.chunked().motion(0, 0, live.chunked().final_frames());
            assert_eq!(canonical[..], want[..canonical.len()]);
        }
    }

    /// Live motion may be this much jerkier than the file path's (the live path's goal).
    const JERK_RATIO_BOUND: f64 = 1.15;

    #[test]
    fn shown_frames_are_about_as_smooth_as_the_file_path() {
        let model = Model::bundled().expect("bundled model loads");
        let mut generator = FastGenerator::new(&model.weights, 1).expect("generator");
        let feats = features(200);
        let want = synthesize(
            &model.manifest,
            &mut generator,
            &feats,
            &[3],
            Smoothing::None,
        )
        .expect("file synthesis")
        .remove(0);
        let mut live = LiveSynthesis::new(&model.manifest, 3, DEFAULT_LOOKAHEAD_FRAMES, 1);
        let mut shown = Vec::new();
        for f in &feats {
            shown.extend(
                live.push_and_run(std::slice::from_ref(f), &mut generator)
                    .expect("live synthesis"),
            );
        }
        let ratio = mean_abs_jerk(&shown) / mean_abs_jerk(&want[..shown.len()]);
        eprintln!("jerk, live / file path: {ratio:.3}");
        assert!(
            ratio <= JERK_RATIO_BOUND,
            "live motion {ratio:.3}x as jerky"
        );
    }

    #[test]
    fn every_frames_sets_how_often_the_estimate_is_rerun() {
        let model = Model::bundled().expect("bundled model loads");
        let mut generator = FastGenerator::new(&model.weights, 1).expect("generator");
        for every in [1, 3] {
            let mut live = LiveSynthesis::new(&model.manifest, 1, 2, every);
            let mut provisional_runs = 0;
            for f in features(90) {
                live.push_features(&[f]).expect("features");
                loop {
                    live.take_shown();
                    let Some(run) = live.next_run() else { break };
                    if run.kind == RunKind::Provisional {
                        provisional_runs += 1;
                    }
                    let out = generator.generate(&run.inputs).expect("runs");
                    live.accept(run.kind, &out).expect("accepted");
                }
            }
            eprintln!("every {every}: {provisional_runs} provisional runs over 90 frames");
            assert!(provisional_runs <= 90 / every + 3 && provisional_runs >= 90 / every / 2);
        }
    }
}

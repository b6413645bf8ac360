//! Chunked synthesis driven one chunk at a time, for generators that answer asynchronously.
//!
//! `gesture_model::synth::synthesize` calls a synchronous generator in a loop. In the browser
//! the GPU answers through a promise (a buffer mapping resolves only after control returns to
//! the event loop), and live input arrives a few frames at a time, so this module turns the same
//! algorithm (docs/DESIGN.md 5: 34-frame chunks every `chunk.hop_frames`, the previous chunk's raw frames as
//! seed, cross-fade 0.8 / 0.6 / 0.4 / 0.2, de-normalisation) into a state machine: ask
//! [`ChunkedSynthesis::next_inputs`], run them however, hand the outputs to
//! [`ChunkedSynthesis::accept`]. Frames become final as soon as no later chunk can change them.
//! Its output equals `synthesize` exactly (tested below), so a seed means the same motion in
//! the CLI and in the page.

use super::{chunk_count, normalise_features, place_chunk, Pose};
use crate::error::ModelError;
use crate::generator::ChunkInput;
use crate::manifest::Manifest;
use crate::noise::chunk_noise;
use crate::skeleton::POSE_DIM;

/// Synthesis of one or more takes (one per seed) over a growing sequence of feature frames.
#[derive(Debug, Clone)]
pub struct ChunkedSynthesis {
    chunk_frames: usize,
    hop_frames: usize,
    audio_dim: usize,
    noise_dim: usize,
    motion_mean: Vec<f32>,
    motion_std: Vec<f32>,
    manifest: Manifest,
    /// Normalised audio features, `frames x audio_dim`.
    audio: Vec<f32>,
    frames: usize,
    /// No more features will come: the last chunk may run past the end (last frame repeated).
    finished: bool,
    seeds: Vec<u64>,
    /// Chunks generated so far.
    chunks_done: usize,
    /// Normalised, cross-faded motion per seed (frames `0 .. chunks_done * hop + chunk`).
    timelines: Vec<Vec<[f32; POSE_DIM]>>,
    seed_poses: Vec<Vec<f32>>,
}

impl ChunkedSynthesis {
    /// An empty synthesis for `seeds` (one take each).
    pub fn new(manifest: &Manifest, seeds: &[u64]) -> Self {
        let arch = &manifest.architecture;
        Self {
            chunk_frames: arch.chunk_frames,
            hop_frames: manifest.chunk.hop_frames,
            audio_dim: arch.audio_dim,
            noise_dim: arch.noise_dim,
            motion_mean: manifest.motion.mean.clone(),
            motion_std: manifest.motion.std.clone(),
            manifest: manifest.clone(),
            audio: Vec::new(),
            frames: 0,
            finished: false,
            seeds: seeds.to_vec(),
            chunks_done: 0,
            timelines: vec![Vec::new(); seeds.len()],
            seed_poses: vec![vec![0.0; arch.chunk_frames * POSE_DIM]; seeds.len()],
        }
    }

    /// A synthesis over a whole file's features, already finished.
    pub fn for_file(
        manifest: &Manifest,
        features: &[[f32; 3]],
        seeds: &[u64],
    ) -> Result<Self, ModelError> {
        let mut s = Self::new(manifest, seeds);
        s.push_features(features)?;
        s.finish();
        Ok(s)
    }

    /// Appends 20 fps prosody frames (`[power_db, f0_semitone, voiced_fraction]`).
    pub fn push_features(&mut self, features: &[[f32; 3]]) -> Result<(), ModelError> {
        let normalised = normalise_features(&self.manifest, features)?;
        self.audio.extend_from_slice(&normalised);
        self.frames += features.len();
        Ok(())
    }

    /// Marks the end of the features; the remaining frames get a (padded) last chunk.
    pub fn finish(&mut self) {
        self.finished = true;
    }

    /// The seed of each take (the noise of the next chunk comes from it).
    pub fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    /// Changes take `take`'s seed from the next chunk on, for live input: chunks already made
    /// stay, the next one draws its noise from `(seed, k)` and is seeded, as always, by the
    /// previous chunk's last frames, so the motion changes character without a jump. Returns
    /// whether there is such a take.
    pub fn reseed(&mut self, take: usize, seed: u64) -> bool {
        match self.seeds.get_mut(take) {
            Some(s) => {
                *s = seed;
                true
            }
            None => false,
        }
    }

    /// Feature frames pushed so far.
    pub fn feature_frames(&self) -> usize {
        self.frames
    }

    /// Chunks generated so far.
    pub fn chunks_done(&self) -> usize {
        self.chunks_done
    }

    /// Chunks the whole take needs (known once finished; so far needed otherwise).
    pub fn chunks_needed(&self) -> usize {
        if self.frames == 0 {
            0
        } else {
            chunk_count(self.frames, self.chunk_frames, self.hop_frames)
        }
    }

    /// The inputs of the next chunk (one per seed), when its features are all there (or the
    /// features are finished) and it is still needed.
    pub fn next_inputs(&self) -> Option<Vec<ChunkInput>> {
        if !self.next_is_ready() {
            return None;
        }
        let k = self.chunks_done;
        let start = k * self.hop_frames;
        let f = self.audio_dim;
        let window: Vec<f32> = (0..self.chunk_frames)
            .flat_map(|t| {
                let src = (start + t).min(self.frames - 1);
                self.audio[src * f..(src + 1) * f].iter().copied()
            })
            .collect();
        Some(self.chunk_inputs(k, &window))
    }

    /// Whether [`Self::next_inputs`] has a chunk: its features are all there (or finished)
    /// and it is still needed.
    fn next_is_ready(&self) -> bool {
        let k = self.chunks_done;
        if self.finished {
            self.frames > 0 && k < self.chunks_needed()
        } else {
            k * self.hop_frames + self.chunk_frames <= self.frames
        }
    }

    /// Chunk `k`'s inputs for every take: the same audio `window`, each take's noise and seed
    /// poses.
    fn chunk_inputs(&self, k: usize, window: &[f32]) -> Vec<ChunkInput> {
        self.seeds
            .iter()
            .zip(&self.seed_poses)
            .map(|(&seed, poses)| ChunkInput {
                audio: window.to_vec(),
                z: chunk_noise(seed, k as u64, self.noise_dim),
                seed: poses.clone(),
            })
            .collect()
    }

    /// The inputs of the next chunk as far as it is heard, for live input: its features up to
    /// the newest frame and the training mean (normalised 0) for the frames not heard yet.
    /// `None` when the chunk is complete ([`Self::next_inputs`] gives it) or the features are
    /// finished. Run through the generator, they give a provisional estimate of the chunk for
    /// [`Self::provisional_motion`]; once the chunk's audio is complete its canonical output
    /// replaces the estimate, so seeds and reproducibility are those of the file path.
    pub fn provisional_inputs(&self) -> Option<Vec<ChunkInput>> {
        if self.finished || self.next_is_ready() {
            return None;
        }
        let k = self.chunks_done;
        let start = k * self.hop_frames;
        let f = self.audio_dim;
        let window: Vec<f32> = (0..self.chunk_frames)
            .flat_map(|t| {
                let src = start + t;
                let heard = src < self.frames;
                (0..f).map(move |d| if heard { self.audio[src * f + d] } else { 0.0 })
            })
            .collect();
        Some(self.chunk_inputs(k, &window))
    }

    /// De-normalised motion of take `take`, frames `from .. to`, where the frames past
    /// [`Self::final_frames`] come from `provisional`, the generator's output for
    /// [`Self::provisional_inputs`] (cross-faded into the previous chunk as the canonical chunk
    /// will be). Frames beyond the provisional chunk are not returned.
    pub fn provisional_motion(
        &self,
        take: usize,
        provisional: &[f32],
        from: usize,
        to: usize,
    ) -> Result<Vec<Pose>, ModelError> {
        if provisional.len() != self.chunk_frames * POSE_DIM {
            return Err(ModelError::input(
                "provisional output",
                "has the wrong size",
            ));
        }
        let Some(timeline) = self.timelines.get(take) else {
            return Err(ModelError::input("take", format!("{take} does not exist")));
        };
        let (k, hop) = (self.chunks_done, self.hop_frames);
        let start = k * hop;
        let to = to.min(start + self.chunk_frames);
        let mut out = Vec::with_capacity(to.saturating_sub(from));
        for frame in from..to {
            let mut pose = if frame < start {
                *timeline.get(frame).ok_or_else(|| {
                    ModelError::input("frame", format!("{frame} is not generated yet"))
                })?
            } else {
                // Past the previous chunk's frames nothing is blended in.
                let previous = timeline.get(frame).unwrap_or(&[0.0; POSE_DIM]);
                super::shown_pose(
                    &self.manifest.chunk,
                    k,
                    frame - start,
                    provisional,
                    previous,
                )
            };
            for ((v, m), s) in pose.iter_mut().zip(&self.motion_mean).zip(&self.motion_std) {
                *v = *v * s + m;
            }
            out.push(pose);
        }
        Ok(out)
    }

    /// Takes the generator's outputs for the inputs of [`Self::next_inputs`].
    pub fn accept(&mut self, outputs: &[Vec<f32>]) -> Result<(), ModelError> {
        let (chunk, hop) = (self.chunk_frames, self.hop_frames);
        if outputs.len() != self.seeds.len() || outputs.iter().any(|o| o.len() != chunk * POSE_DIM)
        {
            return Err(ModelError::input("generator output", "has the wrong size"));
        }
        let k = self.chunks_done;
        for ((timeline, out), poses) in self
            .timelines
            .iter_mut()
            .zip(outputs)
            .zip(&mut self.seed_poses)
        {
            timeline.resize(k * hop + chunk, [0.0; POSE_DIM]);
            place_chunk(timeline, out, poses, k, &self.manifest.chunk);
        }
        self.chunks_done += 1;
        Ok(())
    }

    /// Frames no later chunk will change: all the audio's frames once finished and complete,
    /// else those before the next chunk's overlap.
    pub fn final_frames(&self) -> usize {
        if self.finished && self.chunks_done >= self.chunks_needed() {
            self.frames
        } else {
            (self.chunks_done * self.hop_frames).min(self.frames)
        }
    }

    /// De-normalised motion of take `take` (index into the seeds), frames `from .. to`.
    pub fn motion(&self, take: usize, from: usize, to: usize) -> Vec<Pose> {
        let Some(timeline) = self.timelines.get(take) else {
            return Vec::new();
        };
        let to = to.min(timeline.len()).min(self.frames);
        timeline
            .get(from.min(to)..to)
            .unwrap_or_default()
            .iter()
            .map(|pose| {
                let mut p = *pose;
                for ((v, m), s) in p.iter_mut().zip(&self.motion_mean).zip(&self.motion_std) {
                    *v = *v * s + m;
                }
                p
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::manifest::Overlap;
    use crate::synth::{synthesize, test_features as features, Smoothing};
    use crate::{ChunkGenerator, CpuGenerator, Model};

    fn drive(s: &mut ChunkedSynthesis, generator: &mut CpuGenerator) {
        while let Some(inputs) = s.next_inputs() {
            let out = generator.generate(&inputs).expect("generator runs");
            s.accept(&out).expect("outputs fit");
        }
    }

    #[test]
    fn equals_synthesize_for_files_and_streams() {
        let model = Model::bundled().expect("bundled model loads");
        let mut generator = CpuGenerator::new(model.weights.clone());
        // The authors' grid and a shorter hop; two takes in a batch and one chained sequence;
        // 1 chunk exactly, a padded last chunk, and a long take.
        let cases = [30, 22]
            .into_iter()
            .flat_map(|hop| [&[7u64, 8][..], &[7][..]].map(|seeds| (hop, seeds)))
            .flat_map(|(hop, seeds)| [34, 95, 130].map(|frames| (hop, seeds, frames)));
        for (hop, seeds, frames) in cases {
            let mut manifest = model.manifest.clone();
            manifest.chunk.hop_frames = hop;
            let feats = features(frames);
            let want = synthesize(&manifest, &mut generator, &feats, seeds, Smoothing::None)
                .expect("reference synthesis");
            let mut file =
                ChunkedSynthesis::for_file(&manifest, &feats, seeds).expect("features are finite");
            drive(&mut file, &mut generator);
            // The same features arriving 7 frames at a time, as from a microphone.
            let mut live = ChunkedSynthesis::new(&manifest, seeds);
            let mut final_so_far = 0;
            for part in feats.chunks(7) {
                live.push_features(part).expect("finite");
                drive(&mut live, &mut generator);
                assert!(
                    live.final_frames() >= final_so_far,
                    "final frames never shrink"
                );
                final_so_far = live.final_frames();
            }
            live.finish();
            drive(&mut live, &mut generator);
            assert_eq!(file.final_frames(), frames);
            assert_eq!(live.final_frames(), frames);
            for (take, expected) in want.iter().enumerate() {
                let case = format!("hop {hop}, {frames} frames, take {take}");
                assert_eq!(&file.motion(take, 0, frames), expected, "file, {case}");
                assert_eq!(&live.motion(take, 0, frames), expected, "live, {case}");
            }
        }
    }

    #[test]
    fn provisional_motion_shows_a_chunk_as_its_canonical_placement_does() {
        let model = Model::bundled().expect("bundled model loads");
        let mut generator = CpuGenerator::new(model.weights.clone());
        for (overlap, hop) in [
            (Overlap::Crossfade, 30),
            (Overlap::Seed, 30),
            (Overlap::Seed, 22),
        ] {
            let mut manifest = model.manifest.clone();
            manifest.chunk.overlap = overlap;
            manifest.chunk.hop_frames = hop;
            let feats = features(70);
            let mut s = ChunkedSynthesis::for_file(&manifest, &feats, &[3]).expect("finite");
            for k in 0..2 {
                let inputs = s.next_inputs().expect("a chunk is ready");
                let out = generator.generate(&inputs).expect("generator runs");
                let (from, to) = (k * hop, k * hop + 34);
                let shown = s.provisional_motion(0, &out[0], from, to).expect("fits");
                s.accept(&out).expect("outputs fit");
                assert_eq!(
                    shown,
                    s.motion(0, from, to),
                    "{overlap:?} hop {hop} chunk {k}"
                );
            }
        }
    }

    #[test]
    fn reseeding_changes_only_the_chunks_after_it() {
        let model = Model::bundled().expect("bundled model loads");
        let mut generator = CpuGenerator::new(model.weights.clone());
        let feats = features(130);
        let mut plain = ChunkedSynthesis::new(&model.manifest, &[3]);
        let mut switched = ChunkedSynthesis::new(&model.manifest, &[3]);
        for s in [&mut plain, &mut switched] {
            s.push_features(&feats[..64]).expect("finite");
            drive(s, &mut generator);
        }
        assert_eq!(switched.chunks_done(), 2);
        assert!(switched.reseed(0, 44));
        assert!(!switched.reseed(1, 44), "there is one take only");
        assert_eq!(switched.seeds(), &[44]);
        let next = switched.next_inputs();
        let k = switched.chunks_done() as u64;
        assert!(next.is_none(), "the third chunk waits for its features");
        for s in [&mut plain, &mut switched] {
            s.push_features(&feats[64..]).expect("finite");
        }
        let inputs = switched.next_inputs().expect("the third chunk is ready");
        assert_eq!(
            inputs[0].z,
            chunk_noise(44, k, model.manifest.architecture.noise_dim)
        );
        for s in [&mut plain, &mut switched] {
            drive(s, &mut generator);
        }
        let final_before = 2 * model.manifest.chunk.hop_frames;
        assert_eq!(
            plain.motion(0, 0, final_before),
            switched.motion(0, 0, final_before),
            "frames made before the new seed stay"
        );
        let after = |s: &ChunkedSynthesis| s.motion(0, final_before + 4, 130);
        assert_ne!(
            after(&plain),
            after(&switched),
            "later frames follow the new seed"
        );
    }

    #[test]
    fn live_chunks_wait_for_their_features() {
        let model = Model::bundled().expect("bundled model loads");
        let mut s = ChunkedSynthesis::new(&model.manifest, &[1]);
        s.push_features(&features(33)).expect("finite");
        assert!(
            s.next_inputs().is_none(),
            "33 frames do not make a 34-frame chunk"
        );
        s.push_features(&features(1)).expect("finite");
        assert_eq!(s.next_inputs().map(|v| v.len()), Some(1));
        assert!(s.push_features(&[[f32::NAN, 0.0, 0.0]]).is_err());
    }
}

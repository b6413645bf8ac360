//! The generation worker: one async loop that owns the generators and runs, in turn, the file
//! take's (re)generation and the live input's analysis and chunks.
//!
//! One owner for the generators means no GPU buffer is ever used by two requests at once. A new
//! seed or file bumps `State::file_generation`; the worker notices between chunks and starts
//! over, while playback goes on with the previous motion until the new one is complete. Live
//! input takes a new seed from its next chunk on.

use gesture_model::filter::{lowpass_frames, CausalSmoother, DEFAULT_CUTOFF_HZ};
use gesture_model::skeleton::POSE_DIM;
use gesture_model::{ChunkGenerator, CpuGenerator, MOTION_FPS};
use prosody::{ProsodyConfig, StreamingModelExtractor};
use wasm_bindgen::JsCast;
use wasm_bindgen_futures::JsFuture;

use super::gpu_generator::WebGpuGenerator;
use super::state::{GeneratorKind, Shared};
use crate::synthesis::ChunkedSynthesis;

/// Live frames kept for the plot (8 s at 20 fps).
pub const LIVE_PLOT_FRAMES: usize = 160;

/// The model on the GPU when there is one, else the CPU reference.
pub struct Generators {
    pub gpu: Option<WebGpuGenerator>,
    pub cpu: CpuGenerator,
}

impl Generators {
    pub fn kind(&self) -> GeneratorKind {
        if self.gpu.is_some() {
            GeneratorKind::Gpu
        } else {
            GeneratorKind::Cpu
        }
    }

    /// One output per chunk input.
    pub async fn run(
        &mut self,
        inputs: &[gesture_model::ChunkInput],
    ) -> Result<Vec<Vec<f32>>, String> {
        match self.gpu.as_mut() {
            Some(gpu) => gpu.run(inputs).await,
            None => self.cpu.generate(inputs).map_err(|e| e.to_string()),
        }
    }
}

/// `performance.now()` in ms.
pub fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map(|p| p.now())
        .unwrap_or(0.0)
}

/// Resolves after `ms` milliseconds (lets the page draw and the audio callbacks run).
pub async fn sleep_ms(ms: i32) {
    let promise = js_sys::Promise::new(&mut |resolve, _| {
        if let Some(window) = web_sys::window() {
            let _ = window
                .set_timeout_with_callback_and_timeout_and_arguments_0(resolve.unchecked_ref(), ms);
        }
    });
    let _ = JsFuture::from(promise).await;
}

/// The live input's analysis state (one microphone session).
struct LiveRun {
    session: u64,
    extractor: StreamingModelExtractor,
    synthesis: ChunkedSynthesis,
    smoother: CausalSmoother<POSE_DIM>,
    emitted: usize,
}

/// Runs forever: file jobs first, then live input.
pub async fn run(shared: Shared, mut generators: Generators) {
    let mut live: Option<LiveRun> = None;
    loop {
        let mut busy = file_step(&shared, &mut generators).await;
        busy |= live_step(&shared, &mut generators, &mut live).await;
        if !busy {
            sleep_ms(10).await;
        }
    }
}

/// Generates the whole file take for the pending job, chunk by chunk. Returns whether it did
/// anything.
async fn file_step(shared: &Shared, generators: &mut Generators) -> bool {
    let (job, features, manifest) = {
        let mut s = shared.borrow_mut();
        let Some(job) = s.file_job.take() else {
            return false;
        };
        let Some(take) = s.take.as_ref() else {
            return false;
        };
        (job, take.features.clone(), s.model.manifest.clone())
    };
    let mut synthesis = match ChunkedSynthesis::for_file(&manifest, &features, &[job.seed]) {
        Ok(s) => s,
        Err(e) => {
            let mut s = shared.borrow_mut();
            s.error = Some(format!("cannot generate motion: {e}"));
            s.progress = None;
            return true;
        }
    };
    let total = synthesis.chunks_needed();
    while let Some(inputs) = synthesis.next_inputs() {
        {
            let mut s = shared.borrow_mut();
            if s.file_generation != job.generation {
                return true; // a newer seed or file: start over with that
            }
            s.progress = Some(format!(
                "generating motion: chunk {} of {total}",
                synthesis.chunks_done() + 1
            ));
        }
        let t0 = now_ms();
        let outputs = generators.run(&inputs).await;
        let ms = now_ms() - t0;
        {
            let mut s = shared.borrow_mut();
            match outputs.and_then(|o| synthesis.accept(&o).map_err(|e| e.to_string())) {
                Ok(()) => {
                    s.chunks_generated += 1;
                    s.last_generator_ms = ms;
                }
                Err(e) => {
                    s.error = Some(format!("the generator failed: {e}"));
                    s.progress = None;
                    return true;
                }
            }
        }
        // Let the page draw between chunks.
        sleep_ms(0).await;
    }
    let mut motion = synthesis.motion(0, 0, features.len());
    lowpass_frames(&mut motion, DEFAULT_CUTOFF_HZ, MOTION_FPS as f32);
    let mut s = shared.borrow_mut();
    if s.file_generation == job.generation {
        if let Some(take) = s.take.as_mut() {
            take.motion = motion;
            take.motion_seed = Some(job.seed);
        }
        s.progress = None;
    }
    true
}

/// Analyses new microphone samples and generates every chunk they complete.
async fn live_step(
    shared: &Shared,
    generators: &mut Generators,
    run: &mut Option<LiveRun>,
) -> bool {
    let (session, rate, pending, manifest) = {
        let mut s = shared.borrow_mut();
        let manifest = s.model.manifest.clone();
        let Some(l) = s.live.as_mut() else {
            *run = None;
            return false;
        };
        (
            l.session,
            l.sample_rate_hz,
            std::mem::take(&mut l.pending),
            manifest,
        )
    };
    if run.as_ref().is_none_or(|r| r.session != session) {
        let extractor = match StreamingModelExtractor::new(rate, &ProsodyConfig::default()) {
            Ok(e) => e,
            Err(e) => {
                let mut s = shared.borrow_mut();
                s.error = Some(format!("microphone audio at {rate} Hz: {e}"));
                s.live = None;
                return false;
            }
        };
        *run = Some(LiveRun {
            session,
            extractor,
            synthesis: ChunkedSynthesis::new(&manifest, &[shared.borrow().seed]),
            smoother: CausalSmoother::new(DEFAULT_CUTOFF_HZ, MOTION_FPS as f32),
            emitted: 0,
        });
    }
    let Some(r) = run.as_mut() else {
        return false;
    };
    let mut frames = Vec::new();
    if !pending.is_empty() {
        if let Err(e) = r
            .extractor
            .push(&pending, &mut |f| frames.push(f.to_array()))
        {
            shared.borrow_mut().error = Some(format!("analysing the microphone: {e}"));
        }
    }
    if !frames.is_empty() {
        if let Err(e) = r.synthesis.push_features(&frames) {
            shared.borrow_mut().error = Some(format!("microphone features: {e}"));
        }
        let mut s = shared.borrow_mut();
        if let Some(l) = s.live.as_mut() {
            l.features.extend(frames.iter().copied());
            while l.features.len() > LIVE_PLOT_FRAMES {
                l.features.pop_front();
                l.features_start += 1;
            }
        }
    }
    // A new seed applies from the next chunk on, without restarting the microphone.
    let seed = shared.borrow().seed;
    if r.synthesis.seeds().first() != Some(&seed) {
        r.synthesis.reseed(0, seed);
    }
    let Some(inputs) = r.synthesis.next_inputs() else {
        return !frames.is_empty();
    };
    let chunk_start = r.synthesis.chunks_done() * manifest.chunk.hop_frames;
    let t0 = now_ms();
    let outputs = generators.run(&inputs).await;
    let ms = now_ms() - t0;
    let mut s = shared.borrow_mut();
    let accepted = outputs.and_then(|o| r.synthesis.accept(&o).map_err(|e| e.to_string()));
    if let Err(e) = accepted {
        s.error = Some(format!("the generator failed: {e}"));
        return true;
    }
    s.chunks_generated += 1;
    s.last_generator_ms = ms;
    let fresh = r.synthesis.motion(0, r.emitted, r.synthesis.final_frames());
    r.emitted += fresh.len();
    if let Some(l) = s.live.as_mut().filter(|l| l.session == session) {
        for pose in &fresh {
            l.motion.push_back(r.smoother.push(pose));
        }
        l.chunk_starts.push_back(chunk_start);
        l.last_chunk_seed = Some(seed);
        while l.chunk_starts.len() > 16 {
            l.chunk_starts.pop_front();
        }
    }
    true
}

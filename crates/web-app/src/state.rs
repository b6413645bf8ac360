//! What the page knows, shared by the egui app, the automation API and the handlers of the
//! generation worker's replies ([`crate::gen_client`]).
//!
//! One `Rc<RefCell<State>>` (the page's main thread; generation runs in the worker, which
//! has state of its own); nobody holds a borrow across an `await`, so they never collide.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use gesture_model::manifest::Manifest;
use gesture_model::rest_pose::REST_POSE;
use gesture_model::synth::Pose;

use crate::live_pacing::Schedule;

use crate::audio::Player;
use crate::gen_client::GenWorker;
use crate::protocol::ToWorker;

pub type Shared = Rc<RefCell<State>>;

/// A file's 20 fps model features from the worker's analysis, or why there are none.
pub type Analysis = Result<Vec<[f32; 3]>, String>;

/// Live frames kept for the plot (8 s at 20 fps).
pub const LIVE_PLOT_FRAMES: usize = 160;
/// Live chunk boundaries kept for the plot.
pub const LIVE_CHUNK_MARKS: usize = 16;

/// Which generator runs the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeneratorKind {
    /// The WGSL kernels on WebGPU (the generation worker's device).
    Gpu,
    /// The CPU reference generator in wasm (WebGL2 or no GPU at all).
    Cpu,
}

/// A file (or fetched URL) with its features and generated motion.
pub struct Take {
    pub name: String,
    /// Mono samples as decoded, at `sample_rate_hz` (kept for the WAV export).
    pub samples: Vec<f32>,
    pub sample_rate_hz: u32,
    /// 20 fps `[power_db, f0_semitone, voiced_fraction]`.
    pub features: Vec<[f32; 3]>,
    /// Generated motion for `motion_seed` (empty until the first generation finishes).
    pub motion: Vec<Pose>,
    pub motion_seed: Option<u64>,
}

/// A request the generation worker is (re)generating the file take's motion for; cleared when
/// its motion or its failure comes back.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileJob {
    pub generation: u64,
    pub seed: u64,
}

/// The microphone's state as the API reports it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum MicState {
    Off,
    Starting,
    On,
    Denied(String),
}

impl MicState {
    pub fn label(&self) -> &str {
        match self {
            MicState::Off => "off",
            MicState::Starting => "starting",
            MicState::On => "on",
            MicState::Denied(_) => "denied",
        }
    }
}

/// Live (microphone) input as the page shows it: the features and motion the generation
/// worker sent back (the samples go straight on to it).
pub struct Live {
    /// Distinguishes microphone sessions (the worker restarts its analysis on a new one).
    pub session: u64,
    /// 20 fps features so far (for the plot), `[power_db, f0, voiced]`.
    pub features: VecDeque<[f32; 3]>,
    /// Index of the first frame in `features`.
    pub features_start: usize,
    /// Motion frames ready to show, frame `motion_start + i` is at `i` in the queue.
    pub motion: VecDeque<Pose>,
    pub motion_start: usize,
    /// The microphone's sample rate (the AudioContext's).
    pub sample_rate_hz: u32,
    /// Audio clock (AudioContext seconds) of live sample 0, from the worklet's first block.
    pub started_ctx_s: Option<f64>,
    /// Samples received since the start.
    pub samples_received: u64,
    /// RMS level of the last block (0..1), for the meter.
    pub level: f32,
    /// Chunk boundaries (frame index) generated so far, for the plot.
    pub chunk_starts: VecDeque<usize>,
    /// The seed the newest live chunk was generated with.
    pub last_chunk_seed: Option<u64>,
    /// The live motion frame on screen (fractional: two frames blended).
    pub play_frame: f64,
    /// Generator runs the worker made for this session.
    pub runs: u64,
    /// The worker's live hop H: a provisional run every H new frames.
    pub every_frames: usize,
    /// Which frame to show when, on the audio clock.
    pub schedule: Schedule,
    /// The latest speech onsets (see [`LiveOnset`]).
    pub onsets: VecDeque<LiveOnset>,
}

/// Live speech onsets kept for `status()`.
pub const LIVE_ONSETS_KEPT: usize = 64;

/// A speech onset (half a second of unvoiced frames, then a voiced one) of live input, on the
/// audio clock, each latency with the smoother's group delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveOnset {
    pub frame: usize,
    /// When the worker could show its motion frame (the newest audio it had heard then)
    /// minus the frame's own time: the pipeline alone, as `gesticulate bench live` measures.
    pub ready_latency_s: f64,
    /// When the page's schedule puts it on screen (the target delay, or its arrival if that
    /// was later) minus its time: voice to motion.
    pub latency_s: f64,
    /// The same at the first drawn frame showing it (adds up to one drawing interval).
    pub drawn_latency_s: Option<f64>,
    /// The same, to the moment the blend from idle into live motion passed one half.
    pub blend_latency_s: Option<f64>,
}

/// Everything the page shows and the API reports.
pub struct State {
    /// The model's manifest (the weights live in the generation worker).
    pub manifest: Manifest,
    /// The generation worker (set once at start).
    pub worker: Option<GenWorker>,
    /// Whether the worker loaded the model (`None` until it says).
    pub model_loaded: Option<Result<(), String>>,
    /// Analysis replies not yet collected: (request id, features or why not).
    pub analyses: Vec<(u64, Analysis)>,
    pub analysis_id: u64,
    /// Uncaught errors the worker has reported (a request waiting across one gives up).
    pub worker_errors: u64,
    pub backend: String,
    pub adapter: String,
    /// Avatar texture resolution relative to the view (below 1 on software renderers).
    pub render_scale: f32,
    /// Where the avatar view is on the canvas: x, y, width, height in CSS pixels.
    pub view_rect: [f32; 4],
    /// The avatar view's texture as last drawn (pixels: the view at the render scale).
    pub view_px: Option<(u32, u32)>,
    /// Skinning in a compute shader (WebGPU) rather than on the CPU (WebGL2, `?skinning=cpu`).
    pub gpu_skinning: bool,
    /// The avatar file on screen, for the animated glTF export.
    pub avatar_file: Option<std::rc::Rc<crate::scene::AvatarFile>>,
    /// Samples per pixel of the avatar's picture (1 or 4).
    pub msaa_samples: u32,
    pub generator_kind: GeneratorKind,
    pub notice: Option<String>,
    /// The last error shown in the page (bad file, bad avatar, mic denied).
    pub error: Option<String>,
    pub seed: u64,
    /// Gesture energy ([`gesture_model::energy`]), from `?energy=` or the slider.
    pub energy: f32,
    pub chunks_generated: u64,
    pub frames_rendered: u64,
    pub last_generator_ms: f64,
    pub pose: Pose,
    pub take: Option<Take>,
    pub player: Option<Player>,
    /// Busy text shown while decoding / analysing / generating.
    pub progress: Option<String>,
    pub file_generation: u64,
    pub file_job: Option<FileJob>,
    pub mic: MicState,
    pub live: Option<Live>,
    /// Mic-to-motion latency of the last shown live frame, seconds.
    pub latency_s: Option<f64>,
    /// An avatar file waiting to be loaded by the app (bytes, name).
    pub avatar_request: Option<(Vec<u8>, String)>,
    /// How the last avatar request went (for `loadAvatar`).
    pub avatar_outcome: Option<Result<(), String>>,
    /// The default avatar's bytes (to come back to with one click).
    pub default_avatar: Vec<u8>,
    pub avatar_name: String,
    /// Frame times (ms) of the last frames, for the fps readout.
    pub frame_ms: VecDeque<f64>,
    /// Set when the page's first animated frame was drawn (performance.now() ms).
    pub first_frame_ms: Option<f64>,
    /// The page's audio context (created at start; resumed on the first play).
    pub audio_ctx: Option<web_sys::AudioContext>,
    /// The running microphone, if any.
    pub mic_handle: Option<crate::mic::Mic>,
    /// The canvas the page draws into (for recordings).
    pub canvas: Option<web_sys::HtmlCanvasElement>,
    /// A recording in progress.
    pub recording: Option<crate::recorder::Recording>,
    pub mic_session: u64,
    /// Largest |GPU - CPU| difference of the start-up check of the GPU generator.
    pub gpu_check_max_diff: Option<f32>,
    /// Milliseconds for one chunk at the start-up check: (GPU, CPU).
    pub check_ms: Option<(f64, f64)>,
    /// Workers the CPU generator's single chunks run on (1, or 2 when split by direction).
    pub cpu_workers: u8,
    /// The CPU generator's ms per chunk at the start-up check: (one worker, two).
    pub split_ms: Option<(f64, f64)>,
    /// Text of the file being loaded or the last load's outcome.
    pub loads: u64,
}

impl State {
    pub fn new(manifest: Manifest, default_avatar: Vec<u8>, seed: u64) -> Self {
        Self {
            manifest,
            worker: None,
            model_loaded: None,
            analyses: Vec::new(),
            analysis_id: 0,
            worker_errors: 0,
            backend: "starting".to_string(),
            adapter: String::new(),
            render_scale: 1.0,
            view_rect: [0.0; 4],
            view_px: None,
            gpu_skinning: false,
            msaa_samples: avatar::gpu::MSAA_SAMPLES,
            avatar_file: None,
            generator_kind: GeneratorKind::Cpu,
            notice: None,
            error: None,
            seed,
            energy: gesture_model::energy::DEFAULT_ENERGY,
            chunks_generated: 0,
            frames_rendered: 0,
            last_generator_ms: 0.0,
            pose: REST_POSE,
            take: None,
            player: None,
            progress: None,
            file_generation: 0,
            file_job: None,
            mic: MicState::Off,
            live: None,
            latency_s: None,
            avatar_request: None,
            avatar_outcome: None,
            default_avatar,
            avatar_name: "default mannequin".to_string(),
            frame_ms: VecDeque::new(),
            first_frame_ms: None,
            audio_ctx: None,
            mic_handle: None,
            canvas: None,
            recording: None,
            mic_session: 0,
            gpu_check_max_diff: None,
            check_ms: None,
            cpu_workers: 1,
            split_ms: None,
            loads: 0,
        }
    }

    /// Asks the worker for the file take's motion with the current seed (playback goes on);
    /// supersedes any job still running.
    pub fn request_file_motion(&mut self) {
        let Some(take) = self.take.as_ref() else {
            return;
        };
        self.file_generation += 1;
        let job = FileJob {
            generation: self.file_generation,
            seed: self.seed,
        };
        let posted = match self.worker.as_ref() {
            Some(w) => w.timed("file", || {
                w.post(ToWorker::File {
                    generation: job.generation,
                    seed: job.seed,
                    energy: self.energy,
                    features: take.features.clone(),
                })
            }),
            None => Err("the generation worker has not started".to_string()),
        };
        match posted {
            Ok(()) => self.file_job = Some(job),
            Err(e) => {
                self.error = Some(e);
                self.file_job = None;
                self.progress = None;
            }
        }
    }

    /// Posts `message` to the generation worker; a failure shows in the page.
    pub fn post(&mut self, message: ToWorker) {
        let posted = match self.worker.as_ref() {
            Some(w) => w.post(message),
            None => Err("the generation worker has not started".to_string()),
        };
        if let Err(e) = posted {
            self.error = Some(e);
        }
    }

    /// 95th percentile of the recent frame times, ms.
    pub fn frame_ms_p95(&self) -> Option<f64> {
        let mut v: Vec<f64> = self.frame_ms.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        v.get((v.len() * 95 / 100).min(v.len().saturating_sub(1)))
            .copied()
    }

    /// Frames per second over the recent frames.
    pub fn fps(&self) -> f64 {
        let n = self.frame_ms.len();
        if n < 2 {
            return 0.0;
        }
        let total: f64 = self.frame_ms.iter().sum();
        if total <= 0.0 {
            0.0
        } else {
            1000.0 * n as f64 / total
        }
    }
}

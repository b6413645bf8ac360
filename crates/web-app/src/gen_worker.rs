//! The generation worker: the Rust side of `web/js/gen-worker.js`, a dedicated Web Worker that
//! instantiates the page's own wasm module and does every expensive step of turning audio
//! into motion, so that the page's main thread only draws and handles the UI.
//!
//! It owns the model (sent once at start), the generators (the CPU one from
//! [`make_cpu_generator`], and the WGSL one on the worker's own WebGPU device where the page
//! has WebGPU), the file take's prosody analysis and chunked synthesis (with the low-pass), and
//! the live input's streaming extractor, [`LiveSynthesis`] (provisional chunks on the file
//! path's grid, shown [`DEFAULT_LOOKAHEAD_FRAMES`] behind the newest audio) and causal
//! smoother. It never starts eframe or touches the DOM.
//!
//! On the CPU it can run each single chunk split over itself and a helper worker, one GRU
//! direction each ([`crate::split`]): where the machine has [`SPLIT_MIN_CORES`] or more and
//! [`SplitChoice`] finds two workers faster by the runs' times, or where `?cpu_workers=2`
//! asks for it.
//!
//! Messages ([`crate::protocol`]) come in through [`gen_worker_message`] and land in the
//! [`Inbox`]. Microphone blocks are analysed as each message arrives and their features go
//! straight into the live synthesis; then the one async loop ([`run`]) is woken (it sleeps on
//! a promise while there is nothing to do, it never polls). It takes the file jobs first,
//! then the live runs [`LiveSynthesis::next_run`] asks for, and posts the results back. One
//! owner for the generators means no GPU buffer is ever used by two requests at once. A new
//! file job (new seed or file) supersedes the running one between chunks, while the page goes
//! on playing the previous motion until the new one arrives. Live input takes a new seed from
//! its next chunk on.
//!
//! The live hop H (a provisional run every H new model frames) is the smallest that keeps the
//! runs within half of real time ([`every_frames_for`]): first from the generator's time at
//! the start-up check, then from a running average of the live runs, so a slow generator
//! makes H grow rather than the audio queue up. Every message is analysed on arrival and the
//! synthesis only ever asks for one run of the newest chunk, so nothing piles up.

use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use std::sync::Arc;

use gesture_gpu::GpuGenerator;
use gesture_model::energy::apply_energy;
use gesture_model::filter::{lowpass_frames, CausalSmoother, DEFAULT_CUTOFF_HZ};
use gesture_model::manifest::Manifest;
use gesture_model::skeleton::POSE_DIM;
use gesture_model::synth::live::{LiveSynthesis, RunKind, DEFAULT_LOOKAHEAD_FRAMES};
use gesture_model::synth::{ChunkedSynthesis, Pose};
use gesture_model::weights::GeneratorWeights;
use gesture_model::{ChunkGenerator, FastGenerator, Model, ModelError, MOTION_FPS};
use prosody::{ProsodyConfig, StreamingModelExtractor};
use wasm_bindgen::prelude::*;

use crate::live_pacing::every_frames_for;

use crate::clock::{now_ms, sleep_ms, wait_until_woken};
use crate::protocol::{post_to_parent, FromWorker, ProbeReport, ToWorker};
use crate::split::SplitHelper;
use crate::split_choice::SplitChoice;

/// Generator batches the GPU buffers are sized for.
const GPU_MAX_BATCH: usize = 4;
/// Weight of the newest live run in the running average of the generator's time.
const RUN_MS_SMOOTHING: f64 = 0.1;

/// The CPU generator the worker runs (and checks the WGSL one against): the fast one, with
/// simd128 kernels (the crate's docs say why the reference stays for tests only).
pub fn make_cpu_generator(weights: &GeneratorWeights) -> Result<FastGenerator, ModelError> {
    FastGenerator::new(weights, GPU_MAX_BATCH)
}

/// The model on the GPU when there is one, else on the CPU.
struct Generators {
    /// Awaited with `run_async`: the worker must not block while the GPU works.
    gpu: Option<GpuGenerator>,
    cpu: FastGenerator,
    /// The second worker of the CPU generator's single chunks, where it started and the
    /// machine has the cores (or the page asked for it).
    split: Option<SplitHelper>,
    /// Whether the next single chunk runs split, from the times of each way.
    choice: SplitChoice,
    /// Workers the newest run used.
    last_workers: u8,
}

impl Generators {
    /// One output per chunk input.
    async fn run(&mut self, inputs: &[gesture_model::ChunkInput]) -> Result<Vec<Vec<f32>>, String> {
        if let Some(gpu) = self.gpu.as_mut() {
            self.last_workers = 1;
            return gpu.run_async(inputs).await.map_err(|e| e.to_string());
        }
        let split = inputs.len() == 1 && self.split.is_some() && self.choice.next_is_split();
        let t0 = now_ms();
        let out = self.run_cpu(inputs, split).await;
        if out.is_ok() && self.last_workers == 1 + u8::from(split) {
            self.choice.record(split, now_ms() - t0);
        }
        out
    }

    /// One output per chunk input on the CPU, a single chunk split over two workers where
    /// `split` asks and the helper is there.
    async fn run_cpu(
        &mut self,
        inputs: &[gesture_model::ChunkInput],
        split: bool,
    ) -> Result<Vec<Vec<f32>>, String> {
        if let (true, Some(helper), [input]) = (split, self.split.as_mut(), inputs) {
            match helper.run(&mut self.cpu, input).await {
                Ok(poses) => {
                    self.last_workers = 2;
                    return Ok(vec![poses]);
                }
                Err(e) => {
                    // The chunk runs again on this worker alone, and so do the next ones.
                    web_sys::console::warn_1(
                        &format!("gesticulate worker: {e}; the CPU generator runs on one worker")
                            .into(),
                    );
                    self.split = None;
                }
            }
        }
        self.last_workers = 1;
        self.cpu.generate(inputs).map_err(|e| e.to_string())
    }
}

/// A request to (re)generate the file take's motion.
struct FileJob {
    generation: u64,
    seed: u64,
    energy: f32,
    features: Vec<[f32; 3]>,
}

/// One microphone session's live analysis and synthesis.
struct LiveInput {
    session: u64,
    /// The worklet's end of the samples' channel and its handler.
    port: web_sys::MessagePort,
    _on_samples: Closure<dyn FnMut(web_sys::MessageEvent)>,
    sample_rate_hz: u32,
    /// Audio-clock seconds of the end of the newest block analysed.
    heard_s: f64,
    extractor: StreamingModelExtractor,
    synthesis: LiveSynthesis,
    /// Gesture energy, applied to each shown frame before the smoother.
    energy: f32,
    smoother: CausalSmoother<POSE_DIM>,
    /// Frames posted to the page so far.
    posted: usize,
    /// Generator runs since the last poses were posted, and the newest one's ms.
    runs: u64,
    last_ms: f64,
}

impl LiveInput {
    /// Posts the frames that became showable, if any.
    fn post_shown(&mut self, hop_frames: usize) {
        let mut fresh = self.synthesis.take_shown();
        if fresh.is_empty() {
            return;
        }
        apply_energy(&mut fresh, self.energy);
        let poses: Vec<Pose> = fresh.iter().map(|p| self.smoother.push(p)).collect();
        let first_frame = self.posted;
        self.posted += poses.len();
        post(FromWorker::LivePoses {
            session: self.session,
            first_frame,
            chunk_start: self.synthesis.chunked().chunks_done() * hop_frames,
            seed: self
                .synthesis
                .chunked()
                .seeds()
                .first()
                .copied()
                .unwrap_or(0),
            poses,
            runs: std::mem::take(&mut self.runs),
            ms: self.last_ms,
            every_frames: self.synthesis.every_frames(),
            heard_s: self.heard_s,
        });
    }
}

impl Drop for LiveInput {
    fn drop(&mut self) {
        self.port.set_onmessage(None);
        self.port.close();
    }
}

/// What the message handler leaves for the generation loop. Nobody holds a borrow across an
/// `await`, so the two never collide.
#[derive(Default)]
struct Inbox {
    /// The model and the CPU generator between `init` and `start`.
    loaded: Option<(Model, FastGenerator)>,
    /// The split helper worker (`genWorkerSplitHelper`) until `start` hands it to the
    /// generation loop; dropped (and ended) where it cannot be used.
    helper: Option<SplitHelper>,
    started: bool,
    /// The newest file job's generation: a running job with another one stops.
    file_generation: u64,
    file_job: Option<FileJob>,
    /// The page's seed, for live input.
    seed: u64,
    /// Samples of the analyses whose pieces are still coming in, by request id.
    analyses: HashMap<u64, Vec<f32>>,
    live: Option<LiveInput>,
    /// The model's manifest, once started (live sessions are set up with it).
    manifest: Option<Manifest>,
    /// The generator's ms per chunk: measured at start, then a running average of live runs.
    chunk_ms: Option<f64>,
    /// Resolves the generation loop's wait for work ([`wake`]).
    waker: Option<js_sys::Function>,
}

/// Wakes the generation loop if it waits for work.
fn wake(inbox: &Rc<RefCell<Inbox>>) {
    let waker = inbox.borrow_mut().waker.take();
    crate::clock::wake(waker);
}

/// Resolves at the next [`wake`].
async fn wait_for_work(inbox: &Rc<RefCell<Inbox>>) {
    wait_until_woken(|resolve| inbox.borrow_mut().waker = Some(resolve), None).await;
}

thread_local! {
    static INBOX: Rc<RefCell<Inbox>> = Rc::new(RefCell::new(Inbox::default()));
}

/// Sends a message to the page.
fn post(message: FromWorker) {
    post_to_parent(message.encode());
}

/// `genWorkerSplitHelper(worker)`: `gen-worker.js` hands over the split helper worker it
/// started (before any message of the page is delivered).
#[wasm_bindgen(js_name = genWorkerSplitHelper)]
pub fn gen_worker_split_helper(worker: web_sys::Worker) {
    INBOX.with(|inbox| inbox.borrow_mut().helper = Some(SplitHelper::new(worker)));
}

/// `genWorkerMessage(data)`: called by `gen-worker.js` for every message from the page, once
/// the module is instantiated. Bad messages are answered with a readable error; the worker
/// goes on.
#[wasm_bindgen(js_name = genWorkerMessage)]
pub fn gen_worker_message(data: JsValue) {
    static PANIC_HOOK: std::sync::Once = std::sync::Once::new();
    // eframe logs the page's panics; the worker logs its own (the page then hears of the
    // failure through the worker's error event).
    PANIC_HOOK.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            web_sys::console::error_1(&format!("gesticulate worker: {info}").into());
        }));
    });
    let message = match ToWorker::decode(&data) {
        Ok(m) => m,
        Err(e) => {
            post(FromWorker::Error {
                message: format!("the generation worker got a bad message: {e}"),
            });
            return;
        }
    };
    INBOX.with(|inbox| handle(inbox, message));
}

fn handle(inbox: &Rc<RefCell<Inbox>>, message: ToWorker) {
    match message {
        ToWorker::Init { manifest, weights } => {
            let weights = weights.to_vec();
            let loaded = Model::from_bytes(&manifest, &weights).and_then(|model| {
                let cpu = make_cpu_generator(&model.weights)?;
                Ok((model, cpu))
            });
            match loaded {
                Ok(loaded) => {
                    let mut i = inbox.borrow_mut();
                    i.loaded = Some(loaded);
                    if let Some(helper) = i.helper.as_mut() {
                        helper.set_model(manifest, weights);
                    }
                    drop(i);
                    post(FromWorker::Loaded);
                }
                Err(e) => post(FromWorker::LoadFailed {
                    message: format!("the gesture model does not load: {e}"),
                }),
            }
        }
        ToWorker::Start {
            try_gpu,
            forced,
            cpu_workers,
        } => {
            let mut i = inbox.borrow_mut();
            if i.started {
                return;
            }
            let Some((model, cpu)) = i.loaded.take() else {
                drop(i);
                post(FromWorker::Error {
                    message: "the generation worker was started without a model".to_string(),
                });
                return;
            };
            i.started = true;
            i.manifest = Some(model.manifest.clone());
            let choice = Choice {
                try_gpu,
                forced,
                cpu_workers,
                helper: i.helper.take(),
            };
            let inbox = inbox.clone();
            wasm_bindgen_futures::spawn_local(run(inbox, model, cpu, choice));
        }
        ToWorker::AnalysePiece { id, samples } => {
            let mut i = inbox.borrow_mut();
            let piece = samples.to_vec();
            i.analyses.entry(id).or_default().extend(piece);
        }
        ToWorker::Analyse { id, sample_rate_hz } => {
            let samples = inbox.borrow_mut().analyses.remove(&id).unwrap_or_default();
            let result =
                prosody::extract_model_frames(&samples, sample_rate_hz, &ProsodyConfig::default())
                    .map(|frames| frames.iter().map(|f| f.to_array()).collect())
                    .map_err(|e| e.to_string());
            post(FromWorker::Analysed { id, result });
        }
        ToWorker::File {
            generation,
            seed,
            energy,
            features,
        } => {
            {
                let mut i = inbox.borrow_mut();
                i.file_generation = generation;
                i.file_job = Some(FileJob {
                    generation,
                    seed,
                    energy,
                    features,
                });
            }
            wake(inbox);
        }
        ToWorker::Gesture { seed, energy } => {
            let mut i = inbox.borrow_mut();
            i.seed = seed;
            // A new seed applies from the next chunk on, without restarting the microphone.
            if let Some(live) = i.live.as_mut() {
                live.synthesis.reseed(seed);
                live.energy = energy;
            }
        }
        ToWorker::LiveStart {
            session,
            sample_rate_hz,
            seed,
            energy,
            port,
        } => live_start(inbox, session, sample_rate_hz, (seed, energy), port),
        ToWorker::LiveStop => inbox.borrow_mut().live = None,
    }
}

/// Sets up the analysis and synthesis of a new microphone session.
fn live_start(
    inbox: &Rc<RefCell<Inbox>>,
    session: u64,
    rate: u32,
    (seed, energy): (u64, f32),
    port: web_sys::MessagePort,
) {
    let mut i = inbox.borrow_mut();
    i.seed = seed;
    i.live = None;
    let failed = |message: String| {
        post(FromWorker::LiveFailed {
            session,
            message,
            stop: true,
        })
    };
    let Some(manifest) = i.manifest.as_ref() else {
        failed("the generation worker has not started".to_string());
        return;
    };
    let extractor = match StreamingModelExtractor::new(rate, &ProsodyConfig::default()) {
        Ok(e) => e,
        Err(e) => {
            failed(format!("microphone audio at {rate} Hz: {e}"));
            return;
        }
    };
    let every = i.chunk_ms.map_or(1, every_frames_for);
    // Each block from the worklet is analysed as it arrives; then the generation loop wakes.
    let on_samples =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
            let data = event.data();
            let samples = js_sys::Reflect::get(&data, &"samples".into())
                .ok()
                .and_then(|v| v.dyn_into::<js_sys::Float32Array>().ok());
            let frame = js_sys::Reflect::get(&data, &"frame".into())
                .ok()
                .and_then(|v| v.as_f64());
            let (Some(samples), Some(frame)) = (samples, frame) else {
                post(FromWorker::Error {
                    message: "the microphone worklet sent a bad block".to_string(),
                });
                return;
            };
            INBOX.with(|inbox| {
                live_audio(inbox, session, &samples.to_vec(), frame);
                wake(inbox);
            });
        });
    port.set_onmessage(Some(on_samples.as_ref().unchecked_ref()));
    i.live = Some(LiveInput {
        session,
        port,
        _on_samples: on_samples,
        sample_rate_hz: rate,
        heard_s: 0.0,
        extractor,
        synthesis: LiveSynthesis::new(manifest, seed, DEFAULT_LOOKAHEAD_FRAMES, every),
        energy,
        smoother: CausalSmoother::new(DEFAULT_CUTOFF_HZ, MOTION_FPS as f32),
        posted: 0,
        runs: 0,
        last_ms: 0.0,
    });
}

/// Analyses one microphone block (its first sample at audio-clock frame `frame`) as it
/// arrives and hands its features to the synthesis.
fn live_audio(inbox: &Rc<RefCell<Inbox>>, session: u64, samples: &[f32], frame: f64) {
    let mut i = inbox.borrow_mut();
    let Some(live) = i.live.as_mut().filter(|l| l.session == session) else {
        return;
    };
    live.heard_s = (frame + samples.len() as f64) / f64::from(live.sample_rate_hz.max(1));
    let failed = |message: String| {
        post(FromWorker::LiveFailed {
            session,
            message,
            stop: false,
        })
    };
    let mut frames = Vec::new();
    if let Err(e) = live
        .extractor
        .push(samples, &mut |f| frames.push(f.to_array()))
    {
        failed(format!("analysing the microphone: {e}"));
    }
    if frames.is_empty() {
        return;
    }
    if let Err(e) = live.synthesis.push_features(&frames) {
        failed(format!("microphone features: {e}"));
    }
    post(FromWorker::LiveFeatures {
        session,
        features: frames,
    });
}

/// What the page asked of the generators at start, and the split helper if there is one.
struct Choice {
    try_gpu: bool,
    /// `?generator=gpu|cpu`.
    forced: Option<String>,
    /// `?cpu_workers=1|2`.
    cpu_workers: Option<u8>,
    helper: Option<SplitHelper>,
}

/// Probes the generators, reports the outcome, then runs forever: file jobs first, then live
/// input.
async fn run(inbox: Rc<RefCell<Inbox>>, model: Model, cpu: FastGenerator, choice: Choice) {
    let Choice {
        try_gpu,
        forced,
        cpu_workers,
        helper,
    } = choice;
    let Model { manifest, weights } = model;
    let mut notice = None;
    let gpu = if try_gpu {
        match gpu_generator(&weights).await {
            Ok(g) => Some(g),
            Err(e) => {
                notice = Some(format!(
                    "GPU generator unavailable ({e}); using the CPU one"
                ));
                None
            }
        }
    } else {
        None
    };
    let mut generators = Generators {
        gpu,
        cpu,
        split: None,
        choice: SplitChoice::new(cpu_workers.map(|n| n == 2)),
        last_workers: 1,
    };
    let mut report = self_check(&manifest, &mut generators, forced.as_deref()).await;
    report.notice = report.notice.or(notice);
    // The live hop starts from the chosen generator's time on one chunk.
    let chunk_ms = match (report.gpu, report.check_ms) {
        (true, Some((gpu_ms, _))) => {
            // The GPU runs the chunks: the helper worker ends here.
            drop(helper);
            gpu_ms
        }
        _ => {
            let (one, two) = split_check(&manifest, &mut generators, helper, cpu_workers).await;
            report.split_ms = two.map(|two| (one, two));
            let split = generators.split.is_some() && generators.choice.prefers_split();
            report.cpu_workers = 1 + u8::from(split);
            two.filter(|_| split).unwrap_or(one)
        }
    };
    inbox.borrow_mut().chunk_ms = Some(chunk_ms);
    post(FromWorker::Probe(report));

    loop {
        let mut busy = file_step(&inbox, &manifest, &mut generators).await;
        busy |= live_step(&inbox, &mut generators).await;
        if !busy {
            wait_for_work(&inbox).await;
        }
    }
}

/// Logical cores below which the CPU generator stays on one worker unless `?cpu_workers=2`
/// asks for two: the page's drawing (a software adapter's threads among it) and its main
/// thread need the rest, and on two cores a second worker only competes with them.
const SPLIT_MIN_CORES: u32 = 4;
/// Untimed runs of each way before the start-up check compares the two: the first runs of a
/// wasm function run on the engine's baseline code until its optimising compiler has finished.
/// With one way only there is nothing to compare, and one warm-up run does.
const CHECK_WARM_UP_RUNS: usize = 6;
/// Timed runs of each way at the check, alternated; the fastest of each counts.
const CHECK_RUNS: usize = 3;

/// Times the CPU generator's single chunks on one worker and, with `helper`, on two, and
/// books the times in `generators.choice` (which goes on choosing by the times of the runs
/// that follow). Keeps the helper in `generators.split` where the machine has the cores or
/// `forced` asks for two workers. Returns the ms per chunk of each; a helper that fails or
/// disagrees is dropped.
async fn split_check(
    manifest: &Manifest,
    generators: &mut Generators,
    helper: Option<SplitHelper>,
    forced: Option<u8>,
) -> (f64, Option<f64>) {
    let features = vec![[-25.0, 55.0, 0.6]; manifest.architecture.chunk_frames];
    let Some(inputs) = ChunkedSynthesis::for_file(manifest, &features, &[3])
        .ok()
        .and_then(|s| s.next_inputs())
    else {
        return (0.0, None);
    };
    let wanted = match forced {
        Some(n) => n == 2,
        None => logical_cores() >= SPLIT_MIN_CORES,
    };
    let warn = |e: String| {
        web_sys::console::warn_1(
            &format!("gesticulate worker: {e}; the CPU generator runs on one worker").into(),
        );
    };
    if let Some(mut helper) = helper.filter(|_| wanted) {
        match helper.start().await {
            Ok(()) => generators.split = Some(helper),
            Err(e) => warn(e),
        }
    }
    let ways: &[bool] = if generators.split.is_some() {
        &[false, true]
    } else {
        &[false]
    };
    let warm_up = if ways.len() == 2 {
        CHECK_WARM_UP_RUNS
    } else {
        1
    };
    for &split in ways {
        for _ in 0..warm_up {
            let _ = generators.run_cpu(&inputs, split).await;
        }
    }
    let mut best = [f64::INFINITY; 2];
    let mut outputs: [Vec<Vec<f32>>; 2] = Default::default();
    for _ in 0..CHECK_RUNS {
        for &split in ways {
            let t0 = now_ms();
            let out = generators.run_cpu(&inputs, split).await.unwrap_or_default();
            let ms = now_ms() - t0;
            if generators.last_workers == 1 + u8::from(split) {
                best[usize::from(split)] = best[usize::from(split)].min(ms);
                generators.choice.record(split, ms);
            }
            outputs[usize::from(split)] = out;
        }
    }
    let [one, two] = best;
    if generators.split.is_none() {
        return (one, None);
    }
    // The split run is meant to give the same bits; anything else means a broken helper.
    if outputs[0] != outputs[1] {
        warn("the split run disagrees with the whole one".to_string());
        generators.split = None;
        return (one, None);
    }
    (one, Some(two))
}

/// The machine's logical cores as the browser reports them (1 where it does not).
fn logical_cores() -> u32 {
    let scope: web_sys::WorkerGlobalScope = js_sys::global().unchecked_into();
    (scope.navigator().hardware_concurrency() as u32).max(1)
}

/// The WGSL generator on a WebGPU device of the worker's own (WebGPU works in dedicated
/// workers, and wgpu's browser backend finds `navigator.gpu` there), asked for the same
/// features and limits as eframe's device in the page, so the same kernels run.
async fn gpu_generator(weights: &GeneratorWeights) -> Result<GpuGenerator, String> {
    if !wgpu::util::is_browser_webgpu_supported().await {
        return Err("no WebGPU in the worker".to_string());
    }
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::BROWSER_WEBGPU,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        })
        .await
        .map_err(|e| format!("no WebGPU adapter in the worker: {e}"))?;
    let (device, queue) = adapter
        .request_device(&wgpu::DeviceDescriptor {
            label: Some("gesticulate generator"),
            required_limits: wgpu::Limits {
                max_texture_dimension_2d: 8192,
                ..wgpu::Limits::default()
            },
            ..Default::default()
        })
        .await
        .map_err(|e| format!("no WebGPU device in the worker: {e}"))?;
    // A validation error is reported, not a panic that would take the worker down; the check
    // against the CPU generator then fails and the CPU one takes over.
    device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
        web_sys::console::error_1(&format!("gesticulate worker: WebGPU error: {e}").into());
    }));
    GpuGenerator::new(&device, &queue, weights, GPU_MAX_BATCH).map_err(|e| e.to_string())
}

/// Runs one chunk on the GPU and the CPU, keeps the GPU only if they agree and it is not much
/// slower (or `forced` says which), and says what it found.
async fn self_check(
    manifest: &Manifest,
    generators: &mut Generators,
    forced: Option<&str>,
) -> ProbeReport {
    let mut report = ProbeReport {
        gpu: false,
        check_ms: None,
        max_diff: None,
        notice: None,
        cpu_workers: 1,
        split_ms: None,
    };
    let Some(gpu) = generators.gpu.as_mut() else {
        return report;
    };
    let features: Vec<[f32; 3]> = (0..manifest.architecture.chunk_frames)
        .map(|i| [-25.0 + (i as f32 * 0.7).sin() * 8.0, 55.0, 0.6])
        .collect();
    let inputs = ChunkedSynthesis::for_file(manifest, &features, &[3])
        .ok()
        .and_then(|s| s.next_inputs());
    let Some(inputs) = inputs else {
        generators.gpu = None;
        return report;
    };
    // The first GPU run includes pipeline compilation; the second one is timed.
    let _ = gpu.run_async(&inputs).await;
    let t0 = now_ms();
    let gpu_out = gpu.run_async(&inputs).await.map_err(|e| e.to_string());
    let gpu_ms = now_ms() - t0;
    let t0 = now_ms();
    let cpu_out = generators.cpu.generate(&inputs);
    let cpu_ms = now_ms() - t0;
    let verdict = match (gpu_out, cpu_out) {
        (Ok(g), Ok(c)) => Ok(g
            .iter()
            .flatten()
            .zip(c.iter().flatten())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max)),
        (Err(e), _) => Err(e),
        (_, Err(e)) => Err(e.to_string()),
    };
    report.check_ms = Some((gpu_ms, cpu_ms));
    match verdict {
        Ok(diff) if diff < 1e-3 => {
            report.max_diff = Some(diff);
            // On software adapters (SwiftShader) the CPU generator in wasm can be many times
            // faster than the kernels; live latency matters more than where the maths runs.
            // `?generator=gpu` / `?generator=cpu` overrides the choice.
            let slower = gpu_ms > 1.5 * cpu_ms;
            if forced == Some("cpu") || (slower && forced != Some("gpu")) {
                report.notice = Some(format!(
                    "The GPU generator is correct but slower here ({gpu_ms:.0} ms vs \
                     {cpu_ms:.0} ms a chunk on the CPU): using the CPU generator."
                ));
                generators.gpu = None;
            }
        }
        Ok(diff) => {
            report.max_diff = Some(diff);
            report.notice = Some(format!(
                "the GPU generator disagrees with the CPU reference (max diff {diff:.2e}); using the CPU"
            ));
            generators.gpu = None;
        }
        Err(e) => {
            report.notice = Some(format!("the GPU generator failed ({e}); using the CPU"));
            generators.gpu = None;
        }
    }
    report.gpu = generators.gpu.is_some();
    report
}

/// Generates the whole file take for the pending job, chunk by chunk. Returns whether it did
/// anything.
async fn file_step(
    inbox: &Rc<RefCell<Inbox>>,
    manifest: &Manifest,
    generators: &mut Generators,
) -> bool {
    let Some(job) = inbox.borrow_mut().file_job.take() else {
        return false;
    };
    let generation = job.generation;
    let fail = |message: String| {
        post(FromWorker::FileFailed {
            generation,
            message,
        })
    };
    let mut synthesis = match ChunkedSynthesis::for_file(manifest, &job.features, &[job.seed]) {
        Ok(s) => s,
        Err(e) => {
            fail(format!("cannot generate motion: {e}"));
            return true;
        }
    };
    let total = synthesis.chunks_needed();
    while let Some(inputs) = synthesis.next_inputs() {
        if inbox.borrow().file_generation != generation {
            return true; // a newer seed or file: start over with that
        }
        post(FromWorker::Progress {
            generation,
            text: format!(
                "generating motion: chunk {} of {total}",
                synthesis.chunks_done() + 1
            ),
        });
        let t0 = now_ms();
        let outputs = generators.run(&inputs).await;
        let ms = now_ms() - t0;
        match outputs.and_then(|o| synthesis.accept(&o).map_err(|e| e.to_string())) {
            Ok(()) => post(FromWorker::Chunk {
                ms,
                workers: generators.last_workers,
            }),
            Err(e) => {
                fail(format!("the generator failed: {e}"));
                return true;
            }
        }
        // Take in the messages that came meanwhile (a newer job, live samples).
        sleep_ms(0).await;
    }
    let mut motion = synthesis.motion(0, 0, job.features.len());
    apply_energy(&mut motion, job.energy);
    lowpass_frames(&mut motion, DEFAULT_CUTOFF_HZ, MOTION_FPS as f32);
    if inbox.borrow().file_generation == generation {
        post(FromWorker::Motion {
            generation,
            seed: job.seed,
            poses: motion,
        });
    }
    true
}

/// Runs the generator once for the live synthesis if it asks for a run, and posts the frames
/// that became showable. Returns whether it did anything.
async fn live_step(inbox: &Rc<RefCell<Inbox>>, generators: &mut Generators) -> bool {
    let (session, run, hop) = {
        let mut i = inbox.borrow_mut();
        let hop = i.manifest.as_ref().map_or(1, |m| m.chunk.hop_frames);
        let Some(live) = i.live.as_mut() else {
            return false;
        };
        // Canonical frames may be final without a run.
        live.post_shown(hop);
        let Some(run) = live.synthesis.next_run() else {
            return false;
        };
        (live.session, run, hop)
    };
    let t0 = now_ms();
    let outputs = generators.run(&run.inputs).await;
    let ms = now_ms() - t0;
    // Audio that came during the run is already in the synthesis.
    let mut i = inbox.borrow_mut();
    let average = i.chunk_ms.map_or(ms, |a| a + RUN_MS_SMOOTHING * (ms - a));
    i.chunk_ms = Some(average);
    let Some(live) = i.live.as_mut().filter(|l| l.session == session) else {
        return true; // the microphone stopped or restarted meanwhile
    };
    let accepted = outputs.and_then(|o| {
        live.synthesis
            .accept(run.kind, &o)
            .map_err(|e| e.to_string())
    });
    if let Err(e) = accepted {
        post(FromWorker::LiveFailed {
            session,
            message: format!("the generator failed: {e}"),
            stop: false,
        });
        return true;
    }
    live.runs += 1;
    live.last_ms = ms;
    // The smallest hop whose runs stay within the budget at the generator's speed now.
    live.synthesis.set_every_frames(every_frames_for(average));
    if run.kind == RunKind::Canonical {
        // Canonical runs are counted like the file path's chunks.
        post(FromWorker::Chunk {
            ms,
            workers: generators.last_workers,
        });
    }
    live.post_shown(hop);
    true
}

//! The page's end of the generation worker ([`crate::gen_worker`], running in
//! `web/js/gen-worker.js`): posts audio and requests, and applies the worker's replies to the
//! page's [`State`]. Nothing here analyses audio or runs the generator.
//!
//! Every handler on the main thread that deals with generation (posting a request with its
//! samples, applying a reply) is timed; the longest since the last file was loaded is
//! `status().main_thread_gen_max_ms` (and what it handled, `main_thread_gen_max_what`), which
//! the page test keeps at a few milliseconds.

use std::cell::{Cell, RefCell};
use std::rc::{Rc, Weak};

use wasm_bindgen::closure::Closure;
use wasm_bindgen::JsCast;

use crate::audio::js_message;
use crate::clock::now_ms;
use crate::live_pacing::{is_onset, smoother_delay_s};
use crate::protocol::{FromWorker, ToWorker};
use crate::state::{
    GeneratorKind, Live, LiveOnset, Shared, State, LIVE_CHUNK_MARKS, LIVE_ONSETS_KEPT,
    LIVE_PLOT_FRAMES,
};
use gesture_model::MOTION_FPS;

/// The running worker and its message handlers.
pub struct GenWorker {
    worker: web_sys::Worker,
    busiest: Rc<Busiest>,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::ErrorEvent)>,
}

impl GenWorker {
    /// Takes over `worker` (created by `main.js`, which has handed it the wasm module): its
    /// replies go to `shared`.
    pub fn connect(worker: web_sys::Worker, shared: &Shared) -> Self {
        let busiest = Rc::new(Busiest::default());
        let target: Weak<RefCell<State>> = Rc::downgrade(shared);
        let record = busiest.clone();
        let on_message = Closure::<dyn FnMut(web_sys::MessageEvent)>::new(
            move |event: web_sys::MessageEvent| {
                let t0 = now_ms();
                let mut what = "a bad reply";
                if let Some(shared) = target.upgrade() {
                    let mut s = shared.borrow_mut();
                    match FromWorker::decode(&event.data()) {
                        Ok(message) => {
                            what = message.kind();
                            apply(&mut s, message);
                        }
                        Err(e) => s.error = Some(format!("a bad message from the worker: {e}")),
                    }
                }
                record.record(what, now_ms() - t0);
            },
        );
        let target: Weak<RefCell<State>> = Rc::downgrade(shared);
        let on_error =
            Closure::<dyn FnMut(web_sys::ErrorEvent)>::new(move |event: web_sys::ErrorEvent| {
                let message = format!("the generation worker failed: {}", event.message());
                web_sys::console::error_1(&message.clone().into());
                if let Some(shared) = target.upgrade() {
                    let mut s = shared.borrow_mut();
                    if s.model_loaded.is_none() {
                        s.model_loaded = Some(Err(message.clone()));
                    }
                    s.worker_errors += 1;
                    s.error = Some(message);
                    s.progress = None;
                    s.file_job = None;
                }
            });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        Self {
            worker,
            busiest,
            _on_message: on_message,
            _on_error: on_error,
        }
    }

    /// Runs `f` (generation work on the main thread: building the request `what`, copying
    /// samples) and counts its time.
    pub fn timed<R>(&self, what: &'static str, f: impl FnOnce() -> R) -> R {
        let t0 = now_ms();
        let out = f();
        self.busiest.record(what, now_ms() - t0);
        out
    }

    /// Posts `message`, transferring its buffers.
    pub fn post(&self, message: ToWorker) -> Result<(), String> {
        self.timed(message.kind(), || {
            let (data, transfer) = message.encode();
            self.worker
                .post_message_with_transfer(&data, &transfer)
                .map_err(|e| format!("cannot reach the generation worker: {}", js_message(&e)))
        })
    }

    /// Longest main-thread handler of generation work since [`Self::reset_busiest`] (or the
    /// start): ms, and the message it handled.
    pub fn busiest(&self) -> (f64, &'static str) {
        (self.busiest.ms.get(), self.busiest.what.get())
    }

    /// Starts measuring the longest handler afresh (a new file take).
    pub fn reset_busiest(&self) {
        self.busiest.ms.set(0.0);
        self.busiest.what.set("nothing yet");
    }
}

/// The longest main-thread handler of generation work in the current measurement.
struct Busiest {
    ms: Cell<f64>,
    what: Cell<&'static str>,
}

impl Default for Busiest {
    fn default() -> Self {
        Self {
            ms: Cell::new(0.0),
            what: Cell::new("nothing yet"),
        }
    }
}

impl Busiest {
    fn record(&self, what: &'static str, ms: f64) {
        if ms > self.ms.get() {
            self.ms.set(ms);
            self.what.set(what);
        }
    }
}

/// Notes the speech onsets among live motion frames `frames`, which the worker could show
/// once it had heard the audio up to `heard_s` (audio clock).
fn note_onsets(l: &mut Live, frames: std::ops::Range<usize>, heard_s: f64) {
    let Some(started_s) = l.started_ctx_s else {
        return;
    };
    let smoother = smoother_delay_s();
    for frame in frames {
        if !is_onset(&l.features, l.features_start, frame) {
            continue;
        }
        let ready = heard_s - started_s - frame as f64 / f64::from(MOTION_FPS);
        l.onsets.push_back(LiveOnset {
            frame,
            ready_latency_s: ready + smoother,
            latency_s: ready.max(l.schedule.delay_s()) + smoother,
            drawn_latency_s: None,
            blend_latency_s: None,
        });
        while l.onsets.len() > LIVE_ONSETS_KEPT {
            l.onsets.pop_front();
        }
    }
}

/// Applies one reply of the worker to the page's state.
fn apply(s: &mut State, message: FromWorker) {
    match message {
        FromWorker::Loaded => s.model_loaded = Some(Ok(())),
        FromWorker::LoadFailed { message } => s.model_loaded = Some(Err(message)),
        FromWorker::Probe(p) => {
            s.check_ms = p.check_ms;
            s.gpu_check_max_diff = p.max_diff;
            s.cpu_workers = p.cpu_workers;
            s.split_ms = p.split_ms;
            if p.notice.is_some() {
                s.notice = p.notice;
            }
            s.generator_kind = if p.gpu {
                GeneratorKind::Gpu
            } else {
                GeneratorKind::Cpu
            };
        }
        FromWorker::Analysed { id, result } => {
            s.analyses.push((id, result));
        }
        FromWorker::Progress { generation, text } => {
            if generation == s.file_generation && s.file_job.is_some() {
                s.progress = Some(text);
            }
        }
        FromWorker::Chunk { ms, workers } => {
            s.cpu_workers = workers;
            s.chunks_generated += 1;
            s.last_generator_ms = ms;
        }
        FromWorker::Motion {
            generation,
            seed,
            poses,
        } => {
            if generation == s.file_generation {
                if let Some(take) = s.take.as_mut() {
                    take.motion = poses;
                    take.motion_seed = Some(seed);
                }
                s.progress = None;
                s.file_job = None;
            }
        }
        FromWorker::FileFailed {
            generation,
            message,
        } => {
            if generation == s.file_generation {
                s.error = Some(message);
                s.progress = None;
                s.file_job = None;
            }
        }
        FromWorker::LiveFeatures { session, features } => {
            if let Some(l) = s.live.as_mut().filter(|l| l.session == session) {
                l.features.extend(features);
                while l.features.len() > LIVE_PLOT_FRAMES {
                    l.features.pop_front();
                    l.features_start += 1;
                }
            }
        }
        FromWorker::LivePoses {
            session,
            first_frame,
            chunk_start,
            seed,
            poses,
            runs,
            ms,
            every_frames,
            heard_s,
        } => {
            if runs > 0 {
                s.last_generator_ms = ms;
            }
            if let Some(l) = s.live.as_mut().filter(|l| l.session == session) {
                l.runs += runs;
                if l.every_frames != every_frames {
                    l.every_frames = every_frames;
                    l.schedule.set_every_frames(every_frames);
                }
                // Frames come in order, each once; a gap would mean a lost message.
                let next = l.motion_start + l.motion.len();
                if first_frame == next {
                    note_onsets(l, first_frame..first_frame + poses.len(), heard_s);
                    l.motion.extend(poses);
                } else {
                    s.error = Some(format!(
                        "live motion frames out of order: {first_frame}, expected {next}"
                    ));
                    return;
                }
                if l.chunk_starts.back() != Some(&chunk_start) {
                    l.chunk_starts.push_back(chunk_start);
                }
                l.last_chunk_seed = Some(seed);
                while l.chunk_starts.len() > LIVE_CHUNK_MARKS {
                    l.chunk_starts.pop_front();
                }
            }
        }
        FromWorker::LiveFailed {
            session,
            message,
            stop,
        } => {
            s.error = Some(message);
            if stop && s.live.as_ref().is_some_and(|l| l.session == session) {
                s.live = None;
            }
        }
        FromWorker::Error { message } => s.error = Some(message),
    }
}

//! The messages between the page ([`crate::gen_client`]) and the generation worker
//! ([`crate::gen_worker`]): plain JS objects `{ type, ... }` sent with `postMessage`, audio in
//! and poses out as `Float32Array`s whose buffers are transferred, never copied by the
//! browser. Both ends are this crate, so one module encodes and decodes both directions.
//!
//! Seeds and counters travel as decimal strings: a seed is any `u64` (`?seed=`), which a JS
//! number would round above 2^53.

use gesture_model::skeleton::POSE_DIM;
use gesture_model::synth::Pose;
use js_sys::{Array, Float32Array, Object, Reflect, Uint8Array};
use wasm_bindgen::{JsCast, JsValue};

/// The page to the worker.
pub enum ToWorker {
    /// The model, once at start: the manifest's JSON and the safetensors bytes (transferred).
    Init {
        manifest: Vec<u8>,
        weights: Uint8Array,
    },
    /// The page knows its adapter: probe the generators (the WGSL one only where `try_gpu`)
    /// and start serving jobs. `forced` is `?generator=gpu|cpu`, `cpu_workers`
    /// `?cpu_workers=1|2` (how many workers the CPU generator's single chunks use).
    Start {
        try_gpu: bool,
        forced: Option<String>,
        cpu_workers: Option<u8>,
    },
    /// The next piece of a decoded file's mono samples (transferred) for analysis `id`; the
    /// page sends a long file in pieces so that no single copy holds up its main thread.
    AnalysePiece { id: u64, samples: Float32Array },
    /// All of analysis `id`'s samples are there: analyse them into 20 fps model features.
    Analyse { id: u64, sample_rate_hz: u32 },
    /// (Re)generate a file take's motion with noise seed `seed` and gesture `energy`;
    /// supersedes every earlier file job.
    File {
        generation: u64,
        seed: u64,
        energy: f32,
        features: Vec<[f32; 3]>,
    },
    /// The page's seed or energy changed: live input takes the seed from its next chunk and
    /// the energy from its next frame.
    Gesture { seed: u64, energy: f32 },
    /// A microphone session starts (a new one restarts the live analysis).
    /// A microphone session starts: the worklet's samples come in on `port` (transferred), as
    /// `{samples, frame}` messages straight from the audio thread, not through the page.
    LiveStart {
        session: u64,
        sample_rate_hz: u32,
        seed: u64,
        energy: f32,
        port: web_sys::MessagePort,
    },
    /// The microphone stopped.
    LiveStop,
}

/// What the worker found when it probed the generators at start.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeReport {
    /// Whether the WGSL generator runs the jobs (else the CPU one).
    pub gpu: bool,
    /// Milliseconds for one chunk at the check: (GPU, CPU); `None` without a GPU generator.
    pub check_ms: Option<(f64, f64)>,
    /// Largest |GPU - CPU| difference of the check.
    pub max_diff: Option<f32>,
    /// What the page should tell the user about the choice, if anything.
    pub notice: Option<String>,
    /// Workers the CPU generator's single chunks run on: 2 where splitting each GRU layer's
    /// directions over a second worker was faster at the check, else 1.
    pub cpu_workers: u8,
    /// Milliseconds for one chunk on the CPU at that check: (one worker, two); `None` where
    /// the second worker did not start.
    pub split_ms: Option<(f64, f64)>,
}

/// The worker to the page.
pub enum FromWorker {
    /// The model loaded; the worker takes analysis requests (and jobs after `Start`).
    Loaded,
    LoadFailed {
        message: String,
    },
    Probe(ProbeReport),
    /// The features of `Analyse { id }`, or why there are none.
    Analysed {
        id: u64,
        result: Result<Vec<[f32; 3]>, String>,
    },
    /// Busy text for the file job `generation`.
    Progress {
        generation: u64,
        text: String,
    },
    /// A file chunk (or a live canonical one) was generated in `ms`, on `workers` workers
    /// (1 on the GPU).
    Chunk {
        ms: f64,
        workers: u8,
    },
    /// The file take's whole motion for `generation` (low-passed).
    Motion {
        generation: u64,
        seed: u64,
        poses: Vec<Pose>,
    },
    FileFailed {
        generation: u64,
        message: String,
    },
    /// New live features (for the plot).
    LiveFeatures {
        session: u64,
        features: Vec<[f32; 3]>,
    },
    /// Live motion frames that became showable (smoothed), from frame `first_frame` of the
    /// session on; the chunk they belong to starts at `chunk_start`; the seed in use; the
    /// generator runs since the last such message (`runs`, the newest taking `ms`) and the hop
    /// H the worker now re-runs the provisional chunk at (`every_frames`).
    LivePoses {
        session: u64,
        first_frame: usize,
        chunk_start: usize,
        seed: u64,
        poses: Vec<Pose>,
        runs: u64,
        ms: f64,
        every_frames: usize,
        /// Audio-clock seconds of the newest sample analysed when these frames became
        /// showable.
        heard_s: f64,
    },
    /// Live input failed; with `stop` the analysis could not start at all.
    LiveFailed {
        session: u64,
        message: String,
        stop: bool,
    },
    /// Anything else that went wrong (a bad message, a missing model); the worker goes on.
    Error {
        message: String,
    },
}

/// Posts an encoded message from a dedicated worker to whoever started it.
pub fn post_to_parent((data, transfer): (JsValue, Array)) {
    let scope: web_sys::DedicatedWorkerGlobalScope = js_sys::global().unchecked_into();
    if let Err(e) = scope.post_message_with_transfer(&data, &transfer) {
        web_sys::console::error_2(&"gesticulate worker: cannot post a message".into(), &e);
    }
}

/// A message under construction, with the buffers it transfers.
struct Out {
    object: Object,
    transfer: Array,
}

impl Out {
    fn new(kind: &str) -> Self {
        let out = Self {
            object: Object::new(),
            transfer: Array::new(),
        };
        out.set("type", &JsValue::from_str(kind))
    }

    fn set(self, key: &str, value: &JsValue) -> Self {
        // Setting a property of a fresh plain object cannot fail.
        let _ = Reflect::set(&self.object, &JsValue::from_str(key), value);
        self
    }

    fn str(self, key: &str, value: &str) -> Self {
        self.set(key, &JsValue::from_str(value))
    }

    fn u64(self, key: &str, value: u64) -> Self {
        self.str(key, &value.to_string())
    }

    fn f64(self, key: &str, value: f64) -> Self {
        self.set(key, &JsValue::from_f64(value))
    }

    /// A typed array whose buffer moves with the message.
    fn moved(self, key: &str, array: &JsValue, buffer: JsValue) -> Self {
        self.transfer.push(&buffer);
        self.set(key, array)
    }

    fn floats(self, key: &str, values: &Float32Array) -> Self {
        let buffer = values.buffer().into();
        self.moved(key, values, buffer)
    }

    fn frames<const D: usize>(self, key: &str, frames: &[[f32; D]]) -> Self {
        let flat: &[f32] = frames.as_flattened();
        self.floats(key, &Float32Array::from(flat))
    }

    fn done(self) -> (JsValue, Array) {
        (self.object.into(), self.transfer)
    }
}

/// A received message's fields, with readable errors for anything missing or mistyped.
struct In<'a>(&'a JsValue);

impl In<'_> {
    fn value(&self, key: &str) -> Result<JsValue, String> {
        Reflect::get(self.0, &JsValue::from_str(key))
            .ok()
            .filter(|v| !v.is_undefined())
            .ok_or_else(|| format!("message without `{key}`"))
    }

    fn opt(&self, key: &str) -> Option<JsValue> {
        self.value(key).ok().filter(|v| !v.is_null())
    }

    fn str(&self, key: &str) -> Result<String, String> {
        self.value(key)?
            .as_string()
            .ok_or_else(|| format!("`{key}` is not a string"))
    }

    fn opt_str(&self, key: &str) -> Option<String> {
        self.opt(key).and_then(|v| v.as_string())
    }

    fn u64(&self, key: &str) -> Result<u64, String> {
        self.str(key)?
            .parse()
            .map_err(|_| format!("`{key}` is not a whole number"))
    }

    fn f64(&self, key: &str) -> Result<f64, String> {
        self.value(key)?
            .as_f64()
            .ok_or_else(|| format!("`{key}` is not a number"))
    }

    fn bool(&self, key: &str) -> Result<bool, String> {
        self.value(key)?
            .as_bool()
            .ok_or_else(|| format!("`{key}` is not a boolean"))
    }

    fn byte_array(&self, key: &str) -> Result<Uint8Array, String> {
        self.value(key)?
            .dyn_into()
            .map_err(|_| format!("`{key}` is not a Uint8Array"))
    }

    fn floats(&self, key: &str) -> Result<Float32Array, String> {
        self.value(key)?
            .dyn_into()
            .map_err(|_| format!("`{key}` is not a Float32Array"))
    }

    fn frames<const D: usize>(&self, key: &str) -> Result<Vec<[f32; D]>, String> {
        let flat = self.floats(key)?.to_vec();
        if flat.len() % D != 0 {
            return Err(format!("`{key}` is not a whole number of {D}-value frames"));
        }
        Ok(flat
            .chunks_exact(D)
            .map(|c| std::array::from_fn(|i| c[i]))
            .collect())
    }
}

fn energy(value: f64) -> Result<f32, String> {
    gesture_model::energy::check_energy(value as f32).map_err(|e| e.to_string())
}

fn rate(value: u64) -> Result<u32, String> {
    u32::try_from(value).map_err(|_| format!("sample rate {value} Hz is out of range"))
}

impl ToWorker {
    /// The message's `type`.
    pub fn kind(&self) -> &'static str {
        match self {
            ToWorker::Init { .. } => "init",
            ToWorker::Start { .. } => "start",
            ToWorker::AnalysePiece { .. } => "analyse_piece",
            ToWorker::Analyse { .. } => "analyse",
            ToWorker::File { .. } => "file",
            ToWorker::Gesture { .. } => "gesture",
            ToWorker::LiveStart { .. } => "live_start",
            ToWorker::LiveStop => "live_stop",
        }
    }

    /// The message and the buffers to transfer with it.
    pub fn encode(self) -> (JsValue, Array) {
        let out = Out::new(self.kind());
        match self {
            ToWorker::Init { manifest, weights } => {
                let buffer = weights.buffer().into();
                out.set("manifest", &Uint8Array::from(manifest.as_slice()))
                    .moved("weights", &weights, buffer)
            }
            ToWorker::Start {
                try_gpu,
                forced,
                cpu_workers,
            } => out
                .set("try_gpu", &JsValue::from_bool(try_gpu))
                .set(
                    "forced",
                    &forced.map_or(JsValue::NULL, |f| JsValue::from_str(&f)),
                )
                .set(
                    "cpu_workers",
                    &cpu_workers.map_or(JsValue::NULL, |n| JsValue::from_f64(n.into())),
                ),
            ToWorker::AnalysePiece { id, samples } => out.u64("id", id).floats("samples", &samples),
            ToWorker::Analyse { id, sample_rate_hz } => {
                out.u64("id", id).u64("rate", sample_rate_hz.into())
            }
            ToWorker::File {
                generation,
                seed,
                energy,
                features,
            } => out
                .u64("generation", generation)
                .u64("seed", seed)
                .f64("energy", energy.into())
                .frames("features", &features),
            ToWorker::Gesture { seed, energy } => {
                out.u64("seed", seed).f64("energy", energy.into())
            }
            ToWorker::LiveStart {
                session,
                sample_rate_hz,
                seed,
                energy,
                port,
            } => out
                .u64("session", session)
                .u64("rate", sample_rate_hz.into())
                .u64("seed", seed)
                .f64("energy", energy.into())
                .moved("port", &port, port.clone().into()),
            ToWorker::LiveStop => out,
        }
        .done()
    }

    pub fn decode(data: &JsValue) -> Result<Self, String> {
        let m = In(data);
        Ok(match m.str("type")?.as_str() {
            "init" => ToWorker::Init {
                manifest: m.byte_array("manifest")?.to_vec(),
                weights: m.byte_array("weights")?,
            },
            "start" => ToWorker::Start {
                try_gpu: m.bool("try_gpu")?,
                forced: m.opt_str("forced"),
                cpu_workers: m
                    .opt("cpu_workers")
                    .and_then(|v| v.as_f64())
                    .filter(|n| *n == 1.0 || *n == 2.0)
                    .map(|n| n as u8),
            },
            "analyse_piece" => ToWorker::AnalysePiece {
                id: m.u64("id")?,
                samples: m.floats("samples")?,
            },
            "analyse" => ToWorker::Analyse {
                id: m.u64("id")?,
                sample_rate_hz: rate(m.u64("rate")?)?,
            },
            "file" => ToWorker::File {
                generation: m.u64("generation")?,
                seed: m.u64("seed")?,
                energy: energy(m.f64("energy")?)?,
                features: m.frames("features")?,
            },
            "gesture" => ToWorker::Gesture {
                seed: m.u64("seed")?,
                energy: energy(m.f64("energy")?)?,
            },
            "live_start" => ToWorker::LiveStart {
                session: m.u64("session")?,
                sample_rate_hz: rate(m.u64("rate")?)?,
                seed: m.u64("seed")?,
                energy: energy(m.f64("energy")?)?,
                port: m
                    .value("port")?
                    .dyn_into()
                    .map_err(|_| "`port` is not a MessagePort")?,
            },
            "live_stop" => ToWorker::LiveStop,
            other => return Err(format!("unknown message `{other}`")),
        })
    }
}

impl FromWorker {
    /// The message's `type`.
    pub fn kind(&self) -> &'static str {
        match self {
            FromWorker::Loaded => "loaded",
            FromWorker::LoadFailed { .. } => "load_failed",
            FromWorker::Probe(_) => "probe",
            FromWorker::Analysed { .. } => "analysed",
            FromWorker::Progress { .. } => "progress",
            FromWorker::Chunk { .. } => "chunk",
            FromWorker::Motion { .. } => "motion",
            FromWorker::FileFailed { .. } => "file_failed",
            FromWorker::LiveFeatures { .. } => "live_features",
            FromWorker::LivePoses { .. } => "live_poses",
            FromWorker::LiveFailed { .. } => "live_failed",
            FromWorker::Error { .. } => "error",
        }
    }

    /// The message and the buffers to transfer with it.
    pub fn encode(self) -> (JsValue, Array) {
        let out = Out::new(self.kind());
        match self {
            FromWorker::Loaded => out,
            FromWorker::LoadFailed { message } => out.str("message", &message),
            FromWorker::Probe(p) => {
                let out = out
                    .set("gpu", &JsValue::from_bool(p.gpu))
                    .u64("cpu_workers", p.cpu_workers.into());
                let out = match p.split_ms {
                    Some((one, two)) => out.f64("split_one_ms", one).f64("split_two_ms", two),
                    None => out,
                };
                let out = match p.check_ms {
                    Some((gpu, cpu)) => out.f64("check_gpu_ms", gpu).f64("check_cpu_ms", cpu),
                    None => out,
                };
                let out = match p.max_diff {
                    Some(d) => out.f64("max_diff", d.into()),
                    None => out,
                };
                match p.notice {
                    Some(n) => out.str("notice", &n),
                    None => out,
                }
            }
            FromWorker::Analysed { id, result } => {
                let out = out.u64("id", id);
                match result {
                    Ok(features) => out.frames("features", &features),
                    Err(e) => out.str("error", &e),
                }
            }
            FromWorker::Progress { generation, text } => {
                out.u64("generation", generation).str("text", &text)
            }
            FromWorker::Chunk { ms, workers } => {
                out.f64("ms", ms).u64("workers", workers.into())
            }
            FromWorker::Motion {
                generation,
                seed,
                poses,
            } => out
                .u64("generation", generation)
                .u64("seed", seed)
                .frames("poses", &poses),
            FromWorker::FileFailed {
                generation,
                message,
            } => out.u64("generation", generation).str("message", &message),
            FromWorker::LiveFeatures { session, features } => {
                out.u64("session", session).frames("features", &features)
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
            } => out
                .u64("session", session)
                .u64("first_frame", first_frame as u64)
                .u64("chunk_start", chunk_start as u64)
                .u64("seed", seed)
                .u64("runs", runs)
                .f64("ms", ms)
                .u64("every_frames", every_frames as u64)
                .f64("heard_s", heard_s)
                .frames("poses", &poses),
            FromWorker::LiveFailed {
                session,
                message,
                stop,
            } => out
                .u64("session", session)
                .str("message", &message)
                .set("stop", &JsValue::from_bool(stop)),
            FromWorker::Error { message } => out.str("message", &message),
        }
        .done()
    }

    pub fn decode(data: &JsValue) -> Result<Self, String> {
        let m = In(data);
        Ok(match m.str("type")?.as_str() {
            "loaded" => FromWorker::Loaded,
            "load_failed" => FromWorker::LoadFailed {
                message: m.str("message")?,
            },
            "probe" => FromWorker::Probe(ProbeReport {
                gpu: m.bool("gpu")?,
                check_ms: match (m.f64("check_gpu_ms"), m.f64("check_cpu_ms")) {
                    (Ok(g), Ok(c)) => Some((g, c)),
                    _ => None,
                },
                max_diff: m.f64("max_diff").ok().map(|d| d as f32),
                notice: m.opt_str("notice"),
                cpu_workers: u8::try_from(m.u64("cpu_workers")?)
                    .map_err(|_| "`cpu_workers` is out of range")?,
                split_ms: match (m.f64("split_one_ms"), m.f64("split_two_ms")) {
                    (Ok(one), Ok(two)) => Some((one, two)),
                    _ => None,
                },
            }),
            "analysed" => FromWorker::Analysed {
                id: m.u64("id")?,
                result: match m.opt_str("error") {
                    Some(e) => Err(e),
                    None => Ok(m.frames("features")?),
                },
            },
            "progress" => FromWorker::Progress {
                generation: m.u64("generation")?,
                text: m.str("text")?,
            },
            "chunk" => FromWorker::Chunk {
                ms: m.f64("ms")?,
                workers: u8::try_from(m.u64("workers")?).map_err(|_| "`workers` is out of range")?,
            },
            "motion" => FromWorker::Motion {
                generation: m.u64("generation")?,
                seed: m.u64("seed")?,
                poses: m.frames::<POSE_DIM>("poses")?,
            },
            "file_failed" => FromWorker::FileFailed {
                generation: m.u64("generation")?,
                message: m.str("message")?,
            },
            "live_features" => FromWorker::LiveFeatures {
                session: m.u64("session")?,
                features: m.frames("features")?,
            },
            "live_poses" => FromWorker::LivePoses {
                session: m.u64("session")?,
                first_frame: usize::try_from(m.u64("first_frame")?)
                    .map_err(|_| "`first_frame` is out of range")?,
                chunk_start: usize::try_from(m.u64("chunk_start")?)
                    .map_err(|_| "`chunk_start` is out of range")?,
                seed: m.u64("seed")?,
                runs: m.u64("runs")?,
                ms: m.f64("ms")?,
                every_frames: usize::try_from(m.u64("every_frames")?)
                    .map_err(|_| "`every_frames` is out of range")?,
                heard_s: m.f64("heard_s")?,
                poses: m.frames::<POSE_DIM>("poses")?,
            },
            "live_failed" => FromWorker::LiveFailed {
                session: m.u64("session")?,
                message: m.str("message")?,
                stop: m.bool("stop")?,
            },
            "error" => FromWorker::Error {
                message: m.str("message")?,
            },
            other => return Err(format!("unknown message `{other}`")),
        })
    }
}

/// The generation worker to its split helper, the second worker of the CPU generator's split
/// runs ([`crate::split`]).
pub enum ToSplit {
    /// The model, once: the manifest's JSON and the safetensors bytes (transferred).
    Init {
        manifest: Vec<u8>,
        weights: Uint8Array,
    },
    /// Split run `run`'s chunk: the helper runs step 1 on the reverse direction.
    Layer1 {
        run: u64,
        audio: Float32Array,
        z: Float32Array,
        seed: Float32Array,
    },
    /// The forward GRU-1 states of run `run`: the helper runs step 2.
    Layer2 { run: u64, states: Float32Array },
}

/// The split helper to the generation worker.
pub enum FromSplit {
    /// The model loaded; the helper takes runs.
    Loaded,
    /// The reverse direction's states of run `run` after step `layer` (1 or 2).
    States {
        run: u64,
        layer: u8,
        states: Float32Array,
    },
    /// Loading or a step failed (`run` 0 for loading).
    Failed { run: u64, message: String },
}

impl ToSplit {
    pub fn kind(&self) -> &'static str {
        match self {
            ToSplit::Init { .. } => "split_init",
            ToSplit::Layer1 { .. } => "split_layer1",
            ToSplit::Layer2 { .. } => "split_layer2",
        }
    }

    pub fn encode(self) -> (JsValue, Array) {
        let out = Out::new(self.kind());
        match self {
            ToSplit::Init { manifest, weights } => {
                let buffer = weights.buffer().into();
                out.set("manifest", &Uint8Array::from(manifest.as_slice()))
                    .moved("weights", &weights, buffer)
            }
            ToSplit::Layer1 {
                run,
                audio,
                z,
                seed,
            } => out
                .u64("run", run)
                .floats("audio", &audio)
                .floats("z", &z)
                .floats("seed", &seed),
            ToSplit::Layer2 { run, states } => out.u64("run", run).floats("states", &states),
        }
        .done()
    }

    pub fn decode(data: &JsValue) -> Result<Self, String> {
        let m = In(data);
        Ok(match m.str("type")?.as_str() {
            "split_init" => ToSplit::Init {
                manifest: m.byte_array("manifest")?.to_vec(),
                weights: m.byte_array("weights")?,
            },
            "split_layer1" => ToSplit::Layer1 {
                run: m.u64("run")?,
                audio: m.floats("audio")?,
                z: m.floats("z")?,
                seed: m.floats("seed")?,
            },
            "split_layer2" => ToSplit::Layer2 {
                run: m.u64("run")?,
                states: m.floats("states")?,
            },
            other => return Err(format!("unknown message `{other}`")),
        })
    }
}

impl FromSplit {
    pub fn kind(&self) -> &'static str {
        match self {
            FromSplit::Loaded => "split_loaded",
            FromSplit::States { .. } => "split_states",
            FromSplit::Failed { .. } => "split_failed",
        }
    }

    pub fn encode(self) -> (JsValue, Array) {
        let out = Out::new(self.kind());
        match self {
            FromSplit::Loaded => out,
            FromSplit::States { run, layer, states } => out
                .u64("run", run)
                .u64("layer", layer.into())
                .floats("states", &states),
            FromSplit::Failed { run, message } => out.u64("run", run).str("message", &message),
        }
        .done()
    }

    pub fn decode(data: &JsValue) -> Result<Self, String> {
        let m = In(data);
        Ok(match m.str("type")?.as_str() {
            "split_loaded" => FromSplit::Loaded,
            "split_states" => FromSplit::States {
                run: m.u64("run")?,
                layer: u8::try_from(m.u64("layer")?).map_err(|_| "`layer` is out of range")?,
                states: m.floats("states")?,
            },
            "split_failed" => FromSplit::Failed {
                run: m.u64("run")?,
                message: m.str("message")?,
            },
            other => return Err(format!("unknown message `{other}`")),
        })
    }
}

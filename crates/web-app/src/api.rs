//! Start-up ([`start`]) and the automation API behind `window.gesticulate`: the functions the
//! page's JS glue calls, each a thin wrapper over [`crate::actions`] or the shared state.

use std::cell::RefCell;
use std::rc::Rc;

use gesture_model::manifest::Manifest;
use wasm_bindgen::prelude::*;

use crate::gen_client::GenWorker;
use crate::protocol::ToWorker;
use crate::state::{Shared, State};
use crate::{actions, app, audio, clock, state};

thread_local! {
    /// The running page's state, for the automation API.
    static SHARED: RefCell<Option<Shared>> = const { RefCell::new(None) };
    /// Keeps eframe's runner alive.
    static RUNNER: RefCell<Option<eframe::WebRunner>> = const { RefCell::new(None) };
}

fn shared() -> Result<Shared, JsValue> {
    SHARED
        .with(|s| s.borrow().clone())
        .ok_or_else(|| JsValue::from_str("gesticulate has not started"))
}

fn js_err(message: String) -> JsValue {
    js_sys::Error::new(&message).into()
}

/// Starts the app in `canvas`, with the model manifest and avatar at the given URLs (relative
/// to the page) and the model's weights as bytes; `adapter_info` is the WebGPU adapter's
/// description as JS sees it (may be empty). `worker` is the generation worker
/// (`js/gen-worker.js`), already handed the wasm module: the weights go to it, transferred,
/// and start waits until it has loaded the model. Rejects with a readable message when
/// something essential is missing.
#[wasm_bindgen]
pub async fn start(
    canvas: web_sys::HtmlCanvasElement,
    manifest_url: String,
    weights: js_sys::Uint8Array,
    avatar_url: String,
    adapter_info: String,
    worker: web_sys::Worker,
) -> Result<(), JsValue> {
    let manifest_json = audio::fetch_bytes(&manifest_url).await.map_err(js_err)?;
    let manifest = Manifest::from_json(&manifest_json)
        .map_err(|e| js_err(format!("the gesture model does not load: {e}")))?;
    let avatar = audio::fetch_bytes(&avatar_url).await.map_err(js_err)?;
    let seed = actions::seed_from_url().unwrap_or(1);
    let mut state = State::new(manifest, avatar, seed);
    state.energy = actions::energy_from_url().unwrap_or(gesture_model::energy::DEFAULT_ENERGY);
    state.adapter = adapter_info;
    state.canvas = Some(canvas.clone());
    let shared: Shared = Rc::new(RefCell::new(state));
    let link = GenWorker::connect(worker, &shared);
    link.post(ToWorker::Init {
        manifest: manifest_json,
        weights,
    })
    .map_err(js_err)?;
    shared.borrow_mut().worker = Some(link);
    loop {
        let loaded = shared.borrow().model_loaded.clone();
        match loaded {
            Some(Ok(())) => break,
            Some(Err(e)) => return Err(js_err(e)),
            None => clock::sleep_ms(10).await,
        }
    }
    SHARED.with(|s| *s.borrow_mut() = Some(shared.clone()));

    let runner = eframe::WebRunner::new();
    let app_shared = shared.clone();
    runner
        .start(
            canvas,
            eframe::WebOptions {
                dithering: !app::Off::from_url().dither,
                ..Default::default()
            },
            Box::new(move |cc| {
                app::App::new(cc, app_shared)
                    .map(|a| Box::new(a) as Box<dyn eframe::App>)
                    .map_err(|e| e.into())
            }),
        )
        .await?;
    RUNNER.with(|r| *r.borrow_mut() = Some(runner));
    Ok(())
}

/// `window.gesticulate.status()`: the page's state as a JSON string (the glue parses it).
#[wasm_bindgen]
pub fn status() -> Result<String, JsValue> {
    let shared = shared()?;
    let s = shared.borrow();
    let (mic_level, live_frames, live_chunk_seed) = s.live.as_ref().map_or((0.0, 0, None), |l| {
        (l.level, l.motion_start + l.motion.len(), l.last_chunk_seed)
    });
    let take = s.take.as_ref().map(|t| {
        serde_json::json!({
            "name": t.name,
            "frames": t.features.len(),
            "motion_frames": t.motion.len(),
            "motion_seed": t.motion_seed,
        })
    });
    let ctx_time_s = s.audio_ctx.as_ref().map(|c| c.current_time());
    let live = s.live.as_ref().map(|l| {
        let fps = f64::from(gesture_model::MOTION_FPS);
        let heard = l.features_start + l.features.len();
        let shown = l.play_frame.floor() as usize;
        let received_s = l.samples_received as f64 / f64::from(l.sample_rate_hz.max(1));
        serde_json::json!({
            "started_ctx_s": l.started_ctx_s,
            "ctx_time_s": ctx_time_s,
            "play_frame": l.play_frame,
            "play_audio_s": l.started_ctx_s.map(|t| t + l.play_frame / fps),
            "features_at_play": shown
                .checked_sub(l.features_start)
                .and_then(|i| l.features.get(i))
                .map(|f| f.to_vec()),
            "target_delay_s": l.schedule.delay_s(),
            "late_frames": l.schedule.late_count(),
            "every_frames": l.every_frames,
            "generator_runs": l.runs,
            "heard_frames": heard,
            "motion_frames": l.motion_start + l.motion.len(),
            // Audio handed to the worker but not analysed yet (the extractor's own look-ahead
            // of about 0.2 s included): a growing figure would mean the worker falls behind.
            "backlog_s": received_s - heard as f64 / fps,
            "onsets": l.onsets.iter().map(|o| serde_json::json!({
                "frame": o.frame,
                "ready_latency_s": o.ready_latency_s,
                "latency_s": o.latency_s,
                "drawn_latency_s": o.drawn_latency_s,
                "blend_latency_s": o.blend_latency_s,
            })).collect::<Vec<_>>(),
        })
    });
    let playback = s
        .player
        .as_ref()
        .map(|p| serde_json::json!({ "playing": p.is_playing(), "duration_s": p.duration_s }));
    let value = serde_json::json!({
        "backend": s.backend,
        "adapter": s.adapter,
        "render_scale": s.render_scale,
        "view_rect": s.view_rect,
        "gpu_skinning": s.gpu_skinning,
        "msaa_samples": s.msaa_samples,
        "generator": match s.generator_kind {
            state::GeneratorKind::Gpu => "gpu",
            state::GeneratorKind::Cpu => "cpu",
        },
        "gpu_check_max_diff": s.gpu_check_max_diff,
        "check_gpu_ms": s.check_ms.map(|c| c.0),
        "check_cpu_ms": s.check_ms.map(|c| c.1),
        "cpu_workers": s.cpu_workers,
        "split_check_one_ms": s.split_ms.map(|c| c.0),
        "split_check_two_ms": s.split_ms.map(|c| c.1),
        "main_thread_gen_max_ms": s.worker.as_ref().map(|w| w.busiest().0),
        "main_thread_gen_max_what": s.worker.as_ref().map(|w| w.busiest().1),
        "notice": s.notice,
        "error": s.error,
        "mic": s.mic.label(),
        "mic_level": mic_level,
        "live_motion_frames": live_frames,
        "live_chunk_seed": live_chunk_seed,
        "seed": s.seed,
        "energy": s.energy,
        "chunks_generated": s.chunks_generated,
        "frames_rendered": s.frames_rendered,
        "recording": s.recording.as_ref().map(|r| serde_json::json!({
            "frames_copied": r.frames.copied_frames(),
            "frames_painted": r.frames.painted,
            "frames_skipped": r.frames.skipped,
            "size_px": r.frames.size_px(),
        })),
        "view_px": s.view_px,
        "last_generator_ms": s.last_generator_ms,
        "fps": s.fps(),
        "frame_ms_p95": s.frame_ms_p95(),
        "first_frame_ms": s.first_frame_ms,
        "latency_s": s.latency_s,
        "live": live,
        "progress": s.progress,
        "avatar": s.avatar_name,
        "avatar_mapping": s.avatar_file.as_ref().map(|f| f.retarget.summary()),
        "take": take,
        "playback": playback,
        "loads": s.loads,
        "pose": s.pose.to_vec(),
    });
    Ok(value.to_string())
}

/// `window.gesticulate.setSeed(n)`: resolves when the take's motion for `n` is ready.
#[wasm_bindgen(js_name = setSeed)]
pub async fn set_seed(seed: f64) -> Result<(), JsValue> {
    if !(seed.is_finite() && seed >= 0.0 && seed <= 2f64.powi(53)) {
        return Err(js_err(format!(
            "seed must be a whole number >= 0, got {seed}"
        )));
    }
    actions::set_seed(&shared()?, seed as u64)
        .await
        .map_err(js_err)
}

/// `window.gesticulate.setEnergy(x)`: gesture energy, clamped to 0.25-1.5; resolves when the
/// file take's motion with it is ready.
#[wasm_bindgen(js_name = setEnergy)]
pub async fn set_energy(energy: f64) -> Result<(), JsValue> {
    actions::set_energy(&shared()?, energy as f32)
        .await
        .map_err(js_err)
}

/// `window.gesticulate.loadAudio(url)`: fetch, decode, analyse, play; resolves once the
/// motion is generated.
#[wasm_bindgen(js_name = loadAudio)]
pub async fn load_audio(url: String) -> Result<(), JsValue> {
    actions::load_audio_url(&shared()?, &url)
        .await
        .map_err(js_err)
}

/// `window.gesticulate.loadAvatar(url)`: fetch a `.glb` and show it (or reject with why not).
#[wasm_bindgen(js_name = loadAvatar)]
pub async fn load_avatar(url: String) -> Result<(), JsValue> {
    let shared = shared()?;
    let bytes = audio::fetch_bytes(&url).await.map_err(js_err)?;
    let name = url.rsplit('/').next().unwrap_or(&url).to_string();
    request_avatar(&shared, bytes, name).await
}

/// Hands avatar bytes to the app, which loads them on its next frame, and waits for the outcome.
async fn request_avatar(shared: &Shared, bytes: Vec<u8>, name: String) -> Result<(), JsValue> {
    {
        let mut s = shared.borrow_mut();
        s.avatar_outcome = None;
        s.avatar_request = Some((bytes, name));
    }
    loop {
        let outcome = shared.borrow_mut().avatar_outcome.take();
        if let Some(outcome) = outcome {
            return outcome.map_err(js_err);
        }
        clock::sleep_ms(20).await;
    }
}

/// `window.gesticulate.resetAvatar()`: back to the default mannequin.
#[wasm_bindgen(js_name = resetAvatar)]
pub async fn reset_avatar() -> Result<(), JsValue> {
    let shared = shared()?;
    let bytes = shared.borrow().default_avatar.clone();
    request_avatar(&shared, bytes, "default mannequin".to_string()).await
}

/// `window.gesticulate.startMic()`.
#[wasm_bindgen(js_name = startMic)]
pub async fn start_mic() -> Result<(), JsValue> {
    actions::start_mic(&shared()?).await.map_err(js_err)
}

/// `window.gesticulate.stopMic()`.
#[wasm_bindgen(js_name = stopMic)]
pub fn stop_mic() -> Result<(), JsValue> {
    actions::stop_mic(&shared()?);
    Ok(())
}

/// `window.gesticulate.poseAt(t)`: the file take's pose (36 numbers) at `t_s` seconds.
#[wasm_bindgen(js_name = poseAt)]
pub fn pose_at(t_s: f64) -> Result<Vec<f32>, JsValue> {
    let shared = shared()?;
    let s = shared.borrow();
    let take = s
        .take
        .as_ref()
        .filter(|t| !t.motion.is_empty())
        .ok_or_else(|| js_err("no generated motion yet".to_string()))?;
    Ok(avatar::pose::vector_of(&avatar::pose::sample(
        &take.motion,
        gesture_model::MOTION_FPS as f32,
        t_s as f32,
    ))
    .to_vec())
}

/// `window.gesticulate.seek(t)`: moves file playback to `t_s` seconds.
#[wasm_bindgen]
pub fn seek(t_s: f64) -> Result<(), JsValue> {
    let shared = shared()?;
    let mut s = shared.borrow_mut();
    let player = s
        .player
        .as_mut()
        .ok_or_else(|| js_err("no audio loaded".to_string()))?;
    player.seek(t_s).map_err(js_err)
}

/// `window.gesticulate.exportBvh()`: downloads the take as BVH and returns its text.
#[wasm_bindgen(js_name = exportBvh)]
pub fn export_bvh() -> Result<String, JsValue> {
    actions::export_bvh(&shared()?).map_err(js_err)
}

/// `window.gesticulate.exportGlb()`: downloads the take as an animated `.glb` (the avatar on
/// screen with the motion as a clip) and returns its size in bytes.
#[wasm_bindgen(js_name = exportGlb)]
pub fn export_glb() -> Result<f64, JsValue> {
    actions::export_glb(&shared()?)
        .map(|n| n as f64)
        .map_err(js_err)
}

/// `window.gesticulate.startRecording()`: records the canvas and the take's audio (file or
/// microphone) until `stopRecording()`.
#[wasm_bindgen(js_name = startRecording)]
pub fn start_recording() -> Result<(), JsValue> {
    actions::start_recording(&shared()?).map_err(js_err)
}

/// `window.gesticulate.stopRecording()`: stops, downloads the WebM and resolves to
/// `{size, duration_s, url}` (`url`: an object URL of the recording).
#[wasm_bindgen(js_name = stopRecording)]
pub async fn stop_recording() -> Result<JsValue, JsValue> {
    let (blob, duration_s) = actions::stop_recording(&shared()?).await.map_err(js_err)?;
    let url = web_sys::Url::create_object_url_with_blob(&blob)?;
    let out = js_sys::Object::new();
    js_sys::Reflect::set(&out, &"size".into(), &blob.size().into())?;
    js_sys::Reflect::set(&out, &"duration_s".into(), &duration_s.into())?;
    js_sys::Reflect::set(&out, &"url".into(), &url.into())?;
    Ok(out.into())
}

/// `window.gesticulate.exportWav()`: downloads the file take's audio as WAV.
#[wasm_bindgen(js_name = exportWav)]
pub fn export_wav() -> Result<(), JsValue> {
    actions::export_wav(&shared()?).map_err(js_err)
}

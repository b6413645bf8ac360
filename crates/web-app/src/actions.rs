//! What a user (through the panel) or a script (through `window.gesticulate`) can ask for.
//! Each returns a readable error instead of panicking; the caller shows it in the page.
//! Analysis and generation are requests to the generation worker ([`crate::gen_client`]):
//! these only post them and wait, without blocking, for the replies to land in the state.

use gesture_model::bvh::write_motion;
use gesture_model::synth::Pose;
use gesture_model::MOTION_FPS;
use wasm_bindgen::JsCast;

use crate::audio::{self, js_message, Player};
use crate::clock::sleep_ms;
use crate::protocol::ToWorker;
use crate::state::{MicState, Shared, State, Take};

/// Largest audio file analysed (decoded length), to keep memory bounded.
const MAX_AUDIO_S: f64 = 15.0 * 60.0;
/// Samples the page copies into one message for the worker's analysis (1 MiB, a fraction of
/// a millisecond to copy), yielding between pieces.
const ANALYSIS_PIECE: usize = 1 << 18;

/// The page's audio context, created on first use.
pub fn audio_context(shared: &Shared) -> Result<web_sys::AudioContext, String> {
    let mut s = shared.borrow_mut();
    if let Some(ctx) = s.audio_ctx.as_ref() {
        return Ok(ctx.clone());
    }
    let ctx =
        web_sys::AudioContext::new().map_err(|e| format!("no Web Audio: {}", js_message(&e)))?;
    s.audio_ctx = Some(ctx.clone());
    Ok(ctx)
}

/// Decodes and analyses a file, then plays it while its motion is generated.
pub async fn load_audio_bytes(shared: &Shared, bytes: Vec<u8>, name: &str) -> Result<(), String> {
    let result = load_audio_inner(shared, bytes, name).await;
    let mut s = shared.borrow_mut();
    match &result {
        Ok(()) => s.error = None,
        Err(e) => {
            s.error = Some(e.clone());
            s.progress = None;
        }
    }
    result
}

async fn load_audio_inner(shared: &Shared, bytes: Vec<u8>, name: &str) -> Result<(), String> {
    if let Some(worker) = shared.borrow().worker.as_ref() {
        worker.reset_busiest();
    }
    let ctx = audio_context(shared)?;
    shared.borrow_mut().progress = Some(format!("decoding {name}"));
    let decoded = audio::decode(&ctx, &bytes, name).await?;
    let duration_s = decoded.mono.len() as f64 / f64::from(decoded.sample_rate_hz.max(1));
    if duration_s > MAX_AUDIO_S {
        return Err(format!(
            "{name}: {duration_s:.0} s is longer than the {MAX_AUDIO_S:.0} s this page analyses"
        ));
    }
    shared.borrow_mut().progress = Some(format!("analysing {name} ({duration_s:.1} s)"));
    let features = analyse(shared, &decoded.mono, decoded.sample_rate_hz)
        .await
        .map_err(|e| format!("{name}: {e}"))?;
    // Generate the whole take first, then play audio and motion together from the start.
    let mut player = Player::new(ctx, decoded.buffer);
    let generation = {
        let mut s = shared.borrow_mut();
        if let Some(recording) = s.recording.as_ref() {
            let tap: &web_sys::AudioNode = recording.tap.as_ref();
            player.set_tap(Some(tap.clone()));
        }
        s.take = Some(Take {
            name: name.to_string(),
            samples: decoded.mono,
            sample_rate_hz: decoded.sample_rate_hz,
            features,
            motion: Vec::new(),
            motion_seed: None,
        });
        s.player = Some(player);
        s.loads += 1;
        s.request_file_motion();
        s.file_generation
    };
    wait_for_motion(shared, generation).await?;
    let mut s = shared.borrow_mut();
    if s.file_generation == generation {
        if let Some(player) = s.player.as_mut() {
            player.play_from(0.0)?;
        }
    }
    Ok(())
}

/// The worker's prosody analysis of `samples` (mono at `sample_rate_hz`): 20 fps model
/// features.
async fn analyse(
    shared: &Shared,
    samples: &[f32],
    sample_rate_hz: u32,
) -> Result<Vec<[f32; 3]>, String> {
    let (id, errors) = {
        let mut s = shared.borrow_mut();
        s.analysis_id += 1;
        (s.analysis_id, s.worker_errors)
    };
    for (k, piece) in samples.chunks(ANALYSIS_PIECE).enumerate() {
        if k > 0 {
            sleep_ms(0).await;
        }
        let s = shared.borrow();
        let worker = s
            .worker
            .as_ref()
            .ok_or("the generation worker has not started")?;
        worker.timed("analyse_piece", || {
            worker.post(ToWorker::AnalysePiece {
                id,
                samples: js_sys::Float32Array::from(piece),
            })
        })?;
    }
    {
        let s = shared.borrow();
        let worker = s
            .worker
            .as_ref()
            .ok_or("the generation worker has not started")?;
        worker.post(ToWorker::Analyse { id, sample_rate_hz })?;
    }
    loop {
        {
            let mut s = shared.borrow_mut();
            if let Some(i) = s.analyses.iter().position(|(got, _)| *got == id) {
                return s.analyses.swap_remove(i).1;
            }
            if s.worker_errors != errors {
                return Err(s
                    .error
                    .clone()
                    .unwrap_or_else(|| "the generation worker failed".to_string()));
            }
        }
        sleep_ms(20).await;
    }
}

/// Waits until the file take's motion for `generation` is complete (or superseded).
async fn wait_for_motion(shared: &Shared, generation: u64) -> Result<(), String> {
    loop {
        {
            let s = shared.borrow();
            if s.file_generation != generation {
                return Ok(());
            }
            if s.file_job.is_none() && s.progress.is_none() {
                if let Some(e) = &s.error {
                    return Err(e.clone());
                }
                return Ok(());
            }
        }
        sleep_ms(20).await;
    }
}

/// Fetches `url` and loads it as audio.
pub async fn load_audio_url(shared: &Shared, url: &str) -> Result<(), String> {
    shared.borrow_mut().progress = Some(format!("fetching {url}"));
    match audio::fetch_bytes(url).await {
        Ok(bytes) => {
            let name = url.rsplit('/').next().unwrap_or(url).to_string();
            load_audio_bytes(shared, bytes, &name).await
        }
        Err(e) => {
            let mut s = shared.borrow_mut();
            s.error = Some(e.clone());
            s.progress = None;
            Err(e)
        }
    }
}

/// Sets the seed (also in the URL) and regenerates the take's motion; playback goes on.
pub async fn set_seed(shared: &Shared, seed: u64) -> Result<(), String> {
    write_url_param("seed", &seed.to_string());
    regenerate(shared, |s| s.seed = seed).await
}

/// Sets the gesture energy (clamped to the slider's range); resolves when the file take's
/// motion with it is ready. Live input takes it from its next frame.
pub async fn set_energy(shared: &Shared, energy: f32) -> Result<(), String> {
    let energy = clamp_energy(energy)?;
    write_url_param("energy", &format!("{energy}"));
    regenerate(shared, |s| s.energy = energy).await
}

/// Applies `change` (the seed or the energy), tells the worker the gesture's new seed and
/// energy, regenerates the file take and waits for its motion.
async fn regenerate(shared: &Shared, change: impl FnOnce(&mut State)) -> Result<(), String> {
    let generation = {
        let mut s = shared.borrow_mut();
        change(&mut s);
        let (seed, energy) = (s.seed, s.energy);
        s.post(ToWorker::Gesture { seed, energy });
        s.request_file_motion();
        s.file_generation
    };
    wait_for_motion(shared, generation).await
}

/// `energy` within the slider's range, or why it is not a number.
pub fn clamp_energy(energy: f32) -> Result<f32, String> {
    use gesture_model::energy::{MAX_ENERGY, MIN_ENERGY};
    if energy.is_finite() {
        Ok(energy.clamp(MIN_ENERGY, MAX_ENERGY))
    } else {
        Err(format!(
            "energy must be a number from {MIN_ENERGY} to {MAX_ENERGY}, got {energy}"
        ))
    }
}

/// `?energy=` from the page address, if present and a number (clamped to the slider's range).
pub fn energy_from_url() -> Option<f32> {
    clamp_energy(crate::app::url_param("energy")?.trim().parse().ok()?).ok()
}

/// Sets `?seed=` with the seed (no reload), so the gesture can be shared.
pub fn write_seed_to_url(seed: u64) {
    write_url_param("seed", &seed.to_string());
}

/// Replaces `?name=` in the address bar (no reload), so the gesture can be shared.
fn write_url_param(name: &str, value: &str) {
    let Some(window) = web_sys::window() else {
        return;
    };
    let Ok(href) = window.location().href() else {
        return;
    };
    let Ok(url) = web_sys::Url::new(&href) else {
        return;
    };
    url.search_params().set(name, value);
    if let Ok(history) = window.history() {
        let _ = history.replace_state_with_url(&wasm_bindgen::JsValue::NULL, "", Some(&url.href()));
    }
}

/// `?seed=N` from the page address, if present and a number.
pub fn seed_from_url() -> Option<u64> {
    let window = web_sys::window()?;
    let search = window.location().search().ok()?;
    let params = web_sys::UrlSearchParams::new_with_str(&search).ok()?;
    params.get("seed")?.trim().parse().ok()
}

/// Starts the microphone (resolves once samples flow).
pub async fn start_mic(shared: &Shared) -> Result<(), String> {
    if shared.borrow().mic_handle.is_some() {
        return Ok(());
    }
    let ctx = audio_context(shared)?;
    let session = {
        let mut s = shared.borrow_mut();
        s.mic = MicState::Starting;
        s.mic_session += 1;
        if let Some(p) = s.player.as_mut() {
            p.pause();
        }
        s.mic_session
    };
    match crate::mic::start(shared, &ctx, session).await {
        Ok(mic) => {
            let mut s = shared.borrow_mut();
            if let Some(recording) = s.recording.as_ref() {
                mic.set_tap(Some(recording.tap.as_ref()), None);
            }
            s.mic_handle = Some(mic);
            s.error = None;
            Ok(())
        }
        Err(e) => {
            let mut s = shared.borrow_mut();
            s.mic = MicState::Denied(e.clone());
            s.error = Some(e.clone());
            s.live = None;
            Err(e)
        }
    }
}

/// Stops the microphone.
pub fn stop_mic(shared: &Shared) {
    let mut s = shared.borrow_mut();
    if s.mic_handle.is_some() || s.live.is_some() {
        s.post(ToWorker::LiveStop);
    }
    s.mic_handle = None;
    s.live = None;
    s.mic = MicState::Off;
    s.latency_s = None;
}

/// The current take's motion: the file's, else what the microphone has produced.
pub fn current_motion(shared: &Shared) -> Option<(String, Vec<Pose>)> {
    let s = shared.borrow();
    if let Some(live) = s.live.as_ref().filter(|l| !l.motion.is_empty()) {
        return Some(("live".to_string(), live.motion.iter().copied().collect()));
    }
    let take = s.take.as_ref().filter(|t| !t.motion.is_empty())?;
    Some((take.name.clone(), take.motion.clone()))
}

/// Downloads the current take's motion as BVH; returns the BVH text.
pub fn export_bvh(shared: &Shared) -> Result<String, String> {
    let (name, motion) = current_motion(shared)
        .ok_or("no motion to export yet: load audio or start the microphone")?;
    let text = write_motion(&motion, MOTION_FPS as f32);
    let stem = file_stem(&name);
    download(text.as_bytes(), &format!("{stem}.bvh"), "text/plain")?;
    Ok(text)
}

/// Downloads the take as the avatar on screen with the motion as an animation clip (`.glb`);
/// returns the file's size in bytes.
pub fn export_glb(shared: &Shared) -> Result<usize, String> {
    let (name, motion) = current_motion(shared)
        .ok_or("no motion to export yet: load audio or start the microphone")?;
    let (file, seed) = {
        let s = shared.borrow();
        (s.avatar_file.clone().ok_or("no avatar loaded")?, s.seed)
    };
    let stem = file_stem(&name);
    let clip = format!("{stem} seed {seed}");
    let bytes = avatar::export::animated_glb(
        &file.bytes,
        &file.avatar,
        &file.retarget,
        &motion,
        MOTION_FPS as f32,
        &clip,
    )
    .map_err(|e| format!("exporting glTF: {e}"))?;
    download(
        &bytes,
        &format!("{stem}-seed{seed}.glb"),
        "model/gltf-binary",
    )?;
    Ok(bytes.len())
}

/// Starts recording the avatar view and the take's audio (the file playing, or the
/// microphone).
pub fn start_recording(shared: &Shared) -> Result<(), String> {
    if shared.borrow().recording.is_some() {
        return Err("a recording is already running".to_string());
    }
    let ctx = audio_context(shared)?;
    let mut s = shared.borrow_mut();
    let view_px = s.view_px.ok_or("the avatar view has not been drawn yet")?;
    let audio = if s.mic_handle.is_some() {
        "microphone".to_string()
    } else {
        s.take
            .as_ref()
            .map_or("take".to_string(), |t| file_stem(&t.name).to_string())
    };
    let recording =
        crate::recorder::Recording::start(view_px, &ctx, format!("{audio}-seed{}", s.seed))?;
    let tap: &web_sys::AudioNode = recording.tap.as_ref();
    if let Some(player) = s.player.as_mut() {
        player.set_tap(Some(tap.clone()));
    }
    if let Some(mic) = s.mic_handle.as_ref() {
        mic.set_tap(Some(tap), None);
    }
    s.recording = Some(recording);
    Ok(())
}

/// Stops the recording, offers the WebM as a download (named after the audio and the seed)
/// and returns it with its length in seconds.
pub async fn stop_recording(shared: &Shared) -> Result<(web_sys::Blob, f64), String> {
    let recording = {
        let mut s = shared.borrow_mut();
        let recording = s.recording.take().ok_or("no recording is running")?;
        let tap: &web_sys::AudioNode = recording.tap.as_ref();
        if let Some(player) = s.player.as_mut() {
            player.set_tap(None);
        }
        if let Some(mic) = s.mic_handle.as_ref() {
            mic.set_tap(None, Some(tap));
        }
        recording
    };
    let recorded = recording.stop().await?;
    download_blob(&recorded.blob, &format!("{}.webm", recorded.name))?;
    Ok((recorded.blob, recorded.duration_s))
}

/// Downloads the file take's audio as 16-bit WAV.
pub fn export_wav(shared: &Shared) -> Result<(), String> {
    let (bytes, name) = {
        let s = shared.borrow();
        let take = s.take.as_ref().ok_or("no audio file loaded")?;
        let stem = file_stem(&take.name);
        (
            audio::wav_bytes(&take.samples, take.sample_rate_hz),
            format!("{stem}.wav"),
        )
    };
    download(&bytes, &name, "audio/wav")
}

/// `name` without its extension (downloads are named after the take's audio file).
fn file_stem(name: &str) -> &str {
    name.rsplit_once('.').map_or(name, |(stem, _)| stem)
}

/// Offers `bytes` as a download named `file_name`.
fn download(bytes: &[u8], file_name: &str, mime: &str) -> Result<(), String> {
    let parts = js_sys::Array::of1(&js_sys::Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type(mime);
    let blob = web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options)
        .map_err(|e| js_message(&e))?;
    download_blob(&blob, file_name)
}

/// Offers `blob` as a download named `file_name`.
fn download_blob(blob: &web_sys::Blob, file_name: &str) -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let url = web_sys::Url::create_object_url_with_blob(blob).map_err(|e| js_message(&e))?;
    let anchor: web_sys::HtmlAnchorElement = document
        .create_element("a")
        .map_err(|e| js_message(&e))?
        .dyn_into()
        .map_err(|_| "cannot create a link")?;
    anchor.set_href(&url);
    anchor.set_download(file_name);
    anchor.click();
    let _ = web_sys::Url::revoke_object_url(&url);
    Ok(())
}

/// Opens the browser's file picker; the chosen file goes to `on_file` (bytes, name).
pub fn pick_file(
    accept: &str,
    on_file: impl FnOnce(Vec<u8>, String) + 'static,
) -> Result<(), String> {
    let window = web_sys::window().ok_or("no window")?;
    let document = window.document().ok_or("no document")?;
    let input: web_sys::HtmlInputElement = document
        .create_element("input")
        .map_err(|e| js_message(&e))?
        .dyn_into()
        .map_err(|_| "cannot create a file input")?;
    input.set_type("file");
    input.set_accept(accept);
    let picked = input.clone();
    let mut on_file = Some(on_file);
    let on_change = wasm_bindgen::closure::Closure::<dyn FnMut()>::new(move || {
        let Some(file) = picked.files().and_then(|f| f.get(0)) else {
            return;
        };
        let Some(on_file) = on_file.take() else {
            return;
        };
        let name = file.name();
        wasm_bindgen_futures::spawn_local(async move {
            if let Ok(buffer) = wasm_bindgen_futures::JsFuture::from(file.array_buffer()).await {
                on_file(js_sys::Uint8Array::new(&buffer).to_vec(), name);
            }
        });
    });
    input.set_onchange(Some(on_change.as_ref().unchecked_ref()));
    on_change.forget(); // one small closure per picker opened
    input.click();
    Ok(())
}

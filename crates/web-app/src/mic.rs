//! The microphone: getUserMedia into an AudioWorklet that only forwards samples, in blocks of
//! 256 with the audio-clock position of each block's first sample, straight to the generation
//! worker (a `MessageChannel` whose ends go to the worklet and, with `live_start`, to the
//! worker), which analyses each block as it arrives. The page's main thread, which may be
//! busy drawing, is not on that path: it only hears the level for the meter, the samples
//! sent and the audio time of live sample 0 (which the live motion is scheduled against,
//! [`crate::live_pacing::Schedule`]).

use std::collections::VecDeque;

use wasm_bindgen::closure::Closure;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;
use web_sys::{AudioContext, AudioWorkletNode, MediaStream, MediaStreamAudioSourceNode};

use crate::live_pacing::Schedule;

use crate::audio::js_message;
use crate::protocol::ToWorker;
use crate::state::{Live, MicState, Shared};

/// URL of the worklet module, relative to the page.
const WORKLET_URL: &str = "js/mic-worklet.js";
const PROCESSOR_NAME: &str = "gesticulate-forward-samples";

/// A running microphone; dropping it stops the tracks and disconnects the graph.
pub struct Mic {
    stream: MediaStream,
    source: MediaStreamAudioSourceNode,
    node: AudioWorkletNode,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
}

impl Mic {
    /// Feeds a recording's audio tap with the microphone (or no longer, with `None` and the
    /// old tap).
    pub fn set_tap(&self, tap: Option<&web_sys::AudioNode>, old: Option<&web_sys::AudioNode>) {
        if let Some(old) = old {
            let _ = self.source.disconnect_with_audio_node(old);
        }
        if let Some(tap) = tap {
            let _ = self.source.connect_with_audio_node(tap);
        }
    }
}

impl Drop for Mic {
    fn drop(&mut self) {
        self.node.port().map(|p| p.set_onmessage(None)).ok();
        let _ = self.source.disconnect();
        let _ = self.node.disconnect();
        for track in self.stream.get_tracks().iter() {
            if let Ok(track) = track.dyn_into::<web_sys::MediaStreamTrack>() {
                track.stop();
            }
        }
    }
}

/// Asks for the microphone and starts forwarding its samples.
pub async fn start(shared: &Shared, ctx: &AudioContext, session: u64) -> Result<Mic, String> {
    let window = web_sys::window().ok_or("no window")?;
    let devices = window
        .navigator()
        .media_devices()
        .map_err(|e| format!("no microphone access in this page: {}", js_message(&e)))?;
    let constraints = web_sys::MediaStreamConstraints::new();
    constraints.set_audio(&JsValue::TRUE);
    let promise = devices
        .get_user_media_with_constraints(&constraints)
        .map_err(|e| format!("microphone: {}", js_message(&e)))?;
    let stream: MediaStream = JsFuture::from(promise)
        .await
        .map_err(|e| format!("microphone denied or missing: {}", js_message(&e)))?
        .dyn_into()
        .map_err(|_| "microphone: no media stream".to_string())?;
    let worklet = ctx
        .audio_worklet()
        .map_err(|e| format!("AudioWorklet unavailable: {}", js_message(&e)))?;
    let add = worklet
        .add_module(WORKLET_URL)
        .map_err(|e| format!("loading {WORKLET_URL}: {}", js_message(&e)))?;
    JsFuture::from(add)
        .await
        .map_err(|e| format!("loading {WORKLET_URL}: {}", js_message(&e)))?;
    let node = AudioWorkletNode::new(ctx, PROCESSOR_NAME)
        .map_err(|e| format!("starting the sample forwarder: {}", js_message(&e)))?;
    let source = ctx
        .create_media_stream_source(&stream)
        .map_err(|e| format!("microphone source: {}", js_message(&e)))?;
    source
        .connect_with_audio_node(&node)
        .map_err(|e| js_message(&e))?;
    // The worklet must be pulled by the graph to run; it writes no output, so this is silent.
    node.connect_with_audio_node(&ctx.destination())
        .map_err(|e| js_message(&e))?;
    let _ = ctx.resume();

    let rate = ctx.sample_rate().round() as u32;
    {
        let mut s = shared.borrow_mut();
        s.live = Some(Live {
            session,
            features: VecDeque::new(),
            features_start: 0,
            motion: VecDeque::new(),
            motion_start: 0,
            sample_rate_hz: rate,
            started_ctx_s: None,
            samples_received: 0,
            level: 0.0,
            chunk_starts: VecDeque::new(),
            last_chunk_seed: None,
            play_frame: 0.0,
            runs: 0,
            every_frames: 0,
            schedule: Schedule::default(),
            onsets: VecDeque::new(),
        });
        s.mic = MicState::On;
    }
    // The samples go from the audio thread straight to the generation worker: one end of a
    // channel to the worklet, the other to the worker.
    let channel = web_sys::MessageChannel::new().map_err(|e| js_message(&e))?;
    let port = node.port().map_err(|e| js_message(&e))?;
    let hand_over = js_sys::Object::new();
    let _ = js_sys::Reflect::set(&hand_over, &"port".into(), &channel.port1());
    port.post_message_with_transferable(&hand_over, &js_sys::Array::of1(&channel.port1()))
        .map_err(|e| format!("connecting the microphone: {}", js_message(&e)))?;
    {
        let mut s = shared.borrow_mut();
        let (seed, energy) = (s.seed, s.energy);
        s.post(ToWorker::LiveStart {
            session,
            sample_rate_hz: rate,
            seed,
            energy,
            port: channel.port2(),
        });
    }
    let target = shared.clone();
    let on_message =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
            // `{level, start, sent}`: the meter, the audio-clock frame of sample 0 and the
            // samples sent to the worker so far.
            let data = event.data();
            let get = |key: &str| {
                js_sys::Reflect::get(&data, &key.into())
                    .ok()
                    .and_then(|v| v.as_f64())
            };
            let mut s = target.borrow_mut();
            let Some(live) = s.live.as_mut().filter(|l| l.session == session) else {
                return;
            };
            if let Some(level) = get("level") {
                live.level = level as f32;
            }
            if let Some(sent) = get("sent") {
                live.samples_received = sent as u64;
            }
            if live.started_ctx_s.is_none() {
                live.started_ctx_s = get("start").map(|f| f / f64::from(rate));
            }
        });
    port.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
    Ok(Mic {
        stream,
        source,
        node,
        _on_message: on_message,
    })
}

//! The microphone: getUserMedia into an AudioWorklet that only forwards samples. The page
//! reads each block's level for the meter and passes the block on, transferred, to the
//! generation worker's streaming prosody extractor.

use std::collections::VecDeque;

use js_sys::Float32Array;
use wasm_bindgen::closure::Closure;
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;
use web_sys::{AudioContext, AudioWorkletNode, MediaStream, MediaStreamAudioSourceNode};

use super::audio::js_message;
use super::protocol::ToWorker;
use super::state::{Live, MicState, Shared};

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
            started_ctx_s: ctx.current_time(),
            samples_received: 0,
            level: 0.0,
            chunk_starts: VecDeque::new(),
            last_chunk_seed: None,
            play_frame: 0.0,
        });
        s.mic = MicState::On;
        let seed = s.seed;
        s.post(ToWorker::LiveStart {
            session,
            sample_rate_hz: rate,
            seed,
        });
    }
    let target = shared.clone();
    let on_message =
        Closure::<dyn FnMut(web_sys::MessageEvent)>::new(move |event: web_sys::MessageEvent| {
            let Ok(block) = event.data().dyn_into::<Float32Array>() else {
                return;
            };
            let mut s = target.borrow_mut();
            let s = &mut *s;
            let (Some(live), Some(worker)) = (
                s.live.as_mut().filter(|l| l.session == session),
                s.worker.as_ref(),
            ) else {
                return;
            };
            let posted = worker.timed("live_audio", || {
                let samples = block.to_vec();
                let energy: f32 = samples.iter().map(|v| v * v).sum();
                live.level = (energy / samples.len().max(1) as f32).sqrt();
                live.samples_received += samples.len() as u64;
                worker.post(ToWorker::LiveAudio {
                    session,
                    samples: block,
                })
            });
            if let Err(e) = posted {
                s.error = Some(e);
            }
        });
    let port = node.port().map_err(|e| js_message(&e))?;
    port.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
    Ok(Mic {
        stream,
        source,
        node,
        _on_message: on_message,
    })
}

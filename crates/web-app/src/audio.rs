//! Web Audio: decoding files (decodeAudioData: WAV, MP3, OGG, FLAC) and playing them with a
//! clock the motion follows.
//!
//! The motion's time is the audio's own clock (`AudioContext.currentTime`), not the frame
//! timer, so audio and gestures stay in sync whatever the frame rate.

use js_sys::{ArrayBuffer, Uint8Array};
use wasm_bindgen::{JsCast, JsValue};
use wasm_bindgen_futures::JsFuture;
use web_sys::{AudioBuffer, AudioBufferSourceNode, AudioContext};

/// A readable message from a JS exception or rejection.
pub fn js_message(e: &JsValue) -> String {
    if let Some(err) = e.dyn_ref::<js_sys::Error>() {
        return String::from(err.message());
    }
    e.as_string().unwrap_or_else(|| format!("{e:?}"))
}

/// Fetches `url` into bytes.
pub async fn fetch_bytes(url: &str) -> Result<Vec<u8>, String> {
    let window = web_sys::window().ok_or("no window")?;
    let response = JsFuture::from(window.fetch_with_str(url))
        .await
        .map_err(|e| format!("fetching {url}: {}", js_message(&e)))?;
    let response: web_sys::Response = response
        .dyn_into()
        .map_err(|_| format!("fetching {url}: not a response"))?;
    if !response.ok() {
        return Err(format!("fetching {url}: HTTP {}", response.status()));
    }
    let promise = response
        .array_buffer()
        .map_err(|e| format!("reading {url}: {}", js_message(&e)))?;
    let buffer = JsFuture::from(promise)
        .await
        .map_err(|e| format!("reading {url}: {}", js_message(&e)))?;
    Ok(Uint8Array::new(&buffer).to_vec())
}

/// Decoded audio: mono (channels averaged) at the context's rate.
pub struct Decoded {
    pub buffer: AudioBuffer,
    pub mono: Vec<f32>,
    pub sample_rate_hz: u32,
}

/// Decodes a compressed or WAV file with the browser's decoders.
pub async fn decode(ctx: &AudioContext, bytes: &[u8], name: &str) -> Result<Decoded, String> {
    if bytes.is_empty() {
        return Err(format!("{name}: the file is empty"));
    }
    let array: ArrayBuffer = Uint8Array::from(bytes).buffer();
    let promise = ctx
        .decode_audio_data(&array)
        .map_err(|e| format!("{name}: cannot decode: {}", js_message(&e)))?;
    let buffer: AudioBuffer = JsFuture::from(promise)
        .await
        .map_err(|e| {
            format!(
                "{name}: not audio the browser can decode ({})",
                js_message(&e)
            )
        })?
        .dyn_into()
        .map_err(|_| format!("{name}: decoding gave no audio buffer"))?;
    let channels = buffer.number_of_channels().max(1);
    let mut mono = vec![0.0f32; buffer.length() as usize];
    for c in 0..channels {
        let data = buffer
            .get_channel_data(c)
            .map_err(|e| format!("{name}: reading channel {c}: {}", js_message(&e)))?;
        for (m, v) in mono.iter_mut().zip(data) {
            *m += v / channels as f32;
        }
    }
    if mono.is_empty() {
        return Err(format!("{name}: the file holds no samples"));
    }
    Ok(Decoded {
        sample_rate_hz: buffer.sample_rate().round() as u32,
        buffer,
        mono,
    })
}

/// Plays one decoded buffer with play / pause / seek; its position is the motion's time.
pub struct Player {
    ctx: AudioContext,
    buffer: AudioBuffer,
    source: Option<AudioBufferSourceNode>,
    /// Context time at which position 0 would have played (while playing).
    origin_ctx_s: f64,
    /// Position while paused.
    paused_at_s: f64,
    pub duration_s: f64,
    /// A recording's audio tap, fed as well as the speakers.
    tap: Option<web_sys::AudioNode>,
}

impl Player {
    pub fn new(ctx: AudioContext, buffer: AudioBuffer) -> Self {
        let duration_s = buffer.duration();
        Self {
            ctx,
            buffer,
            source: None,
            origin_ctx_s: 0.0,
            paused_at_s: 0.0,
            duration_s,
            tap: None,
        }
    }

    pub fn is_playing(&self) -> bool {
        self.source.is_some()
    }

    /// Position in seconds (stops at the end).
    pub fn position_s(&mut self) -> f64 {
        if self.source.is_some() {
            let t = self.ctx.current_time() - self.origin_ctx_s;
            if t >= self.duration_s {
                self.stop_source();
                self.paused_at_s = self.duration_s;
                return self.duration_s;
            }
            t.max(0.0)
        } else {
            self.paused_at_s
        }
    }

    /// Starts (or restarts) playing from `from_s`.
    pub fn play_from(&mut self, from_s: f64) -> Result<(), String> {
        self.stop_source();
        let from_s = if from_s >= self.duration_s {
            0.0
        } else {
            from_s.max(0.0)
        };
        let _ = self.ctx.resume();
        let source = self
            .ctx
            .create_buffer_source()
            .map_err(|e| js_message(&e))?;
        source.set_buffer(Some(&self.buffer));
        source
            .connect_with_audio_node(&self.ctx.destination())
            .map_err(|e| js_message(&e))?;
        if let Some(tap) = self.tap.as_ref() {
            source
                .connect_with_audio_node(tap)
                .map_err(|e| js_message(&e))?;
        }
        source
            .start_with_when_and_grain_offset(0.0, from_s)
            .map_err(|e| js_message(&e))?;
        self.origin_ctx_s = self.ctx.current_time() - from_s;
        self.source = Some(source);
        Ok(())
    }

    /// Feeds a recording's audio tap as well (or no longer, with `None`).
    pub fn set_tap(&mut self, tap: Option<web_sys::AudioNode>) {
        if let Some(source) = self.source.as_ref() {
            if let Some(old) = self.tap.as_ref() {
                let _ = source.disconnect_with_audio_node(old);
            }
            if let Some(new) = tap.as_ref() {
                let _ = source.connect_with_audio_node(new);
            }
        }
        self.tap = tap;
    }

    pub fn pause(&mut self) {
        let t = self.position_s();
        self.stop_source();
        self.paused_at_s = t;
    }

    /// Moves to `to_s`, playing on if playing.
    pub fn seek(&mut self, to_s: f64) -> Result<(), String> {
        let to_s = to_s.clamp(0.0, self.duration_s);
        if self.is_playing() {
            self.play_from(to_s)
        } else {
            self.paused_at_s = to_s;
            Ok(())
        }
    }

    fn stop_source(&mut self) {
        if let Some(source) = self.source.take() {
            // Deprecated only in favour of the same call on AudioScheduledSourceNode (a web-sys
            // feature this crate does not otherwise need).
            #[allow(deprecated)]
            let _ = source.stop_with_when(0.0);
            let _ = source.disconnect();
        }
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        self.stop_source();
    }
}

/// 16-bit PCM mono WAV bytes of `samples` (for the take's audio download).
pub fn wav_bytes(samples: &[f32], sample_rate_hz: u32) -> Vec<u8> {
    let data_len = (samples.len() * 2) as u32;
    let mut out = Vec::with_capacity(44 + data_len as usize);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data_len).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&sample_rate_hz.to_le_bytes());
    out.extend_from_slice(&(sample_rate_hz * 2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    for &s in samples {
        let v = (s.clamp(-1.0, 1.0) * 32767.0).round() as i16;
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

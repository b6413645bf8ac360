//! The prosody extractor as a wasm module, so its speed in wasm can be measured.
//!
//! `gesticulate bench features` builds this crate for `wasm32-unknown-unknown`, binds it with
//! `wasm-bindgen --target nodejs` and times [`extract_model_frames`] from
//! `web/bench/prosody_bench.mjs` under Node.js: the same code path the browser runs.

use wasm_bindgen::prelude::*;

/// Decodes a WAV file's bytes to mono samples.
#[wasm_bindgen]
pub fn decode_wav_mono(bytes: &[u8]) -> Result<Vec<f32>, JsError> {
    let audio = prosody::wav::read_mono_from(std::io::Cursor::new(bytes), 4.0 * 3600.0)?;
    Ok(audio.samples)
}

/// The sample rate in a WAV file's header.
#[wasm_bindgen]
pub fn wav_sample_rate_hz(bytes: &[u8]) -> Result<u32, JsError> {
    Ok(prosody::wav::WavDecoder::new(std::io::Cursor::new(bytes))?
        .info()
        .sample_rate_hz)
}

/// Extracts the 20 fps model frames of `samples`; returns how many there are.
#[wasm_bindgen]
pub fn extract_model_frames(samples: &[f32], sample_rate_hz: u32) -> Result<u32, JsError> {
    let frames =
        prosody::extract_model_frames(samples, sample_rate_hz, &prosody::ProsodyConfig::default())?;
    Ok(frames.len() as u32)
}

//! The prosody extractor and the fast CPU generator as a wasm module, so that their speed and
//! results in wasm can be checked under Node.js: the same code paths the browser runs.
//!
//! - `gesticulate bench features` builds this crate for `wasm32-unknown-unknown`, binds it with
//!   `wasm-bindgen --target nodejs` and times [`extract_model_frames`] from
//!   `web/bench/prosody_bench.mjs`;
//! - `scripts/test.sh` runs `crates/bench-wasm/tests/fast_generator.test.mjs`, which checks
//!   [`fast_generator_check`] (the fast generator against the reference, in wasm with simd128),
//!   and `gesticulate bench generator --wasm` times [`time_fast_generator`].

use gesture_model::fast::simd::Backend;
use gesture_model::fast::split_in_turn;
use gesture_model::generator::{chunk_by_chunk_difference, max_abs_difference};
use gesture_model::golden::Golden;
use gesture_model::noise::{random_chunk_inputs, random_sequence};
use gesture_model::{ChunkGenerator, ChunkInput, CpuGenerator, FastGenerator, Model};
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

/// The fast generator against the reference in this wasm build, on the bundled model: the
/// golden inputs, random batches of 1, 3 and 16 chunks and a 70-chunk sequence. Returns a JSON
/// object with the backend's name, the largest difference of each case (normalised units) and
/// `split_same_bits`: whether split runs (the page's two workers, here one after the other)
/// gave the whole runs' bits on the random batch of 3.
#[wasm_bindgen]
pub fn fast_generator_check() -> Result<String, JsError> {
    let model = Model::bundled()?;
    let a = model.manifest.architecture;
    let mut reference = CpuGenerator::new(model.weights.clone());
    let golden = Golden::from_bytes(include_bytes!(
        "../../gesture-model/tests/data/default.golden.safetensors"
    ))?;
    let mut fast = FastGenerator::new(&model.weights, 16)?;
    let mut cases = Vec::new();
    let golden_diff = max_abs_difference(
        &fast.generate(&golden.inputs)?,
        &reference.generate(&golden.inputs)?,
    );
    cases.push(format!("\"golden\": {golden_diff}"));
    for batch in [1, 3, 16] {
        let inputs = random_chunk_inputs(&model.manifest.architecture, batch, 10 * batch as u64);
        let diff = max_abs_difference(&fast.generate(&inputs)?, &reference.generate(&inputs)?);
        cases.push(format!("\"batch_{batch}\": {diff}"));
    }
    // The fast chain chunk by chunk against the reference on the same seeds (see
    // gesture-model's fast_matches_reference_over_a_70_chunk_sequence).
    let (first_seed, chunks) = random_sequence(&a, 70, 100, 7);
    let chain = fast.generate_sequence(&first_seed, &chunks, a.seed_frames)?;
    let diff =
        chunk_by_chunk_difference(&mut reference, &first_seed, &chunks, &chain, a.seed_frames)?;
    cases.push(format!("\"sequence_70\": {diff}"));
    cases.push(format!(
        "\"split_same_bits\": {}",
        split_same_bits(&model, &random_chunk_inputs(&a, 3, 30))?
    ));
    Ok(format!(
        "{{\"backend\": \"{}\", {}}}",
        fast.backend().name(),
        cases.join(", ")
    ))
}

/// Whether split runs of `inputs` (each chunk's GRU directions on two generators) give the
/// bits of whole runs.
fn split_same_bits(model: &Model, inputs: &[ChunkInput]) -> Result<bool, JsError> {
    let make = || FastGenerator::new(&model.weights, 1);
    let (mut whole, mut forward, mut reverse) = (make()?, make()?, make()?);
    let states = forward.split_states_len();
    let (mut fwd, mut rev) = (vec![0.0; states], vec![0.0; states]);
    let mut same = true;
    for input in inputs {
        let mut want = vec![0.0; whole.output_len()];
        whole.generate_into(std::slice::from_ref(input), &mut want)?;
        let mut got = vec![f32::NAN; whole.output_len()];
        split_in_turn(
            &mut forward,
            &mut reverse,
            input,
            [&mut fwd, &mut rev],
            &mut got,
        )?;
        same &= got == want;
    }
    Ok(same)
}

/// Milliseconds per chunk of the fast generator in this wasm build (bundled model, `batch`
/// chunks per call, the median of `repeats` calls after `warm_up` untimed ones), timed with
/// `now_ms` (JS `performance.now`); `portable` runs the portable kernels instead of simd128.
#[wasm_bindgen]
pub fn time_fast_generator(
    portable: bool,
    batch: usize,
    warm_up: usize,
    repeats: usize,
    now_ms: &js_sys::Function,
) -> Result<f64, JsError> {
    let model = Model::bundled()?;
    let batch = batch.max(1);
    let inputs = random_chunk_inputs(&model.manifest.architecture, batch, 1);
    let backend = if portable {
        Backend::Portable
    } else {
        Backend::best()
    };
    let mut fast = FastGenerator::with_backend(&model.weights, batch, backend)?;
    let mut out = vec![0.0; batch * fast.output_len()];
    let now = || {
        now_ms
            .call0(&JsValue::NULL)
            .ok()
            .and_then(|v| v.as_f64())
            .unwrap_or(0.0)
    };
    for _ in 0..warm_up {
        fast.generate_into(&inputs, &mut out)?;
    }
    let mut times = Vec::with_capacity(repeats.max(1));
    for _ in 0..repeats.max(1) {
        let start = now();
        fast.generate_into(&inputs, &mut out)?;
        times.push((now() - start) / batch as f64);
    }
    times.sort_by(f64::total_cmp);
    Ok(times[times.len() / 2])
}

//! The generator's WGSL dispatches on the generation worker's WebGPU device, awaited without
//! blocking.
//!
//! `gesture_gpu::GpuGenerator::run` waits for its read-back with `device.poll` and a blocking
//! channel, which cannot work on the web (WebGPU resolves a buffer mapping only after control
//! returns to the event loop, and the worker must keep taking messages meanwhile). So this
//! wraps the same generator and uses its split API: `submit` records and submits the
//! dispatches, the mapping of `readback_buffer` is awaited as a promise here, and `decode`
//! turns the bytes into poses. The worker checks it against the CPU generator at start (see
//! `gen_worker::self_check`).

use std::cell::RefCell;
use std::sync::{Arc, Mutex};

use gesture_gpu::GpuGenerator;
use gesture_model::generator::ChunkInput;
use gesture_model::weights::GeneratorWeights;
use wasm_bindgen::JsValue;

/// The generator on the page's WebGPU device.
pub struct WebGpuGenerator {
    inner: GpuGenerator,
}

impl WebGpuGenerator {
    /// Uploads the weights and builds every buffer and pipeline.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &GeneratorWeights,
        max_batch: usize,
    ) -> Result<Self, String> {
        GpuGenerator::new(device, queue, weights, max_batch)
            .map(|inner| Self { inner })
            .map_err(|e| e.to_string())
    }

    /// Normalised poses (`frames x 36` each) for a batch of chunks.
    pub async fn run(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, String> {
        let mut out = Vec::with_capacity(inputs.len());
        for batch in inputs.chunks(self.inner.max_batch().max(1)) {
            let bytes = self.inner.submit(batch).map_err(|e| e.to_string())?;
            let buffer = self.inner.readback_buffer();
            let slice = buffer.slice(..bytes);
            map_read(slice).await?;
            let outputs = {
                let view = slice.get_mapped_range().map_err(|e| e.to_string())?;
                self.inner.decode(&view)
            };
            buffer.unmap();
            out.extend(outputs);
        }
        Ok(out)
    }
}

thread_local! {
    /// The pending read-back's promise resolver. The mapping callback must be `Send` (wgpu's
    /// bound), which a JS function is not, so it is parked here; the generation loop maps one
    /// buffer at a time.
    static RESOLVE: RefCell<Option<js_sys::Function>> = const { RefCell::new(None) };
}

/// Maps `slice` for reading and waits (without blocking the thread) until it is mapped.
async fn map_read(slice: wgpu::BufferSlice<'_>) -> Result<(), String> {
    let result: Arc<Mutex<Option<Result<(), String>>>> = Arc::new(Mutex::new(None));
    let promise = js_sys::Promise::new(&mut |resolve, _reject| {
        RESOLVE.with(|r| *r.borrow_mut() = Some(resolve));
    });
    let sink = result.clone();
    slice.map_async(wgpu::MapMode::Read, move |r| {
        if let Ok(mut slot) = sink.lock() {
            *slot = Some(r.map_err(|e| e.to_string()));
        }
        if let Some(resolve) = RESOLVE.with(|r| r.borrow_mut().take()) {
            let _ = resolve.call0(&JsValue::NULL);
        }
    });
    wasm_bindgen_futures::JsFuture::from(promise)
        .await
        .map_err(|e| format!("{e:?}"))?;
    let outcome = result.lock().ok().and_then(|mut slot| slot.take());
    outcome.unwrap_or_else(|| Err("the GPU read-back never finished".to_string()))
}

//! The generator's 8 WGSL dispatches with an asynchronous read-back, for the browser.
//!
//! Adapter, not a second design: `gesture_gpu::GpuGenerator::run` waits for its buffer mapping
//! with `device.poll` and a blocking channel, which cannot work on the web (WebGPU resolves a
//! mapping only after control returns to the event loop, and the page's thread must never
//! block). This module builds the same pipelines from the same shaders, packed weights and
//! input layout (`gesture_gpu::layout`, `gesture_gpu::shaders`), records the same dispatches,
//! and awaits the mapping as a promise. The page checks it against the CPU reference at start
//! (`selfTest` in the automation API), so a drift from gesture-gpu shows up at once. If
//! gesture-gpu grows an async `run`, this file should go.

use std::cell::RefCell;
use std::sync::{Arc, Mutex};

use gesture_gpu::layout::{input_layout, pack, Dims, InputLayout};
use gesture_gpu::shaders;
use gesture_model::generator::{check_input, ChunkInput};
use gesture_model::manifest::Architecture;
use gesture_model::weights::GeneratorWeights;
use wasm_bindgen::JsValue;
use wgpu::util::DeviceExt;

/// One dispatch: pipeline, bindings and grid `(x, ceil(y_per_chunk * batch / y_block), 1)`.
struct Stage {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    x: u32,
    y_per_chunk: u32,
    y_block: u32,
}

/// The generator on the page's WebGPU device.
pub struct WebGpuGenerator {
    device: wgpu::Device,
    queue: wgpu::Queue,
    arch: Architecture,
    max_batch: usize,
    dims: Dims,
    inputs_layout: InputLayout,
    dims_buffer: wgpu::Buffer,
    inputs: wgpu::Buffer,
    poses: wgpu::Buffer,
    staging: wgpu::Buffer,
    stages: Vec<Stage>,
}

fn storage(
    device: &wgpu::Device,
    label: &str,
    floats: usize,
    extra: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: (floats.max(4) * 4) as u64,
        usage: wgpu::BufferUsages::STORAGE | extra,
        mapped_at_creation: false,
    })
}

impl WebGpuGenerator {
    /// Uploads the weights and builds every buffer and pipeline (as `GpuGenerator::new`).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &GeneratorWeights,
        max_batch: usize,
    ) -> Result<Self, String> {
        let max_batch = max_batch.max(1);
        let packed = pack(weights, max_batch).map_err(|e| e.to_string())?;
        let a = &weights.arch;
        let (t, h) = (a.chunk_frames, a.gru_hidden);
        let weight_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("generator weights"),
            contents: bytemuck::cast_slice(&packed.data),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let uniform = |label: &str, bytes: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            })
        };
        let dims_buffer = uniform("generator dims", bytemuck::bytes_of(&packed.dims));
        let layer_buffers = packed
            .layers
            .map(|l| uniform("generator layer", bytemuck::bytes_of(&l)));
        let inputs_layout = input_layout(weights, max_batch);
        let copy_dst = wgpu::BufferUsages::COPY_DST;
        let none = wgpu::BufferUsages::empty();
        let inputs = storage(device, "generator inputs", inputs_layout.len, copy_dst);
        let x0 = storage(device, "gru1 input", max_batch * t * a.gru_input(), none);
        let g = storage(device, "gru input projections", max_batch * t * 6 * h, none);
        let hid = storage(device, "gru outputs", max_batch * 2 * t * h, none);
        let xn = storage(device, "normalised gru outputs", max_batch * t * h, none);
        let pose_floats = max_batch * t * a.pose_dim;
        let poses = storage(device, "poses", pose_floats, wgpu::BufferUsages::COPY_SRC);
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("poses readback"),
            size: (pose_floats * 4) as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let pipeline = |label: &str, source: &str| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let input_pipeline = pipeline("generator_input", shaders::INPUT);
        let project_pipeline = pipeline("gru_project", shaders::PROJECT);
        let recurrent_pipeline = pipeline("gru_recurrent", shaders::RECURRENT);
        let norm_pipeline = pipeline("layer_norm", shaders::LAYER_NORM);
        let output_pipeline = pipeline("generator_output", shaders::OUTPUT);
        let bind = |pipeline: &wgpu::ComputePipeline, buffers: &[&wgpu::Buffer]| {
            let layout = pipeline.get_bind_group_layout(0);
            let entries: Vec<wgpu::BindGroupEntry<'_>> = buffers
                .iter()
                .enumerate()
                .map(|(i, b)| wgpu::BindGroupEntry {
                    binding: i as u32,
                    resource: b.as_entire_binding(),
                })
                .collect();
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &layout,
                entries: &entries,
            })
        };
        // The grid of each kernel, as in gesture-gpu: gru_project.wgsl runs one invocation per
        // 4 rows x 4 frames, 64 per workgroup.
        let rows_groups = (6 * h / 4).div_ceil(64) as u32;
        let mut stages = vec![Stage {
            bind_group: bind(
                &input_pipeline,
                &[&dims_buffer, &weight_buffer, &inputs, &x0],
            ),
            pipeline: input_pipeline,
            x: t as u32,
            y_per_chunk: 1,
            y_block: 1,
        }];
        for (layer, layer_input) in layer_buffers.iter().zip([&x0, &xn]) {
            stages.push(Stage {
                bind_group: bind(
                    &project_pipeline,
                    &[&dims_buffer, &weight_buffer, layer, layer_input, &g],
                ),
                pipeline: project_pipeline.clone(),
                x: rows_groups,
                y_per_chunk: t as u32,
                y_block: 4,
            });
            stages.push(Stage {
                bind_group: bind(
                    &recurrent_pipeline,
                    &[&dims_buffer, &weight_buffer, layer, &g, &hid],
                ),
                pipeline: recurrent_pipeline.clone(),
                x: 2,
                y_per_chunk: 1,
                y_block: 1,
            });
            stages.push(Stage {
                bind_group: bind(
                    &norm_pipeline,
                    &[&dims_buffer, &weight_buffer, layer, &hid, &xn],
                ),
                pipeline: norm_pipeline.clone(),
                x: 1,
                y_per_chunk: 1,
                y_block: 1,
            });
        }
        stages.push(Stage {
            bind_group: bind(
                &output_pipeline,
                &[&dims_buffer, &weight_buffer, &xn, &poses],
            ),
            pipeline: output_pipeline,
            x: t as u32,
            y_per_chunk: 1,
            y_block: 1,
        });
        Ok(Self {
            device: device.clone(),
            queue: queue.clone(),
            arch: weights.arch,
            max_batch,
            dims: packed.dims,
            inputs_layout,
            dims_buffer,
            inputs,
            poses,
            staging,
            stages,
        })
    }

    /// Normalised poses (`frames x 36` each) for a batch of chunks.
    pub async fn run(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, String> {
        let mut out = Vec::with_capacity(inputs.len());
        for batch in inputs.chunks(self.max_batch) {
            out.extend(self.run_batch(batch).await?);
        }
        Ok(out)
    }

    async fn run_batch(&mut self, batch: &[ChunkInput]) -> Result<Vec<Vec<f32>>, String> {
        let a = self.arch;
        for input in batch {
            check_input(&a, input).map_err(|e| e.to_string())?;
        }
        let n = batch.len();
        let mut data = vec![0.0f32; self.inputs_layout.len];
        for (i, input) in batch.iter().enumerate() {
            let audio = self.inputs_layout.audio + i * a.chunk_frames * a.audio_dim;
            data[audio..audio + input.audio.len()].copy_from_slice(&input.audio);
            let z = self.inputs_layout.z + i * a.noise_dim;
            data[z..z + input.z.len()].copy_from_slice(&input.z);
            let seed = self.inputs_layout.seed + i * a.chunk_frames * a.pose_dim;
            data[seed..seed + input.seed.len()].copy_from_slice(&input.seed);
        }
        self.queue
            .write_buffer(&self.inputs, 0, bytemuck::cast_slice(&data));
        let dims = Dims {
            batch: n as u32,
            ..self.dims
        };
        self.queue
            .write_buffer(&self.dims_buffer, 0, bytemuck::bytes_of(&dims));
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("generator"),
            });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("generator"),
                timestamp_writes: None,
            });
            for stage in &self.stages {
                pass.set_pipeline(&stage.pipeline);
                pass.set_bind_group(0, &stage.bind_group, &[]);
                let y = (stage.y_per_chunk * n as u32).div_ceil(stage.y_block);
                pass.dispatch_workgroups(stage.x, y, 1);
            }
        }
        let floats = n * a.chunk_frames * a.pose_dim;
        let bytes = (floats * 4) as u64;
        encoder.copy_buffer_to_buffer(&self.poses, 0, &self.staging, 0, bytes);
        self.queue.submit([encoder.finish()]);

        let slice = self.staging.slice(..bytes);
        map_read(slice).await?;
        let values: Vec<f32> = {
            let view = slice.get_mapped_range().map_err(|e| e.to_string())?;
            bytemuck::cast_slice(&view).to_vec()
        };
        self.staging.unmap();
        Ok(values
            .chunks(a.chunk_frames * a.pose_dim)
            .map(<[f32]>::to_vec)
            .collect())
    }
}

thread_local! {
    /// The pending read-back's promise resolver. The mapping callback must be `Send` (wgpu's
    /// bound), which a JS function is not, so it is parked here; the worker maps one buffer at
    /// a time.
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

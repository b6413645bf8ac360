//! [`GpuGenerator`]: the weights uploaded once, the batch path's buffers and stages created in
//! `new`, and [`GpuGenerator::run`] / [`GpuGenerator::run_async`] for batches of chunks (the
//! sequence path is in the `sequence` module).

use gesture_model::generator::check_input;
use gesture_model::manifest::Architecture;
use gesture_model::weights::GeneratorWeights;
use gesture_model::{ChunkGenerator, ChunkInput, ModelError, SequenceChunk};
use wgpu::util::DeviceExt;

use crate::codegen::Form;
use crate::error::GpuError;
use crate::layout::{self, input_layout, pack, Dims, InputLayout, WeightFormat};
use crate::resources::{
    encoder, fixed_subgroup_size, pose_buffers, record_pass, storage, weight_texture, InputBuffers,
};
use crate::stages::{self, Stage};
use crate::{recurrent, sequence, shaders, DISPATCHES_PER_BATCH};

/// The generator on the GPU.
pub struct GpuGenerator {
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) arch: Architecture,
    pub(crate) max_batch: usize,
    pub(crate) dims: Dims,
    pub(crate) inputs_layout: InputLayout,
    pub(crate) dims_buffer: wgpu::Buffer,
    pub(crate) weight_view: wgpu::TextureView,
    /// What the weight-streaming kernels read: the packed f16 texture, or `weight_view`.
    pub(crate) stream_view: wgpu::TextureView,
    pub(crate) layer_buffers: [wgpu::Buffer; 2],
    pub(crate) inputs: wgpu::Buffer,
    /// GRU input projections of the current batch (both layers in turn).
    pub(crate) g: wgpu::Buffer,
    pub(crate) poses: wgpu::Buffer,
    pub(crate) staging: wgpu::Buffer,
    pub(crate) stages: Vec<Stage>,
    /// How the weight-streaming kernels' texture stores the weights.
    pub(crate) weight_format: WeightFormat,
    /// The subgroup width the generated kernels were specialised for (those whose shape allows
    /// it), if any.
    pub(crate) subgroup_size: Option<usize>,
    /// The sequence path's kernel (`gru_seed.wgsl`), created in `new`.
    pub(crate) seed_pipeline: wgpu::ComputePipeline,
    /// The sequence path's buffers and bind groups, created on its first use.
    pub(crate) sequence: Option<sequence::SequenceResources>,
}

impl GpuGenerator {
    /// Uploads the weights and creates every buffer and pipeline for batches of up to
    /// `max_batch` chunks.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        weights: &GeneratorWeights,
        max_batch: usize,
    ) -> Result<Self, GpuError> {
        let max_batch = max_batch.max(1);
        let packed = pack(weights, max_batch)?;
        let a = &weights.arch;
        let (t, h) = (a.chunk_frames, a.gru_hidden);
        // Every kernel can read the f32 texture. The kernels that stream weights (input and
        // output MLPs, projections) read the packed f16 one instead where every weight is
        // exactly an f16: half the fetches (see `stages::Kernel::streams_weights`).
        let f32_words = packed.data.iter().map(|x| x.to_bits()).collect();
        let weight_view =
            weight_texture(device, queue, f32_words, wgpu::TextureFormat::Rgba32Float)?;
        let (stream_view, weight_format) = match layout::pack_f16_texels(&packed.data) {
            Some(words) => (
                weight_texture(device, queue, words, wgpu::TextureFormat::Rgba32Uint)?,
                WeightFormat::PackedF16,
            ),
            None => (weight_view.clone(), WeightFormat::F32),
        };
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
        let inputs_layout = input_layout(a, max_batch);
        let copy_dst = wgpu::BufferUsages::COPY_DST;
        let none = wgpu::BufferUsages::empty();
        let InputBuffers { inputs, x0, gc } =
            InputBuffers::new(device, a, max_batch, inputs_layout.len, "generator ");
        let g = storage(
            device,
            "gru input projections",
            max_batch * t * 6 * h,
            copy_dst,
        );
        let hid = storage(device, "gru outputs", max_batch * 2 * t * h, none);
        let xn = storage(device, "normalised gru outputs", max_batch * t * h, none);
        let (poses, staging) = pose_buffers(device, max_batch * t * a.pose_dim, "");

        let device_subgroups = fixed_subgroup_size(device);
        let build = stages::Build {
            device,
            dims: &dims_buffer,
            weight_view: &weight_view,
            stream_view: &stream_view,
            weight_format,
            form: Form::for_subgroups(device_subgroups),
            subgroup_size: device_subgroups,
        };
        let buffers = stages::StageBuffers {
            layers: [&layer_buffers[0], &layer_buffers[1]],
            inputs: &inputs,
            x0: &x0,
            gc: &gc,
            g: &g,
            hid: &hid,
            xn: &xn,
            poses: &poses,
        };
        let stages = build.stages(a, stages::table(a, &buffers));
        let seed_pipeline = build.pipeline("gru_seed", &shaders::seed(), WeightFormat::F32);
        let subgroup_size = recurrent::subgroup_width(h, device_subgroups);
        debug_assert_eq!(stages.len() as u32, DISPATCHES_PER_BATCH);
        Ok(Self {
            device: device.clone(),
            queue: queue.clone(),
            arch: weights.arch,
            max_batch,
            dims: packed.dims,
            inputs_layout,
            dims_buffer,
            weight_view,
            stream_view,
            layer_buffers,
            inputs,
            g,
            poses,
            staging,
            stages,
            seed_pipeline,
            weight_format,
            subgroup_size,
            sequence: None,
        })
    }

    /// The subgroup width the kernels share data across, or `None` where they use workgroup
    /// memory only (no `subgroups` feature on the device, or no fixed width).
    pub fn subgroup_size(&self) -> Option<usize> {
        self.subgroup_size
    }

    /// How the weight-streaming kernels (MLPs, projections) read the weights: packed f16 where
    /// every weight is exactly an f16, like the bundled model's.
    pub fn weight_format(&self) -> WeightFormat {
        self.weight_format
    }

    /// Largest batch one submission takes; [`GpuGenerator::run`] splits larger ones.
    pub fn max_batch(&self) -> usize {
        self.max_batch
    }

    /// Normalised poses (`frames x 36` each) for a batch of chunks, blocking until the GPU is
    /// done (native callers: a browser cannot block, it awaits [`GpuGenerator::run_async`]).
    pub fn run(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, GpuError> {
        pollster::block_on(self.run_async(inputs))
    }

    /// [`GpuGenerator::run`], awaiting each batch's read-back instead of blocking on it.
    pub async fn run_async(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, GpuError> {
        let mut out = Vec::with_capacity(inputs.len());
        for batch in inputs.chunks(self.max_batch.max(1)) {
            let bytes = self.submit(batch)?;
            out.extend(self.read_poses(&self.staging, bytes).await?);
        }
        Ok(out)
    }

    /// Submits dispatch `stage` (0-based, of [`DISPATCHES_PER_BATCH`]) `repeats` times in one
    /// pass and waits for it; nothing else runs and the outputs are meaningless. Per-kernel
    /// timings for `gesticulate bench generator --stages`: the time of `r` repeats minus that
    /// of one, over `r - 1`, is a kernel's cost without the submission around it.
    pub fn run_stage_repeated(
        &mut self,
        batch: &[ChunkInput],
        stage: usize,
        repeats: usize,
    ) -> Result<(), GpuError> {
        let batch = &batch[..batch.len().min(self.max_batch)];
        let stage = self.stages.get(stage).ok_or_else(|| {
            GpuError::Model(ModelError::input(
                "stage",
                format!("is {stage}, the generator has {DISPATCHES_PER_BATCH}"),
            ))
        })?;
        let n = batch.len() as u32;
        let mut encoder = encoder(&self.device, "generator stage");
        record_pass(&mut encoder, "generator stage", |pass| {
            for _ in 0..repeats {
                stage.record(pass, n, None);
            }
        });
        self.queue.submit([encoder.finish()]);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(gpu_device::ReadbackError::Poll(e.to_string())))?;
        Ok(())
    }

    /// Awaits the submitted work, maps the first `bytes` of `staging` (a `MAP_READ` buffer the
    /// last submission copied poses into) and decodes them per chunk.
    pub(crate) async fn read_poses(
        &self,
        staging: &wgpu::Buffer,
        bytes: u64,
    ) -> Result<Vec<Vec<f32>>, GpuError> {
        let slice = staging.slice(..bytes);
        gpu_device::map_read(&self.device, slice).await?;
        let outputs = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(gpu_device::ReadbackError::Map(e.to_string())))?;
            self.decode(&view)
        };
        staging.unmap();
        Ok(outputs)
    }

    /// Uploads a batch (at most [`GpuGenerator::max_batch`] chunks) and submits its dispatches
    /// and the copy into [`GpuGenerator::readback_buffer`], without waiting. Returns the number
    /// of bytes to map there; pass the mapped bytes to [`GpuGenerator::decode`].
    /// [`GpuGenerator::run_async`] does all of it.
    pub fn submit(&mut self, batch: &[ChunkInput]) -> Result<u64, GpuError> {
        let a = self.arch;
        if batch.len() > self.max_batch {
            return Err(GpuError::Model(ModelError::input(
                "batch",
                format!(
                    "has {} chunks, this generator takes {}",
                    batch.len(),
                    self.max_batch
                ),
            )));
        }
        for input in batch {
            check_input(&a, input)?;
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

        let mut encoder = encoder(&self.device, "generator");
        record_pass(&mut encoder, "generator", |pass| {
            for stage in &self.stages {
                stage.record(pass, n as u32, None);
            }
        });
        let bytes = (n * a.chunk_frames * a.pose_dim * 4) as u64;
        encoder.copy_buffer_to_buffer(&self.poses, 0, &self.staging, 0, bytes);
        self.queue.submit([encoder.finish()]);
        Ok(bytes)
    }

    /// The buffer that holds the poses of the last submitted batch (`MAP_READ`).
    pub fn readback_buffer(&self) -> &wgpu::Buffer {
        &self.staging
    }

    /// Per-chunk outputs (`frames x 36` each) from the mapped bytes of the read-back buffer.
    pub fn decode(&self, bytes: &[u8]) -> Vec<Vec<f32>> {
        let per_chunk = self.arch.chunk_frames * self.arch.pose_dim;
        bytes
            .chunks_exact(per_chunk * 4)
            .map(|chunk| {
                chunk
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect()
            })
            .collect()
    }
}

fn model_error(e: GpuError) -> ModelError {
    match e {
        GpuError::Model(m) => m,
        other => ModelError::Backend(other.to_string()),
    }
}

impl ChunkGenerator for GpuGenerator {
    fn generate(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, ModelError> {
        self.run(inputs).map_err(model_error)
    }

    fn generate_sequence(
        &mut self,
        first_seed: &[f32],
        chunks: &[SequenceChunk],
        seed_frames: usize,
    ) -> Result<Vec<Vec<f32>>, ModelError> {
        if seed_frames != self.arch.seed_frames {
            return Err(ModelError::input(
                "seed_frames",
                format!("is {seed_frames}, the model's is {}", self.arch.seed_frames),
            ));
        }
        self.run_sequence(first_seed, chunks).map_err(model_error)
    }
}

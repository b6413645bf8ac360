//! The Gesticulate generator (docs/DESIGN.md 5) as WGSL compute shaders on wgpu.
//!
//! The caller owns the device and queue ([`GpuGenerator::new`] takes them), so the web app, the
//! CLI and the tests share one code path. Weights are uploaded once; every buffer, bind group
//! and pipeline of the batch path is created in `new` (the sequence path's buffers on its first
//! use, see the `sequence` module). A call to [`GpuGenerator::run`] processes
//! a batch of up to `max_batch` chunks (several seeds, or any chunks whose seed poses are known)
//! in one submission of [`DISPATCHES_PER_BATCH`] dispatches:
//!
//! 1. the input MLPs ([`input`], generated): the audio features of every frame, and the
//!    noise MLP and seed poses already multiplied by their columns of GRU-1's `W_ih`, once per
//!    chunk (they are the same for every frame, or zero after the seed frames);
//! 2. the GRU-1 input projections of the audio features of all frames and both directions
//!    ([`project`], generated for the layer's shape), plus the folded terms;
//! 3. the GRU-1 recurrence ([`recurrent`], generated for the hidden width), one workgroup per
//!    (direction, chunk);
//! 4. the direction sum and LayerNorm over the (34, 256) block ([`norm`], generated);
//! 5. - 7. the same three for GRU-2;
//! 8. the output MLP ([`output`], generated).
//!
//! Why this shape: on software rasterisers (lavapipe, SwiftShader) a dispatch costs ~100 us, a
//! `workgroupBarrier` much more than the arithmetic around it, and (lavapipe) a load from
//! storage or workgroup memory is a loop over the SIMD lanes that costs more than the
//! multiply-adds it feeds, unless it reads workgroup memory at a constant address outside any
//! loop or branch (then it costs about what a register does; DEVELOPERS.md has the cost
//! model, docs/PERFORMANCE.md the measurements). So the weights are a texture (texel fetches are the cheapest gathers there;
//! packed two quads of f16 per texel where every weight is exactly an f16, as in the bundled
//! model, so the kernels that stream weights fetch each texel once for two quads); the
//! projection and the input and output MLPs copy their inputs into workgroup memory once and
//! read them at constant addresses from loops written out at generation, the projection in
//! 4-row x 17-frame register blocks, the MLPs 17 frames per workgroup; the recurrence is
//! generated with its dot products written out so each invocation's weights (4 or 8
//! consecutive hidden units) stay in named values for all 34 steps; and barriers are used only
//! where the data dependence demands (the recurrence: 1 per step; the MLPs' and projection's
//! staging; the LayerNorm reduction). Where the device has subgroup operations with one fixed
//! width (lavapipe), the recurrence shares the state among lanes with subgroup broadcasts
//! instead of a memory read per quad and lane (see [`recurrent`]); `gpu_device::headless_device` asks
//! for the feature. Elsewhere (the browser, where SwiftShader compiles every pipeline when the
//! page starts) the kernels are generated in their compact [`Form`], loops kept as loops.
//! The same kernels give real GPUs hundreds to thousands of invocations per dispatch.
//! Batching multiplies the work per dispatch without adding dispatches.
//!
//! A file's chunks are chained through their seed poses, so they cannot be one batch;
//! [`GpuGenerator::run_sequence`] runs them in one submission instead, the input MLPs and
//! GRU-1 projections of all chunks batched up front and only a small seed-pose term
//! (`gru_seed.wgsl`) plus dispatches 3 to 8 per chunk (see the `sequence` module).

mod codegen;
mod error;
pub mod input;
pub mod layout;
pub mod norm;
pub mod output;
pub mod project;
pub mod recurrent;
mod sequence;

use gesture_model::generator::check_input;
use gesture_model::manifest::Architecture;
use gesture_model::weights::GeneratorWeights;
use gesture_model::{ChunkGenerator, ChunkInput, ModelError, SequenceChunk};
use wgpu::util::DeviceExt;

pub use codegen::Form;
pub use error::GpuError;
use layout::{input_layout, pack, Dims, InputLayout, WeightFormat};
pub use sequence::{
    SEQUENCE_DISPATCHES_PER_CHUNK, SEQUENCE_DISPATCHES_PER_SEGMENT, SEQUENCE_SEGMENT_CHUNKS,
};

/// Compute dispatches per batch of chunks (whatever the batch size).
pub const DISPATCHES_PER_BATCH: u32 = 8;

/// WGSL sources of the generator's kernels, each with the shared declarations of
/// `generator_common.wgsl` prepended (WGSL has no includes).
pub mod shaders {
    macro_rules! with_common {
        ($file:literal) => {
            concat!(
                include_str!("../../../shaders/generator_common.wgsl"),
                include_str!(concat!("../../../shaders/", $file))
            )
        };
    }
    pub const SEED: &str = with_common!("gru_seed.wgsl");
    /// All of them, with their file names.
    pub const ALL: [(&str, &str); 1] = [("gru_seed.wgsl", SEED)];
    /// The prelude alone.
    pub const COMMON: &str = include_str!("../../../shaders/generator_common.wgsl");

    /// The GRU input-projection kernel for `shape`, prelude included: generated, not a file
    /// (see [`crate::project`]), its loop in `form`.
    pub fn project(shape: crate::project::Shape, form: crate::Form) -> String {
        format!("{COMMON}{}", crate::project::source(shape, form))
    }

    /// The input-MLP kernel for these layer widths, prelude included: generated, not a file
    /// (see [`crate::input`]), its loops in `form`.
    pub fn input(widths: crate::input::Widths, form: crate::Form) -> String {
        format!("{COMMON}{}", crate::input::source(widths, form))
    }

    /// The output-MLP kernel for GRU width `hidden` and hidden-layer width `out_hidden`,
    /// prelude included: generated, not a file (see [`crate::output`]), its loops in `form`.
    pub fn output(hidden: usize, out_hidden: usize, form: crate::Form) -> String {
        format!(
            "{COMMON}{}",
            crate::output::source(hidden, out_hidden, form)
        )
    }

    /// The LayerNorm kernel for chunks of `frames` x `hidden`, prelude included: generated,
    /// not a file (see [`crate::norm`]).
    pub fn layer_norm(frames: usize, hidden: usize) -> String {
        format!("{COMMON}{}", crate::norm::source(frames, hidden))
    }

    /// The GRU recurrence kernel for hidden width `hidden`, prelude included: generated, not
    /// a file (see [`crate::recurrent`]). With `subgroup_size` (a device whose subgroups are
    /// always that wide, and the `subgroups` feature enabled) the variant that shares the
    /// hidden state through subgroup broadcasts, where the width allows it.
    pub fn recurrent(hidden: usize, subgroup_size: Option<usize>) -> String {
        // No `enable subgroups;`: naga 30 rejects the directive and takes the builtins with
        // the device feature alone (browsers, which want it, get the variant without them).
        format!(
            "{COMMON}{}",
            crate::recurrent::source(hidden, subgroup_size)
        )
    }
}

/// One dispatch: its pipeline, bindings and grid `(x, y * batch, 1)`.
struct Stage {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    /// Workgroups along x; along y, `ceil(y_per_chunk * batch / y_block)`.
    x: u32,
    y_per_chunk: u32,
    y_block: u32,
}

impl Stage {
    /// Records this dispatch for a batch of `chunks`, with `bind` in place of the stage's own
    /// bind group where given.
    fn record(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        chunks: u32,
        bind: Option<&wgpu::BindGroup>,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind.unwrap_or(&self.bind_group), &[]);
        let y = (self.y_per_chunk * chunks).div_ceil(self.y_block);
        pass.dispatch_workgroups(self.x, y, 1);
    }
}

/// A new command encoder labelled `label`.
fn encoder(device: &wgpu::Device, label: &str) -> wgpu::CommandEncoder {
    device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
}

/// Records one compute pass into `encoder`, its commands issued by `record`.
fn record_pass(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    record: impl FnOnce(&mut wgpu::ComputePass<'_>),
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: None,
    });
    record(&mut pass);
}

/// The generator on the GPU.
pub struct GpuGenerator {
    device: wgpu::Device,
    queue: wgpu::Queue,
    arch: Architecture,
    max_batch: usize,
    dims: Dims,
    inputs_layout: InputLayout,
    dims_buffer: wgpu::Buffer,
    weight_view: wgpu::TextureView,
    /// What the weight-streaming kernels read: the packed f16 texture, or `weight_view`.
    stream_view: wgpu::TextureView,
    layer_buffers: [wgpu::Buffer; 2],
    inputs: wgpu::Buffer,
    /// GRU input projections of the current batch (both layers in turn).
    g: wgpu::Buffer,
    poses: wgpu::Buffer,
    staging: wgpu::Buffer,
    stages: Vec<Stage>,
    /// How the weight-streaming kernels' texture stores the weights.
    weight_format: WeightFormat,
    /// The subgroup width the generated kernels were specialised for (those whose shape allows
    /// it), if any.
    subgroup_size: Option<usize>,
    /// The sequence path's kernel (`gru_seed.wgsl`), created in `new`.
    seed_pipeline: wgpu::ComputePipeline,
    /// The sequence path's buffers and bind groups, created on its first use.
    sequence: Option<sequence::SequenceResources>,
}

/// The subgroup width the kernels may rely on: only where the device has the `subgroups`
/// feature enabled and its adapter reports one fixed width (lavapipe: 8), since the generated
/// code shares data among exactly that many lanes.
fn fixed_subgroup_size(device: &wgpu::Device) -> Option<usize> {
    if !device.features().contains(wgpu::Features::SUBGROUP) {
        return None;
    }
    let info = device.adapter_info();
    (info.subgroup_min_size == info.subgroup_max_size).then_some(info.subgroup_min_size as usize)
}

/// A bind group for a generator kernel: binding 0 the dims uniform, 1 the weight texture,
/// then `buffers` from binding 2 on.
fn bind_group(
    device: &wgpu::Device,
    pipeline: &wgpu::ComputePipeline,
    dims: &wgpu::Buffer,
    weight_view: &wgpu::TextureView,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let layout = pipeline.get_bind_group_layout(0);
    let mut entries = vec![
        wgpu::BindGroupEntry {
            binding: 0,
            resource: dims.as_entire_binding(),
        },
        wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::TextureView(weight_view),
        },
    ];
    entries.extend(
        buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32 + 2,
                resource: b.as_entire_binding(),
            }),
    );
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &layout,
        entries: &entries,
    })
}

/// Floats per chunk of the input kernel's folded GRU-1 terms (`gc`): 6H rows for each seed
/// frame and one more slot for every later frame (see `input.rs`).
fn folded_floats(a: &Architecture) -> usize {
    (a.seed_frames + 1) * 6 * a.gru_hidden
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

/// The buffers GRU-1's input kernel works with for `chunks` chunks: the packed inputs it reads
/// (`inputs_floats` long), the audio MLP's per-frame features it writes (`x0`) and the folded
/// noise and seed terms (`gc`). The batch path and the sequence path each own one set.
struct InputBuffers {
    inputs: wgpu::Buffer,
    x0: wgpu::Buffer,
    gc: wgpu::Buffer,
}

impl InputBuffers {
    fn new(
        device: &wgpu::Device,
        a: &Architecture,
        chunks: usize,
        inputs_floats: usize,
        prefix: &str,
    ) -> Self {
        let none = wgpu::BufferUsages::empty();
        let audio_floats = chunks * a.chunk_frames * a.audio_out;
        Self {
            inputs: storage(
                device,
                &format!("{prefix}inputs"),
                inputs_floats,
                wgpu::BufferUsages::COPY_DST,
            ),
            x0: storage(
                device,
                &format!("{prefix}gru1 audio features"),
                audio_floats,
                none,
            ),
            gc: storage(
                device,
                &format!("{prefix}gru1 folded terms"),
                chunks * folded_floats(a),
                none,
            ),
        }
    }
}

/// A storage buffer of `floats` normalised poses that the output kernel writes, and the
/// `MAP_READ` buffer they are copied into to be read back.
fn pose_buffers(
    device: &wgpu::Device,
    floats: usize,
    prefix: &str,
) -> (wgpu::Buffer, wgpu::Buffer) {
    let copy_dst = wgpu::BufferUsages::COPY_DST;
    let poses = storage(
        device,
        &format!("{prefix}poses"),
        floats,
        wgpu::BufferUsages::COPY_SRC | copy_dst,
    );
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(&format!("{prefix}poses readback")),
        size: (floats * 4) as u64,
        usage: wgpu::BufferUsages::MAP_READ | copy_dst,
        mapped_at_creation: false,
    });
    (poses, staging)
}

/// Uploads `words` (four 32-bit words per texel) as a weight texture of `format` (see
/// `layout`).
fn weight_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut words: Vec<u32>,
    format: wgpu::TextureFormat,
) -> Result<wgpu::TextureView, GpuError> {
    let width = layout::WEIGHT_TEXTURE_WIDTH;
    let height = layout::weight_texture_height(words.len());
    let max = device.limits().max_texture_dimension_2d;
    if height > max {
        return Err(GpuError::Unsupported(format!(
            "the weights need a texture {height} texels high, the device allows {max}"
        )));
    }
    words.resize((width * height * 4) as usize, 0);
    let size = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("generator weights"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(&words),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(width * 16),
            rows_per_image: Some(height),
        },
        size,
    );
    Ok(texture.create_view(&Default::default()))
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
        // exactly an f16: half the fetches. The recurrence, which loads its weights once into
        // registers, stays on f32: with packed weights LLVM (lavapipe) redid the unpacking in
        // every step and the kernel ran 2-3x slower.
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

        // `streams`: a kernel that reads the streaming texture (`stream_view`).
        let module = |label: &str, source: &str, streams: bool| {
            let format = if streams {
                weight_format
            } else {
                WeightFormat::F32
            };
            let source = layout::with_weight_format(source, format);
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            })
        };
        let pipeline_for = |label: &str, source: &str, streams: bool| {
            let module = module(label, source, streams);
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let pipeline = |label: &str, source: &str| pipeline_for(label, source, false);
        let streaming = |label: &str, source: &str| pipeline_for(label, source, true);
        // Each subgroup kernel falls back to its portable form where its shape does not fit.
        let device_subgroups = fixed_subgroup_size(device);
        let form = Form::for_subgroups(device_subgroups);
        let project_pipelines = [
            project::Shape::first_layer(a),
            project::Shape::second_layer(a),
        ]
        .map(|shape| streaming("gru_project", &shaders::project(shape, form)));
        let recurrent_pipeline =
            pipeline("gru_recurrent", &shaders::recurrent(h, device_subgroups));
        let output_pipeline =
            streaming("generator_output", &shaders::output(h, a.out_hidden, form));
        let widths = input::Widths::of(a);
        let input_pipeline = streaming("generator_input", &shaders::input(widths, form));
        let subgroup_size = device_subgroups.filter(|&n| recurrent::supports_subgroup_size(h, n));
        let norm_pipeline = pipeline("layer_norm", &shaders::layer_norm(t, h));
        let seed_pipeline = pipeline("gru_seed", shaders::SEED);

        let bind = |pipeline: &wgpu::ComputePipeline, buffers: &[&wgpu::Buffer]| {
            bind_group(device, pipeline, &dims_buffer, &weight_view, buffers)
        };
        let bind_streaming = |pipeline: &wgpu::ComputePipeline, buffers: &[&wgpu::Buffer]| {
            bind_group(device, pipeline, &dims_buffer, &stream_view, buffers)
        };
        // The projection: one invocation per 4 rows x 17 frames of a chunk.
        let rows_groups = (6 * h / project::ROW_BLOCK).div_ceil(project::WORKGROUP) as u32;
        let mut stages = vec![Stage {
            bind_group: bind_streaming(&input_pipeline, &[&inputs, &x0, &layer_buffers[0], &gc]),
            pipeline: input_pipeline,
            x: t.div_ceil(input::FRAMES_PER_GROUP) as u32, // frame blocks
            y_per_chunk: 1,
            y_block: 1,
        }];
        let project_buffers: [&[&wgpu::Buffer]; 2] = [
            &[&layer_buffers[0], &x0, &g, &gc],
            &[&layer_buffers[1], &xn, &g],
        ];
        for ((layer, buffers), project_pipeline) in layer_buffers
            .iter()
            .zip(project_buffers)
            .zip(project_pipelines)
        {
            stages.push(Stage {
                bind_group: bind_streaming(&project_pipeline, buffers),
                pipeline: project_pipeline,
                x: rows_groups,
                y_per_chunk: t.div_ceil(project::FRAME_BLOCK) as u32,
                y_block: 1,
            });
            stages.push(Stage {
                bind_group: bind(&recurrent_pipeline, &[layer, &g, &hid]),
                pipeline: recurrent_pipeline.clone(),
                x: 2, // directions
                y_per_chunk: 1,
                y_block: 1,
            });
            stages.push(Stage {
                bind_group: bind(&norm_pipeline, &[layer, &hid, &xn]),
                pipeline: norm_pipeline.clone(),
                x: 1,
                y_per_chunk: 1,
                y_block: 1,
            });
        }
        stages.push(Stage {
            bind_group: bind_streaming(&output_pipeline, &[&xn, &poses]),
            pipeline: output_pipeline,
            x: t.div_ceil(output::FRAMES_PER_GROUP) as u32, // frame blocks
            y_per_chunk: 1,
            y_block: 1,
        });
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
    async fn read_poses(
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

//! The sequence path: all chunks of a file, chained through their seed poses, on the device.
//!
//! Chunk `k`'s seed poses are chunk `k - 1`'s last `seed_frames` raw outputs, so a file's
//! chunks cannot run as one batch. But only GRU-1's input depends on the seed, and only in
//! its seed columns and first `seed_frames` frames. So per segment of up to
//! [`SEQUENCE_SEGMENT_CHUNKS`] chunks, one submission records:
//!
//! 1. up front, [`SEQUENCE_DISPATCHES_PER_SEGMENT`] dispatches at B = the segment's chunks:
//!    the input MLPs (`input.rs`) and GRU-1's input projection
//!    ([`crate::project`]) with zero seeds, biases included;
//! 2. per chunk, a copy of its GRU-1 projections into the ordinary path's buffer, then
//!    [`SEQUENCE_DISPATCHES_PER_CHUNK`] dispatches: `gru_seed.wgsl` adds the seed-pose term
//!    from the previous chunk's output (still in the poses buffer), then the ordinary path's
//!    dispatches 3 to 8 at B = 1; then a copy of the poses into the segment's output buffer.
//!
//! No CPU round trip between chunks: one submission and one read-back per segment. The
//! result equals the ordinary path chunk by chunk up to float rounding order (the seed term is
//! added after the rest of the dot product instead of within it).
//!
//! The segment's buffers (about 15 MB for the default model) and bind groups are created on
//! the first call of [`GpuGenerator::run_sequence`] and reused afterwards, so a generator that
//! never runs a sequence (the page's live path) does not pay for them.

use gesture_model::{ModelError, SequenceChunk};

use crate::layout::{input_layout, Dims, InputLayout};
use crate::resources::{bind_group, encoder, pose_buffers, record_pass, storage, InputBuffers};
use crate::{GpuError, GpuGenerator};

/// Chunks per submission of [`GpuGenerator::run_sequence`] (96 s of audio at the default hop);
/// longer sequences take several submissions, the seed carried over on the device.
pub const SEQUENCE_SEGMENT_CHUNKS: usize = 64;

/// Dispatches per segment before its chunks (input MLPs and GRU-1 projection, batched).
pub const SEQUENCE_DISPATCHES_PER_SEGMENT: u32 = 2;

/// Dispatches per chunk of a sequence (seed term, then the ordinary dispatches 3 to 8).
pub const SEQUENCE_DISPATCHES_PER_CHUNK: u32 = 7;

/// Index of the ordinary path's first stage that the sequence path runs per chunk (the GRU-1
/// recurrence); the ones before it run batched up front.
const FIRST_PER_CHUNK_STAGE: usize = 2;

/// Buffers and bind groups of the sequence path, for one segment.
pub(crate) struct SequenceResources {
    layout: InputLayout,
    /// `Dims` with `batch` = the segment's chunk count and the input offsets of `layout`.
    dims: wgpu::Buffer,
    inputs: wgpu::Buffer,
    /// GRU-1 input projections of every chunk of the segment (zero seeds).
    g1: wgpu::Buffer,
    /// Every chunk's normalised poses.
    poses: wgpu::Buffer,
    staging: wgpu::Buffer,
    input_bind: wgpu::BindGroup,
    project_bind: wgpu::BindGroup,
    seed_bind: wgpu::BindGroup,
}

impl GpuGenerator {
    /// Creates the sequence path's buffers and bind groups on first use (see the module docs).
    fn ensure_sequence_resources(&mut self) {
        if self.sequence.is_none() {
            let a = self.arch;
            let (t, h, s) = (a.chunk_frames, a.gru_hidden, SEQUENCE_SEGMENT_CHUNKS);
            let device = &self.device;
            let layout = input_layout(&a, s);
            let dims = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("sequence dims"),
                size: size_of::<Dims>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let InputBuffers { inputs, x0, gc } =
                InputBuffers::new(device, &a, s, layout.len, "sequence ");
            let g1 = storage(device, "sequence gru1 projections", s * t * 6 * h, {
                wgpu::BufferUsages::COPY_SRC
            });
            let (poses, staging) = pose_buffers(device, s * t * a.pose_dim, "sequence ");
            let input_bind = bind_group(
                device,
                &self.stages[0].pipeline,
                &dims,
                &self.stream_view,
                &[&inputs, &x0, &self.layer_buffers[0], &gc],
            );
            let project_bind = bind_group(
                device,
                &self.stages[1].pipeline,
                &dims,
                &self.stream_view,
                &[&self.layer_buffers[0], &x0, &g1, &gc],
            );
            let seed_bind = bind_group(
                device,
                &self.seed_pipeline,
                &self.dims_buffer,
                &self.weight_view,
                &[&self.layer_buffers[0], &self.poses, &self.g],
            );
            self.sequence = Some(SequenceResources {
                layout,
                dims,
                inputs,
                g1,
                poses,
                staging,
                input_bind,
                project_bind,
                seed_bind,
            });
        }
    }

    /// Normalised poses (`frames x 36` each) of consecutive chunks of one sequence, chained on
    /// the device: chunk 0 is seeded with `first_seed` (`frames x 36`, zero after the seed
    /// frames; all zero at the start of a file), chunk `k > 0` with chunk `k - 1`'s last
    /// `seed_frames` raw output frames, as [`gesture_model::generator::next_seed`] gives them.
    /// Equal to [`GpuGenerator::run`] chunk by chunk with those seeds, within float rounding.
    /// One submission per [`SEQUENCE_SEGMENT_CHUNKS`] chunks; the first call creates the
    /// path's buffers (see the module docs).
    pub fn run_sequence(
        &mut self,
        first_seed: &[f32],
        chunks: &[SequenceChunk],
    ) -> Result<Vec<Vec<f32>>, GpuError> {
        let a = self.arch;
        let (t, p) = (a.chunk_frames, a.pose_dim);
        check_sequence(&a, first_seed, chunks)?;
        if chunks.is_empty() {
            return Ok(Vec::new());
        }
        // The seed kernel reads the previous chunk's last seed frames from the poses buffer:
        // put the first seed where a previous chunk's output would have it.
        let mut previous = vec![0.0f32; t * p];
        let seed_len = a.seed_frames * p;
        previous[(t - a.seed_frames) * p..].copy_from_slice(&first_seed[..seed_len]);
        self.queue
            .write_buffer(&self.poses, 0, bytemuck::cast_slice(&previous));
        let one = Dims {
            batch: 1,
            ..self.dims
        };
        self.queue
            .write_buffer(&self.dims_buffer, 0, bytemuck::bytes_of(&one));
        let mut out = Vec::with_capacity(chunks.len());
        for segment in chunks.chunks(SEQUENCE_SEGMENT_CHUNKS) {
            out.extend(self.run_segment(segment)?);
        }
        Ok(out)
    }

    fn run_segment(&mut self, segment: &[SequenceChunk]) -> Result<Vec<Vec<f32>>, GpuError> {
        let a = self.arch;
        let (t, h, p) = (a.chunk_frames, a.gru_hidden, a.pose_dim);
        let n = segment.len();
        self.ensure_sequence_resources();
        let res = self.sequence.as_ref().expect("created above");
        let mut data = vec![0.0f32; res.layout.len];
        for (i, chunk) in segment.iter().enumerate() {
            let audio = res.layout.audio + i * t * a.audio_dim;
            data[audio..audio + chunk.audio.len()].copy_from_slice(&chunk.audio);
            let z = res.layout.z + i * a.noise_dim;
            data[z..z + chunk.z.len()].copy_from_slice(&chunk.z);
        }
        self.queue
            .write_buffer(&res.inputs, 0, bytemuck::cast_slice(&data));
        let dims = Dims {
            batch: n as u32,
            in_audio: res.layout.audio as u32,
            in_z: res.layout.z as u32,
            in_seed: res.layout.seed as u32,
            ..self.dims
        };
        self.queue
            .write_buffer(&res.dims, 0, bytemuck::bytes_of(&dims));

        let mut encoder = encoder(&self.device, "generator sequence");
        record_pass(&mut encoder, "sequence inputs", |pass| {
            for (stage, bind) in self.stages[..FIRST_PER_CHUNK_STAGE]
                .iter()
                .zip([&res.input_bind, &res.project_bind])
            {
                stage.record(pass, n as u32, Some(bind));
            }
        });
        let g1_bytes = (t * 6 * h * 4) as u64;
        let pose_bytes = (t * p * 4) as u64;
        for k in 0..n as u64 {
            encoder.copy_buffer_to_buffer(&res.g1, k * g1_bytes, &self.g, 0, g1_bytes);
            record_pass(&mut encoder, "sequence chunk", |pass| {
                pass.set_pipeline(&self.seed_pipeline);
                pass.set_bind_group(0, &res.seed_bind, &[]);
                pass.dispatch_workgroups((6 * h).div_ceil(64) as u32, a.seed_frames as u32, 1);
                for stage in &self.stages[FIRST_PER_CHUNK_STAGE..] {
                    stage.record(pass, 1, None);
                }
            });
            encoder.copy_buffer_to_buffer(&self.poses, 0, &res.poses, k * pose_bytes, pose_bytes);
        }
        let bytes = n as u64 * pose_bytes;
        encoder.copy_buffer_to_buffer(&res.poses, 0, &res.staging, 0, bytes);
        self.queue.submit([encoder.finish()]);
        pollster::block_on(self.read_poses(&res.staging, bytes))
    }
}

/// Lengths and finiteness of a sequence's inputs.
fn check_sequence(
    a: &gesture_model::manifest::Architecture,
    first_seed: &[f32],
    chunks: &[SequenceChunk],
) -> Result<(), GpuError> {
    let check = |what: String, values: &[f32], len: usize| {
        if values.len() != len {
            return Err(ModelError::input(
                what.as_str(),
                format!("has {} values, want {len}", values.len()),
            ));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ModelError::input(
                what.as_str(),
                format!("element {i} is not finite"),
            ));
        }
        Ok(())
    };
    check("first seed".into(), first_seed, a.chunk_frames * a.pose_dim)?;
    for (k, chunk) in chunks.iter().enumerate() {
        check(
            format!("chunk {k} audio"),
            &chunk.audio,
            a.chunk_frames * a.audio_dim,
        )?;
        check(format!("chunk {k} z"), &chunk.z, a.noise_dim)?;
    }
    Ok(())
}

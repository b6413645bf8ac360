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
//!
//! Where things are:
//! - [`GpuGenerator`] (`generator`): construction, the batch path, the [`ChunkGenerator`]
//!   implementation; `sequence`: the chained path of a file's chunks;
//! - `stages`: the batch path's eight dispatches as a table (kernel, buffers, grid), built
//!   into pipelines; `resources`: buffers, the weight texture, bind groups;
//! - [`layout`]: the weights' packing and the uniform structs, whose WGSL is generated from
//!   Rust; [`shaders`]: every kernel's source with the shared prelude;
//! - the kernel generators: [`input`], [`project`], [`recurrent`], [`norm`], [`output`]
//!   (their output for the bundled model is committed under `snapshots/`, and a test keeps it
//!   current).
//!
//! [`ChunkGenerator`]: gesture_model::ChunkGenerator

mod codegen;
mod error;
mod generator;
pub mod input;
pub mod layout;
pub mod norm;
pub mod output;
pub mod project;
pub mod recurrent;
mod resources;
mod sequence;
pub mod shaders;
mod stages;

pub use codegen::Form;
pub use error::GpuError;
pub use generator::GpuGenerator;
pub use sequence::{
    SEQUENCE_DISPATCHES_PER_CHUNK, SEQUENCE_DISPATCHES_PER_SEGMENT, SEQUENCE_SEGMENT_CHUNKS,
};

/// Compute dispatches per batch of chunks (whatever the batch size; `stages::table` lists them).
pub const DISPATCHES_PER_BATCH: u32 = 8;

//! The fast CPU generator: the same model as the reference [`crate::CpuGenerator`], shaped for
//! the CPU and batched over chunks.
//!
//! The reference runs one chunk at a time with scalar dot products over `Vec<Vec<f32>>`; it is
//! the readable ground truth. This one computes the same function (to within float rounding:
//! the tests hold it to 2e-5 of the reference) for the page and the CLI:
//! - every dense layer and every GRU input projection is one matrix product over all frames of
//!   all chunks in the batch, against weights packed once at load ([`pack`]) and walked by a
//!   cache-blocked SIMD microkernel ([`kernels::gemm`]);
//! - GRU-1's input is `[audio, noise, seed]`: the noise columns are projected once per chunk
//!   and the seed columns only for the seed frames (the seed poses are zero after them), so the
//!   per-frame product covers the audio columns alone;
//! - the recurrence is, per time step, one product of the batch's states with the packed
//!   `W_hh` of all three gates, then a fused gate update over contiguous rows;
//! - LayerNorm and the output MLP run over contiguous rows.
//!
//! All buffers are allocated in [`FastGenerator::new`] for `max_batch` chunks; larger requests
//! run in slices of that size. [`FastGenerator::generate_into`] allocates nothing on one
//! thread. Natively a batch of two or more chunks is split over two threads (the chunks are
//! independent); a single chunk, as in live input and a file's chain of chunks, runs on one,
//! or as a split run (each GRU layer's two directions on two generators, see
//! [`FastGenerator::split_layer1`]), which is how the page shares a chunk between two workers.
//! The instruction set is chosen at construction ([`simd::Backend::best`]): AVX2 on
//! x86-64 CPUs that have them, simd128 in wasm builds with that target feature, else portable
//! Rust.

mod kernels;
mod pack;
pub mod simd;

use kernels::{add_assign, gemm, gemm_panels, gru_gates, layer_norm, Epilogue, Lhs};
use pack::{Packed, PANEL};
use simd::{dispatch, Backend, Kernel, Simd};

use crate::error::ModelError;
use crate::generator::{check_parts, next_seed, ChunkGenerator, ChunkInput, SequenceChunk};
use crate::manifest::Architecture;
use crate::weights::{BiGru, GeneratorWeights, LayerNorm};

/// One GRU layer, packed: the input projection of both directions side by side, and each
/// direction's recurrent weights.
#[derive(Debug, Clone)]
struct PackedGru {
    /// `W_hh` and `b_hh` of the forward and reverse directions (`3H` outputs each).
    hh: [Packed; 2],
}

/// The weights in the layout the kernels read.
#[derive(Debug, Clone)]
struct PackedWeights {
    audio1: Packed,
    audio2: Packed,
    noise1: Packed,
    noise2: Packed,
    /// GRU-1's audio columns, both directions, no bias.
    gru1_audio: Packed,
    /// GRU-1's noise columns, both directions, with both `b_ih` (added once per chunk).
    gru1_noise: Packed,
    /// GRU-1's seed-pose columns, both directions, no bias.
    gru1_seed: Packed,
    gru1: PackedGru,
    norm1: LayerNorm,
    /// GRU-2's input projection, both directions, with `b_ih`.
    gru2_ih: Packed,
    gru2: PackedGru,
    norm2: LayerNorm,
    out1: Packed,
    out2: Packed,
}

/// Values per row of the input projections: each direction's `3H` gates, padded to a panel.
fn gate_stride(hidden: usize) -> usize {
    (3 * hidden).div_ceil(PANEL) * PANEL
}

impl PackedWeights {
    fn new(w: &GeneratorWeights) -> Self {
        let a = &w.arch;
        let linear =
            |l: &crate::weights::Linear| Packed::layer(&l.weight, l.out_dim, l.in_dim, &l.bias);
        let h = a.gru_hidden;
        // GRU-1's input columns: audio features, then noise features, then seed poses.
        let (audio_cols, noise_cols, seed_cols) = (
            0..a.audio_out,
            a.audio_out..a.audio_out + a.noise_out,
            a.audio_out + a.noise_out..a.gru_input(),
        );
        let both = |gru: &BiGru, cols: std::ops::Range<usize>, bias: bool| {
            Packed::concat(&[&gru.forward, &gru.reverse].map(|d| {
                Packed::from_rows(
                    &d.w_ih,
                    3 * h,
                    gru.input,
                    cols.clone(),
                    bias.then_some(d.b_ih.as_slice()),
                )
            }))
        };
        let recurrent = |gru: &BiGru| PackedGru {
            hh: [&gru.forward, &gru.reverse].map(|d| Packed::layer(&d.w_hh, 3 * h, h, &d.b_hh)),
        };
        Self {
            audio1: linear(&w.audio1),
            audio2: linear(&w.audio2),
            noise1: linear(&w.noise1),
            noise2: linear(&w.noise2),
            gru1_audio: both(&w.gru1, audio_cols, false),
            gru1_noise: both(&w.gru1, noise_cols, true),
            gru1_seed: both(&w.gru1, seed_cols, false),
            gru1: recurrent(&w.gru1),
            norm1: w.norm1.clone(),
            gru2_ih: both(&w.gru2, 0..h, true),
            gru2: recurrent(&w.gru2),
            norm2: w.norm2.clone(),
            out1: linear(&w.out1),
            out2: linear(&w.out2),
        }
    }
}

/// Every intermediate of one batch, allocated once for `max_batch` chunks (row-major, one row
/// per frame or per chunk).
#[derive(Debug, Clone)]
struct Scratch {
    audio: Vec<f32>,
    z: Vec<f32>,
    /// The seed frames' poses only (`seed_frames` rows per chunk).
    seed: Vec<f32>,
    audio_hidden: Vec<f32>,
    audio_out: Vec<f32>,
    noise_hidden: Vec<f32>,
    noise_out: Vec<f32>,
    /// GRU-1's per-chunk noise term (with `b_ih`), both directions.
    noise_proj: Vec<f32>,
    /// A GRU layer's input projections, both directions: `2 x gate_stride` per frame.
    gates_in: Vec<f32>,
    /// One step's recurrent projections: `gate_stride` per chunk.
    gates_h: Vec<f32>,
    /// One direction's state: `H` per chunk.
    state: Vec<f32>,
    /// A GRU layer's output (directions summed): `H` per frame. In a split run, this
    /// side's direction alone until the other's states arrive.
    hidden: Vec<f32>,
    /// A split run's other direction's states, one chunk (`frames x H`).
    other: Vec<f32>,
    out_hidden: Vec<f32>,
    out: Vec<f32>,
}

impl Scratch {
    fn new(a: &Architecture, chunks: usize) -> Self {
        let rows = chunks * a.chunk_frames;
        let g = gate_stride(a.gru_hidden);
        Self {
            audio: vec![0.0; rows * a.audio_dim],
            z: vec![0.0; chunks * a.noise_dim],
            seed: vec![0.0; chunks * a.seed_frames * a.pose_dim],
            audio_hidden: vec![0.0; rows * a.audio_hidden],
            audio_out: vec![0.0; rows * a.audio_out],
            noise_hidden: vec![0.0; chunks * a.noise_hidden],
            noise_out: vec![0.0; chunks * a.noise_out],
            noise_proj: vec![0.0; chunks * 2 * g],
            gates_in: vec![0.0; rows * 2 * g],
            gates_h: vec![0.0; chunks * g],
            state: vec![0.0; chunks * a.gru_hidden],
            hidden: vec![0.0; rows * a.gru_hidden],
            other: vec![0.0; a.chunk_frames * a.gru_hidden],
            out_hidden: vec![0.0; rows * a.out_hidden],
            out: vec![0.0; rows * a.pose_dim],
        }
    }
}

/// The fast CPU generator (see the module docs).
#[derive(Debug, Clone)]
pub struct FastGenerator {
    arch: Architecture,
    backend: Backend,
    max_batch: usize,
    weights: PackedWeights,
    /// One set of buffers per thread, each for `ceil(max_batch / threads)` chunks.
    scratch: Vec<Scratch>,
    /// How far a split run has come (see [`FastGenerator::split_layer1`]).
    split: SplitStage,
}

/// One of a GRU layer's two directions: in a split run each side runs one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    Forward,
    Reverse,
}

impl Direction {
    fn index(self) -> usize {
        match self {
            Direction::Forward => 0,
            Direction::Reverse => 1,
        }
    }
}

/// The step a split run has done last.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SplitStage {
    Idle,
    Layer1(Direction),
    Layer2(Direction),
}

/// Threads a batch is split over by default: two natively where the machine has them (the
/// chunks of a batch are independent), one in wasm (no threads there).
pub fn default_threads() -> usize {
    if cfg!(target_arch = "wasm32") {
        1
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get().min(2))
    }
}

impl FastGenerator {
    /// Packs `weights` and allocates buffers for batches of up to `max_batch` chunks, on the
    /// fastest backend this machine has, with [`default_threads`].
    pub fn new(weights: &GeneratorWeights, max_batch: usize) -> Result<Self, ModelError> {
        Self::with_backend(weights, max_batch, Backend::best())
    }

    /// As [`FastGenerator::new`], on a given backend (an error when this machine or build
    /// cannot run it).
    pub fn with_backend(
        weights: &GeneratorWeights,
        max_batch: usize,
        backend: Backend,
    ) -> Result<Self, ModelError> {
        Self::with_threads(weights, max_batch, backend, default_threads())
    }

    /// As [`FastGenerator::with_backend`], splitting each batch of two or more chunks over
    /// `threads` threads (scoped, started per call; a single chunk runs on the caller's).
    pub fn with_threads(
        weights: &GeneratorWeights,
        max_batch: usize,
        backend: Backend,
        threads: usize,
    ) -> Result<Self, ModelError> {
        if max_batch == 0 {
            return Err(ModelError::input("max_batch", "must be at least 1"));
        }
        if threads == 0 {
            return Err(ModelError::input("threads", "must be at least 1"));
        }
        if !backend.is_available() {
            return Err(ModelError::input(
                "backend",
                format!(
                    "{} is not available on this machine or build",
                    backend.name()
                ),
            ));
        }
        Ok(Self {
            arch: weights.arch,
            backend,
            max_batch,
            weights: PackedWeights::new(weights),
            scratch: (0..threads.min(max_batch))
                .map(|_| Scratch::new(&weights.arch, max_batch.div_ceil(threads)))
                .collect(),
            split: SplitStage::Idle,
        })
    }

    /// Threads a batch is split over.
    pub fn threads(&self) -> usize {
        self.scratch.len()
    }

    /// The instruction set in use.
    pub fn backend(&self) -> Backend {
        self.backend
    }

    /// Chunks per internal batch.
    pub fn max_batch(&self) -> usize {
        self.max_batch
    }

    /// Values of one chunk's output (`frames x pose_dim`).
    pub fn output_len(&self) -> usize {
        self.arch.chunk_frames * self.arch.pose_dim
    }

    /// Writes the outputs of `inputs` one after the other into `out`
    /// (`inputs.len() x frames x pose_dim`), without allocating (on one thread; starting the
    /// other threads is the only allocation with several). Every input is checked before any
    /// is run.
    pub fn generate_into(
        &mut self,
        inputs: &[ChunkInput],
        out: &mut [f32],
    ) -> Result<(), ModelError> {
        let len = self.output_len();
        if out.len() != inputs.len() * len {
            return Err(ModelError::input(
                "output buffer",
                format!("has {} values, want {}", out.len(), inputs.len() * len),
            ));
        }
        for input in inputs {
            check_parts(&self.arch, &input.audio, &input.z, &input.seed)?;
        }
        for (batch, out) in inputs
            .chunks(self.max_batch)
            .zip(out.chunks_mut(self.max_batch * len))
        {
            // Chunk i runs on thread i / per, in its slot i % per.
            let per = batch.len().div_ceil(self.scratch.len());
            for (i, input) in batch.iter().enumerate() {
                let scratch = &mut self.scratch[i / per];
                stage(
                    &self.arch,
                    scratch,
                    i % per,
                    &input.audio,
                    &input.z,
                    &input.seed,
                );
            }
            self.run(batch.len(), per);
            for (part, scratch) in out.chunks_mut(per * len).zip(&self.scratch) {
                part.copy_from_slice(&scratch.out[..part.len()]);
            }
        }
        Ok(())
    }

    /// Runs `chunks` staged chunks, `per` on each thread's buffers in turn; the poses land in
    /// each `scratch.out`.
    fn run(&mut self, chunks: usize, per: usize) {
        let (a, w, backend) = (&self.arch, &self.weights, self.backend);
        let forward = move |s: &mut Scratch, chunks: usize| {
            dispatch(
                backend,
                Forward {
                    a,
                    w,
                    s,
                    chunks,
                    phase: Phase::Whole,
                },
            );
        };
        let mut parts = self
            .scratch
            .iter_mut()
            .enumerate()
            .map(|(t, s)| (s, chunks.saturating_sub(t * per).min(per)))
            .filter(|(_, n)| *n > 0);
        let Some((first, first_n)) = parts.next() else {
            return;
        };
        if first_n == chunks {
            // All on this thread: no scope (it allocates its bookkeeping).
            forward(first, first_n);
            return;
        }
        std::thread::scope(|scope| {
            for (s, n) in parts {
                scope.spawn(move || forward(s, n));
            }
            forward(first, first_n);
        });
    }
}

/// A split run: one chunk with its GRU layers' two directions on two threads or workers, each
/// with a generator of its own, for the B = 1 runs of live input and a file's chain of chunks
/// where a batch has nothing else to split. Each side calls, in turn:
/// 1. [`FastGenerator::split_layer1`] with the chunk and its direction: the input MLPs and its
///    direction of GRU-1. The states it returns go to the other side;
/// 2. [`FastGenerator::split_layer2`] with the other side's GRU-1 states: GRU-1's sum and
///    LayerNorm, then its direction of GRU-2. The reverse side sends these states on;
/// 3. the forward side only: [`FastGenerator::split_output`] with the reverse GRU-2 states:
///    GRU-2's sum and LayerNorm and the output MLP, the poses out.
///
/// The poses have the same bits as [`FastGenerator::generate_into`]'s: each side does the same
/// operations on the same values, and each sum of the two directions is one f32 addition,
/// which commutes. None of the three allocates.
impl FastGenerator {
    /// Step 1 of a split run (see above): returns this direction's GRU-1 states
    /// (`frames x H`, row-major).
    pub fn split_layer1(
        &mut self,
        input: &ChunkInput,
        direction: Direction,
    ) -> Result<&[f32], ModelError> {
        check_parts(&self.arch, &input.audio, &input.z, &input.seed)?;
        stage(
            &self.arch,
            &mut self.scratch[0],
            0,
            &input.audio,
            &input.z,
            &input.seed,
        );
        self.split = SplitStage::Layer1(direction);
        Ok(self.run_phase(Phase::Layer1(direction)))
    }

    /// Step 2 of a split run: takes the other direction's GRU-1 states, returns this
    /// direction's GRU-2 states.
    pub fn split_layer2(&mut self, other: &[f32]) -> Result<&[f32], ModelError> {
        let SplitStage::Layer1(direction) = self.split else {
            return Err(ModelError::input(
                "split run",
                "split_layer2 needs split_layer1 first",
            ));
        };
        self.take_other(other)?;
        self.split = SplitStage::Layer2(direction);
        Ok(self.run_phase(Phase::Layer2(direction)))
    }

    /// Step 3 of a split run, on the forward side: takes the reverse GRU-2 states and writes
    /// the chunk's poses into `out` ([`FastGenerator::output_len`] values).
    pub fn split_output(&mut self, other: &[f32], out: &mut [f32]) -> Result<(), ModelError> {
        if self.split != SplitStage::Layer2(Direction::Forward) {
            return Err(ModelError::input(
                "split run",
                "split_output runs on the forward side after its split_layer2",
            ));
        }
        let len = self.output_len();
        if out.len() != len {
            return Err(ModelError::input(
                "output buffer",
                format!("has {} values, want {len}", out.len()),
            ));
        }
        self.take_other(other)?;
        self.split = SplitStage::Idle;
        self.run_phase(Phase::Output);
        out.copy_from_slice(&self.scratch[0].out[..len]);
        Ok(())
    }

    /// Values of one direction's states over a chunk (`frames x H`).
    pub fn split_states_len(&self) -> usize {
        self.arch.chunk_frames * self.arch.gru_hidden
    }

    fn take_other(&mut self, other: &[f32]) -> Result<(), ModelError> {
        let want = self.split_states_len();
        if other.len() != want {
            self.split = SplitStage::Idle;
            return Err(ModelError::input(
                "the other direction's states",
                format!("have {} values, want {want}", other.len()),
            ));
        }
        self.scratch[0].other.copy_from_slice(other);
        Ok(())
    }

    /// Runs one phase of a split run on the first buffers; returns this side's states.
    fn run_phase(&mut self, phase: Phase) -> &[f32] {
        let s = &mut self.scratch[0];
        dispatch(
            self.backend,
            Forward {
                a: &self.arch,
                w: &self.weights,
                s,
                chunks: 1,
                phase,
            },
        );
        &self.scratch[0].hidden[..self.arch.chunk_frames * self.arch.gru_hidden]
    }
}

/// Both sides of a split run of `input`, one after the other on this thread, as two workers
/// would run them (for checks that split runs give the whole run's bits): `forward` and
/// `reverse` are the two sides' generators, `states` two buffers of
/// [`FastGenerator::split_states_len`] values for the states they swap, `out` the poses.
/// Allocates nothing.
pub fn split_in_turn(
    forward: &mut FastGenerator,
    reverse: &mut FastGenerator,
    input: &ChunkInput,
    states: [&mut [f32]; 2],
    out: &mut [f32],
) -> Result<(), ModelError> {
    let [fwd, rev] = states;
    fwd.copy_from_slice(forward.split_layer1(input, Direction::Forward)?);
    rev.copy_from_slice(reverse.split_layer1(input, Direction::Reverse)?);
    // Each side takes the other's GRU-1 states.
    let rev2 = reverse.split_layer2(fwd)?;
    forward.split_layer2(rev)?;
    rev.copy_from_slice(rev2);
    forward.split_output(rev, out)
}

/// Copies one chunk's (checked) inputs into slot `slot` of `s`.
fn stage(a: &Architecture, s: &mut Scratch, slot: usize, audio: &[f32], z: &[f32], seed: &[f32]) {
    s.audio[slot * audio.len()..(slot + 1) * audio.len()].copy_from_slice(audio);
    s.z[slot * z.len()..(slot + 1) * z.len()].copy_from_slice(z);
    let seeded = a.seed_frames * a.pose_dim;
    s.seed[slot * seeded..(slot + 1) * seeded].copy_from_slice(&seed[..seeded]);
}

impl ChunkGenerator for FastGenerator {
    fn generate(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, ModelError> {
        let len = self.output_len();
        let mut flat = vec![0.0; inputs.len() * len];
        self.generate_into(inputs, &mut flat)?;
        Ok(flat.chunks_exact(len).map(<[f32]>::to_vec).collect())
    }

    /// Chunk by chunk (each seed is the previous output), staging straight from `chunks`.
    fn generate_sequence(
        &mut self,
        first_seed: &[f32],
        chunks: &[SequenceChunk],
        seed_frames: usize,
    ) -> Result<Vec<Vec<f32>>, ModelError> {
        for chunk in chunks {
            check_parts(&self.arch, &chunk.audio, &chunk.z, first_seed)?;
        }
        let mut seed = first_seed.to_vec();
        let mut outputs = Vec::with_capacity(chunks.len());
        let len = self.output_len();
        for chunk in chunks {
            stage(
                &self.arch,
                &mut self.scratch[0],
                0,
                &chunk.audio,
                &chunk.z,
                &seed,
            );
            self.run(1, 1);
            let out = self.scratch[0].out[..len].to_vec();
            next_seed(&out, &mut seed, seed_frames);
            outputs.push(out);
        }
        Ok(outputs)
    }
}

/// What one [`Forward`] run computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// The whole model, both directions of each GRU layer.
    Whole,
    /// A split run's step 1: the input MLPs and one direction of GRU-1.
    Layer1(Direction),
    /// Step 2: GRU-1's sum (this side's states and `other`) and LayerNorm, then one direction
    /// of GRU-2.
    Layer2(Direction),
    /// Step 3: GRU-2's sum and LayerNorm, then the output MLP.
    Output,
}

/// One batch through the model (or one phase of a split run), generic over the backend.
struct Forward<'a> {
    a: &'a Architecture,
    w: &'a PackedWeights,
    s: &'a mut Scratch,
    chunks: usize,
    phase: Phase,
}

impl Kernel for Forward<'_> {
    type Output = ();

    #[inline(always)]
    fn run<S: Simd>(self, simd: S) {
        let Forward {
            a,
            w,
            s,
            chunks,
            phase,
        } = self;
        let rows = chunks * a.chunk_frames;
        let h = a.gru_hidden;
        let both = 0..2;
        match phase {
            Phase::Whole => {
                gru1_input(simd, a, w, s, chunks, both.clone());
                recurrence(simd, a, &w.gru1, s, chunks, both.clone());
                norm_chunks(
                    simd,
                    &w.norm1,
                    &mut s.hidden[..rows * h],
                    a.chunk_frames * h,
                );
                gru2_input(simd, a, w, s, chunks, both.clone());
                recurrence(simd, a, &w.gru2, s, chunks, both);
                norm_chunks(
                    simd,
                    &w.norm2,
                    &mut s.hidden[..rows * h],
                    a.chunk_frames * h,
                );
                output(simd, a, w, s, chunks);
            }
            Phase::Layer1(d) => {
                let dir = d.index()..d.index() + 1;
                gru1_input(simd, a, w, s, 1, dir.clone());
                recurrence(simd, a, &w.gru1, s, 1, dir);
            }
            Phase::Layer2(d) => {
                let dir = d.index()..d.index() + 1;
                add_other(simd, s, &w.norm1, rows * h);
                gru2_input(simd, a, w, s, 1, dir.clone());
                recurrence(simd, a, &w.gru2, s, 1, dir);
            }
            Phase::Output => {
                add_other(simd, s, &w.norm2, rows * h);
                output(simd, a, w, s, 1);
            }
        }
    }
}

/// A split run's sum of the two directions' states of one chunk, then that layer's LayerNorm.
#[inline(always)]
fn add_other<S: Simd>(simd: S, s: &mut Scratch, norm: &LayerNorm, len: usize) {
    add_assign(simd, &mut s.hidden[..len], &s.other[..len]);
    layer_norm(simd, &mut s.hidden[..len], &norm.gamma, &norm.beta);
}

/// The panels of directions `dirs` in a GRU input projection packed for both directions.
fn direction_panels(a: &Architecture, dirs: &std::ops::Range<usize>) -> std::ops::Range<usize> {
    let per = gate_stride(a.gru_hidden) / PANEL;
    dirs.start * per..dirs.end * per
}

/// The input MLPs, then GRU-1's input projection for directions `dirs` into `s.gates_in`: the
/// per-chunk noise term and bias, the audio columns over all frames, the seed columns over the
/// seed frames.
#[inline(always)]
fn gru1_input<S: Simd>(
    simd: S,
    a: &Architecture,
    w: &PackedWeights,
    s: &mut Scratch,
    chunks: usize,
    dirs: std::ops::Range<usize>,
) {
    let frames = a.chunk_frames;
    let rows = chunks * frames;
    let g = gate_stride(a.gru_hidden);
    let panels = direction_panels(a, &dirs);
    gemm(
        simd,
        Lhs::new(&s.audio, a.audio_dim, rows),
        &w.audio1,
        &mut s.audio_hidden,
        a.audio_hidden,
        Epilogue::BiasLeaky,
    );
    gemm(
        simd,
        Lhs::new(&s.audio_hidden, a.audio_hidden, rows),
        &w.audio2,
        &mut s.audio_out,
        a.audio_out,
        Epilogue::BiasLeaky,
    );
    gemm(
        simd,
        Lhs::new(&s.z, a.noise_dim, chunks),
        &w.noise1,
        &mut s.noise_hidden,
        a.noise_hidden,
        Epilogue::BiasLeaky,
    );
    gemm(
        simd,
        Lhs::new(&s.noise_hidden, a.noise_hidden, chunks),
        &w.noise2,
        &mut s.noise_out,
        a.noise_out,
        Epilogue::BiasLeaky,
    );
    gemm_panels(
        simd,
        Lhs::new(&s.noise_out, a.noise_out, chunks),
        &w.gru1_noise,
        panels.clone(),
        &mut s.noise_proj,
        2 * g,
        Epilogue::Bias,
    );
    let cols = dirs.start * g..dirs.end * g;
    for c in 0..chunks {
        let term = &s.noise_proj[c * 2 * g..(c + 1) * 2 * g];
        for row in s.gates_in[c * frames * 2 * g..(c + 1) * frames * 2 * g].chunks_exact_mut(2 * g)
        {
            row[cols.clone()].copy_from_slice(&term[cols.clone()]);
        }
    }
    gemm_panels(
        simd,
        Lhs::new(&s.audio_out, a.audio_out, rows),
        &w.gru1_audio,
        panels.clone(),
        &mut s.gates_in,
        2 * g,
        Epilogue::Accumulate,
    );
    let seeded = a.seed_frames * a.pose_dim;
    for c in 0..chunks {
        gemm_panels(
            simd,
            Lhs::new(&s.seed[c * seeded..], a.pose_dim, a.seed_frames),
            &w.gru1_seed,
            panels.clone(),
            &mut s.gates_in[c * frames * 2 * g..],
            2 * g,
            Epilogue::Accumulate,
        );
    }
}

/// GRU-2's input projection (with `b_ih`) of the normalised GRU-1 output, directions `dirs`.
#[inline(always)]
fn gru2_input<S: Simd>(
    simd: S,
    a: &Architecture,
    w: &PackedWeights,
    s: &mut Scratch,
    chunks: usize,
    dirs: std::ops::Range<usize>,
) {
    let g = gate_stride(a.gru_hidden);
    gemm_panels(
        simd,
        Lhs::new(&s.hidden, a.gru_hidden, chunks * a.chunk_frames),
        &w.gru2_ih,
        direction_panels(a, &dirs),
        &mut s.gates_in,
        2 * g,
        Epilogue::Bias,
    );
}

/// The output MLP over the normalised GRU-2 output, into `s.out`.
#[inline(always)]
fn output<S: Simd>(simd: S, a: &Architecture, w: &PackedWeights, s: &mut Scratch, chunks: usize) {
    let rows = chunks * a.chunk_frames;
    gemm(
        simd,
        Lhs::new(&s.hidden, a.gru_hidden, rows),
        &w.out1,
        &mut s.out_hidden,
        a.out_hidden,
        Epilogue::BiasLeaky,
    );
    gemm(
        simd,
        Lhs::new(&s.out_hidden, a.out_hidden, rows),
        &w.out2,
        &mut s.out,
        a.pose_dim,
        Epilogue::Bias,
    );
}

/// LayerNorm over each chunk's `(frames, hidden)` block of `hidden`, `block` values each.
#[inline(always)]
fn norm_chunks<S: Simd>(simd: S, norm: &LayerNorm, hidden: &mut [f32], block: usize) {
    for chunk in hidden.chunks_exact_mut(block) {
        layer_norm(simd, chunk, &norm.gamma, &norm.beta);
    }
}

/// Directions `dirs` of one GRU layer over `s.gates_in`, summed into `s.hidden` (the first
/// one copied, the second added).
#[inline(always)]
fn recurrence<S: Simd>(
    simd: S,
    a: &Architecture,
    gru: &PackedGru,
    s: &mut Scratch,
    chunks: usize,
    dirs: std::ops::Range<usize>,
) {
    let (frames, h, g) = (a.chunk_frames, a.gru_hidden, gate_stride(a.gru_hidden));
    let first = dirs.start;
    for dir in dirs {
        let hh = &gru.hh[dir];
        s.state[..chunks * h].fill(0.0);
        for step in 0..frames {
            let t = if dir == 0 { step } else { frames - 1 - step };
            gemm(
                simd,
                Lhs::new(&s.state, h, chunks),
                hh,
                &mut s.gates_h,
                g,
                Epilogue::Bias,
            );
            for c in 0..chunks {
                let row = c * frames + t;
                let gi = &s.gates_in[row * 2 * g + dir * g..][..3 * h];
                let state = &mut s.state[c * h..(c + 1) * h];
                gru_gates(simd, gi, &s.gates_h[c * g..][..3 * h], state);
                let out = &mut s.hidden[row * h..(row + 1) * h];
                if dir == first {
                    out.copy_from_slice(state);
                } else {
                    add_assign(simd, out, state);
                }
            }
        }
    }
}

// prelude: generator_common.wgsl
// Generator, sequence path (GpuGenerator::run_sequence), first dispatch of every chunk: adds
// the seed-pose term of GRU-1's input projection,
//   g[t, row] += W_ih[row, seed columns] . pose_prev[frames - seed_frames + t],  t < seed_frames,
// where pose_prev is the previous chunk's raw output, still in the `poses` buffer.
//
// Why: in a file the chunks are chained (chunk k's seed poses are chunk k-1's last generated
// frames), but GRU-1's input is [audio MLP, noise MLP, seed pose] and the seed part is zero
// after the first seed_frames frames. So the input MLPs and the input projection of all of a
// file's chunks run up front as one large batch with zero seeds (the input-MLP kernel and
// the projection kernel at B = the number of chunks: the biases are in there once), and only this
// small term (seed_frames x 6H rows of pose_dim multiply-adds, about 1% of the projection)
// stays on the sequential path, reading the seed where the previous chunk wrote it: no CPU
// round trip between chunks. One invocation per (row, seed frame); each workgroup of 64 rows
// first copies its seed frame's pose into workgroup memory (one barrier), then every
// invocation reads it at constant addresses, the loop over its quads written out up to
// MAX_POSE_QUADS and quads past the pose weighted 0; rows past the end compute on the last row
// and store nothing. Why: on lavapipe a load from storage or workgroup memory inside a loop or
// a branch, or at a per-invocation address, is a loop over the SIMD lanes; with each
// invocation loading the pose itself in a loop this kernel cost more than a GRU projection.
// On real GPUs it is a few thousand invocations reading a broadcast vector.

@group(0) @binding(2) var<uniform> layer: Layer;
@group(0) @binding(3) var<storage, read> poses: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> g: array<f32>;

// Quads of a pose at most (gesture_gpu::layout::MAX_POSE_DIM / 4, which a test checks).
const MAX_POSE_QUADS: u32 = 9u;

var<workgroup> seed: array<vec4<f32>, MAX_POSE_QUADS>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(local_invocation_id) lid: vec3<u32>) {
    let rows = 6u * dims.hidden;
    // The dispatch has one workgroup row per seed frame.
    let t = gid.y;
    let pose_quads = dims.pose_dim / 4u;
    if (lid.x < pose_quads) {
        seed[lid.x] = poses[(dims.frames - dims.seed_frames + t) * pose_quads + lid.x];
    }
    workgroupBarrier();
    let row = min(gid.x, rows - 1u);
    // The seed columns follow the audio and noise features in each W_ih row (quad-aligned).
    let w0 = layer.w_ih / 4u + row * layer.w_ih_row_quads + (dims.audio_out + dims.noise_out) / 4u;
    let zero = vec4<f32>(0.0);
    var acc = select(zero, wq(w0), 0u < pose_quads) * seed[0];
    acc = acc + select(zero, wq(w0 + 1u), 1u < pose_quads) * seed[1];
    acc = acc + select(zero, wq(w0 + 2u), 2u < pose_quads) * seed[2];
    acc = acc + select(zero, wq(w0 + 3u), 3u < pose_quads) * seed[3];
    acc = acc + select(zero, wq(w0 + 4u), 4u < pose_quads) * seed[4];
    acc = acc + select(zero, wq(w0 + 5u), 5u < pose_quads) * seed[5];
    acc = acc + select(zero, wq(w0 + 6u), 6u < pose_quads) * seed[6];
    acc = acc + select(zero, wq(w0 + 7u), 7u < pose_quads) * seed[7];
    acc = acc + select(zero, wq(w0 + 8u), 8u < pose_quads) * seed[8];
    if (gid.x < rows && t < dims.seed_frames) {
        let o = t * rows + row;
        g[o] = g[o] + dot(acc, vec4<f32>(1.0));
    }
}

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
// round trip between chunks. One invocation per (row, seed frame), no shared memory, no
// barriers; on software rasterisers it is one cheap dispatch, on real GPUs a few thousand
// invocations.

@group(0) @binding(2) var<uniform> layer: Layer;
@group(0) @binding(3) var<storage, read> poses: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> g: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let rows = 6u * dims.hidden;
    let row = gid.x;
    let t = gid.y;
    if (row >= rows || t >= dims.seed_frames) {
        return;
    }
    let pose_quads = dims.pose_dim / 4u;
    // The seed columns follow the audio and noise features in each W_ih row (quad-aligned).
    let w0 = layer.w_ih / 4u + row * layer.w_ih_row_quads + (dims.audio_out + dims.noise_out) / 4u;
    let p0 = (dims.frames - dims.seed_frames + t) * pose_quads;
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < pose_quads; k = k + 1u) {
        acc = acc + wq(w0 + k) * poses[p0 + k];
    }
    let o = t * rows + row;
    g[o] = g[o] + dot(acc, vec4<f32>(1.0));
}

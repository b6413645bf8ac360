// prelude: generator_common.wgsl
// Generator, dispatches 2 and 5 of 8: GRU input projections of all frames at once,
// g[frame, row] = W_ih[row] . x[frame] + b_ih[row] for both directions (rows 0..6H: forward r,
// z, n, then reverse r, z, n; PyTorch's weight_ih_l0 and weight_ih_l0_reverse stacked).
//
// No shared memory, no barriers (see generator_input.wgsl for the design). Layer widths and
// weight offsets come from `layer`.

@group(0) @binding(2) var<uniform> layer: Layer;
@group(0) @binding(3) var<storage, read> x: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> g: array<f32>;

// Register blocking: each invocation computes a 4-row x 8-frame block, so every weight texel
// it loads feeds eight dot products and every input vec4 four. On lavapipe every load whose
// address is not a compile-time constant is a per-lane gather and costs far more than the
// arithmetic, so the loads per multiply-add set the time: 12 loads per 128 of them here
// (4 x 4 blocks took 8 per 64, about 1.4x the time). The 8 accumulators are named, not an
// array, because an indexed private array is itself a per-lane gather there. On real GPUs
// the block still leaves hundreds of invocations per chunk and thousands per batch.
const FRAME_BLOCK: u32 = 8u;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let rows = 6u * dims.hidden;
    let frames = dims.batch * dims.frames;
    let row0 = gid.x * 4u;
    let frame0 = gid.y * FRAME_BLOCK;
    if (row0 >= rows || frame0 >= frames) {
        return;
    }
    let quads = layer.in_width / 4u;
    let w_base = layer.w_ih / 4u + row0 * quads;
    // Frames past the end read the last frame and are not stored.
    let last = frames - 1u;
    let x0 = min(frame0, last) * quads;
    let x1 = min(frame0 + 1u, last) * quads;
    let x2 = min(frame0 + 2u, last) * quads;
    let x3 = min(frame0 + 3u, last) * quads;
    let x4 = min(frame0 + 4u, last) * quads;
    let x5 = min(frame0 + 5u, last) * quads;
    let x6 = min(frame0 + 6u, last) * quads;
    let x7 = min(frame0 + 7u, last) * quads;
    var acc0 = vec4<f32>(0.0); // frame0, rows row0..row0+3
    var acc1 = vec4<f32>(0.0);
    var acc2 = vec4<f32>(0.0);
    var acc3 = vec4<f32>(0.0);
    var acc4 = vec4<f32>(0.0);
    var acc5 = vec4<f32>(0.0);
    var acc6 = vec4<f32>(0.0);
    var acc7 = vec4<f32>(0.0);
    for (var k = 0u; k < quads; k = k + 1u) {
        let wm = mat4x4<f32>(
            wq(w_base + k),
            wq(w_base + quads + k),
            wq(w_base + 2u * quads + k),
            wq(w_base + 3u * quads + k),
        );
        // transpose(wm) * x = the four rows' dot products with x.
        acc0 = acc0 + x[x0 + k] * wm;
        acc1 = acc1 + x[x1 + k] * wm;
        acc2 = acc2 + x[x2 + k] * wm;
        acc3 = acc3 + x[x3 + k] * wm;
        acc4 = acc4 + x[x4 + k] * wm;
        acc5 = acc5 + x[x5 + k] * wm;
        acc6 = acc6 + x[x6 + k] * wm;
        acc7 = acc7 + x[x7 + k] * wm;
    }
    let bias = vec4<f32>(
        w(layer.b_ih + row0),
        w(layer.b_ih + row0 + 1u),
        w(layer.b_ih + row0 + 2u),
        w(layer.b_ih + row0 + 3u),
    );
    store(frame0, frames, rows, row0, acc0 + bias);
    store(frame0 + 1u, frames, rows, row0, acc1 + bias);
    store(frame0 + 2u, frames, rows, row0, acc2 + bias);
    store(frame0 + 3u, frames, rows, row0, acc3 + bias);
    store(frame0 + 4u, frames, rows, row0, acc4 + bias);
    store(frame0 + 5u, frames, rows, row0, acc5 + bias);
    store(frame0 + 6u, frames, rows, row0, acc6 + bias);
    store(frame0 + 7u, frames, rows, row0, acc7 + bias);
}

// Rows row0..row0+3 of `frame`, unless the frame is past the end.
fn store(frame: u32, frames: u32, rows: u32, row0: u32, v: vec4<f32>) {
    if (frame < frames) {
        let o = frame * rows + row0;
        g[o] = v.x;
        g[o + 1u] = v.y;
        g[o + 2u] = v.z;
        g[o + 3u] = v.w;
    }
}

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

// Register blocking: each invocation computes an 8-row x 8-frame block, so every weight texel
// it loads feeds eight dot products and every input vec4 eight. On lavapipe every load whose
// address is not a compile-time constant is a per-lane gather and costs far more than the
// arithmetic, so the loads per multiply-add set the time: 16 loads per 256 of them here
// (4 x 4 blocks took 8 per 64). The 16 accumulators are named, not an array, because an
// indexed private array is itself a per-lane gather there (spilled named values are plain
// vector loads). On real GPUs the block still leaves a hundred invocations per chunk and
// thousands per batch.
const ROW_BLOCK: u32 = 8u;
const FRAME_BLOCK: u32 = 8u;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let rows = 6u * dims.hidden;
    let frames = dims.batch * dims.frames;
    let row0 = gid.x * ROW_BLOCK;
    let frame0 = gid.y * FRAME_BLOCK;
    if (row0 >= rows || frame0 >= frames) {
        return;
    }
    let quads = layer.in_width / 4u;
    let w_lo = layer.w_ih / 4u + row0 * quads; // rows row0 .. row0 + 3
    let w_hi = w_lo + 4u * quads; // rows row0 + 4 .. row0 + 7
    // Frames past the end read the last frame and are not stored.
    let last = frames - 1u;
    let x0 = min(frame0 + 0u, last) * quads;
    let x1 = min(frame0 + 1u, last) * quads;
    let x2 = min(frame0 + 2u, last) * quads;
    let x3 = min(frame0 + 3u, last) * quads;
    let x4 = min(frame0 + 4u, last) * quads;
    let x5 = min(frame0 + 5u, last) * quads;
    let x6 = min(frame0 + 6u, last) * quads;
    let x7 = min(frame0 + 7u, last) * quads;
    var lo0 = vec4<f32>(0.0); // frame0 + 0, rows row0 .. row0 + 3
    var hi0 = vec4<f32>(0.0);
    var lo1 = vec4<f32>(0.0);
    var hi1 = vec4<f32>(0.0);
    var lo2 = vec4<f32>(0.0);
    var hi2 = vec4<f32>(0.0);
    var lo3 = vec4<f32>(0.0);
    var hi3 = vec4<f32>(0.0);
    var lo4 = vec4<f32>(0.0);
    var hi4 = vec4<f32>(0.0);
    var lo5 = vec4<f32>(0.0);
    var hi5 = vec4<f32>(0.0);
    var lo6 = vec4<f32>(0.0);
    var hi6 = vec4<f32>(0.0);
    var lo7 = vec4<f32>(0.0);
    var hi7 = vec4<f32>(0.0);
    for (var k = 0u; k < quads; k = k + 1u) {
        let wm_lo = mat4x4<f32>(
            wq(w_lo + k),
            wq(w_lo + quads + k),
            wq(w_lo + 2u * quads + k),
            wq(w_lo + 3u * quads + k),
        );
        let wm_hi = mat4x4<f32>(
            wq(w_hi + k),
            wq(w_hi + quads + k),
            wq(w_hi + 2u * quads + k),
            wq(w_hi + 3u * quads + k),
        );
        // x * wm = transpose(wm) * x: the four rows' dot products with x.
        let v0 = x[x0 + k];
        lo0 = lo0 + v0 * wm_lo;
        hi0 = hi0 + v0 * wm_hi;
        let v1 = x[x1 + k];
        lo1 = lo1 + v1 * wm_lo;
        hi1 = hi1 + v1 * wm_hi;
        let v2 = x[x2 + k];
        lo2 = lo2 + v2 * wm_lo;
        hi2 = hi2 + v2 * wm_hi;
        let v3 = x[x3 + k];
        lo3 = lo3 + v3 * wm_lo;
        hi3 = hi3 + v3 * wm_hi;
        let v4 = x[x4 + k];
        lo4 = lo4 + v4 * wm_lo;
        hi4 = hi4 + v4 * wm_hi;
        let v5 = x[x5 + k];
        lo5 = lo5 + v5 * wm_lo;
        hi5 = hi5 + v5 * wm_hi;
        let v6 = x[x6 + k];
        lo6 = lo6 + v6 * wm_lo;
        hi6 = hi6 + v6 * wm_hi;
        let v7 = x[x7 + k];
        lo7 = lo7 + v7 * wm_lo;
        hi7 = hi7 + v7 * wm_hi;
    }
    let b_lo = vec4<f32>(
        w(layer.b_ih + row0),
        w(layer.b_ih + row0 + 1u),
        w(layer.b_ih + row0 + 2u),
        w(layer.b_ih + row0 + 3u),
    );
    let b_hi = vec4<f32>(
        w(layer.b_ih + row0 + 4u),
        w(layer.b_ih + row0 + 5u),
        w(layer.b_ih + row0 + 6u),
        w(layer.b_ih + row0 + 7u),
    );
    store(frame0 + 0u, frames, rows, row0, lo0 + b_lo, hi0 + b_hi);
    store(frame0 + 1u, frames, rows, row0, lo1 + b_lo, hi1 + b_hi);
    store(frame0 + 2u, frames, rows, row0, lo2 + b_lo, hi2 + b_hi);
    store(frame0 + 3u, frames, rows, row0, lo3 + b_lo, hi3 + b_hi);
    store(frame0 + 4u, frames, rows, row0, lo4 + b_lo, hi4 + b_hi);
    store(frame0 + 5u, frames, rows, row0, lo5 + b_lo, hi5 + b_hi);
    store(frame0 + 6u, frames, rows, row0, lo6 + b_lo, hi6 + b_hi);
    store(frame0 + 7u, frames, rows, row0, lo7 + b_lo, hi7 + b_hi);
}

// Rows row0 .. row0 + 7 of `frame`, unless the frame is past the end.
fn store(frame: u32, frames: u32, rows: u32, row0: u32, lo: vec4<f32>, hi: vec4<f32>) {
    if (frame < frames) {
        let o = frame * rows + row0;
        g[o] = lo.x;
        g[o + 1u] = lo.y;
        g[o + 2u] = lo.z;
        g[o + 3u] = lo.w;
        g[o + 4u] = hi.x;
        g[o + 5u] = hi.y;
        g[o + 6u] = hi.z;
        g[o + 7u] = hi.w;
    }
}

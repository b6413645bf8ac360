// Generator, dispatches 2 and 5 of 8: GRU input projections of all frames at once,
// g[frame, row] = W_ih[row] . x[frame] + b_ih[row] for both directions (rows 0..6H: forward r,
// z, n, then reverse r, z, n; PyTorch's weight_ih_l0 and weight_ih_l0_reverse stacked).
//
// One invocation per (row, frame) with vec4 loads and no shared memory (see
// generator_input.wgsl for the design). Layer widths and weight offsets come from `layer`.

struct Dims {
    batch: u32,
    frames: u32,
    audio_dim: u32,
    noise_dim: u32,
    audio_hidden: u32,
    audio_out: u32,
    noise_hidden: u32,
    noise_out: u32,
    pose_dim: u32,
    gru_in: u32,
    hidden: u32,
    out_hidden: u32,
    a1_w: u32,
    a1_b: u32,
    a2_w: u32,
    a2_b: u32,
    n1_w: u32,
    n1_b: u32,
    n2_w: u32,
    n2_b: u32,
    o1_w: u32,
    o1_b: u32,
    o2_w: u32,
    o2_b: u32,
    in_audio: u32,
    in_z: u32,
    in_seed: u32,
    _pad0: u32,
}

struct Layer {
    in_width: u32,
    w_ih: u32,
    b_ih: u32,
    w_hh: u32,
    b_hh: u32,
    gamma: u32,
    beta: u32,
    _pad0: u32,
}

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> weights: array<vec4<f32>>;
@group(0) @binding(2) var<uniform> layer: Layer;
@group(0) @binding(3) var<storage, read> x: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> g: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let row = gid.x;
    let frame = gid.y;
    let rows = 6u * dims.hidden;
    if (row >= rows || frame >= dims.batch * dims.frames) {
        return;
    }
    let quads = layer.in_width / 4u;
    let w_base = layer.w_ih / 4u + row * quads;
    let x_base = frame * quads;
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < quads; k = k + 1u) {
        acc = acc + weights[w_base + k] * x[x_base + k];
    }
    let b = weights[(layer.b_ih + row) >> 2u][(layer.b_ih + row) & 3u];
    g[frame * rows + row] = acc.x + acc.y + acc.z + acc.w + b;
}

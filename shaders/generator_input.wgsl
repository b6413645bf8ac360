// Generator, dispatch 1 of 8: the GRU-1 input frames x0 = [audio MLP, noise MLP, seed pose].
//
// Design of the whole generator (DESIGN.md 5; see crates/gesture-gpu/src/lib.rs): 8 dispatches
// per batch of chunks, each kernel one thread per output value or row with vec4 loads, because
// on software rasterisers (lavapipe, SwiftShader) a dispatch costs ~100 us and a
// workgroupBarrier far more than the arithmetic around it, while real GPUs still get hundreds
// of rows per dispatch. Only the GRU recurrence (one workgroup per chunk and direction) and the
// LayerNorm reduction use barriers, where the data dependence leaves no other choice.
//
// All weights live in one storage buffer of vec4 (every tensor starts on a 4-float boundary);
// offsets, in floats, come in the uniform. Here each invocation computes one element of x0 and
// recomputes the small MLP hidden layer it needs (64 values of 3 or 20 inputs): cheaper than
// another dispatch.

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

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> weights: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> inputs: array<f32>;
@group(0) @binding(3) var<storage, read_write> x0: array<f32>;

fn w(i: u32) -> f32 {
    return weights[i >> 2u][i & 3u];
}

fn leaky(x: f32) -> f32 {
    return select(0.2 * x, x, x >= 0.0);
}

// Output `o` of a two-layer MLP (LeakyReLU after each layer) on inputs[x_off .. x_off + d_in].
fn mlp2(o: u32, x_off: u32, d_in: u32, d_hidden: u32, w1: u32, b1: u32, w2: u32, b2: u32) -> f32 {
    var acc = w(b2 + o);
    for (var k = 0u; k < d_hidden; k = k + 1u) {
        var hk = w(b1 + k);
        for (var f = 0u; f < d_in; f = f + 1u) {
            hk = hk + w(w1 + k * d_in + f) * inputs[x_off + f];
        }
        acc = acc + w(w2 + o * d_hidden + k) * leaky(hk);
    }
    return leaky(acc);
}

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    let frame = gid.y; // b * frames + t
    if (i >= dims.gru_in || frame >= dims.batch * dims.frames) {
        return;
    }
    let b = frame / dims.frames;
    var v: f32;
    if (i < dims.audio_out) {
        let x_off = dims.in_audio + frame * dims.audio_dim;
        v = mlp2(i, x_off, dims.audio_dim, dims.audio_hidden, dims.a1_w, dims.a1_b, dims.a2_w, dims.a2_b);
    } else if (i < dims.audio_out + dims.noise_out) {
        let x_off = dims.in_z + b * dims.noise_dim;
        v = mlp2(i - dims.audio_out, x_off, dims.noise_dim, dims.noise_hidden, dims.n1_w, dims.n1_b, dims.n2_w, dims.n2_b);
    } else {
        v = inputs[dims.in_seed + frame * dims.pose_dim + (i - dims.audio_out - dims.noise_out)];
    }
    x0[frame * dims.gru_in + i] = v;
}

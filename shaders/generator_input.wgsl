// prelude: generator_common.wgsl
// Generator, dispatch 1 of 8: the GRU-1 input frames x0 = [audio MLP, noise MLP, seed pose].
//
// Design of the whole generator (DESIGN.md 5; see crates/gesture-gpu/src/lib.rs): 8 dispatches
// per batch of chunks, each kernel one thread per output value or row with vec4 loads, because
// on software rasterisers (lavapipe, SwiftShader) a dispatch costs ~100 us and a
// workgroupBarrier far more than the arithmetic around it, while real GPUs still get hundreds
// of rows per dispatch. Only the GRU recurrence (one workgroup per chunk and direction) and the
// LayerNorm reduction use barriers, where the data dependence leaves no other choice.
//
// All weights live in one rgba32float texture (generator_common.wgsl; every tensor starts on a
// 4-float boundary); offsets, in floats, come in the uniform. Here one workgroup handles one frame: its first
// invocations compute the hidden layers of the audio and noise MLPs (64 + 64 values) into
// workgroup memory, one barrier, then every invocation computes elements of x0 from them
// (vec4 rows). The noise MLP is recomputed per frame: cheaper than another dispatch.

@group(0) @binding(2) var<storage, read> inputs: array<f32>;
@group(0) @binding(3) var<storage, read_write> x0: array<f32>;

// Hidden layers: audio in quads 0 .. audio_hidden / 4, noise after it (at most 256 + 256).
var<workgroup> hidden: array<vec4<f32>, 128>;

fn leaky(x: f32) -> f32 {
    return select(0.2 * x, x, x >= 0.0);
}

// Hidden unit k of an MLP's first layer on inputs[x_off .. x_off + d_in].
fn first_layer(k: u32, x_off: u32, d_in: u32, w1: u32, b1: u32) -> f32 {
    var acc = w(b1 + k);
    for (var f = 0u; f < d_in; f = f + 1u) {
        acc = acc + w(w1 + k * d_in + f) * inputs[x_off + f];
    }
    return leaky(acc);
}

// Output o of an MLP's second layer from hidden quads [h_quad0, h_quad0 + d_hidden / 4).
fn second_layer(o: u32, h_quad0: u32, d_hidden: u32, w2: u32, b2: u32) -> f32 {
    let quads = d_hidden / 4u;
    let base = w2 / 4u + o * quads;
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < quads; k = k + 1u) {
        acc = acc + wq(base + k) * hidden[h_quad0 + k];
    }
    return leaky(acc.x + acc.y + acc.z + acc.w + w(b2 + o));
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let frame = wid.y * dims.frames + wid.x; // chunk * frames + t
    let b = wid.y;
    let i = lid.x;
    let audio_off = dims.in_audio + frame * dims.audio_dim;
    let noise_off = dims.in_z + b * dims.noise_dim;
    let noise_quad0 = dims.audio_hidden / 4u;
    if (i < dims.audio_hidden) {
        let v = first_layer(i, audio_off, dims.audio_dim, dims.a1_w, dims.a1_b);
        hidden[i >> 2u][i & 3u] = v;
    } else if (i < dims.audio_hidden + dims.noise_hidden) {
        let k = i - dims.audio_hidden;
        let v = first_layer(k, noise_off, dims.noise_dim, dims.n1_w, dims.n1_b);
        hidden[noise_quad0 + (k >> 2u)][k & 3u] = v;
    }
    workgroupBarrier();
    for (var e = i; e < dims.gru_in; e = e + 256u) {
        var v: f32;
        if (e < dims.audio_out) {
            v = second_layer(e, 0u, dims.audio_hidden, dims.a2_w, dims.a2_b);
        } else if (e < dims.audio_out + dims.noise_out) {
            let o = e - dims.audio_out;
            v = second_layer(o, noise_quad0, dims.noise_hidden, dims.n2_w, dims.n2_b);
        } else {
            v = inputs[dims.in_seed + frame * dims.pose_dim + (e - dims.audio_out - dims.noise_out)];
        }
        x0[frame * dims.gru_in + e] = v;
    }
}

// Shared declarations of the generator's kernels, prepended to each of them (WGSL has no
// includes): gesture-gpu concatenates this file with every generator shader, and the naga test
// does the same for files whose first line names it as their prelude.
//
// `Dims` and `Layer` mirror `gesture_gpu::layout::{Dims, Layer}` field for field (a test
// checks the sizes). All weights live in one storage buffer of vec4s (the default limit of 8
// storage buffers per stage rules out one buffer per tensor); `w(i)` reads scalar `i` of it.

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

fn w(i: u32) -> f32 {
    return weights[i >> 2u][i & 3u];
}

// prelude: generator_common.wgsl
// Generator, dispatch 8 of 8: the output MLP, 256 -> 128 (LeakyReLU 0.2) -> 36, per frame.
//
// One workgroup per 4 frames of a chunk (workgroup id x: frame block, y: chunk): invocation i
// computes hidden unit i of all 4 frames (vec4 loads of the normalised GRU-2 output), one
// barrier, then invocation f * 36 + o computes pose value o of frame f.
//
// Why 4 frames: on software rasterisers every weight texel fetch costs about as much as the
// multiply-adds of a whole row, so each fetched texel feeds 4 frames instead of 1 (the kernel
// took as long as a GRU projection with one frame per workgroup). Frames past the chunk's end
// (34 = 8 * 4 + 2) compute on its last frame and are not stored.

@group(0) @binding(2) var<storage, read> x: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> poses: array<f32>;

const FRAMES_PER_GROUP: u32 = 4u;

// Hidden layer of the 4 frames, frame f in quads f * 32 .. (out_hidden at most 128).
var<workgroup> hidden_shared: array<vec4<f32>, 128>;

fn leaky(v: f32) -> f32 {
    return select(0.2 * v, v, v >= 0.0);
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let i = lid.x;
    let t0 = wid.x * FRAMES_PER_GROUP;
    let last = dims.frames - 1u;
    let chunk0 = wid.y * dims.frames;
    let in_quads = dims.hidden / 4u;
    let out_quads = dims.out_hidden / 4u;
    let x0 = (chunk0 + min(t0, last)) * in_quads;
    let x1 = (chunk0 + min(t0 + 1u, last)) * in_quads;
    let x2 = (chunk0 + min(t0 + 2u, last)) * in_quads;
    let x3 = (chunk0 + min(t0 + 3u, last)) * in_quads;
    if (i < dims.out_hidden) {
        let w_base = dims.o1_w / 4u + i * in_quads;
        var a0 = vec4<f32>(0.0);
        var a1 = vec4<f32>(0.0);
        var a2 = vec4<f32>(0.0);
        var a3 = vec4<f32>(0.0);
        for (var k = 0u; k < in_quads; k = k + 1u) {
            let wk = wq(w_base + k);
            a0 = a0 + wk * x[x0 + k];
            a1 = a1 + wk * x[x1 + k];
            a2 = a2 + wk * x[x2 + k];
            a3 = a3 + wk * x[x3 + k];
        }
        let b = w(dims.o1_b + i);
        let one = vec4<f32>(1.0);
        let q = i >> 2u;
        let c = i & 3u;
        hidden_shared[q][c] = leaky(dot(a0, one) + b);
        hidden_shared[out_quads + q][c] = leaky(dot(a1, one) + b);
        hidden_shared[2u * out_quads + q][c] = leaky(dot(a2, one) + b);
        hidden_shared[3u * out_quads + q][c] = leaky(dot(a3, one) + b);
    }
    workgroupBarrier();
    let f = i / dims.pose_dim;
    let o = i % dims.pose_dim;
    let t = t0 + f;
    if (f < FRAMES_PER_GROUP && t < dims.frames) {
        let w_base = dims.o2_w / 4u + o * out_quads;
        let h_base = f * out_quads;
        var acc = vec4<f32>(0.0);
        for (var k = 0u; k < out_quads; k = k + 1u) {
            acc = acc + wq(w_base + k) * hidden_shared[h_base + k];
        }
        poses[(chunk0 + t) * dims.pose_dim + o] = acc.x + acc.y + acc.z + acc.w + w(dims.o2_b + o);
    }
}

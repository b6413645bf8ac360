// prelude: generator_common.wgsl
// Generator, dispatch 8 of 8: the output MLP, 256 -> 128 (LeakyReLU 0.2) -> 36, per frame.
//
// One workgroup per (frame, chunk): invocation i computes hidden unit i (vec4 loads of the
// normalised GRU-2 output), one barrier, then the first 36 invocations compute the poses.

@group(0) @binding(2) var<storage, read> x: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> poses: array<f32>;

var<workgroup> hidden_shared: array<vec4<f32>, 64>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let frame = wid.y * dims.frames + wid.x;
    let i = lid.x;
    let in_quads = dims.hidden / 4u;
    let out_quads = dims.out_hidden / 4u;
    if (i < dims.out_hidden) {
        let w_base = dims.o1_w / 4u + i * in_quads;
        var acc = vec4<f32>(0.0);
        for (var k = 0u; k < in_quads; k = k + 1u) {
            acc = acc + wq(w_base + k) * x[frame * in_quads + k];
        }
        let v = acc.x + acc.y + acc.z + acc.w + w(dims.o1_b + i);
        hidden_shared[i >> 2u][i & 3u] = select(0.2 * v, v, v >= 0.0);
    }
    workgroupBarrier();
    if (i < dims.pose_dim) {
        let w_base = dims.o2_w / 4u + i * out_quads;
        var acc = vec4<f32>(0.0);
        for (var k = 0u; k < out_quads; k = k + 1u) {
            acc = acc + wq(w_base + k) * hidden_shared[k];
        }
        poses[frame * dims.pose_dim + i] = acc.x + acc.y + acc.z + acc.w + w(dims.o2_b + i);
    }
}

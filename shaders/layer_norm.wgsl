// prelude: generator_common.wgsl
// Generator, dispatches 4 and 7 of 8: sum of the two GRU directions and the LayerNorm over the
// whole (frames, hidden) block of each chunk, written out as the next stage's input:
//   x[b, t, k] = (h_fwd + h_rev - mean_b) / sqrt(var_b + 1e-5) * gamma[t, k] + beta[t, k].
//
// One workgroup of 256 per chunk (workgroup id y): strided partial sums, then a tree reduction in workgroup
// memory (two-pass: mean, then variance about it, for accuracy). Normalising here, once per
// element, keeps the following projection a plain mat-vec.

@group(0) @binding(2) var<uniform> layer: Layer;
@group(0) @binding(3) var<storage, read> h_in: array<f32>;
@group(0) @binding(4) var<storage, read_write> x_out: array<f32>;

var<workgroup> partial: array<f32, 256>;

// Sum of partial[0..256] into partial[0]; all invocations must call it.
fn reduce(i: u32) {
    for (var stride = 128u; stride > 0u; stride = stride >> 1u) {
        workgroupBarrier();
        if (i < stride) {
            partial[i] = partial[i] + partial[i + stride];
        }
    }
    workgroupBarrier();
}

fn summed(b: u32, e: u32, n: u32) -> f32 {
    return h_in[(b * 2u) * n + e] + h_in[(b * 2u + 1u) * n + e];
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let b = wid.y;
    let i = lid.x;
    let n = dims.frames * dims.hidden;

    var s = 0.0;
    for (var e = i; e < n; e = e + 256u) {
        s = s + summed(b, e, n);
    }
    partial[i] = s;
    reduce(i);
    let mean = partial[0] / f32(n);
    workgroupBarrier();

    var v = 0.0;
    for (var e = i; e < n; e = e + 256u) {
        let d = summed(b, e, n) - mean;
        v = v + d * d;
    }
    partial[i] = v;
    reduce(i);
    let inv_std = inverseSqrt(partial[0] / f32(n) + 1e-5);

    for (var e = i; e < n; e = e + 256u) {
        let normalised = (summed(b, e, n) - mean) * inv_std;
        x_out[b * n + e] = normalised * w(layer.gamma + e) + w(layer.beta + e);
    }
}

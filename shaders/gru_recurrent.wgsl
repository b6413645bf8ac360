// prelude: generator_common.wgsl
// Generator, dispatches 3 and 6 of 8: the GRU recurrence over all frames, both directions.
//
// One workgroup per (direction, chunk); invocation j owns hidden unit j. Each step reads the
// previous hidden state from workgroup memory, computes its three recurrent dot products
// (W_hr, W_hz, W_hn rows j, vec4 loads) and the PyTorch gate update
//   r = sig(gi_r + W_hr h + b_hr), z = sig(gi_z + W_hz h + b_hz),
//   n = tanh(gi_n + r * (W_hn h + b_hn)), h' = (1 - z) n + z h,
// with gi from gru_project.wgsl. Two barriers per step (34 steps) are the price of keeping the
// whole recurrence in one dispatch; the alternative, a dispatch per step, costs 68 dispatches
// of ~100 us each on software rasterisers. Hidden width at most 256 (the workgroup size).
// Output: h[((chunk * 2 + direction) * frames + t) * hidden + j].

@group(0) @binding(2) var<uniform> layer: Layer;
@group(0) @binding(3) var<storage, read> g: array<f32>;
@group(0) @binding(4) var<storage, read_write> h_out: array<f32>;

var<workgroup> h_shared: array<vec4<f32>, 64>;

fn sigmoid(x: f32) -> f32 {
    return 1.0 / (1.0 + exp(-x));
}

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_id) lid: vec3<u32>, @builtin(workgroup_id) wid: vec3<u32>) {
    let dir = wid.x;
    let b = wid.y;
    let hidden = dims.hidden;
    let frames = dims.frames;
    let j = lid.x;
    let quads = hidden / 4u;
    let owns_unit = j < hidden;
    if (j < 64u) {
        h_shared[j] = vec4<f32>(0.0);
    }
    workgroupBarrier();

    let row_r = dir * 3u * hidden + j;
    let row_z = row_r + hidden;
    let row_n = row_z + hidden;
    let base = layer.w_hh / 4u;
    // This invocation's three W_hh rows (3 KB), copied once into private memory and reused by
    // all 34 steps. On lavapipe a storage-buffer load is a per-lane gather while private memory
    // is laid out lane by lane, so the step loop reads contiguous vectors: about twice as fast
    // as reading W_hh from the storage buffer every step. Real GPUs keep it in registers or
    // spill it to fast local memory.
    var rows: array<vec4<f32>, 192>;
    if (owns_unit) {
        for (var k = 0u; k < quads; k = k + 1u) {
            rows[k] = wq(base + row_r * quads + k);
            rows[64u + k] = wq(base + row_z * quads + k);
            rows[128u + k] = wq(base + row_n * quads + k);
        }
    }
    var h = 0.0;
    for (var s = 0u; s < frames; s = s + 1u) {
        let t = select(s, frames - 1u - s, dir == 1u);
        var h_new = 0.0;
        if (owns_unit) {
            var acc_r = vec4<f32>(0.0);
            var acc_z = vec4<f32>(0.0);
            var acc_n = vec4<f32>(0.0);
            for (var k = 0u; k < quads; k = k + 1u) {
                let hv = h_shared[k];
                acc_r = acc_r + rows[k] * hv;
                acc_z = acc_z + rows[64u + k] * hv;
                acc_n = acc_n + rows[128u + k] * hv;
            }
            let gh_r = acc_r.x + acc_r.y + acc_r.z + acc_r.w + w(layer.b_hh + row_r);
            let gh_z = acc_z.x + acc_z.y + acc_z.z + acc_z.w + w(layer.b_hh + row_z);
            let gh_n = acc_n.x + acc_n.y + acc_n.z + acc_n.w + w(layer.b_hh + row_n);
            let g_base = (b * frames + t) * 6u * hidden;
            let r = sigmoid(g[g_base + row_r] + gh_r);
            let z = sigmoid(g[g_base + row_z] + gh_z);
            let n = tanh(g[g_base + row_n] + r * gh_n);
            h_new = (1.0 - z) * n + z * h;
        }
        workgroupBarrier();
        if (owns_unit) {
            h = h_new;
            h_shared[j >> 2u][j & 3u] = h_new;
            h_out[((b * 2u + dir) * frames + t) * hidden + j] = h_new;
        }
        workgroupBarrier();
    }
}

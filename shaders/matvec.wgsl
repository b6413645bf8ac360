// Batched matrix-vector product with bias: y[b] = W x[b] + bias.
//
// Why this shape: on software rasterisers (lavapipe, SwiftShader) a workgroupBarrier costs far
// more than the arithmetic around it, and a dispatch costs ~100 us. So each invocation computes
// one whole output row for one batch item with vec4 loads and no shared memory or barriers; on a
// real GPU the many rows (256 to 768 per layer) still fill the device.
//
// Layout: W is row-major, `rows x cols`, with `cols` a multiple of 4 (the loader pads), read as
// vec4<f32>. x is `batch x cols`, y is `batch x rows`.

struct Dims {
    rows: u32,
    cols: u32,
    batch: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> dims: Dims;
@group(0) @binding(1) var<storage, read> weight: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> bias: array<f32>;
@group(0) @binding(3) var<storage, read> x: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> y: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let row = gid.x;
    let item = gid.y;
    if (row >= dims.rows || item >= dims.batch) {
        return;
    }
    let quads = dims.cols / 4u;
    let w_base = row * quads;
    let x_base = item * quads;
    var acc = vec4<f32>(0.0);
    for (var k = 0u; k < quads; k = k + 1u) {
        acc = acc + weight[w_base + k] * x[x_base + k];
    }
    y[item * dims.rows + row] = acc.x + acc.y + acc.z + acc.w + bias[row];
}

// Shared declarations of the generator's kernels, prepended to each of them (WGSL has no
// includes): `gesture_gpu::shaders::common` puts the uniform structs `Dims` and `Layer`,
// generated from `gesture_gpu::layout::{Dims, Layer}`, before this file, and the result before
// every generator kernel.
//
// All weights live in one texture read with textureLoad, not in a storage buffer: rgba32float,
// quad q (floats 4q .. 4q + 4) in texel q; or, where every weight is exactly an f16 (the
// bundled model), rgba32uint with two quads of packed halves per texel, so one fetch gives
// two quads (`wq2`) and the kernels that stream weights make half the fetches. Texel t is at
// (t % 2048, t / 2048); every tensor starts on an even quad.
// On lavapipe a storage-buffer load whose address is not a compile-time constant becomes a
// loop over the SIMD lanes with a bounds check and a branch per lane and component, while a
// texel fetch is a branch-free gather of whole 16-byte texels, several times cheaper; on real
// GPUs texture fetches go through the texture cache and cost about what buffer loads cost.
// One texture (not one per tensor) keeps a single binding whatever the number of tensors.
// `wq(q)` reads quad q, `w(i)` scalar i.

@group(0) @binding(0) var<uniform> dims: Dims;

// Texels per row of `weights` (a power of two; gesture_gpu::layout::WEIGHT_TEXTURE_WIDTH).
const WEIGHT_ROW_SHIFT: u32 = 11u;

fn texel(t: u32) -> vec2<u32> {
    return vec2<u32>(t & ((1u << WEIGHT_ROW_SHIFT) - 1u), t >> WEIGHT_ROW_SHIFT);
}

// begin weight access (f32 texels; gesture_gpu::layout::PACKED_F16_ACCESS replaces this part)
@group(0) @binding(1) var weights: texture_2d<f32>;

fn wq(q: u32) -> vec4<f32> {
    return textureLoad(weights, texel(q), 0);
}

// Quads 2p and 2p + 1 (one texel fetch where the weights are packed f16).
fn wq2(p: u32) -> mat2x4<f32> {
    return mat2x4<f32>(wq(2u * p), wq(2u * p + 1u));
}
// end weight access

fn w(i: u32) -> f32 {
    return wq(i >> 2u)[i & 3u];
}

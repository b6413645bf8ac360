// Shows the avatar's offscreen picture in the page: one full-screen triangle over the
// viewport egui gives the paint callback, sampling the picture with bilinear filtering.
// The picture holds linear colours in an sRGB texture. `fs_linear_target` is for sRGB
// targets (the hardware encodes); `fs_gamma_target` encodes by hand for the non-sRGB canvas
// formats browsers prefer. Kept this small on purpose: software rasterisers pay per fragment.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@group(0) @binding(0) var picture: texture_2d<f32>;
@group(0) @binding(1) var picture_sampler: sampler;

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    let x = f32((index << 1u) & 2u);
    let y = f32(index & 2u);
    var out: VertexOut;
    out.clip = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 0.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@fragment
fn fs_linear_target(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSample(picture, picture_sampler, in.uv).rgb, 1.0);
}

@fragment
fn fs_gamma_target(in: VertexOut) -> @location(0) vec4<f32> {
    let c = textureSample(picture, picture_sampler, in.uv).rgb;
    let encoded = select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, c * 12.92, c < vec3<f32>(0.0031308));
    return vec4<f32>(encoded, 1.0);
}

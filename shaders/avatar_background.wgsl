// The backdrop: a vertical gradient (light at the top, darker below) with a gentle vignette,
// drawn as one full-screen triangle behind the avatar.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) index: u32) -> VertexOut {
    let x = f32((index << 1u) & 2u);
    let y = f32(index & 2u);
    var out: VertexOut;
    out.clip = vec4<f32>(x * 2.0 - 1.0, 1.0 - y * 2.0, 1.0, 1.0);
    out.uv = vec2<f32>(x, y);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let top = vec3<f32>(0.42, 0.47, 0.55);
    let bottom = vec3<f32>(0.10, 0.11, 0.13);
    let t = smoothstep(0.0, 1.0, in.uv.y);
    let d = in.uv - vec2<f32>(0.5, 0.45);
    let vignette = 1.0 - 0.35 * dot(d, d);
    return vec4<f32>(mix(top, bottom, t) * vignette, 1.0);
}

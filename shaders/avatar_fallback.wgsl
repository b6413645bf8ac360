// The browser's fallback avatar shading (WebGL2, no compute shaders): vertices skinned on the
// CPU arrive with their material's base colour (rgb) and whether it is lit (w: 1 lit, 0 unlit);
// a key and a fill light and a sky/ground ambient, in linear colour (the sRGB target encodes
// it). Simpler than avatar_mesh.wgsl on
// purpose: it must run where only WebGL2 exists.

struct Scene {
    view_proj: mat4x4<f32>,
    key_dir: vec4<f32>,
    fill_dir: vec4<f32>,
    up: vec4<f32>,
}

@group(0) @binding(0) var<uniform> scene: Scene;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) color: vec4<f32>,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = scene.view_proj * vec4<f32>(v.position, 1.0);
    out.normal = v.normal;
    out.color = v.color;
    return out;
}

@fragment
fn fs_main(v: VertexOut) -> @location(0) vec4<f32> {
    let n = normalize(v.normal);
    let key = max(dot(n, scene.key_dir.xyz), 0.0);
    let fill = 0.5 * (dot(n, scene.fill_dir.xyz) * 0.5 + 0.5);
    let sky = 0.5 * (dot(n, scene.up.xyz) * 0.5 + 0.5);
    let light = 0.85 * key + 0.3 * fill + 0.15 + 0.15 * sky;
    return vec4<f32>(mix(v.color.rgb, v.color.rgb * light, v.color.w), 1.0);
}

// Shading of the skinned avatar: base colour (factor * sRGB texture), a warm key light, a cool
// wrapped fill light, a rim light from behind, a sky/ground ambient and a soft highlight; an
// unlit material (`lit.x` = 0: KHR_materials_unlit, MToon) is its base colour as it is.
// Colours are linear; the render target's sRGB format encodes them.

struct Scene {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    key_dir: vec4<f32>,
    fill_dir: vec4<f32>,
    rim_dir: vec4<f32>,
    up: vec4<f32>,
}

struct MaterialParams {
    base_color: vec4<f32>,
    // x: 1 lit, 0 unlit.
    lit: vec4<f32>,
}

@group(0) @binding(0) var<uniform> scene: Scene;
@group(1) @binding(0) var<uniform> material: MaterialParams;
@group(1) @binding(1) var base_texture: texture_2d<f32>;
@group(1) @binding(2) var base_sampler: sampler;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

@vertex
fn vs_main(
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
    @location(2) uv: vec2<f32>,
) -> VertexOut {
    var out: VertexOut;
    out.clip = scene.view_proj * vec4<f32>(position.xyz, 1.0);
    out.world = position.xyz;
    out.normal = normal.xyz;
    out.uv = uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let albedo = material.base_color * textureSample(base_texture, base_sampler, in.uv);
    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let v = normalize(scene.eye.xyz - in.world);
    let up = scene.up.xyz;
    let key = max(dot(n, scene.key_dir.xyz), 0.0);
    let fill_wrap = dot(n, scene.fill_dir.xyz) * 0.5 + 0.5;
    let fill = fill_wrap * fill_wrap;
    let rim_facing = 1.0 - max(dot(n, v), 0.0);
    let rim = pow(rim_facing, 3.0) * max(dot(n, scene.rim_dir.xyz) + 0.35, 0.0);
    let hemi = dot(n, up) * 0.5 + 0.5;
    let ambient = mix(vec3<f32>(0.16, 0.14, 0.13), vec3<f32>(0.30, 0.33, 0.38), hemi);
    let h = normalize(scene.key_dir.xyz + v);
    let spec = pow(max(dot(n, h), 0.0), 48.0) * 0.18 * key;
    let light = ambient
        + key * vec3<f32>(1.00, 0.93, 0.84) * 0.95
        + fill * vec3<f32>(0.55, 0.64, 0.80) * 0.35;
    let colour = albedo.rgb * light + vec3<f32>(spec) + rim * vec3<f32>(0.70, 0.78, 0.95) * 0.45;
    return vec4<f32>(mix(albedo.rgb, colour, material.lit.x), 1.0);
}

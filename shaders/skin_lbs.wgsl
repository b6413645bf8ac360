// Linear blend skinning, one thread per vertex.
//
// Each vertex blends up to four joint matrices (world * inverse bind) from the palette with
// weights that sum to 1; positions and normals are written to a buffer the renderer then reads
// as its vertex buffer. Normals use the blended matrix's linear part (exact for rotations and
// uniform scale) and are renormalised.

struct SourceVertex {
    position: vec4<f32>,
    normal: vec4<f32>,
    joints: vec4<u32>,
    weights: vec4<f32>,
}

struct SkinnedVertex {
    position: vec4<f32>,
    normal: vec4<f32>,
}

struct Params {
    vertex_count: u32,
    palette_len: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<storage, read> palette: array<mat4x4<f32>>;
@group(0) @binding(1) var<storage, read> source: array<SourceVertex>;
@group(0) @binding(2) var<storage, read_write> skinned: array<SkinnedVertex>;
@group(0) @binding(3) var<uniform> params: Params;

fn joint_matrix(j: u32) -> mat4x4<f32> {
    return palette[min(j, params.palette_len - 1u)];
}

@compute @workgroup_size(64)
fn skin(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x + id.y * 65535u * 64u;
    if (i >= params.vertex_count) {
        return;
    }
    let v = source[i];
    let m = joint_matrix(v.joints.x) * v.weights.x
        + joint_matrix(v.joints.y) * v.weights.y
        + joint_matrix(v.joints.z) * v.weights.z
        + joint_matrix(v.joints.w) * v.weights.w;
    let p = m * vec4<f32>(v.position.xyz, 1.0);
    let n = (m * vec4<f32>(v.normal.xyz, 0.0)).xyz;
    let len = length(n);
    var unit = vec3<f32>(0.0, 1.0, 0.0);
    if (len > 1e-12) {
        unit = n / len;
    }
    skinned[i] = SkinnedVertex(vec4<f32>(p.xyz, 1.0), vec4<f32>(unit, 0.0));
}

//! Linear blend skinning on the CPU: the reference the GPU kernel (`shaders/skin_lbs.wgsl`) is
//! tested against, and the source of pose-dependent bounds for framing.

use glam::{Mat4, Vec3};

use crate::model::Vertex;

/// A skinned vertex: world position and unit normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skinned {
    pub position: Vec3,
    pub normal: Vec3,
}

/// Skins one vertex with the joint-matrix palette (world * inverse bind per entry).
///
/// Joint indices beyond the palette use its last entry, as the shader does.
pub fn skin_vertex(vertex: &Vertex, palette: &[Mat4]) -> Skinned {
    let last = palette.len().saturating_sub(1);
    let mut m = Mat4::ZERO;
    for k in 0..4 {
        let j = (vertex.joints[k] as usize).min(last);
        m += palette.get(j).copied().unwrap_or(Mat4::IDENTITY) * vertex.weights[k];
    }
    let position = m.transform_point3(vertex.position);
    let normal = m.transform_vector3(vertex.normal).normalize_or(Vec3::Y);
    Skinned { position, normal }
}

/// Skins every vertex.
pub fn skin(vertices: &[Vertex], palette: &[Mat4]) -> Vec<Skinned> {
    vertices.iter().map(|v| skin_vertex(v, palette)).collect()
}

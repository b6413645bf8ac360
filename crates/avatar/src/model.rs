//! The avatar as the renderer and the retargeter see it: a node tree with rest transforms,
//! skins, triangle primitives with skin attributes, materials and textures.
//!
//! Every primitive is expressed as skinned: a primitive without a skin is bound, with weight 1,
//! to a palette entry for its own node (its node's world matrix), so one skinning path serves
//! both (an unskinned hat follows its node, which follows its parent bone).

use glam::{Mat4, Quat, Vec3};

/// A node of the scene graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub name: String,
    /// The node's index in the glTF file (the loader orders nodes parents first).
    pub gltf_index: usize,
    pub parent: Option<usize>,
    /// Rest (default) local transform.
    pub rest: Transform,
}

/// A local transform as translation, rotation and scale.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    pub translation: Vec3,
    pub rotation: Quat,
    pub scale: Vec3,
}

impl Transform {
    pub const IDENTITY: Self = Self {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One entry of the joint-matrix palette: the node it follows and the inverse bind matrix
/// (identity for unskinned primitives, whose vertices are in their node's space).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaletteEntry {
    pub node: usize,
    pub inverse_bind: Mat4,
}

/// A vertex with up to four palette influences whose weights sum to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertex {
    pub position: Vec3,
    pub normal: Vec3,
    pub uv: [f32; 2],
    /// Indices into [`Avatar::palette`].
    pub joints: [u32; 4],
    pub weights: [f32; 4],
}

/// A triangle list with one material.
#[derive(Debug, Clone, PartialEq)]
pub struct Primitive {
    /// The mesh node this primitive came from.
    pub node: usize,
    pub material: usize,
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

/// Base colour of a surface (the rest of glTF's PBR material is not used by the renderer).
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear RGBA factor.
    pub base_color: [f32; 4],
    /// Index into [`Avatar::textures`] of the base-colour texture (sRGB).
    pub base_color_texture: Option<usize>,
    /// Drawn as its base colour without lighting: the file asks for it (the
    /// `KHR_materials_unlit` extension, a VRM 1.0 `VRMC_materials_mtoon` material or a VRM 0.x
    /// MToon or unlit shader). Toon-shaded avatars are painted with their shading in the
    /// texture, and lit a second time they look dull and blotchy.
    pub unlit: bool,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            name: "default".to_string(),
            base_color: [0.8, 0.8, 0.8, 1.0],
            base_color_texture: None,
            unlit: false,
        }
    }
}

/// An RGBA8 image (sRGB colour).
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
}

/// A loaded avatar.
#[derive(Debug, Clone, PartialEq)]
pub struct Avatar {
    pub nodes: Vec<Node>,
    pub palette: Vec<PaletteEntry>,
    pub primitives: Vec<Primitive>,
    pub materials: Vec<Material>,
    pub textures: Vec<Texture>,
    /// Things the loader fixed or left out (e.g. influences beyond four renormalised).
    pub warnings: Vec<String>,
    /// The file's VRM humanoid map, with node indices of this avatar (not of the file).
    pub humanoid: Option<crate::humanoid::Humanoid>,
}

impl Avatar {
    /// Index of the node called `name`.
    pub fn node_index(&self, name: &str) -> Option<usize> {
        self.nodes.iter().position(|n| n.name == name)
    }

    /// World matrices of all nodes for the given local transforms (parents precede children
    /// in evaluation; the loader stores nodes so that parents come first).
    pub fn world_matrices(&self, locals: &[Transform]) -> Vec<Mat4> {
        let mut world = vec![Mat4::IDENTITY; self.nodes.len()];
        for (i, node) in self.nodes.iter().enumerate() {
            let local = locals[i].matrix();
            world[i] = match node.parent {
                Some(p) => world[p] * local,
                None => local,
            };
        }
        world
    }

    /// The rest local transforms of all nodes.
    pub fn rest_locals(&self) -> Vec<Transform> {
        self.nodes.iter().map(|n| n.rest).collect()
    }

    /// The joint-matrix palette (world * inverse bind) for the given node world matrices.
    pub fn palette_matrices(&self, world: &[Mat4]) -> Vec<Mat4> {
        self.palette
            .iter()
            .map(|e| world[e.node] * e.inverse_bind)
            .collect()
    }

    /// Total vertex count over all primitives.
    pub fn vertex_count(&self) -> usize {
        self.primitives.iter().map(|p| p.vertices.len()).sum()
    }
}

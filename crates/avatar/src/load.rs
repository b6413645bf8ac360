//! Loading a skinned glTF 2.0 avatar (`.glb`, or `.gltf` with its buffers) with the gltf crate.
//!
//! Accepted: any number of meshes and triangle primitives, skins with inverse bind matrices,
//! node TRS or matrices, base-colour factors and textures. Meshes without a skin follow their
//! node. Refused with a [`LoadError`] naming the problem: no skinned mesh at all, a skin
//! without inverse bind matrices, a skinned primitive without `JOINTS_0`/`WEIGHTS_0`, or a joint
//! index outside its skin. Influences beyond four (`JOINTS_1`...) are cut to the four largest
//! and renormalised, with a warning.

use std::collections::HashMap;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};

use crate::model::{Avatar, Material, Node, PaletteEntry, Primitive, Texture, Transform, Vertex};

/// Why an avatar could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The message carries the I/O error itself (not as a `source`), so that error chains
    /// printed cause by cause do not repeat it.
    #[error("reading {path}: {io}")]
    Io { path: String, io: std::io::Error },
    #[error("not a valid glTF 2.0 file: {0}")]
    Gltf(#[from] gltf::Error),
    #[error("the file has no skinned mesh (an avatar needs a mesh with a skin)")]
    NoSkin,
    #[error("skin {skin:?} has no inverse bind matrices")]
    MissingInverseBindMatrices { skin: String },
    #[error("skin {skin:?} has {matrices} inverse bind matrices for {joints} joints")]
    InverseBindCount {
        skin: String,
        matrices: usize,
        joints: usize,
    },
    #[error("mesh {mesh:?} primitive {primitive}: {problem}")]
    Primitive {
        mesh: String,
        primitive: usize,
        problem: String,
    },
}

/// Loads an avatar from a file (`.glb`, or `.gltf` with buffers and images beside it).
pub fn load_file(path: &Path) -> Result<Avatar, LoadError> {
    let bytes = std::fs::read(path).map_err(|io| LoadError::Io {
        path: path.display().to_string(),
        io,
    })?;
    if bytes.starts_with(b"glTF") {
        return load_glb(&bytes);
    }
    let (document, buffers, images) = gltf::import(path)?;
    Ok(with_extensions(
        convert(&document, &buffers, &images)?,
        &bytes,
    ))
}

/// Loads an avatar from the bytes of a `.glb` (or a self-contained `.gltf`).
pub fn load_glb(bytes: &[u8]) -> Result<Avatar, LoadError> {
    let (document, buffers, images) = gltf::import_slice(bytes)?;
    Ok(with_extensions(
        convert(&document, &buffers, &images)?,
        bytes,
    ))
}

fn name_or(name: Option<&str>, fallback: String) -> String {
    name.map_or(fallback, str::to_string)
}

fn convert(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    images: &[gltf::image::Data],
) -> Result<Avatar, LoadError> {
    let mut warnings = Vec::new();
    // Nodes in parent-first order, from the default scene (or every root).
    let roots: Vec<gltf::Node<'_>> = match document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        Some(scene) => scene.nodes().collect(),
        None => {
            let mut is_child = vec![false; document.nodes().len()];
            for node in document.nodes() {
                for child in node.children() {
                    is_child[child.index()] = true;
                }
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    let mut order: Vec<(gltf::Node<'_>, Option<usize>)> =
        roots.into_iter().map(|n| (n, None)).collect();
    let mut new_index = HashMap::new();
    let mut nodes = Vec::new();
    let mut cursor = 0;
    while cursor < order.len() {
        let (node, parent) = order[cursor].clone();
        cursor += 1;
        if new_index.contains_key(&node.index()) {
            continue; // a node reachable twice (invalid glTF): keep the first
        }
        let index = nodes.len();
        new_index.insert(node.index(), index);
        let (t, r, s) = node.transform().decomposed();
        nodes.push(Node {
            name: name_or(node.name(), format!("node{}", node.index())),
            gltf_index: node.index(),
            parent,
            rest: Transform {
                translation: Vec3::from_array(t),
                rotation: Quat::from_array(r).normalize(),
                scale: Vec3::from_array(s),
            },
        });
        for child in node.children() {
            order.push((child, Some(index)));
        }
    }

    let materials: Vec<Material> = document
        .materials()
        .map(|m| {
            let pbr = m.pbr_metallic_roughness();
            Material {
                name: name_or(m.name(), format!("material{}", m.index().unwrap_or(0))),
                base_color: pbr.base_color_factor(),
                base_color_texture: pbr
                    .base_color_texture()
                    .map(|info| info.texture().source().index()),
                unlit: false,
            }
        })
        .collect();
    let mut materials = materials;
    let default_material = materials.len();
    materials.push(Material::default());

    let mut textures = Vec::with_capacity(images.len());
    for (i, image) in images.iter().enumerate() {
        match to_rgba8(image) {
            Some(t) => textures.push(t),
            None => {
                warnings.push(format!(
                    "image {i} has pixel format {:?}; drawn with its material's colour only",
                    image.format
                ));
                textures.push(Texture {
                    width: 1,
                    height: 1,
                    rgba8: vec![255; 4],
                });
            }
        }
    }

    // Palette: the joints of every skin, then one entry per unskinned mesh node.
    let mut palette = Vec::new();
    let mut skin_base = HashMap::new();
    let mut node_entry = HashMap::new();
    let mut primitives = Vec::new();
    let mut any_skin = false;
    for node in document.nodes() {
        let (Some(mesh), Some(&node_index)) = (node.mesh(), new_index.get(&node.index())) else {
            continue;
        };
        let mesh_name = name_or(mesh.name(), format!("mesh{}", mesh.index()));
        let binding = match node.skin() {
            Some(skin) => {
                any_skin = true;
                let joint_count = skin.joints().count();
                let base = match skin_base.get(&skin.index()) {
                    Some(&base) => base,
                    None => {
                        let base = palette.len();
                        add_skin(&skin, buffers, &new_index, &mut palette)?;
                        skin_base.insert(skin.index(), base);
                        base
                    }
                };
                Binding::Skin { base, joint_count }
            }
            None => Binding::Node(*node_entry.entry(node_index).or_insert_with(|| {
                palette.push(PaletteEntry {
                    node: node_index,
                    inverse_bind: Mat4::IDENTITY,
                });
                palette.len() - 1
            })),
        };
        for primitive in mesh.primitives() {
            let context = |problem: String| LoadError::Primitive {
                mesh: mesh_name.clone(),
                primitive: primitive.index(),
                problem,
            };
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                warnings.push(format!(
                    "mesh {mesh_name:?} primitive {}: mode {:?} is not drawn (only triangles are)",
                    primitive.index(),
                    primitive.mode()
                ));
                continue;
            }
            let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<Vec3> = reader
                .read_positions()
                .ok_or_else(|| context("no POSITION attribute".to_string()))?
                .map(Vec3::from_array)
                .collect();
            let n = positions.len();
            let mut normals: Vec<Vec3> = reader
                .read_normals()
                .map(|it| it.map(Vec3::from_array).collect())
                .unwrap_or_default();
            let uvs: Vec<[f32; 2]> = reader
                .read_tex_coords(0)
                .map(|it| it.into_f32().collect())
                .unwrap_or_else(|| vec![[0.0, 0.0]; n]);
            let indices: Vec<u32> = match reader.read_indices() {
                Some(it) => it.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if let Some(bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(context(format!("index {bad} beyond its {n} vertices")));
            }
            if normals.len() != n {
                normals = flat_normals(&positions, &indices);
            }
            let influences = match binding {
                Binding::Skin { base, joint_count } => read_influences(
                    read_skin_sets(&reader).map_err(context)?,
                    n,
                    base,
                    joint_count,
                    &mesh_name,
                    &primitive,
                    &mut warnings,
                )
                .map_err(context)?,
                Binding::Node(entry) => vec![([entry as u32; 4], [1.0, 0.0, 0.0, 0.0]); n],
            };
            let vertices = (0..n)
                .map(|i| Vertex {
                    position: positions[i],
                    normal: normals[i].normalize_or(Vec3::Y),
                    uv: uvs.get(i).copied().unwrap_or([0.0, 0.0]),
                    joints: influences[i].0,
                    weights: influences[i].1,
                })
                .collect();
            primitives.push(Primitive {
                node: node_index,
                material: primitive.material().index().unwrap_or(default_material),
                vertices,
                indices,
            });
        }
    }
    if !any_skin {
        return Err(LoadError::NoSkin);
    }
    Ok(Avatar {
        nodes,
        palette,
        primitives,
        materials,
        textures,
        warnings,
        humanoid: None,
    })
}

/// Indices of the materials of the glTF JSON `doc` that are to be drawn unlit (see
/// [`Material::unlit`]).
fn unlit_materials(doc: &serde_json::Value) -> Vec<usize> {
    let empty = Vec::new();
    let materials = doc["materials"].as_array().unwrap_or(&empty);
    // VRM 0.x: `materialProperties` entries name their material and its Unity shader.
    let vrm0 = doc["extensions"]["VRM"]["materialProperties"]
        .as_array()
        .unwrap_or(&empty);
    let vrm0_unlit = |name: Option<&str>, index: usize| {
        let entry = vrm0
            .get(index)
            .filter(|e| e["name"].as_str() == name)
            .or_else(|| vrm0.iter().find(|e| e["name"].as_str() == name));
        entry
            .and_then(|e| e["shader"].as_str())
            .is_some_and(|shader| {
                shader.starts_with("VRM/MToon") || shader.starts_with("VRM/Unlit")
            })
    };
    materials
        .iter()
        .enumerate()
        .filter(|(i, m)| {
            let extensions = &m["extensions"];
            extensions.get("KHR_materials_unlit").is_some()
                || extensions.get("VRMC_materials_mtoon").is_some()
                || vrm0_unlit(m["name"].as_str(), *i)
        })
        .map(|(i, _)| i)
        .collect()
}

/// Adds what the `gltf` crate does not read from the file `bytes` (a glTF binary or JSON) to
/// `avatar`: which materials are unlit, and the VRM humanoid map, its node indices turned into
/// the avatar's (bones that name no node are left out).
fn with_extensions(mut avatar: Avatar, bytes: &[u8]) -> Avatar {
    let doc = if bytes.starts_with(b"glTF") {
        crate::glb::split_glb(bytes).ok().map(|(doc, _)| doc)
    } else {
        serde_json::from_slice(bytes).ok()
    };
    if let Some(doc) = doc.as_ref() {
        for i in unlit_materials(doc) {
            if let Some(material) = avatar.materials.get_mut(i) {
                material.unlit = true;
            }
        }
    }
    let Some(humanoid) = doc
        .as_ref()
        .and_then(crate::humanoid::Humanoid::from_gltf_json)
    else {
        return avatar;
    };
    let bones = humanoid
        .bones
        .iter()
        .filter_map(|(name, file_node)| {
            let node = avatar
                .nodes
                .iter()
                .position(|n| n.gltf_index == *file_node)?;
            Some((name.clone(), node))
        })
        .collect();
    avatar.humanoid = Some(crate::humanoid::Humanoid {
        version: humanoid.version,
        bones,
    });
    avatar
}

/// How a mesh node's vertices reach the palette.
#[derive(Debug, Clone, Copy)]
enum Binding {
    /// Skinned: the skin's joints start at palette entry `base`.
    Skin { base: usize, joint_count: usize },
    /// Unskinned: the node's own palette entry.
    Node(usize),
}

fn add_skin(
    skin: &gltf::Skin<'_>,
    buffers: &[gltf::buffer::Data],
    new_index: &HashMap<usize, usize>,
    palette: &mut Vec<PaletteEntry>,
) -> Result<(), LoadError> {
    let skin_name = name_or(skin.name(), format!("skin{}", skin.index()));
    let reader = skin.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let matrices: Vec<Mat4> = reader
        .read_inverse_bind_matrices()
        .ok_or_else(|| LoadError::MissingInverseBindMatrices {
            skin: skin_name.clone(),
        })?
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    let joints: Vec<gltf::Node<'_>> = skin.joints().collect();
    if matrices.len() != joints.len() {
        return Err(LoadError::InverseBindCount {
            skin: skin_name,
            matrices: matrices.len(),
            joints: joints.len(),
        });
    }
    for (joint, inverse_bind) in joints.iter().zip(matrices) {
        // A joint outside the scene cannot move; it then stays at its bind pose (node 0 with
        // its bind matrix would be wrong, so bind it to identity at the root instead).
        let (node, inverse_bind) = match new_index.get(&joint.index()) {
            Some(&n) => (n, inverse_bind),
            None => (0, Mat4::IDENTITY),
        };
        palette.push(PaletteEntry { node, inverse_bind });
    }
    Ok(())
}

/// Four palette indices and their weights.
type Influences = ([u32; 4], [f32; 4]);

/// Joint index / weight pairs of one `JOINTS_n` / `WEIGHTS_n` set.
type SkinSet = (Vec<[u16; 4]>, Vec<[f32; 4]>);

fn read_skin_sets<'a, 's, F>(reader: &gltf::mesh::Reader<'a, 's, F>) -> Result<Vec<SkinSet>, String>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let mut sets = Vec::new();
    for set in 0.. {
        match (reader.read_joints(set), reader.read_weights(set)) {
            (Some(j), Some(w)) => sets.push((j.into_u16().collect(), w.into_f32().collect())),
            (None, None) => break,
            _ => return Err(format!("JOINTS_{set} and WEIGHTS_{set} must come together")),
        }
    }
    Ok(sets)
}

fn read_influences(
    sets: Vec<SkinSet>,
    n: usize,
    base: usize,
    joint_count: usize,
    mesh_name: &str,
    primitive: &gltf::Primitive<'_>,
    warnings: &mut Vec<String>,
) -> Result<Vec<Influences>, String> {
    if sets.is_empty() {
        return Err("skinned, but has no JOINTS_0 / WEIGHTS_0".to_string());
    }
    if sets.len() > 1 {
        warnings.push(format!(
            "mesh {mesh_name:?} primitive {}: {} influences per vertex cut to the largest 4 and renormalised",
            primitive.index(),
            sets.len() * 4
        ));
    }
    let mut out = Vec::with_capacity(n);
    let mut unbound = 0usize;
    for v in 0..n {
        let mut all: Vec<(u16, f32)> = Vec::with_capacity(sets.len() * 4);
        for (joints, weights) in &sets {
            let (Some(j), Some(w)) = (joints.get(v), weights.get(v)) else {
                return Err(format!("skin attributes shorter than the {n} positions"));
            };
            for k in 0..4 {
                if w[k] > 0.0 && w[k].is_finite() {
                    if j[k] as usize >= joint_count {
                        return Err(format!(
                            "vertex {v} uses joint {} but the skin has {joint_count}",
                            j[k]
                        ));
                    }
                    all.push((j[k], w[k]));
                }
            }
        }
        all.sort_by(|a, b| b.1.total_cmp(&a.1));
        all.truncate(4);
        let sum: f32 = all.iter().map(|x| x.1).sum();
        let mut joints = [base as u32; 4];
        let mut weights = [0.0f32; 4];
        if sum > 0.0 {
            for (k, (j, w)) in all.iter().enumerate() {
                joints[k] = base as u32 + u32::from(*j);
                weights[k] = w / sum;
            }
        } else {
            unbound += 1;
            weights[0] = 1.0;
        }
        out.push((joints, weights));
    }
    if unbound > 0 {
        warnings.push(format!(
            "mesh {mesh_name:?} primitive {}: {unbound} vertices without weights bound to the skin's first joint",
            primitive.index()
        ));
    }
    Ok(out)
}

/// Per-vertex normals as the area-weighted mean of the faces around each vertex.
fn flat_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
        let n = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        for i in [a, b, c] {
            normals[i] += n;
        }
    }
    normals
        .into_iter()
        .map(|n| n.normalize_or(Vec3::Y))
        .collect()
}

fn to_rgba8(image: &gltf::image::Data) -> Option<Texture> {
    use gltf::image::Format;
    let px = (image.width * image.height) as usize;
    let p = &image.pixels;
    let rgba8: Vec<u8> = match image.format {
        Format::R8G8B8A8 => p.clone(),
        Format::R8G8B8 => p
            .chunks_exact(3)
            .flat_map(|c| [c[0], c[1], c[2], 255])
            .collect(),
        Format::R8G8 => p
            .chunks_exact(2)
            .flat_map(|c| [c[0], c[0], c[0], c[1]])
            .collect(),
        Format::R8 => p.iter().flat_map(|&c| [c, c, c, 255]).collect(),
        // 16-bit channels (little endian): keep the high byte.
        Format::R16G16B16A16 => p
            .chunks_exact(8)
            .flat_map(|c| [c[1], c[3], c[5], c[7]])
            .collect(),
        Format::R16G16B16 => p
            .chunks_exact(6)
            .flat_map(|c| [c[1], c[3], c[5], 255])
            .collect(),
        _ => return None,
    };
    (rgba8.len() == px * 4).then_some(Texture {
        width: image.width,
        height: image.height,
        rgba8,
    })
}

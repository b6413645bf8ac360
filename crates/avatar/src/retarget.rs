//! Retargeting the model's 12 joints (Takeuchi skeleton) onto an avatar's skeleton.
//!
//! 1. A VRM file's humanoid map (the `VRM` or `VRMC_vrm` extension, [`crate::humanoid`])
//!    names the bone for each model joint; without one a name map finds them. It recognises Mixamo
//!    (`mixamorig:LeftArm`), Quaternius (`Abdomen`, `Torso`, `UpperArm.L`), GENEA (`b_spine0`,
//!    `b_l_arm`), VRM humanoid (`leftUpperArm`), Unreal (`spine_01`, `clavicle_l`, `upperarm_l`)
//!    and CMU-style names, and a small mapping file (`ModelJoint = avatar bone`, one a line, `#`
//!    comments) overrides it. The two spine joints map structurally: `Spine1` is the bone where
//!    the neck and both shoulders meet, `Spine` the bone above the hips on the way there.
//! 2. Rotations transfer in world space relative to each skeleton's rest pose. The model's rest
//!    has every joint rotation at identity (a T-pose, left arm along -X, facing -Z). A frame
//!    rotation `A` takes the model's (left, up, forward) to the avatar's, measured from its
//!    bones; a per-bone rest correction `C` turns the avatar's rest bone direction onto the
//!    model's (so an A-pose avatar is first lifted into the T-pose). A mapped bone's world
//!    rotation is then `A * W_model * A^-1 * C * R_rest`, and its local rotation follows from its
//!    posed parent. Unmapped bones keep their rest local transform.

use glam::{Mat3, Quat, Vec3};

use gesture_model::skeleton::{rest_positions_cm, JOINT_COUNT, MODEL_JOINTS, SKELETON};

use crate::humanoid::{VrmVersion, MODEL_JOINT_BONES};
use crate::model::{Avatar, Transform};

/// Why a retargeting could not be set up.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RetargetError {
    #[error("mapping file line {line}: {problem}")]
    MappingFile { line: usize, problem: String },
    #[error(
        "could not find the avatar's {what} (mapped model joints: {mapped}); give a mapping file"
    )]
    MissingBones { what: String, mapped: String },
}

/// Where the bone map came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MapSource {
    /// The file's VRM humanoid map.
    Humanoid(VrmVersion),
    /// Bone names.
    Names,
}

impl MapSource {
    pub fn label(self) -> &'static str {
        match self {
            MapSource::Humanoid(v) => v.label(),
            MapSource::Names => "bone names",
        }
    }
}

/// The model joint each avatar bone plays, and how to turn model poses into avatar poses.
#[derive(Debug, Clone)]
pub struct Retarget {
    /// For each model joint, the avatar node it drives.
    pub map: [Option<usize>; JOINT_COUNT],
    /// How `map` was found (before a mapping file's overrides, see `overridden`).
    pub source: MapSource,
    /// Whether a mapping file changed the map.
    pub overridden: bool,
    /// Model frame -> avatar frame.
    pub frame: Quat,
    /// Per model joint: the world-space rest correction of its avatar bone.
    correction: [Quat; JOINT_COUNT],
    /// Rest world rotations of the avatar's nodes.
    rest_world_rotation: Vec<Quat>,
    /// The avatar's up, left and forward directions (world) and its height scale (world units
    /// per model centimetre).
    pub up: Vec3,
    pub left: Vec3,
    pub forward: Vec3,
    pub scale_per_cm: f32,
    /// World position of the avatar's model-`Hips` equivalent and of its head.
    pub hips: Vec3,
    pub head: Vec3,
}

/// Which side of the body a bone name says it is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
    Centre,
}

/// Splits a bone name into its side and a lower-case core without separators or prefixes
/// (`mixamorig:LeftForeArm` -> (Left, "forearm"); `b_l_arm` -> (Left, "arm");
/// `UpperArm.L` -> (Left, "upperarm"); `clavicle_l` -> (Left, "clavicle")).
fn classify(name: &str) -> (Side, String) {
    let base = name.rsplit([':', '|']).next().unwrap_or(name);
    let mut side = Side::Centre;
    let mut core = String::new();
    for token in base.split(['.', '_', ' ', '-']).filter(|t| !t.is_empty()) {
        let lower = token.to_ascii_lowercase();
        match lower.as_str() {
            "l" | "left" => side = Side::Left,
            "r" | "right" => side = Side::Right,
            "b" | "bip01" | "bip001" | "mixamorig" | "def" | "jnt" | "j" => {}
            _ => {
                let rest = if let Some(r) = lower.strip_prefix("left") {
                    side = Side::Left;
                    r
                } else if let Some(r) = lower.strip_prefix("right") {
                    side = Side::Right;
                    r
                } else {
                    lower.as_str()
                };
                core.push_str(rest);
            }
        }
    }
    // CMU-style lShldr / rForeArm / lCollar / lHand.
    for (prefix, s) in [("l", Side::Left), ("r", Side::Right)] {
        if side == Side::Centre {
            if let Some(rest) = core.strip_prefix(prefix) {
                if ["shldr", "forearm", "collar", "hand", "uparm", "clavicle"].contains(&rest) {
                    side = s;
                    core = rest.to_string();
                }
            }
        }
    }
    (side, core)
}

/// The limb part a bone core names: 0 shoulder, 1 upper arm, 2 forearm, 3 hand.
fn limb_part(core: &str) -> Option<usize> {
    match core {
        "shoulder" | "clavicle" | "collar" | "collarbone" => Some(0),
        "upperarm" | "arm" | "humerus" | "shldr" | "uparm" => Some(1),
        "forearm" | "lowerarm" | "elbow" | "radius" => Some(2),
        "hand" | "wrist" | "palm" => Some(3),
        _ => None,
    }
}

fn is_hips(core: &str) -> bool {
    matches!(core, "hips" | "hip" | "pelvis")
}

fn is_neck(core: &str) -> bool {
    core.starts_with("neck")
}

/// The default name map over the avatar's skin joints.
fn name_map(avatar: &Avatar) -> ([Option<usize>; JOINT_COUNT], Option<usize>) {
    let joints = skin_joints(avatar);
    let depth = |n: usize| {
        let mut d = 0;
        let mut p = avatar.nodes[n].parent;
        while let Some(q) = p {
            d += 1;
            p = avatar.nodes[q].parent;
        }
        d
    };
    // Among several candidates take the one nearest the root (e.g. `Neck` over `Neck1`).
    let pick = |pred: &dyn Fn(Side, &str) -> bool| -> Option<usize> {
        joints
            .iter()
            .copied()
            .filter(|&n| {
                let (side, core) = classify(&avatar.nodes[n].name);
                pred(side, &core)
            })
            .min_by_key(|&n| (depth(n), n))
    };
    let mut map = [None; JOINT_COUNT];
    map[3] = pick(&|s, c| s == Side::Centre && c == "head");
    map[2] = pick(&|s, c| s == Side::Centre && is_neck(c));
    for (side, base) in [(Side::Left, 4), (Side::Right, 8)] {
        for part in 0..4 {
            map[base + part] = pick(&|s, c| s == side && limb_part(c) == Some(part));
        }
    }
    // GENEA-style rigs call the pelvis bone `b_root`; a `Root` above the hips loses to them.
    let hips = pick(&|s, c| s == Side::Centre && is_hips(c))
        .or_else(|| pick(&|s, c| s == Side::Centre && c == "root"));
    (map, hips)
}

/// Nodes that are joints of some skin.
fn skin_joints(avatar: &Avatar) -> Vec<usize> {
    let mut joints: Vec<usize> = avatar
        .palette
        .iter()
        .filter(|e| e.inverse_bind != glam::Mat4::IDENTITY || is_bone_like(avatar, e.node))
        .map(|e| e.node)
        .collect();
    joints.sort_unstable();
    joints.dedup();
    joints
}

fn is_bone_like(avatar: &Avatar, node: usize) -> bool {
    !avatar.primitives.iter().any(|p| p.node == node)
}

fn ancestors(avatar: &Avatar, node: usize) -> Vec<usize> {
    let mut out = vec![node];
    let mut p = avatar.nodes[node].parent;
    while let Some(q) = p {
        out.push(q);
        p = avatar.nodes[q].parent;
    }
    out
}

/// Maps `Spine1` to the lowest common ancestor of the neck and the two shoulders (or upper
/// arms), and `Spine` to the bone just below the hips on the path to it.
fn map_spine(avatar: &Avatar, map: &mut [Option<usize>; JOINT_COUNT], hips: Option<usize>) {
    let ends: Vec<usize> = [map[2], map[4].or(map[5]), map[8].or(map[9])]
        .into_iter()
        .flatten()
        .collect();
    if ends.len() < 2 {
        return;
    }
    let first = ancestors(avatar, ends[0]);
    let common = first.iter().copied().find(|a| {
        ends[1..]
            .iter()
            .all(|&e| ancestors(avatar, e).contains(a) && !ends.contains(a))
    });
    if map[1].is_none() {
        map[1] = common;
    }
    if map[0].is_none() {
        if let Some(chest) = map[1] {
            let path = ancestors(avatar, chest);
            // The bone whose parent is the hips (or the topmost bone of the skin).
            let below_hips = match hips.and_then(|h| path.iter().position(|&n| n == h)) {
                Some(k) if k >= 2 => Some(path[k - 1]),
                _ => None,
            };
            map[0] = below_hips;
        }
    }
}

/// Parses a mapping file: `ModelJoint = avatar bone name` per line; `#` starts a comment;
/// `ModelJoint =` (nothing after) leaves that joint unmapped.
pub fn parse_mapping(
    text: &str,
    avatar: &Avatar,
) -> Result<Vec<(usize, Option<usize>)>, RetargetError> {
    let mut out = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let err = |problem: String| RetargetError::MappingFile {
            line: i + 1,
            problem,
        };
        let (joint, bone) = line
            .split_once('=')
            .ok_or_else(|| err(format!("expected `ModelJoint = bone`, found {line:?}")))?;
        let joint = joint.trim();
        let j = gesture_model::skeleton::model_joint_index(joint).ok_or_else(|| {
            err(format!(
                "{joint:?} is not a model joint (one of {})",
                MODEL_JOINTS.join(", ")
            ))
        })?;
        let bone = bone.trim();
        let node = if bone.is_empty() {
            None
        } else {
            Some(
                avatar
                    .node_index(bone)
                    .ok_or_else(|| err(format!("the avatar has no node {bone:?}")))?,
            )
        };
        out.push((j, node));
    }
    Ok(out)
}

/// The shortest rotation taking direction `from` onto `to` (identity for degenerate input).
fn arc(from: Vec3, to: Vec3) -> Quat {
    match (from.try_normalize(), to.try_normalize()) {
        (Some(a), Some(b)) => Quat::from_rotation_arc(a, b),
        _ => Quat::IDENTITY,
    }
}

impl Retarget {
    /// Sets up retargeting with the file's VRM humanoid map where it has one, else the
    /// default name map, overridden by `mapping` (a mapping file's text) when given.
    pub fn new(avatar: &Avatar, mapping: Option<&str>) -> Result<Self, RetargetError> {
        let (mut map, hips, source) = match &avatar.humanoid {
            Some(h) => {
                let map = std::array::from_fn(|j| {
                    MODEL_JOINT_BONES[j].iter().find_map(|bone| h.node(bone))
                });
                let hips = h.node("hips").or_else(|| name_map(avatar).1);
                (map, hips, MapSource::Humanoid(h.version))
            }
            None => {
                let (map, hips) = name_map(avatar);
                (map, hips, MapSource::Names)
            }
        };
        let overridden = mapping.is_some();
        if let Some(text) = mapping {
            for (j, node) in parse_mapping(text, avatar)? {
                map[j] = node;
            }
        }
        map_spine(avatar, &mut map, hips);

        let locals = avatar.rest_locals();
        let world = avatar.world_matrices(&locals);
        let pos = |n: usize| world[n].w_axis.truncate();
        let rest_world_rotation: Vec<Quat> = world
            .iter()
            .map(|m| m.to_scale_rotation_translation().1.normalize())
            .collect();

        let mapped_names = || {
            MODEL_JOINTS
                .iter()
                .zip(&map)
                .filter_map(|(j, n)| n.map(|n| format!("{j}={}", avatar.nodes[n].name)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let (Some(l_arm), Some(r_arm)) = (map[5].or(map[4]), map[9].or(map[8])) else {
            return Err(RetargetError::MissingBones {
                what: "left and right arms".to_string(),
                mapped: mapped_names(),
            });
        };
        // The same landmarks on both skeletons give each its (left, up, forward) frame. Index
        // k in `SKELETON` is model joint k - 1; 0 is the root (Hips).
        let l_model = if map[5].is_some() { 6 } else { 5 };
        let r_model = if map[9].is_some() { 10 } else { 9 };
        let top = [(3, 4), (2, 3), (1, 2)]
            .into_iter()
            .find_map(|(j, k)| map[j].map(|n| (n, k)));
        let bottom = hips
            .map(|n| (n, 0))
            .or_else(|| map[0].map(|n| (n, 1)))
            .or_else(|| map[1].and_then(|n| avatar.nodes[n].parent).map(|n| (n, 0)));
        let (Some((top, top_model)), Some((bottom, bottom_model))) = (top, bottom) else {
            return Err(RetargetError::MissingBones {
                what: "head or neck and hips or spine".to_string(),
                mapped: mapped_names(),
            });
        };
        let model_rest = rest_positions_cm();
        let basis = |up: Vec3, across: Vec3, fallback: Vec3| {
            let up = up.normalize_or(Vec3::Y);
            let left = (across - up * across.dot(up)).normalize_or(fallback);
            (left, up, left.cross(up))
        };
        let (left, up, forward) = basis(pos(top) - pos(bottom), pos(l_arm) - pos(r_arm), Vec3::X);
        let (m_left, m_up, m_forward) = basis(
            model_rest[top_model] - model_rest[bottom_model],
            model_rest[l_model] - model_rest[r_model],
            Vec3::NEG_X,
        );
        let model_basis = Mat3::from_cols(m_left, m_up, m_forward);
        let avatar_basis = Mat3::from_cols(left, up, forward);
        let frame = Quat::from_mat3(&(avatar_basis * model_basis.transpose())).normalize();

        // Rest corrections from bone directions (joint -> child joint).
        let model_dir = |j: usize| -> Vec3 {
            let s = j + 1;
            match SKELETON.iter().position(|c| c.parent == Some(s)) {
                Some(c) => model_rest[c] - model_rest[s],
                None => Vec3::from_array(SKELETON[s].end_cm.unwrap_or([0.0, 1.0, 0.0])),
            }
        };
        let avatar_dir = |j: usize, node: usize| -> Option<Vec3> {
            // The mapped model child if any, else the mean of the node's children.
            let s = j + 1;
            let child_joint = SKELETON.iter().position(|c| c.parent == Some(s));
            if let Some(c) = child_joint.and_then(|c| map[c - 1]) {
                return Some(pos(c) - pos(node));
            }
            let children: Vec<Vec3> = (0..avatar.nodes.len())
                .filter(|&c| avatar.nodes[c].parent == Some(node))
                .map(|c| pos(c) - pos(node))
                .filter(|d| d.length() > 1e-6)
                .collect();
            if children.is_empty() {
                None
            } else {
                Some(children.iter().sum::<Vec3>() / children.len() as f32)
            }
        };
        let mut correction = [Quat::IDENTITY; JOINT_COUNT];
        for j in 0..JOINT_COUNT {
            // The spine and neck keep their own curvature; limbs and head align to the model.
            if j < 3 {
                continue;
            }
            if let Some(node) = map[j] {
                if let Some(d) = avatar_dir(j, node) {
                    correction[j] = arc(d, frame * model_dir(j));
                }
            }
        }
        let model_height_cm = model_rest[top_model].distance(model_rest[bottom_model]);
        let scale_per_cm = pos(top).distance(pos(bottom)) / model_height_cm.max(1e-3);
        Ok(Self {
            map,
            source,
            overridden,
            frame,
            correction,
            rest_world_rotation,
            up,
            left,
            forward,
            scale_per_cm,
            hips: pos(bottom),
            head: pos(top),
        })
    }

    /// Local node transforms that put the avatar in the model pose `local_rotations` (model
    /// joint order, relative to the Takeuchi rest).
    pub fn pose(&self, avatar: &Avatar, local_rotations: &[Quat; JOINT_COUNT]) -> Vec<Transform> {
        // World rotations of the model's joints (rest = identity everywhere).
        let mut model_world = [Quat::IDENTITY; 13];
        for (i, joint) in SKELETON.iter().enumerate().skip(1) {
            let parent = joint.parent.map_or(Quat::IDENTITY, |p| model_world[p]);
            model_world[i] = parent * local_rotations[i - 1];
        }
        let mut target = vec![None; avatar.nodes.len()];
        for j in 0..JOINT_COUNT {
            if let Some(node) = self.map[j] {
                let delta = self.frame * model_world[j + 1] * self.frame.inverse();
                target[node] =
                    Some((delta * self.correction[j] * self.rest_world_rotation[node]).normalize());
            }
        }
        let mut locals = avatar.rest_locals();
        let mut world_rotation = vec![Quat::IDENTITY; avatar.nodes.len()];
        for (i, node) in avatar.nodes.iter().enumerate() {
            let parent = node.parent.map_or(Quat::IDENTITY, |p| world_rotation[p]);
            if let Some(t) = target[i] {
                locals[i].rotation = (parent.inverse() * t).normalize();
            }
            world_rotation[i] = parent * locals[i].rotation;
        }
        locals
    }

    /// The avatar nodes the model's joints drive, in node order (each once).
    pub fn driven_nodes(&self) -> Vec<usize> {
        let mut nodes: Vec<usize> = self.map.iter().flatten().copied().collect();
        nodes.sort_unstable();
        nodes.dedup();
        nodes
    }

    /// The model joints that drive no avatar bone.
    pub fn unmapped(&self) -> Vec<&'static str> {
        MODEL_JOINTS
            .iter()
            .zip(&self.map)
            .filter(|(_, n)| n.is_none())
            .map(|(j, _)| *j)
            .collect()
    }

    /// How the bones were mapped, for the page: the source and the joints without a bone.
    pub fn summary(&self) -> String {
        let source = if self.overridden {
            format!("{} and a mapping file", self.source.label())
        } else {
            self.source.label().to_string()
        };
        match self.unmapped().as_slice() {
            [] => format!("{source}; all 12 model joints mapped"),
            missing => format!("{source}; no bone for {}", missing.join(", ")),
        }
    }

    /// Names of the avatar bones each model joint drives (for messages).
    pub fn describe(&self, avatar: &Avatar) -> String {
        MODEL_JOINTS
            .iter()
            .zip(&self.map)
            .map(|(j, n)| match n {
                Some(n) => format!("{j}={}", avatar.nodes[*n].name),
                None => format!("{j}=(unmapped)"),
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bone_names_of_common_conventions_classify() {
        let cases = [
            ("mixamorig:LeftForeArm", Side::Left, "forearm"),
            ("mixamorig:RightShoulder", Side::Right, "shoulder"),
            ("UpperArm.L", Side::Left, "upperarm"),
            ("Palm.R", Side::Right, "palm"),
            ("b_l_arm", Side::Left, "arm"),
            ("b_r_wrist", Side::Right, "wrist"),
            ("b_spine3", Side::Centre, "spine3"),
            ("leftUpperArm", Side::Left, "upperarm"),
            ("rightHand", Side::Right, "hand"),
            ("clavicle_l", Side::Left, "clavicle"),
            ("upperarm_r", Side::Right, "upperarm"),
            ("lowerarm_l", Side::Left, "lowerarm"),
            ("lShldr", Side::Left, "shldr"),
            ("rForeArm", Side::Right, "forearm"),
            ("Head", Side::Centre, "head"),
        ];
        for (name, side, core) in cases {
            assert_eq!(classify(name), (side, core.to_string()), "{name}");
        }
        assert_eq!(limb_part("handindex1"), None);
        assert_eq!(limb_part("forearm"), Some(2));
    }
}

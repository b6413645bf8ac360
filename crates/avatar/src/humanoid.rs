//! VRM's humanoid bone map: which node is the hips, the chest, the left upper arm and so on,
//! stated by the file (`VRM` extension for VRM 0.x, `VRMC_vrm` for VRM 1.0) instead of guessed
//! from bone names, which in VRM files are often "Left elbow", "J_Bip_L_LowerArm" or any text
//! in any language.

use serde_json::Value;

use gesture_model::skeleton::JOINT_COUNT;

/// Which VRM version's humanoid map a file has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VrmVersion {
    /// VRM 0.x (the `VRM` extension; models face -Z).
    V0,
    /// VRM 1.0 (the `VRMC_vrm` extension; models face +Z).
    V1,
}

impl VrmVersion {
    pub fn label(self) -> &'static str {
        match self {
            VrmVersion::V0 => "VRM 0.x humanoid",
            VrmVersion::V1 => "VRM 1.0 humanoid",
        }
    }
}

/// A file's humanoid map: VRM bone names (`hips`, `leftUpperArm`, ...) and their nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct Humanoid {
    pub version: VrmVersion,
    /// (VRM bone name, node index in the glTF file).
    pub bones: Vec<(String, usize)>,
}

/// The VRM bones each model joint takes, in `MODEL_JOINTS` order, first choice first (a
/// model without `chest` drives `upperChest` as the model's `Spine1`).
pub const MODEL_JOINT_BONES: [&[&str]; JOINT_COUNT] = [
    &["spine"],
    &["chest", "upperChest"],
    &["neck"],
    &["head"],
    &["leftShoulder"],
    &["leftUpperArm"],
    &["leftLowerArm"],
    &["leftHand"],
    &["rightShoulder"],
    &["rightUpperArm"],
    &["rightLowerArm"],
    &["rightHand"],
];

impl Humanoid {
    /// The humanoid map of a glTF document's JSON, if it has one (VRM 1.0 first).
    pub fn from_gltf_json(doc: &Value) -> Option<Self> {
        let node_of = |v: &Value| v.as_u64().and_then(|n| usize::try_from(n).ok());
        if let Some(bones) = doc["extensions"]["VRMC_vrm"]["humanoid"]["humanBones"].as_object() {
            let bones = bones
                .iter()
                .filter_map(|(name, b)| Some((name.clone(), node_of(&b["node"])?)))
                .collect();
            return Some(Self {
                version: VrmVersion::V1,
                bones,
            });
        }
        if let Some(bones) = doc["extensions"]["VRM"]["humanoid"]["humanBones"].as_array() {
            let bones = bones
                .iter()
                .filter_map(|b| Some((b["bone"].as_str()?.to_string(), node_of(&b["node"])?)))
                .collect();
            return Some(Self {
                version: VrmVersion::V0,
                bones,
            });
        }
        None
    }

    /// The node of VRM bone `name`.
    pub fn node(&self, name: &str) -> Option<usize> {
        self.bones.iter().find(|(b, _)| b == name).map(|(_, n)| *n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn both_versions_parse_and_bad_entries_are_skipped() {
        let v0 = json!({"extensions": {"VRM": {"humanoid": {"humanBones": [
            {"bone": "hips", "node": 3}, {"bone": "leftHand", "node": 9}, {"bone": "neck"}
        ]}}}});
        let h = Humanoid::from_gltf_json(&v0).expect("VRM 0.x");
        assert_eq!(h.version, VrmVersion::V0);
        assert_eq!(
            (h.node("hips"), h.node("leftHand"), h.node("neck")),
            (Some(3), Some(9), None)
        );
        let v1 = json!({"extensions": {"VRMC_vrm": {"humanoid": {"humanBones": {
            "hips": {"node": 1}, "head": {"node": "x"}
        }}}}});
        let h = Humanoid::from_gltf_json(&v1).expect("VRM 1.0");
        assert_eq!(h.version, VrmVersion::V1);
        assert_eq!((h.node("hips"), h.node("head")), (Some(1), None));
        assert_eq!(Humanoid::from_gltf_json(&json!({"asset": {}})), None);
    }
}

//! VRM avatars: bones mapped through the humanoid extension (VRM 0.x and 1.0), not names.

mod support;

use avatar::glb::{join_glb, split_glb};
use avatar::humanoid::{VrmVersion, MODEL_JOINT_BONES};
use avatar::retarget::MapSource;
use avatar::Retarget;
use gesture_model::skeleton::MODEL_JOINTS;
use serde_json::json;

#[test]
fn a_vrm_0_file_maps_through_its_humanoid() {
    let Some(path) = support::shared_asset("avatars/cryptovoxels.vrm") else {
        return;
    };
    let avatar = avatar::load_file(&path).expect("the VRM loads");
    let humanoid = avatar.humanoid.as_ref().expect("a humanoid map");
    assert_eq!(humanoid.version, VrmVersion::V0);
    let retarget = Retarget::new(&avatar, None).expect("retargets");
    assert_eq!(retarget.source, MapSource::Humanoid(VrmVersion::V0));
    assert!(retarget.unmapped().is_empty(), "{}", retarget.summary());
    let name = |j: &str| {
        let k = MODEL_JOINTS.iter().position(|m| *m == j).expect("joint");
        avatar.nodes[retarget.map[k].expect("mapped")].name.clone()
    };
    assert_eq!(name("LeftForeArm"), "Left elbow");
    assert_eq!(name("RightHand"), "Right wrist");
    // VRM 0.x models face -Z.
    assert!(retarget.forward.z < -0.9, "forward {}", retarget.forward);
}

/// A VRM 1.0 file made from a glTF avatar: every node renamed to a meaningless name (spaces,
/// non-Latin letters), the bones stated only by a `VRMC_vrm` humanoid block.
fn vrm1_from(glb: &[u8], original: &avatar::Avatar, map: &Retarget) -> Vec<u8> {
    let (mut doc, bin) = split_glb(glb).expect("glb");
    let hips = original
        .nodes
        .iter()
        .find(|n| n.name.eq_ignore_ascii_case("hips"))
        .map(|n| n.gltf_index);
    let mut bones = serde_json::Map::new();
    for (j, node) in map.map.iter().enumerate() {
        let node = node.expect("the original maps every joint");
        let index = original.nodes[node].gltf_index;
        bones.insert(
            MODEL_JOINT_BONES[j][0].to_string(),
            json!({ "node": index }),
        );
    }
    if let Some(h) = hips {
        bones.insert("hips".to_string(), json!({ "node": h }));
    }
    for (i, node) in doc["nodes"]
        .as_array_mut()
        .expect("nodes")
        .iter_mut()
        .enumerate()
    {
        node["name"] = json!(format!("骨 {i} ノード"));
    }
    doc["extensionsUsed"] = json!(["VRMC_vrm"]);
    doc["extensions"] = json!({ "VRMC_vrm": {
        "specVersion": "1.0",
        "meta": { "name": "test", "licenseUrl": "https://vrm.dev/licenses/1.0/" },
        "humanoid": { "humanBones": bones },
    }});
    join_glb(&doc, bin).expect("joined")
}

#[test]
fn a_vrm_1_file_with_meaningless_names_maps_through_its_humanoid() {
    let Some(path) = support::shared_asset("avatars/quaternius_male_suit.glb") else {
        return;
    };
    let glb = std::fs::read(path).expect("read");
    let original = avatar::load_glb(&glb).expect("loads");
    let by_names = Retarget::new(&original, None).expect("the original maps by names");
    let vrm = vrm1_from(&glb, &original, &by_names);
    let avatar = avatar::load_glb(&vrm).expect("the VRM 1.0 file loads");
    assert!(avatar.nodes.iter().all(|n| n.name.starts_with("骨 ")));
    let retarget = Retarget::new(&avatar, None).expect("maps through the humanoid");
    assert_eq!(retarget.source, MapSource::Humanoid(VrmVersion::V1));
    for (j, (a, b)) in retarget.map.iter().zip(&by_names.map).enumerate() {
        let (a, b) = (a.expect("mapped"), b.expect("mapped"));
        assert_eq!(
            avatar.nodes[a].gltf_index, original.nodes[b].gltf_index,
            "{}",
            MODEL_JOINTS[j]
        );
    }
    // glTF (and VRM 1.0) models face +Z.
    assert!(retarget.forward.z > 0.9, "forward {}", retarget.forward);
    // Without the humanoid block the names say nothing: retargeting fails by name.
    let (mut doc, bin) = split_glb(&vrm).expect("glb");
    doc.as_object_mut().expect("object").remove("extensions");
    let plain = avatar::load_glb(&join_glb(&doc, bin).expect("joined")).expect("loads");
    assert!(plain.humanoid.is_none());
    assert!(Retarget::new(&plain, None).is_err());
}

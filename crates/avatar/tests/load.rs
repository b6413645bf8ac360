//! glTF loading: the shared avatars and the default mannequin load, with clear errors for bad
//! files.

mod support;

#[test]
fn every_shared_avatar_loads() {
    for name in support::SHARED_AVATARS {
        let Some(path) = support::shared_asset(name) else {
            continue;
        };
        let avatar = avatar::load_file(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!(
            "{name}: {} nodes, {} palette, {} primitives, {} vertices, {} materials, {} textures, warnings {:?}",
            avatar.nodes.len(),
            avatar.palette.len(),
            avatar.primitives.len(),
            avatar.vertex_count(),
            avatar.materials.len(),
            avatar.textures.len(),
            avatar.warnings
        );
        assert!(!avatar.primitives.is_empty() && avatar.vertex_count() > 1000);
        assert!(
            avatar.palette.len() >= 13,
            "{name}: {} joints",
            avatar.palette.len()
        );
        for p in &avatar.primitives {
            assert!(p.indices.len() % 3 == 0 && !p.indices.is_empty());
            for v in &p.vertices {
                let sum: f32 = v.weights.iter().sum();
                assert!((sum - 1.0).abs() < 1e-4, "{name}: weights sum to {sum}");
                assert!(v
                    .joints
                    .iter()
                    .all(|&j| (j as usize) < avatar.palette.len()));
            }
        }
    }
}

/// The mannequin's `.glb` with its JSON chunk edited by `edit`.
fn edited_mannequin(edit: impl Fn(&str) -> String) -> Vec<u8> {
    let glb = avatar::MANNEQUIN_GLB;
    let json_len = u32::from_le_bytes([glb[12], glb[13], glb[14], glb[15]]) as usize;
    let json = std::str::from_utf8(&glb[20..20 + json_len]).expect("utf-8 JSON");
    let mut new_json = edit(json.trim_end()).into_bytes();
    while !new_json.len().is_multiple_of(4) {
        new_json.push(b' ');
    }
    let bin = &glb[20 + json_len..];
    let total = 12 + 8 + new_json.len() + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(new_json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&new_json);
    out.extend_from_slice(bin);
    out
}

#[test]
fn the_bundled_mannequin_loads_with_one_skinned_primitive() {
    let avatar = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    assert_eq!(avatar.primitives.len(), 1);
    assert_eq!(avatar.palette.len(), 13);
    assert!(avatar.node_index("LeftForeArm").is_some());
}

#[test]
fn a_file_without_a_skin_is_refused() {
    let glb = edited_mannequin(|j| j.replace(",\"skin\":0", ""));
    let err = avatar::load_glb(&glb).expect_err("no skin");
    assert!(matches!(err, avatar::LoadError::NoSkin), "{err}");
}

#[test]
fn a_skin_without_inverse_bind_matrices_is_refused_by_name() {
    let glb = edited_mannequin(|j| j.replace("\"inverseBindMatrices\":5,", ""));
    let err = avatar::load_glb(&glb).expect_err("no inverse binds");
    assert!(err.to_string().contains("Takeuchi"), "{err}");
    assert!(matches!(
        err,
        avatar::LoadError::MissingInverseBindMatrices { .. }
    ));
}

#[test]
fn more_than_four_influences_keep_the_largest_four_renormalised() {
    // A second influence set (here the first repeated, so 8 per vertex) must be cut to 4.
    let glb = edited_mannequin(|j| {
        j.replace(
            "\"WEIGHTS_0\":3}",
            "\"WEIGHTS_0\":3,\"JOINTS_1\":2,\"WEIGHTS_1\":3}",
        )
    });
    let avatar = avatar::load_glb(&glb).expect("loads with a warning");
    assert!(
        avatar.warnings.iter().any(|w| w.contains("largest 4")),
        "{:?}",
        avatar.warnings
    );
    for v in &avatar.primitives[0].vertices {
        let sum: f32 = v.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }
}

#[test]
fn broken_files_give_errors_not_panics() {
    assert!(avatar::load_glb(b"not a gltf file").is_err());
    let glb = avatar::MANNEQUIN_GLB;
    for cut in [12, 20, 100, glb.len() / 2, glb.len() - 4] {
        assert!(
            avatar::load_glb(&glb[..cut]).is_err(),
            "cut at {cut} accepted"
        );
    }
    let out_of_range = edited_mannequin(|j| j.replace("\"joints\":[1,", "\"joints\":[99,"));
    assert!(avatar::load_glb(&out_of_range).is_err());
    let missing = avatar::load_file(std::path::Path::new("no/such/avatar.glb"));
    assert!(matches!(missing, Err(avatar::LoadError::Io { .. })));
}

#[test]
fn an_unskinned_mesh_follows_its_node() {
    // The mannequin's mesh again, as a plain (unskinned) node under the left hand.
    let glb = edited_mannequin(|j| {
        j.replace(
            "{\"name\":\"LeftHand\",\"translation\":[-17.165703,0,0]}",
            "{\"name\":\"LeftHand\",\"translation\":[-17.165703,0,0],\"children\":[15]}",
        )
        .replace(
            "{\"name\":\"Mannequin\",\"mesh\":0,\"skin\":0}",
            "{\"name\":\"Mannequin\",\"mesh\":0,\"skin\":0},{\"name\":\"Prop\",\"mesh\":0,\"scale\":[0.1,0.1,0.1]}",
        )
    });
    let avatar = avatar::load_glb(&glb).expect("loads");
    assert_eq!(avatar.primitives.len(), 2, "the prop is drawn too");
    let prop_node = avatar.node_index("Prop").expect("prop node");
    let prop = avatar
        .primitives
        .iter()
        .find(|p| p.node == prop_node)
        .expect("prop primitive");
    let entry = prop.vertices[0].joints[0] as usize;
    assert_eq!(avatar.palette[entry].node, prop_node);
    // Raise the left arm: the prop moves with the hand, rigidly.
    let retarget = avatar::Retarget::new(&avatar, None).expect("retarget");
    let skin = |pose: &avatar::pose::JointRotations| {
        let world = avatar.world_matrices(&retarget.pose(&avatar, pose));
        let palette = avatar.palette_matrices(&world);
        (
            avatar::skin_cpu::skin(&prop.vertices, &palette),
            world[avatar.node_index("LeftHand").expect("hand")],
        )
    };
    let (rest, hand_rest) = skin(&avatar::pose::T_POSE);
    let (up, hand_up) = skin(&avatar::pose::NamedPose::ArmsUp.rotations());
    for ((a, b), v) in rest.iter().zip(&up).zip(&prop.vertices).step_by(97) {
        let expect_a =
            (hand_rest * avatar.nodes[prop_node].rest.matrix()).transform_point3(v.position);
        let expect_b =
            (hand_up * avatar.nodes[prop_node].rest.matrix()).transform_point3(v.position);
        assert!(a.position.distance(expect_a) < 1e-4);
        assert!(b.position.distance(expect_b) < 1e-4);
    }
    let moved = rest[0].position.distance(up[0].position);
    assert!(moved > 0.05, "prop moved only {moved} m");
}

#[test]
fn a_required_extension_we_cannot_read_is_named_in_the_error() {
    let glb = edited_mannequin(|j| {
        j.replacen(
            "{\"asset\":",
            "{\"extensionsUsed\":[\"KHR_draco_mesh_compression\"],\"extensionsRequired\":[\"KHR_draco_mesh_compression\"],\"asset\":",
            1,
        )
    });
    let err = avatar::load_glb(&glb).expect_err("draco is not supported");
    assert!(err.to_string().contains("draco"), "{err}");
}

//! Retargeting: the model's poses land on the right bones of every avatar (limb directions
//! match the model's in world space, the head turns to the figure's own left, nothing is
//! mirrored), and the mannequin takes the model's rotations unchanged.

mod support;

use avatar::pose::NamedPose;
use avatar::{Avatar, Retarget};
use gesture_model::skeleton::{model_joint_index, rest_positions_cm, JOINT_COUNT, SKELETON};
use glam::{Quat, Vec3};

/// Largest angle (degrees) between a retargeted limb bone and the model's.
const LIMB_DIRECTION_TOLERANCE_DEG: f32 = 2.0;

/// f32 round-off through the glTF root's half turn and 0.01 scale.
const MANNEQUIN_ROTATION_TOLERANCE_RAD: f32 = 1e-3;

fn avatars() -> Vec<(String, Avatar)> {
    let mut out = vec![(
        "mannequin".to_string(),
        avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin"),
    )];
    for name in support::SHARED_AVATARS {
        if let Some(path) = support::shared_asset(name) {
            out.push((name.to_string(), avatar::load_file(&path).expect(name)));
        }
    }
    out
}

/// Model joint world rotations and positions (cm) for local rotations.
fn model_fk(rotations: &[Quat; JOINT_COUNT]) -> ([Quat; 13], [Vec3; 13]) {
    let rest = rest_positions_cm();
    let mut rot = [Quat::IDENTITY; 13];
    let mut pos = rest;
    for (i, joint) in SKELETON.iter().enumerate().skip(1) {
        let p = joint.parent.unwrap_or(0);
        rot[i] = rot[p] * rotations[i - 1];
        pos[i] = pos[p] + rot[p] * (rest[i] - rest[p]);
    }
    (rot, pos)
}

fn angle_deg(a: Vec3, b: Vec3) -> f32 {
    a.normalize()
        .dot(b.normalize())
        .clamp(-1.0, 1.0)
        .acos()
        .to_degrees()
}

#[test]
fn every_avatar_maps_all_twelve_joints() {
    for (name, avatar) in avatars() {
        let retarget = Retarget::new(&avatar, None).expect(&name);
        eprintln!("{name}: {}", retarget.describe(&avatar));
        for (j, node) in retarget.map.iter().enumerate() {
            // The robot has no hand bone (its palms hang off the forearm): hands stay at rest.
            let optional = name.contains("robot") && (j == 7 || j == 11);
            assert!(
                node.is_some() || optional,
                "{name}: model joint {j} unmapped"
            );
        }
        // The figure's left is on the left: the left arm lies along +left from the right.
        let world = avatar.world_matrices(&avatar.rest_locals());
        let x = |n: Option<usize>| n.map_or(0.0, |n| world[n].w_axis.truncate().dot(retarget.left));
        assert!(
            x(retarget.map[5]) > x(retarget.map[9]),
            "{name}: sides swapped"
        );
    }
}

#[test]
fn limbs_point_where_the_model_points_in_every_pose() {
    let limbs = [
        ("LeftShoulder", "LeftArm"),
        ("LeftArm", "LeftForeArm"),
        ("LeftForeArm", "LeftHand"),
        ("RightShoulder", "RightArm"),
        ("RightArm", "RightForeArm"),
        ("RightForeArm", "RightHand"),
    ];
    for (name, avatar) in avatars() {
        let retarget = Retarget::new(&avatar, None).expect(&name);
        for pose in NamedPose::ALL {
            let rotations = pose.rotations();
            let world = avatar.world_matrices(&retarget.pose(&avatar, &rotations));
            let (_, model_pos) = model_fk(&rotations);
            for (from, to) in limbs {
                let (jf, jt) = (
                    model_joint_index(from).unwrap_or(0),
                    model_joint_index(to).unwrap_or(0),
                );
                let (Some(nf), Some(nt)) = (retarget.map[jf], retarget.map[jt]) else {
                    assert!(name.contains("robot"), "{name}: {from} or {to} unmapped");
                    continue;
                };
                let avatar_dir = world[nt].w_axis.truncate() - world[nf].w_axis.truncate();
                let model_dir = retarget.frame * (model_pos[jt + 1] - model_pos[jf + 1]);
                let err = angle_deg(avatar_dir, model_dir);
                assert!(
                    err < LIMB_DIRECTION_TOLERANCE_DEG,
                    "{name} {}: bone {from}->{to} is {err:.1} degrees off",
                    pose.name()
                );
            }
        }
    }
}

#[test]
fn head_turns_to_the_figures_left_and_nods_down() {
    for (name, avatar) in avatars() {
        let retarget = Retarget::new(&avatar, None).expect(&name);
        let head = retarget.map[3].expect("head mapped");
        let rest = avatar.world_matrices(&retarget.pose(&avatar, &avatar::pose::T_POSE));
        let face = |pose: &[Quat; JOINT_COUNT]| {
            let world = avatar.world_matrices(&retarget.pose(&avatar, pose));
            let delta = world[head].to_scale_rotation_translation().1
                * rest[head].to_scale_rotation_translation().1.inverse();
            delta * retarget.forward
        };
        // ArmsUp turns the head 40 degrees to the figure's left.
        let turned = face(&NamedPose::ArmsUp.rotations());
        let sideways = turned.dot(retarget.left);
        assert!(
            (sideways - 40f32.to_radians().sin()).abs() < 0.08,
            "{name}: head turn moved the face {sideways:.2} toward the left"
        );
        // Gesture nods 20 degrees (neck): the face points down.
        let nodded = face(&NamedPose::Gesture.rotations());
        assert!(
            nodded.dot(retarget.up) < -0.2,
            "{name}: nod went {:.2} up",
            nodded.dot(retarget.up)
        );
    }
}

#[test]
fn the_mannequin_takes_model_rotations_unchanged() {
    let avatar = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    let retarget = Retarget::new(&avatar, None).expect("retarget");
    let rotations = NamedPose::Gesture.rotations();
    let locals = retarget.pose(&avatar, &rotations);
    for (j, node) in retarget.map.iter().enumerate() {
        let node = node.expect("mapped");
        assert_eq!(
            avatar.nodes[node].name,
            gesture_model::skeleton::MODEL_JOINTS[j]
        );
        let diff = locals[node].rotation.inverse() * rotations[j];
        let err = gesture_model::rotation::quat_to_rotvec(diff).length();
        assert!(
            err < MANNEQUIN_ROTATION_TOLERANCE_RAD,
            "joint {j}: {err} rad"
        );
    }
}

#[test]
fn a_mapping_file_overrides_the_name_map_and_reports_bad_lines() {
    let avatar = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    let text = "# custom\nHead = Neck\nLeftHand =\n";
    let retarget = Retarget::new(&avatar, Some(text)).expect("mapping");
    assert_eq!(retarget.map[3], avatar.node_index("Neck"));
    assert_eq!(retarget.map[7], None);
    let bad = Retarget::new(&avatar, Some("Elbow = Neck")).expect_err("not a joint");
    assert!(bad.to_string().contains("line 1"), "{bad}");
    let missing = Retarget::new(&avatar, Some("Head = NoSuchBone")).expect_err("no node");
    assert!(missing.to_string().contains("NoSuchBone"), "{missing}");
}

//! The rest pose of silence: torso and head upright, both arms hanging relaxed at the sides with
//! the elbows slightly bent.
//!
//! The skeleton's own rest pose (every rotation the identity) is a T-pose, which is how the BVH
//! corpus defines its offsets but not how anyone stands while silent. The trainer's synthetic
//! corpus rests in this pose between gestures (`trainer/gesticulate_trainer/synth/poses.py`,
//! `rest_params()`), so it is also what the page shows, and idles around, when nobody speaks.
//!
//! `assets/rest_pose.json` holds the same numbers; a test here and the trainer's
//! `tests/test_rest_pose.py` both check against it, so the two sides cannot drift apart.

use glam::Quat;

use crate::rotation::rotvec_to_quat;
use crate::skeleton::{JOINT_COUNT, POSE_DIM};

/// The rest pose as 36 numbers: per model joint (in [`crate::skeleton::MODEL_JOINTS`] order)
/// the rotation vector (axis * angle, radians) of its local rotation relative to the T-pose.
#[rustfmt::skip]
pub const REST_POSE: [f32; POSE_DIM] = [
    0.0, 0.0, 0.0, // Spine
    0.0, 0.0, 0.0, // Spine1
    0.0, 0.0, 0.0, // Neck
    0.0, 0.0, 0.0, // Head
    0.0, 0.0, 0.0, // LeftShoulder
    -0.215_212_42, -0.229_215_67, 1.419_346_3, // LeftArm
    0.0, -0.244_346_1, 0.0, // LeftForeArm
    0.0, -0.069_813_17, 0.0, // LeftHand
    0.0, 0.0, 0.0, // RightShoulder
    -0.215_212_42, 0.229_215_67, -1.419_346_3, // RightArm
    0.0, 0.244_346_1, 0.0, // RightForeArm
    0.0, 0.069_813_17, 0.0, // RightHand
];

/// The rest pose as one local rotation per model joint.
pub fn rest_rotations() -> [Quat; JOINT_COUNT] {
    std::array::from_fn(|j| {
        rotvec_to_quat(glam::Vec3::new(
            REST_POSE[3 * j],
            REST_POSE[3 * j + 1],
            REST_POSE[3 * j + 2],
        ))
    })
}

#[cfg(test)]
mod tests {
    use glam::Vec3;

    use super::*;
    use crate::skeleton::{MODEL_JOINTS, SKELETON};

    /// World positions (cm) of all skeleton joints for local rotations of the model joints.
    fn world_positions_cm(local: &[Quat; JOINT_COUNT]) -> [Vec3; 13] {
        let mut position = [Vec3::ZERO; 13];
        let mut rotation = [Quat::IDENTITY; 13];
        for (i, joint) in SKELETON.iter().enumerate() {
            let own = if i == 0 { Quat::IDENTITY } else { local[i - 1] };
            let offset = Vec3::from_array(joint.offset_cm);
            match joint.parent {
                Some(p) => {
                    position[i] = position[p] + rotation[p] * offset;
                    rotation[i] = rotation[p] * own;
                }
                None => {
                    position[i] = offset;
                    rotation[i] = own;
                }
            }
        }
        position
    }

    #[test]
    fn matches_the_shared_asset() {
        let text = include_str!("../assets/rest_pose.json");
        let asset: serde_json::Value = serde_json::from_str(text).expect("rest_pose.json parses");
        let joints = &asset["joints"];
        for (j, name) in MODEL_JOINTS.iter().enumerate() {
            let values = joints[name]
                .as_array()
                .unwrap_or_else(|| panic!("rest_pose.json lacks joint {name}"));
            assert_eq!(values.len(), 3, "{name}");
            for (k, v) in values.iter().enumerate() {
                let v = v.as_f64().expect("a number") as f32;
                let ours = REST_POSE[3 * j + k];
                assert!(
                    (v - ours).abs() < 1e-6,
                    "{name}[{k}]: asset {v}, Rust {ours}"
                );
            }
        }
        assert_eq!(joints.as_object().map(|o| o.len()), Some(JOINT_COUNT));
    }

    #[test]
    fn arms_hang_at_the_sides() {
        let p = world_positions_cm(&rest_rotations());
        let at = |name: &str| {
            let j = MODEL_JOINTS.iter().position(|&n| n == name).expect("joint");
            p[j + 1]
        };
        for (shoulder, elbow, hand, outward) in [
            ("LeftArm", "LeftForeArm", "LeftHand", -1.0),
            ("RightArm", "RightForeArm", "RightHand", 1.0),
        ] {
            let (s, e, h) = (at(shoulder), at(elbow), at(hand));
            // Elbow and wrist well below the shoulder (the upper arm is 15 cm, the forearm
            // 17 cm), not stretched sideways, the elbow a little out from the body.
            assert!(
                s.y - e.y > 12.0 && s.y - h.y > 25.0,
                "{hand} at {h}, shoulder {s}"
            );
            assert!(
                (h.x - s.x).abs() < 15.0,
                "{hand} too far sideways: {h} vs {s}"
            );
            assert!(
                outward * (e.x - s.x) > 0.0,
                "{elbow} tucked into the body: {e}"
            );
        }
        let (l, r) = (at("LeftHand"), at("RightHand"));
        assert!(
            (l.y - r.y).abs() < 1e-3 && (l.x + r.x).abs() < 0.5,
            "{l} vs {r}"
        );
    }
}

//! The model's skeleton: 12 upper-body joints of the Takeuchi et al. 2017 gesture corpus.
//!
//! The facts (names, parents, rest offsets in centimetres, ZXY Euler channels) are those of the
//! corpus' BVH hierarchy. In the rest pose every joint rotation is the identity: the figure
//! stands upright along +Y with the arms stretched sideways (a T-pose); the left arm extends
//! along -X, the right arm along +X, and the figure faces -Z (in the corpus' full hierarchy the
//! toes and thumbs point along -Z, and only a figure facing -Z has its left at -X in BVH's
//! right-handed frame). The pose of silence, arms hanging at the sides, is
//! [`crate::rest_pose::REST_POSE`].
//!
//! Motion is 36 numbers a frame: for each joint of [`MODEL_JOINTS`] in order, the rotation
//! vector (axis * angle, radians) of its local rotation relative to the rest pose.

use glam::Vec3;

/// A joint of the skeleton (the root plus the model's joints).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Joint {
    /// Name in the BVH hierarchy.
    pub name: &'static str,
    /// Index of the parent in [`SKELETON`], `None` for the root.
    pub parent: Option<usize>,
    /// Offset from the parent joint in the rest pose, in centimetres.
    pub offset_cm: [f32; 3],
    /// For joints without a child in this skeleton, the offset of the BVH "End Site" (for
    /// heads and hands: the tip of the head and of the middle finger), in centimetres.
    pub end_cm: Option<[f32; 3]>,
}

/// The joints, root first, then the 12 model joints in model order (so model joint `j` is
/// `SKELETON[j + 1]`). Parents always come before children.
pub const SKELETON: [Joint; 13] = [
    joint("Hips", None, [0.0, 60.0, 0.0], None),
    joint("Spine", Some(0), [0.0, 4.744019, 0.0], None),
    joint("Spine1", Some(1), [0.0, 11.747704, 0.0], None),
    joint("Neck", Some(2), [0.0, 11.699501, -1.06359], None),
    joint(
        "Head",
        Some(3),
        [0.0, 8.099556, 1.15708],
        Some([0.0, 7.463501, 0.0]),
    ),
    joint(
        "LeftShoulder",
        Some(2),
        [-2.32396, 10.457596, 0.333555],
        None,
    ),
    joint("LeftArm", Some(5), [-7.10262, 0.0, 0.0], None),
    joint("LeftForeArm", Some(6), [-15.3019, 0.0, 0.0], None),
    joint(
        "LeftHand",
        Some(7),
        [-17.165703, 0.0, 0.0],
        Some([-13.936119, 0.0, -0.671109]),
    ),
    joint(
        "RightShoulder",
        Some(2),
        [2.286459, 10.457596, 0.333558],
        None,
    ),
    joint("RightArm", Some(9), [7.102619, 0.0, 0.0], None),
    joint("RightForeArm", Some(10), [15.301899, 0.0, 0.0], None),
    joint(
        "RightHand",
        Some(11),
        [17.165699, 0.0, 0.0],
        Some([13.93615, 0.0, -0.671109]),
    ),
];

const fn joint(
    name: &'static str,
    parent: Option<usize>,
    offset_cm: [f32; 3],
    end_cm: Option<[f32; 3]>,
) -> Joint {
    Joint {
        name,
        parent,
        offset_cm,
        end_cm,
    }
}

/// Number of joints the model drives.
pub const JOINT_COUNT: usize = 12;
/// Numbers per motion frame (a rotation vector per joint).
pub const POSE_DIM: usize = JOINT_COUNT * 3;
/// The model's joints, in the order of the 36-D pose vector.
pub const MODEL_JOINTS: [&str; JOINT_COUNT] = [
    "Spine",
    "Spine1",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
];

/// Index of a model joint by name.
pub fn model_joint_index(name: &str) -> Option<usize> {
    MODEL_JOINTS.iter().position(|&j| j == name)
}

/// Rest-pose world positions of all [`SKELETON`] joints, in centimetres.
pub fn rest_positions_cm() -> [Vec3; 13] {
    let mut out = [Vec3::ZERO; 13];
    for (i, joint) in SKELETON.iter().enumerate() {
        let offset = Vec3::from_array(joint.offset_cm);
        out[i] = match joint.parent {
            Some(p) => out[p] + offset,
            None => offset,
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_joints_follow_the_root_in_order() {
        for (j, name) in MODEL_JOINTS.iter().enumerate() {
            assert_eq!(SKELETON[j + 1].name, *name);
        }
        for (i, joint) in SKELETON.iter().enumerate() {
            if let Some(p) = joint.parent {
                assert!(p < i, "{} has parent after it", joint.name);
            }
        }
    }

    #[test]
    fn rest_pose_is_a_t_pose() {
        let p = rest_positions_cm();
        let left_hand = p[model_joint_index("LeftHand").map_or(0, |i| i + 1)];
        let right_hand = p[model_joint_index("RightHand").map_or(0, |i| i + 1)];
        let head = p[model_joint_index("Head").map_or(0, |i| i + 1)];
        assert!(left_hand.x < -40.0 && right_hand.x > 40.0);
        assert!((left_hand.y - right_hand.y).abs() < 1e-3);
        assert!(head.y > left_hand.y);
    }
}

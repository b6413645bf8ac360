//! Model poses: 36-D rotation vectors to joint quaternions, and motion sampled at any time.
//!
//! Motion at 20 fps is shown at display rate by slerping each joint between the two nearest
//! frames (never by blending Euler angles or rotation vectors component-wise).
//!
//! Two poses serve as references: [`T_POSE`], the skeleton's own rest (every rotation the
//! identity, arms stretched sideways), which the BVH offsets and all rotations are relative to,
//! and [`rest`], the rest pose of silence (arms hanging at the sides,
//! [`gesture_model::rest_pose`]), which is how the figure stands when nobody speaks.

use gesture_model::rotation::rotvec_to_quat;
use gesture_model::skeleton::{model_joint_index, JOINT_COUNT, POSE_DIM};
use glam::{Quat, Vec3};

/// Local rotations of the model's joints, relative to the Takeuchi T-pose.
pub type JointRotations = [Quat; JOINT_COUNT];

/// The skeleton's T-pose (every joint at identity, arms stretched sideways): what rotations are
/// relative to, not a pose anyone stands in.
pub const T_POSE: JointRotations = [Quat::IDENTITY; JOINT_COUNT];

/// The rest pose of silence: upright, arms hanging relaxed at the sides
/// ([`gesture_model::rest_pose::REST_POSE`]).
pub fn rest() -> JointRotations {
    gesture_model::rest_pose::rest_rotations()
}

/// Joint rotations of one 36-D pose vector.
pub fn rotations_of(pose: &[f32; POSE_DIM]) -> JointRotations {
    std::array::from_fn(|j| rotvec_to_quat(Vec3::from_slice(&pose[3 * j..3 * j + 3])))
}

/// The pose at time `t_s` of motion sampled at `fps`, slerping between neighbouring frames;
/// times before the first or after the last frame hold the end frames. Empty motion (or a bad
/// `fps`) is the [`rest`] pose.
pub fn sample(frames: &[[f32; POSE_DIM]], fps: f32, t_s: f32) -> JointRotations {
    if frames.is_empty() || fps.is_nan() || fps <= 0.0 {
        return rest();
    }
    let x = (t_s * fps).clamp(0.0, (frames.len() - 1) as f32);
    let i = (x.floor() as usize).min(frames.len() - 1);
    let k = (i + 1).min(frames.len() - 1);
    let a = rotations_of(&frames[i]);
    let b = rotations_of(&frames[k]);
    let f = x - i as f32;
    std::array::from_fn(|j| a[j].slerp(b[j], f).normalize())
}

/// Named test poses used by the golden images and by `gesticulate render --pose`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NamedPose {
    /// The rest pose of silence: arms hanging at the sides ([`rest`]).
    Rest,
    /// The skeleton's T-pose, arms stretched sideways ([`T_POSE`]).
    TPose,
    /// Both arms raised 60 degrees, the left elbow bent forward, the head turned to the
    /// figure's left.
    ArmsUp,
    /// Arms lowered toward the sides, the right elbow bent forward, a nod.
    Gesture,
}

impl NamedPose {
    pub const ALL: [NamedPose; 4] = [
        NamedPose::Rest,
        NamedPose::TPose,
        NamedPose::ArmsUp,
        NamedPose::Gesture,
    ];

    pub fn name(self) -> &'static str {
        match self {
            NamedPose::Rest => "rest",
            NamedPose::TPose => "t-pose",
            NamedPose::ArmsUp => "arms-up",
            NamedPose::Gesture => "gesture",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }

    /// The joint rotations; [`NamedPose::ArmsUp`] and [`NamedPose::Gesture`] are set relative
    /// to the T-pose. In the model's frame the figure's left is -X, up +Y and forward -Z;
    /// `R_z(a)` turns +X toward +Y, `R_y(a)` turns -Z toward -X, `R_x(a)` turns -Z toward +Y.
    pub fn rotations(self) -> JointRotations {
        if self == NamedPose::Rest {
            return rest();
        }
        let mut r = T_POSE;
        let set = |r: &mut JointRotations, name: &str, q: Quat| {
            if let Some(j) = model_joint_index(name) {
                r[j] = q;
            }
        };
        let deg = f32::to_radians;
        match self {
            NamedPose::Rest | NamedPose::TPose => {}
            NamedPose::ArmsUp => {
                // Left arm (along -X) raised 60 degrees: R_z(-a) turns -X toward +Y.
                set(&mut r, "LeftArm", Quat::from_rotation_z(deg(-60.0)));
                // Left elbow bent 70 degrees forward: R_y(-a) turns -X toward -Z.
                set(&mut r, "LeftForeArm", Quat::from_rotation_y(deg(-70.0)));
                // Right arm (along +X) raised 60 degrees: R_z(a) turns +X toward +Y.
                set(&mut r, "RightArm", Quat::from_rotation_z(deg(60.0)));
                // Head turned 40 degrees toward the figure's left: R_y(a) turns -Z toward -X.
                set(&mut r, "Head", Quat::from_rotation_y(deg(40.0)));
            }
            NamedPose::Gesture => {
                // Arms lowered 70 degrees toward the sides.
                set(&mut r, "LeftArm", Quat::from_rotation_z(deg(70.0)));
                set(&mut r, "RightArm", Quat::from_rotation_z(deg(-70.0)));
                // Right elbow bent 80 degrees forward: R_y(a) turns +X toward -Z.
                set(&mut r, "RightForeArm", Quat::from_rotation_y(deg(80.0)));
                // A nod (the face goes down) and the chest turned a little to the left.
                set(&mut r, "Neck", Quat::from_rotation_x(deg(-20.0)));
                set(&mut r, "Spine1", Quat::from_rotation_y(deg(10.0)));
            }
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_model::rotation::quat_to_rotvec;

    #[test]
    fn sampling_slerps_between_frames_and_holds_the_ends() {
        let a = [0.0f32; POSE_DIM];
        let mut b = [0.0f32; POSE_DIM];
        b[0] = 1.0; // Spine: 1 rad about X
        let frames = [a, b];
        let mid = sample(&frames, 20.0, 0.025);
        assert!((quat_to_rotvec(mid[0]) - Vec3::new(0.5, 0.0, 0.0)).length() < 1e-5);
        assert!(sample(&frames, 20.0, -1.0)[0].angle_between(Quat::IDENTITY) < 1e-6);
        assert!((quat_to_rotvec(sample(&frames, 20.0, 9.0)[0]).x - 1.0).abs() < 1e-5);
        assert_eq!(sample(&[], 20.0, 1.0), rest());
    }

    #[test]
    fn named_poses_round_trip_and_rest_is_not_the_t_pose() {
        for pose in NamedPose::ALL {
            assert_eq!(NamedPose::from_name(pose.name()), Some(pose));
        }
        assert_eq!(NamedPose::TPose.rotations(), T_POSE);
        assert_eq!(NamedPose::Rest.rotations(), rest());
        let arm = model_joint_index("LeftArm").expect("LeftArm");
        // The upper arm hangs down: rotated by far more than 45 degrees from the T-pose.
        assert!(rest()[arm].angle_between(Quat::IDENTITY) > 1.2);
    }
}

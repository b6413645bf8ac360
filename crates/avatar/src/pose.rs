//! Model poses: 36-D rotation vectors to joint quaternions, and motion sampled at any time.
//!
//! Motion at 20 fps is shown at display rate by slerping each joint between the two nearest
//! frames (never by blending Euler angles or rotation vectors component-wise).
//!
//! Two poses serve as references: [`T_POSE`], the skeleton's own rest (every rotation the
//! identity, arms stretched sideways), which the BVH offsets and all rotations are relative to,
//! and [`rest`], the rest pose of silence (arms hanging at the sides,
//! [`gesture_model::rest_pose`]), which is how the figure stands when nobody speaks.

use std::f32::consts::TAU;

use gesture_model::rotation::{quat_to_rotvec, rotvec_to_quat};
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

/// The 36-D pose vector (rotation vectors) of joint rotations: [`rotations_of`]'s inverse.
pub fn vector_of(rotations: &JointRotations) -> [f32; POSE_DIM] {
    let mut out = [0.0; POSE_DIM];
    for (j, q) in rotations.iter().enumerate() {
        out[3 * j..3 * j + 3].copy_from_slice(&quat_to_rotvec(*q).to_array());
    }
    out
}

/// Each joint slerped from `a` (at `w` = 0) to `b` (at `w` = 1); `w` is clamped to 0..=1.
pub fn blend(a: &JointRotations, b: &JointRotations, w: f32) -> JointRotations {
    std::array::from_fn(|j| a[j].slerp(b[j], w.clamp(0.0, 1.0)).normalize())
}

/// The pose of silence at `t_s` seconds: the [`rest`] pose (arms hanging at the sides, the pose
/// the training corpus rests in) with a gentle breathing sway of the spine, neck, head and
/// arms, a few hundredths of a radian with periods of 4.7 to 9.7 s.
pub fn idle(t_s: f32) -> JointRotations {
    let mut sway = [0.0f32; POSE_DIM];
    let wave = |period_s: f32, phase: f32| (TAU * t_s / period_s + phase).sin();
    sway[0] = 0.015 * wave(4.7, 0.0); // Spine, bend
    sway[4] = 0.02 * wave(6.1, 1.0); // Spine1, twist
    sway[6] = 0.02 * wave(5.3, 2.0); // Neck
    sway[11] = 0.03 * wave(7.9, 0.5); // Head, tilt
    sway[10] = 0.025 * wave(9.7, 1.5); // Head, turn
                                       // The hanging arms swing a little forward and back with the breath (local Y of the upper
                                       // arm; the right arm's is mirrored).
    sway[16] = 0.03 * wave(4.7, 0.3); // LeftArm
    sway[28] = -0.03 * wave(4.7, 0.6); // RightArm
    let sway = rotations_of(&sway);
    let rest = rest();
    // The sway is local to each joint, applied on top of its rest rotation.
    std::array::from_fn(|j| (rest[j] * sway[j]).normalize())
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

    #[test]
    fn vector_of_inverts_rotations_of() {
        let pose: [f32; POSE_DIM] = std::array::from_fn(|i| 0.05 * (i as f32 - 17.0).sin());
        let back = vector_of(&rotations_of(&pose));
        for (a, b) in pose.iter().zip(back) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn blend_goes_from_one_pose_to_the_other_and_clamps() {
        let (a, b) = (rest(), T_POSE);
        for (w, expected) in [(0.0, &a), (1.0, &b), (-3.0, &a), (7.0, &b)] {
            let got = blend(&a, &b, w);
            for j in 0..JOINT_COUNT {
                assert!(got[j].angle_between(expected[j]) < 1e-4, "w {w}, joint {j}");
            }
        }
        let half = blend(&a, &b, 0.5);
        let j = model_joint_index("RightArm").expect("a model joint");
        let (to_a, to_b) = (half[j].angle_between(a[j]), half[j].angle_between(b[j]));
        assert!(to_a > 0.1 && (to_a - to_b).abs() < 1e-3, "{to_a} {to_b}");
    }

    #[test]
    fn idle_sways_a_little_about_the_rest_pose() {
        let rest = rest();
        let mut largest = 0.0f32;
        for k in 0..200 {
            let pose = idle(0.1 * k as f32);
            for j in 0..JOINT_COUNT {
                largest = largest.max(pose[j].angle_between(rest[j]));
            }
        }
        assert!(largest > 0.01 && largest < 0.05, "sway of {largest} rad");
        assert_ne!(idle(0.0), idle(1.0), "it moves");
    }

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

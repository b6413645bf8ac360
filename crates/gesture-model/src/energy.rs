//! Gesture energy: every joint's rotation scaled away from (above 1) or towards (below 1) the
//! rest pose, in the rotation group.
//!
//! A pose's joint rotation `q` is the rest rotation `r` followed by an offset `d = r⁻¹ q` (the
//! same split the page's idle motion uses). Energy `e` keeps the offset's axis and scales its
//! angle: `q' = r · exp(e · log d)`. Scaling the rotation-vector components instead would
//! change the axis of large rotations and not reach the rest pose at 0. Applied after the
//! generator and before the low-pass, for file takes and live input alike.

use glam::{Quat, Vec3};

use crate::error::ModelError;
use crate::rest_pose::rest_rotations;
use crate::rotation::{quat_to_rotvec, rotvec_to_quat};
use crate::synth::Pose;

/// The page's slider range and default.
pub const MIN_ENERGY: f32 = 0.25;
pub const MAX_ENERGY: f32 = 1.5;
pub const DEFAULT_ENERGY: f32 = 1.0;

/// Energies outside `0..=MAX_ACCEPTED_ENERGY` are refused: beyond it an offset's angle passes
/// a half turn and the arms fold through the body.
pub const MAX_ACCEPTED_ENERGY: f32 = 2.0;

/// `energy` if it is a finite number in `0..=MAX_ACCEPTED_ENERGY`.
pub fn check_energy(energy: f32) -> Result<f32, ModelError> {
    if energy.is_finite() && (0.0..=MAX_ACCEPTED_ENERGY).contains(&energy) {
        Ok(energy)
    } else {
        Err(ModelError::input(
            "energy",
            format!("must be a number from 0 to {MAX_ACCEPTED_ENERGY}, got {energy}"),
        ))
    }
}

/// Scales the rotations of every pose in `motion` by `energy` (see the module docs). Energy 1
/// leaves the motion as it is.
pub fn apply_energy(motion: &mut [Pose], energy: f32) {
    if energy == 1.0 {
        return;
    }
    let rest = rest_rotations();
    for pose in motion {
        scale_pose(pose, &rest, energy);
    }
}

/// Scales one pose's rotations by `energy` about the rest rotations `rest`.
pub fn scale_pose(pose: &mut Pose, rest: &[Quat], energy: f32) {
    for (j, r) in rest.iter().enumerate() {
        let joint = &mut pose[3 * j..3 * j + 3];
        let q = rotvec_to_quat(Vec3::from_slice(joint));
        let offset = r.inverse() * q;
        // The offset's rotation vector is its logarithm (shortest way round).
        let scaled = rotvec_to_quat(quat_to_rotvec(offset) * energy);
        joint.copy_from_slice(&quat_to_rotvec((*r * scaled).normalize()).to_array());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::POSE_DIM;

    fn some_motion() -> Vec<Pose> {
        (0..20)
            .map(|t| std::array::from_fn(|i| 0.6 * ((t * 7 + i * 13) as f32 * 0.37).sin()))
            .collect()
    }

    fn angle_between(a: &[f32], b: &[f32]) -> f32 {
        let qa = rotvec_to_quat(Vec3::from_slice(a));
        let qb = rotvec_to_quat(Vec3::from_slice(b));
        // The rotation vector's length (atan2-based), not `angle_between` (acos loses ~1e-3
        // near zero in f32).
        quat_to_rotvec(qa.inverse() * qb).length()
    }

    #[test]
    fn energy_one_is_the_identity_and_zero_the_rest_pose() {
        let motion = some_motion();
        let mut same = motion.clone();
        scale_pose_all(&mut same, 1.0);
        let rest = rest_rotations();
        let rest_pose: Pose = std::array::from_fn(|i| quat_to_rotvec(rest[i / 3])[i % 3]);
        let mut still = motion.clone();
        apply_energy(&mut still, 0.0);
        for ((a, b), z) in motion.iter().zip(&same).zip(&still) {
            for j in 0..POSE_DIM / 3 {
                let s = 3 * j..3 * j + 3;
                assert!(
                    angle_between(&a[s.clone()], &b[s.clone()]) < 1e-4,
                    "energy 1 moved joint {j}"
                );
                assert!(
                    angle_between(&z[s.clone()], &rest_pose[s]) < 1e-4,
                    "energy 0: joint {j} not at rest"
                );
            }
        }
    }

    /// `scale_pose` on every frame, bypassing `apply_energy`'s shortcut for 1.
    fn scale_pose_all(motion: &mut [Pose], energy: f32) {
        let rest = rest_rotations();
        motion.iter_mut().for_each(|p| scale_pose(p, &rest, energy));
    }

    #[test]
    fn energy_scales_each_offset_angle_and_keeps_its_axis() {
        let motion = some_motion();
        let rest = rest_rotations();
        let mut half = motion.clone();
        scale_pose_all(&mut half, 0.5);
        for (a, h) in motion.iter().zip(&half) {
            for (j, r) in rest.iter().enumerate() {
                let s = 3 * j..3 * j + 3;
                let d = r.inverse() * rotvec_to_quat(Vec3::from_slice(&a[s.clone()]));
                let dh = r.inverse() * rotvec_to_quat(Vec3::from_slice(&h[s]));
                let (full, halved) = (quat_to_rotvec(d), quat_to_rotvec(dh));
                assert!(
                    (halved * 2.0 - full).length() < 1e-4,
                    "joint {j}: {full} vs {halved}"
                );
            }
        }
    }

    #[test]
    fn bad_energies_are_refused() {
        for e in [f32::NAN, f32::INFINITY, -0.1, 2.5] {
            assert!(check_energy(e).is_err(), "{e}");
        }
        assert_eq!(check_energy(0.6).ok(), Some(0.6));
    }
}

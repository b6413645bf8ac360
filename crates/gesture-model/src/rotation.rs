//! Rotation vectors (axis * angle, radians) and quaternions.
//!
//! Motion is blended in quaternion or rotation-vector space, never as Euler angles
//! (docs/DESIGN.md 4).

use glam::{Quat, Vec3};

/// Quaternion of a rotation vector.
pub fn rotvec_to_quat(v: Vec3) -> Quat {
    let angle = v.length();
    if angle < 1e-8 {
        // Second-order expansion keeps tiny rotations accurate.
        let half = 0.5 * v;
        return Quat::from_xyzw(half.x, half.y, half.z, 1.0 - 0.125 * angle * angle).normalize();
    }
    Quat::from_axis_angle(v / angle, angle)
}

/// Rotation vector of a quaternion, with angle in `0 ..= pi`.
pub fn quat_to_rotvec(q: Quat) -> Vec3 {
    let q = if q.w < 0.0 { -q } else { q }.normalize();
    let xyz = Vec3::new(q.x, q.y, q.z);
    let sin_half = xyz.length();
    if sin_half < 1e-8 {
        return 2.0 * xyz;
    }
    let angle = 2.0 * sin_half.atan2(q.w);
    xyz * (angle / sin_half)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_identity() {
        for v in [
            Vec3::new(0.3, -0.2, 0.9),
            Vec3::new(1e-9, 0.0, 0.0),
            Vec3::new(0.0, 3.0, 0.0),
            Vec3::ZERO,
        ] {
            let back = quat_to_rotvec(rotvec_to_quat(v));
            assert!((back - v).length() < 1e-5, "{v} -> {back}");
        }
    }

    #[test]
    fn quarter_turn_about_y_maps_x_to_minus_z() {
        let q = rotvec_to_quat(Vec3::new(0.0, std::f32::consts::FRAC_PI_2, 0.0));
        let r = q * Vec3::X;
        assert!((r - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
    }
}

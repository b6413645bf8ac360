//! A camera that frames the avatar's upper body from the front, and the three lights, placed in
//! the avatar's own frame so every avatar is lit the same way.

use glam::{Mat4, Vec3};

use crate::retarget::Retarget;

/// Camera and light directions for one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub fov_y_rad: f32,
    pub near: f32,
    pub far: f32,
    /// Unit vectors toward the lights.
    pub key_dir: Vec3,
    pub fill_dir: Vec3,
    pub rim_dir: Vec3,
}

impl View {
    /// Frames the upper body of the avatar measured by `retarget` (hips to above the head,
    /// and the arm span of a T-pose, from model proportions), for `aspect` = width / height.
    pub fn upper_body(retarget: &Retarget, aspect: f32) -> Self {
        let torso = retarget.hips.distance(retarget.head).max(1e-4);
        let (left, up) = (retarget.left, retarget.up);
        let corners = [
            retarget.hips - up * (0.25 * torso) - left * (1.62 * torso),
            retarget.head + up * (0.42 * torso) + left * (1.62 * torso),
        ];
        Self::fit(retarget, &corners, aspect)
    }

    /// Frames the given world points (e.g. the vertices of the avatar in its rest pose), from
    /// the front, keeping only what lies above a quarter torso below the hips.
    pub fn fit(retarget: &Retarget, points: &[Vec3], aspect: f32) -> Self {
        let torso = retarget.hips.distance(retarget.head).max(1e-4);
        Self::fit_above(retarget, points, -0.25 * torso, aspect)
    }

    /// Frames the given world points from the front, keeping only what lies above `floor`
    /// (a height along the avatar's up axis relative to the hips; negative is below them), which
    /// becomes the bottom of the picture. The camera stands back far enough that every kept
    /// point, the nearest ones (hands forward) included, is inside the picture.
    pub fn fit_above(retarget: &Retarget, points: &[Vec3], floor: f32, aspect: f32) -> Self {
        let up = retarget.up;
        let forward = retarget.forward;
        let left = retarget.left;
        let torso = retarget.hips.distance(retarget.head).max(1e-4);
        let local = |p: Vec3| {
            let d = p - retarget.hips;
            Vec3::new(d.dot(left), d.dot(up), d.dot(forward))
        };
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for q in points.iter().map(|&p| local(p)).filter(|q| q.y >= floor) {
            lo = lo.min(q);
            hi = hi.max(q);
        }
        if lo.x > hi.x {
            return Self::upper_body(retarget, aspect);
        }
        lo.y = floor;
        let centre = (lo + hi) * 0.5;
        let target = retarget.hips + left * centre.x + up * centre.y + forward * centre.z;
        let margin = 1.06;
        let fov_y_rad = 24f32.to_radians();
        let tan_h = (0.5 * fov_y_rad).tan() / margin;
        let tan_w = tan_h * aspect.max(1e-3);
        // The nearest distance from the target at which every point projects inside the
        // picture (the floor's corners included, so the bottom edge is the floor).
        let corners = [
            Vec3::new(lo.x, floor, centre.z),
            Vec3::new(hi.x, floor, centre.z),
        ];
        let distance = points
            .iter()
            .map(|&p| local(p))
            .filter(|q| q.y >= floor)
            .chain(corners)
            .map(|q| {
                let d = q - centre;
                d.z + (d.x.abs() / tan_w).max(d.y.abs() / tan_h)
            })
            .fold(1e-3 * torso, f32::max);
        let eye = target + forward * distance + up * (0.05 * torso);
        // Lights from the viewer's side: the figure's right is the viewer's left.
        let right = -left;
        Self {
            eye,
            target,
            up,
            fov_y_rad,
            near: distance * 0.1,
            far: distance * 4.0,
            key_dir: (forward * 0.75 + up * 0.6 + right * 0.55).normalize(),
            fill_dir: (forward * 0.8 + left * 0.7 - up * 0.15).normalize(),
            rim_dir: (-forward * 0.8 + up * 0.5 + left * 0.3).normalize(),
        }
    }

    /// View-projection matrix (wgpu clip space, depth 0..1).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        // Right-handed, depth 0..1 and +Y up in clip space: glam's "directx" convention, which
        // is also wgpu's.
        let view = glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up);
        let proj = glam::camera::rh::proj::directx::perspective(
            self.fov_y_rad,
            aspect,
            self.near,
            self.far,
        );
        proj * view
    }
}

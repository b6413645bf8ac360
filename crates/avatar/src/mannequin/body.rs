//! The mannequin's shape as a signed distance field on the Takeuchi skeleton, and its skin
//! weights.
//!
//! Units are the skeleton's centimetres in its own frame: up +Y, the figure's left along -X.
//! The palms face down in the T-pose and the thumbs point forward, so the face points along
//! -Z (forward = left x up). Body parts are rounded cones, ellipsoids and rounded boxes joined
//! with a smooth minimum, so the surface has no seams at the joints.

use gesture_model::skeleton::{rest_positions_cm, SKELETON};
use glam::Vec3;

/// Index of a joint of [`SKELETON`] by name.
fn joint(name: &str) -> usize {
    SKELETON.iter().position(|j| j.name == name).unwrap_or(0)
}

/// Distance to a cone with rounded ends: radius `ra` at `a`, `rb` at `b` (Inigo Quilez).
fn round_cone(p: Vec3, a: Vec3, b: Vec3, ra: f32, rb: f32) -> f32 {
    let ba = b - a;
    let l2 = ba.length_squared();
    let rr = ra - rb;
    let a2 = l2 - rr * rr;
    let il2 = 1.0 / l2;
    let pa = p - a;
    let y = pa.dot(ba);
    let z = y - l2;
    let x2 = (pa * l2 - ba * y).length_squared();
    let y2 = y * y * l2;
    let z2 = z * z * l2;
    let k = rr.signum() * rr * rr * x2;
    if z.signum() * a2 * z2 > k {
        return (x2 + z2).sqrt() * il2 - rb;
    }
    if y.signum() * a2 * y2 < k {
        return (x2 + y2).sqrt() * il2 - ra;
    }
    ((x2 * a2 * il2).sqrt() + y * rr) * il2 - ra
}

/// Approximate distance to an ellipsoid (a bound that is good near the surface).
fn ellipsoid(p: Vec3, centre: Vec3, radii: Vec3) -> f32 {
    let q = p - centre;
    let k0 = (q / radii).length();
    let k1 = (q / (radii * radii)).length();
    if k1 < 1e-9 {
        return -radii.min_element();
    }
    k0 * (k0 - 1.0) / k1
}

/// Distance to a box with half extents `half` and edges rounded by `round`, along +X.
fn round_box(p: Vec3, centre: Vec3, half: Vec3, round: f32) -> f32 {
    let q = (p - centre).abs() - half + Vec3::splat(round);
    q.max(Vec3::ZERO).length() + q.max_element().min(0.0) - round
}

/// Polynomial smooth minimum with blend radius `k`.
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// The mannequin's shape: joint positions of the rest pose and the field built on them.
#[derive(Debug, Clone)]
pub struct Body {
    p: [Vec3; 13],
}

impl Default for Body {
    fn default() -> Self {
        Self {
            p: rest_positions_cm(),
        }
    }
}

/// Mirrors a point of the left side onto the right (`x -> -x`).
fn mirror(v: Vec3) -> Vec3 {
    Vec3::new(-v.x, v.y, v.z)
}

impl Body {
    fn at(&self, name: &str) -> Vec3 {
        self.p[joint(name)]
    }

    /// Signed distance (cm, negative inside) of one arm; `p` is given in left-arm space (the
    /// right arm is evaluated on the mirrored point).
    fn arm(&self, p: Vec3) -> f32 {
        let shoulder = self.at("LeftArm");
        let elbow = self.at("LeftForeArm");
        let wrist = self.at("LeftHand");
        let deltoid = ellipsoid(
            p,
            shoulder + Vec3::new(-0.5, 0.1, 0.0),
            Vec3::new(3.6, 3.3, 3.3),
        );
        let upper = round_cone(p, shoulder, elbow, 2.8, 2.15);
        let fore = round_cone(p, elbow, wrist + Vec3::new(0.8, 0.0, 0.0), 2.1, 1.35);
        let palm = round_box(
            p,
            wrist + Vec3::new(-3.7, -0.1, -0.1),
            Vec3::new(3.5, 0.85, 2.35),
            0.8,
        );
        let fingers = round_box(
            p,
            wrist + Vec3::new(-10.2, -0.15, -0.25),
            Vec3::new(3.4, 0.55, 2.1),
            0.55,
        );
        let thumb = round_cone(
            p,
            wrist + Vec3::new(-1.3, -0.55, -1.7),
            wrist + Vec3::new(-6.6, -0.8, -4.3),
            0.95,
            0.7,
        );
        let hand = smin(smin(palm, fingers, 0.9), thumb, 0.7);
        // The cones meet with nearly equal radii at the elbow and wrist; a small blend radius
        // keeps the smooth minimum from swelling them into rings.
        let arm = smin(smin(deltoid, upper, 1.5), fore, 0.5);
        smin(arm, hand, 0.9)
    }

    /// Signed distance (cm, negative inside) of the whole figure.
    pub fn sdf(&self, p: Vec3) -> f32 {
        let hips = self.at("Hips");
        let spine1 = self.at("Spine1");
        let neck = self.at("Neck");
        let head = self.at("Head");
        let pelvis = ellipsoid(
            p,
            hips + Vec3::new(0.0, -2.2, 0.4),
            Vec3::new(8.4, 6.0, 5.4),
        );
        // Short thigh stubs, rounded off: a display torso rather than a sack.
        let thighs = round_cone(
            Vec3::new(p.x.abs(), p.y, p.z),
            hips + Vec3::new(4.4, -4.5, 0.2),
            hips + Vec3::new(4.9, -10.2, -0.1),
            4.3,
            3.9,
        );
        // Torso parts are round cones squashed front to back (z scaled) into ovals.
        let squash = |q: Vec3, k: f32| Vec3::new(q.x, q.y, q.z * k);
        let waist = round_cone(
            squash(p, 1.4),
            hips + Vec3::new(0.0, 1.5, 0.0),
            spine1 + Vec3::new(0.0, -2.0, 0.0),
            7.0,
            7.1,
        ) / 1.4;
        let chest = ellipsoid(
            p,
            spine1 + Vec3::new(0.0, 4.6, 0.0),
            Vec3::new(9.2, 8.4, 6.1),
        );
        let shoulders = round_cone(
            p,
            Vec3::new(-7.4, neck.y - 2.3, 0.6),
            Vec3::new(7.4, neck.y - 2.3, 0.6),
            3.2,
            3.2,
        );
        let neck_part = round_cone(
            p,
            neck + Vec3::new(0.0, -2.0, 0.3),
            head + Vec3::new(0.0, 0.8, 0.2),
            3.2,
            2.6,
        );
        let skull = ellipsoid(
            p,
            head + Vec3::new(0.0, 3.4, -0.6),
            Vec3::new(4.4, 5.6, 5.2),
        );
        let jaw = ellipsoid(
            p,
            head + Vec3::new(0.0, 0.5, -2.2),
            Vec3::new(3.3, 2.6, 3.3),
        );
        let nose = ellipsoid(
            p,
            head + Vec3::new(0.0, 2.5, -5.7),
            Vec3::new(0.75, 1.25, 1.0),
        );
        let ears = ellipsoid(
            Vec3::new(p.x.abs(), p.y, p.z),
            head + Vec3::new(4.25, 2.8, 0.0),
            Vec3::new(0.7, 1.6, 1.1),
        );
        let head_part = smin(smin(smin(skull, jaw, 2.0), nose, 0.6), ears, 0.5);

        let hip_part = smin(pelvis, thighs, 2.0);
        let torso = smin(smin(smin(hip_part, waist, 2.5), chest, 3.0), shoulders, 2.5);
        let left = if p.x < 0.0 { p } else { mirror(p) };
        let arms = self.arm(left);
        let upper = smin(smin(torso, neck_part, 2.0), head_part, 1.6);
        smin(upper, arms, 1.6)
    }

    /// The bones that skin the surface: for each joint of [`SKELETON`], the segment it moves
    /// (from the joint to its child or end site) and the radius of the body part around it.
    pub fn bones(&self) -> Vec<Bone> {
        let at = |n: &str| self.at(n);
        let mut bones = vec![
            Bone::new(
                "Hips",
                at("Hips") + Vec3::new(0.0, -8.0, 0.0),
                at("Hips") + Vec3::new(0.0, 2.5, 0.0),
                6.5,
            ),
            Bone::new("Spine", at("Spine"), at("Spine1"), 6.5),
            Bone::new(
                "Spine1",
                at("Spine1"),
                at("Neck") + Vec3::new(0.0, -4.0, 0.0),
                6.5,
            ),
            Bone::new(
                "Neck",
                at("Neck") + Vec3::new(0.0, -1.0, 0.0),
                at("Head"),
                2.8,
            ),
            Bone::new(
                "Head",
                at("Head") + Vec3::new(0.0, 2.0, -0.5),
                at("Head") + Vec3::new(0.0, 5.0, -0.5),
                4.0,
            ),
        ];
        for side in ["Left", "Right"] {
            let m = |v: Vec3| if side == "Left" { v } else { mirror(v) };
            let l = |n: &str| m(self.at(&format!("Left{n}")));
            let hand_end = l("Hand") + m(Vec3::new(-13.9, 0.0, -0.7));
            bones.push(Bone::new(
                &format!("{side}Shoulder"),
                l("Shoulder"),
                l("Arm"),
                2.8,
            ));
            bones.push(Bone::new(
                &format!("{side}Arm"),
                l("Arm"),
                l("ForeArm"),
                2.8,
            ));
            bones.push(Bone::new(
                &format!("{side}ForeArm"),
                l("ForeArm"),
                l("Hand"),
                1.9,
            ));
            bones.push(Bone::new(
                &format!("{side}Hand"),
                l("Hand") + m(Vec3::new(-1.0, 0.0, 0.0)),
                hand_end,
                1.2,
            ));
        }
        bones
    }
}

/// A bone segment for skin weights.
#[derive(Debug, Clone)]
pub struct Bone {
    /// Index of the joint in [`SKELETON`].
    pub joint: usize,
    pub from: Vec3,
    pub to: Vec3,
    pub radius: f32,
}

impl Bone {
    fn new(name: &str, from: Vec3, to: Vec3, radius: f32) -> Self {
        Self {
            joint: joint(name),
            from,
            to,
            radius,
        }
    }

    /// Distance from `p` to the bone's capsule surface (0 inside it).
    fn gap(&self, p: Vec3) -> f32 {
        let ba = self.to - self.from;
        let t = ((p - self.from).dot(ba) / ba.length_squared()).clamp(0.0, 1.0);
        ((p - self.from - ba * t).length() - self.radius).max(0.0)
    }
}

/// Width (cm) over which the weight of a bone fades as a vertex leaves its capsule.
const FALLOFF_CM: f32 = 1.7;

/// Up to four joints and weights (summing to 1, largest first) for a point on the surface.
///
/// Each bone's weight is `exp(-(gap / falloff)^2)` where `gap` is the distance from the point to
/// the bone's capsule; the best four are kept and renormalised. A point equally near two bones
/// (an elbow, an armpit) blends them evenly, and the blend fades smoothly along the limb.
pub fn skin_weights(bones: &[Bone], p: Vec3) -> ([u8; 4], [f32; 4]) {
    let mut scored: Vec<(f32, usize)> = bones
        .iter()
        .map(|b| (-(b.gap(p) / FALLOFF_CM).powi(2), b.joint))
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    let best = scored[0].0;
    let mut joints = [0u8; 4];
    let mut weights = [0.0f32; 4];
    for (slot, &(score, joint)) in scored.iter().take(4).enumerate() {
        joints[slot] = joint as u8;
        weights[slot] = (score - best).exp();
    }
    // Drop negligible influences so joints far away never twitch the surface.
    for w in &mut weights {
        if *w < 0.01 {
            *w = 0.0;
        }
    }
    let sum: f32 = weights.iter().sum();
    for (w, j) in weights.iter_mut().zip(&mut joints) {
        *w /= sum;
        if *w == 0.0 {
            *j = 0;
        }
    }
    (joints, weights)
}

//! The mannequin's shape as a signed distance field on the Takeuchi skeleton, and its skin
//! weights.
//!
//! Units are the skeleton's centimetres in its own frame: up +Y, the figure's left along -X.
//! The palms face down in the T-pose and the thumbs point forward, so the face points along
//! -Z (forward = left x up). Body parts are rounded cones, ellipsoids and rounded boxes joined
//! with a smooth minimum, so the surface has no seams at the joints.

use gesture_model::skeleton::{rest_positions_cm, SKELETON};
use glam::Vec3;

/// Height of the floor the mannequin stands on, in the skeleton's centimetres: the hips (at
/// 60) are about half the figure's height above it, as in an adult.
pub const FLOOR_Y_CM: f32 = 14.0;
/// Height of the knees.
const KNEE_Y_CM: f32 = 37.0;

/// The left leg's joints (hip, knee, ankle), none of them driven by the model.
struct LegPoints {
    hip: Vec3,
    knee: Vec3,
    ankle: Vec3,
}

/// One finger of the left hand, relative to the wrist: its base knuckle, the lengths of its
/// three segments, its radius at the base and the tip, and how it points: `spread` turns it
/// about the vertical (toward +Z, the little finger's side, for positive angles) and `curl`
/// bends each joint toward the palm (radians).
struct Finger {
    base: Vec3,
    lengths: [f32; 3],
    radii: (f32, f32),
    spread: f32,
    curl: [f32; 3],
}

impl Finger {
    /// The four joints from the base knuckle to the tip.
    fn joints(&self) -> [Vec3; 4] {
        let mut points = [self.base; 4];
        let mut bend = 0.0f32;
        for k in 0..3 {
            bend += self.curl[k];
            // Along -X, bent down (-Y) by `bend` and turned toward +Z by `spread`.
            let dir = Vec3::new(
                -bend.cos() * self.spread.cos(),
                -bend.sin(),
                bend.cos() * self.spread.sin(),
            );
            points[k + 1] = points[k] + dir * self.lengths[k];
        }
        points
    }

    fn sdf(&self, q: Vec3) -> f32 {
        let j = self.joints();
        let (r0, r3) = self.radii;
        let r = |k: usize| r0 + (r3 - r0) * k as f32 / 3.0;
        let mut d = f32::MAX;
        for k in 0..3 {
            d = d.min(round_cone(q, j[k], j[k + 1], r(k), r(k + 1)));
        }
        d
    }
}

/// Index, middle, ring and little finger of the left hand, in a relaxed pose.
const FINGERS: [Finger; 4] = [
    Finger {
        base: Vec3::new(-6.7, -0.05, -1.62),
        lengths: [2.5, 1.55, 1.3],
        radii: (0.56, 0.45),
        spread: -0.06,
        curl: [0.22, 0.3, 0.2],
    },
    Finger {
        base: Vec3::new(-6.9, -0.05, -0.54),
        lengths: [2.75, 1.75, 1.4],
        radii: (0.57, 0.46),
        spread: 0.0,
        curl: [0.26, 0.34, 0.22],
    },
    Finger {
        base: Vec3::new(-6.7, -0.1, 0.54),
        lengths: [2.55, 1.65, 1.35],
        radii: (0.54, 0.44),
        spread: 0.07,
        curl: [0.3, 0.38, 0.24],
    },
    Finger {
        base: Vec3::new(-6.2, -0.15, 1.6),
        lengths: [2.0, 1.25, 1.15],
        radii: (0.48, 0.4),
        spread: 0.16,
        curl: [0.34, 0.42, 0.26],
    },
];

/// The left thumb: from the base of its metacarpal by the wrist, forward and out, relaxed.
const THUMB: Finger = Finger {
    base: Vec3::new(-1.2, -0.5, -1.5),
    lengths: [2.9, 1.9, 1.55],
    radii: (0.78, 0.52),
    spread: -0.72,
    curl: [0.28, 0.2, 0.18],
};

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

    /// Signed distance (cm, negative inside) of one arm up to the wrist; `p` is given in
    /// left-arm space (the right arm is evaluated on the mirrored point). The hand is a mesh of
    /// its own ([`Body::hand`]), finer than the body's.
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
        // The cones meet with nearly equal radii at the elbow; a small blend radius keeps the
        // smooth minimum from swelling them into a ring.
        smin(smin(deltoid, upper, 1.5), fore, 0.5)
    }

    /// Signed distance (cm, negative inside) of the left hand in a relaxed pose, the fingers
    /// slightly curled toward the palm and fanned, with a short wrist that overlaps the
    /// forearm's end. `p` is in the skeleton's frame; the right hand is the mirror image.
    ///
    /// The hand frame of the T-pose: the fingers point along -X, the palm faces down (-Y) and
    /// the thumb points forward (-Z), the index finger on the thumb's side.
    pub fn hand(&self, p: Vec3) -> f32 {
        let wrist = self.at("LeftHand");
        let q = p - wrist;
        let stub = round_cone(
            q,
            Vec3::new(1.6, 0.0, 0.0),
            Vec3::new(-1.2, -0.05, 0.0),
            1.38,
            1.3,
        );
        let palm = round_box(
            q,
            Vec3::new(-3.9, -0.1, 0.0),
            Vec3::new(3.2, 0.78, 2.25),
            0.7,
        );
        let thenar = ellipsoid(q, Vec3::new(-2.6, -0.55, -1.45), Vec3::new(2.1, 0.85, 1.1));
        let mut hand = smin(smin(stub, palm, 0.8), thenar, 0.6);
        for finger in FINGERS {
            hand = smin(hand, finger.sdf(q), 0.35);
        }
        smin(hand, THUMB.sdf(q), 0.45)
    }

    /// Points of the left hand's surface region (a box in the skeleton's frame that holds the
    /// hand with a margin): the grid the hands are meshed on.
    pub fn hand_box(&self) -> (Vec3, Vec3) {
        let wrist = self.at("LeftHand");
        (
            wrist + Vec3::new(-13.5, -4.5, -6.8),
            wrist + Vec3::new(3.6, 2.4, 3.6),
        )
    }

    /// Signed distance (cm, negative inside) of one leg, standing; `p` is given in left-leg
    /// space (the right leg is evaluated on the mirrored point).
    fn leg(&self, p: Vec3) -> f32 {
        let l = self.leg_points();
        let thigh = round_cone(p, l.hip, l.knee, 4.2, 2.85);
        let quad = ellipsoid(
            p,
            l.hip.lerp(l.knee, 0.42) + Vec3::new(0.15, 0.0, -0.5),
            Vec3::new(3.5, 8.0, 3.6),
        );
        let shin = round_cone(p, l.knee, l.ankle, 2.7, 1.45);
        let calf = ellipsoid(
            p,
            l.knee.lerp(l.ankle, 0.3) + Vec3::new(0.0, 0.0, 0.9),
            Vec3::new(2.4, 5.6, 2.5),
        );
        let floor = FLOOR_Y_CM;
        let heel = ellipsoid(
            p,
            Vec3::new(l.ankle.x, floor + 1.6, l.ankle.z + 1.5),
            Vec3::new(1.45, 1.6, 1.8),
        );
        let ball_centre = Vec3::new(l.ankle.x - 0.4, floor + 1.15, l.ankle.z - 6.0);
        let ball = ellipsoid(p, ball_centre, Vec3::new(1.95, 1.15, 3.0));
        let toes = ellipsoid(
            p,
            Vec3::new(l.ankle.x - 0.55, floor + 0.85, l.ankle.z - 8.9),
            Vec3::new(1.8, 0.85, 1.4),
        );
        let arch = round_cone(
            p,
            Vec3::new(l.ankle.x, floor + 1.5, l.ankle.z + 1.0),
            ball_centre,
            1.4,
            1.15,
        );
        let instep = round_cone(
            p,
            l.ankle,
            ball_centre + Vec3::new(0.0, 0.6, 1.2),
            1.45,
            1.05,
        );
        let foot = smin(
            smin(smin(smin(heel, arch, 1.0), ball, 1.2), toes, 0.9),
            instep,
            1.2,
        );
        smin(
            smin(smin(thigh, quad, 2.0), smin(shin, calf, 1.5), 2.2),
            foot,
            0.9,
        )
    }

    /// The joints of the left leg in the skeleton's frame (the model drives none of them: the
    /// legs stand still and follow the hips).
    fn leg_points(&self) -> LegPoints {
        let hips = self.at("Hips");
        LegPoints {
            hip: hips + Vec3::new(-4.7, -4.2, 0.2),
            knee: Vec3::new(hips.x - 5.0, KNEE_Y_CM, 0.1),
            ankle: Vec3::new(hips.x - 5.1, FLOOR_Y_CM + 3.6, 0.7),
        }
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

        let side = if p.x < 0.0 { p } else { mirror(p) };
        let hip_part = smin(pelvis, self.leg(side), 2.4);
        let torso = smin(smin(smin(hip_part, waist, 2.5), chest, 3.0), shoulders, 2.5);
        let arms = self.arm(side);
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
        let leg = self.leg_points();
        let sides: [fn(Vec3) -> Vec3; 2] = [|v| v, mirror];
        for m in sides {
            // The legs are rigid with the hips: every segment of them skins to the root.
            bones.push(Bone::new("Hips", m(leg.hip), m(leg.knee), 4.0));
            bones.push(Bone::new("Hips", m(leg.knee), m(leg.ankle), 2.5));
            bones.push(Bone::new(
                "Hips",
                m(leg.ankle + Vec3::new(0.0, -2.0, 1.4)),
                m(leg.ankle + Vec3::new(-0.6, -2.6, -9.4)),
                1.6,
            ));
        }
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

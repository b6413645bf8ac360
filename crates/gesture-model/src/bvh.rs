//! BVH motion files: a writer for the Takeuchi upper-body hierarchy and a reader for any BVH.
//!
//! The model's motion is 36 numbers a frame (docs/DESIGN.md 4): for each of [`MODEL_JOINTS`] the
//! rotation vector of its local rotation relative to the rest pose. A BVH file stores Euler
//! angles in degrees, in each joint's channel order; the Takeuchi corpus uses `Zrotation
//! Xrotation Yrotation`, meaning the local rotation is `Rz * Rx * Ry` (the channel order is the
//! order of the matrix product). Euler angles are only ever converted to and from quaternions
//! here, one frame at a time; they are never blended.
//!
//! Reading maps the 12 model joints by name (exact names first, then common aliases such as
//! the CMU `abdomen`/`chest`/`lShldr` family and the Mixamo `mixamorig:` prefix). A BVH rest
//! pose has every joint rotation at zero, so a joint's world rotation is its rotation relative
//! to rest; the model joint's local rotation is taken relative to its nearest mapped model
//! ancestor, which folds in any intermediate joints (e.g. `Spine2`, `Neck1`) the model lacks.
//! The root's own rotation (the figure turning on the spot) is not part of the model and is
//! dropped.

use std::fmt::Write as _;

use glam::{EulerRot, Quat, Vec3};

use crate::rotation::{quat_to_rotvec, rotvec_to_quat};
use crate::skeleton::{Joint, JOINT_COUNT, MODEL_JOINTS, POSE_DIM, SKELETON};

/// What went wrong reading a BVH file.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BvhError {
    /// The text does not follow the BVH grammar.
    #[error("BVH line {line}: {message}")]
    Syntax { line: usize, message: String },
    /// A joint declares a channel other than X/Y/Z position or rotation.
    #[error("BVH joint {joint:?}: unsupported channel {channel:?}")]
    UnsupportedChannel { joint: String, channel: String },
    /// A motion line holds a different number of values than the hierarchy has channels.
    #[error("BVH motion frame {frame}: expected {expected} values, found {found}")]
    FrameLength {
        frame: usize,
        expected: usize,
        found: usize,
    },
    /// `Frames:` disagrees with the number of motion lines.
    #[error("BVH declares {declared} frames but holds {found}")]
    FrameCount { declared: usize, found: usize },
    /// The frame time is zero, negative or not a number.
    #[error("BVH frame time {0} is not a positive number of seconds")]
    FrameTime(f64),
    /// None of the model's joints was found by name.
    #[error(
        "BVH has none of the model's joints (looked for {looked_for}); its joints are: {found}"
    )]
    NoModelJoints { looked_for: String, found: String },
}

/// Motion read from a BVH file, in the model's representation.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Frames per second (1 / frame time).
    pub fps: f32,
    /// One 36-D pose per frame: rotation vectors (radians) relative to rest, in model order.
    pub frames: Vec<[f32; POSE_DIM]>,
    /// For each model joint, the BVH joint it was read from (`None`: not found, left at rest).
    pub sources: [Option<String>; JOINT_COUNT],
}

/// Writes motion as a BVH file on the Takeuchi upper-body hierarchy (root `Hips`, ZXY Euler
/// degrees, offsets in centimetres), one line per frame at `fps` frames per second.
///
/// The root carries three rotation channels, always zero, as in the corpus the model follows.
/// Non-finite values are written as zero rotations so the file always parses.
pub fn write_motion(frames: &[[f32; POSE_DIM]], fps: f32) -> String {
    let mut out = String::with_capacity(2048 + frames.len() * 40 * 12);
    out.push_str("HIERARCHY\n");
    write_joint(&mut out, 0, 0);
    out.push_str("MOTION\n");
    let _ = writeln!(out, "Frames: {}", frames.len());
    let frame_time_s = if fps.is_finite() && fps > 0.0 {
        1.0 / f64::from(fps)
    } else {
        1.0 / f64::from(crate::MOTION_FPS)
    };
    let _ = writeln!(out, "Frame Time: {frame_time_s:.8}");
    for frame in frames {
        out.push_str("0.000000 0.000000 0.000000");
        for j in 0..JOINT_COUNT {
            let v = Vec3::new(frame[3 * j], frame[3 * j + 1], frame[3 * j + 2]);
            let v = if v.is_finite() { v } else { Vec3::ZERO };
            let [z, x, y] = quat_to_zxy_degrees(rotvec_to_quat(v));
            let _ = write!(out, " {z:.6} {x:.6} {y:.6}");
        }
        out.push('\n');
    }
    out
}

/// ZXY Euler angles in degrees `[z, x, y]` with `q = Rz(z) * Rx(x) * Ry(y)`.
pub fn quat_to_zxy_degrees(q: Quat) -> [f32; 3] {
    let (z, x, y) = q.normalize().to_euler(EulerRot::ZXY);
    [z.to_degrees(), x.to_degrees(), y.to_degrees()]
}

/// The rotation `Rz(z) * Rx(x) * Ry(y)` of ZXY Euler angles in degrees.
pub fn zxy_degrees_to_quat([z, x, y]: [f32; 3]) -> Quat {
    Quat::from_rotation_z(z.to_radians())
        * Quat::from_rotation_x(x.to_radians())
        * Quat::from_rotation_y(y.to_radians())
}

fn write_joint(out: &mut String, index: usize, depth: usize) {
    let joint: &Joint = &SKELETON[index];
    let pad = "\t".repeat(depth);
    let keyword = if joint.parent.is_none() {
        "ROOT"
    } else {
        "JOINT"
    };
    let _ = writeln!(out, "{pad}{keyword} {}", joint.name);
    let _ = writeln!(out, "{pad}{{");
    let [x, y, z] = joint.offset_cm;
    let _ = writeln!(out, "{pad}\tOFFSET {x:.6} {y:.6} {z:.6}");
    let _ = writeln!(out, "{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation");
    let children: Vec<usize> = (0..SKELETON.len())
        .filter(|&c| SKELETON[c].parent == Some(index))
        .collect();
    for &child in &children {
        write_joint(out, child, depth + 1);
    }
    if children.is_empty() {
        let [x, y, z] = joint.end_cm.unwrap_or([0.0, 0.0, 0.0]);
        let _ = writeln!(out, "{pad}\tEnd Site");
        let _ = writeln!(out, "{pad}\t{{");
        let _ = writeln!(out, "{pad}\t\tOFFSET {x:.6} {y:.6} {z:.6}");
        let _ = writeln!(out, "{pad}\t}}");
    }
    let _ = writeln!(out, "{pad}}}");
}

/// One channel of a BVH joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Channel {
    Position,
    RotationX,
    RotationY,
    RotationZ,
}

/// A joint of a parsed BVH hierarchy.
#[derive(Debug, Clone)]
struct BvhJoint {
    name: String,
    parent: Option<usize>,
    channels: Vec<Channel>,
    /// Index of this joint's first value in a motion line.
    first_value: usize,
}

/// Reads any BVH file and maps its joints onto the model's 12 joints by name.
pub fn read_motion(text: &str) -> Result<Motion, BvhError> {
    let mut tokens = Tokens::new(text);
    let joints = parse_hierarchy(&mut tokens)?;
    let channel_count: usize = joints.iter().map(|j| j.channels.len()).sum();

    tokens.expect("MOTION")?;
    tokens.expect("Frames:")?;
    let declared = tokens.number()? as usize;
    tokens.expect("Frame")?;
    tokens.expect("Time:")?;
    let frame_time_s = tokens.number()?;
    if !(frame_time_s.is_finite() && frame_time_s > 0.0) {
        return Err(BvhError::FrameTime(frame_time_s));
    }

    let sources = map_model_joints(&joints);
    if sources.iter().all(Option::is_none) {
        return Err(BvhError::NoModelJoints {
            looked_for: MODEL_JOINTS.join(", "),
            found: joints
                .iter()
                .map(|j| j.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    // The model's root (Hips) is the BVH joint named like it, else the BVH root.
    let hips = find_joint(&joints, &["hips", "hip", "pelvis", "root"]).unwrap_or(0);
    let model_parent_source = model_parent_sources(&sources, hips);

    // Motion lines: values may wrap over lines in odd writers, so read by count, not by line.
    let mut frames = Vec::with_capacity(declared);
    let mut values = vec![0.0f32; channel_count];
    let mut world = vec![Quat::IDENTITY; joints.len()];
    while frames.len() < declared {
        for (i, value) in values.iter_mut().enumerate() {
            match tokens.next() {
                Some(t) => {
                    *value = t.parse::<f32>().map_err(|_| BvhError::Syntax {
                        line: tokens.line,
                        message: format!("expected a number, found {t:?}"),
                    })?;
                }
                None if i == 0 => {
                    return Err(BvhError::FrameCount {
                        declared,
                        found: frames.len(),
                    })
                }
                None => {
                    return Err(BvhError::FrameLength {
                        frame: frames.len(),
                        expected: channel_count,
                        found: i,
                    })
                }
            }
        }
        for (index, joint) in joints.iter().enumerate() {
            let local = local_rotation(joint, &values);
            world[index] = match joint.parent {
                Some(p) => world[p] * local,
                None => local,
            };
        }
        let mut pose = [0.0f32; POSE_DIM];
        for j in 0..JOINT_COUNT {
            let Some(source) = sources[j] else { continue };
            let parent_world = model_parent_source[j].map_or(Quat::IDENTITY, |p| world[p]);
            let local = parent_world.inverse() * world[source];
            let v = quat_to_rotvec(local);
            pose[3 * j..3 * j + 3].copy_from_slice(&v.to_array());
        }
        frames.push(pose);
    }
    if let Some(extra) = tokens.next() {
        return Err(BvhError::Syntax {
            line: tokens.line,
            message: format!(
                "unexpected {extra:?} after the {declared} declared frames (values per frame: {channel_count})"
            ),
        });
    }
    Ok(Motion {
        fps: (1.0 / frame_time_s) as f32,
        frames,
        sources: std::array::from_fn(|j| sources[j].map(|s| joints[s].name.clone())),
    })
}

/// The local rotation of `joint` from its channel values (the product in channel order).
fn local_rotation(joint: &BvhJoint, values: &[f32]) -> Quat {
    let mut q = Quat::IDENTITY;
    for (k, channel) in joint.channels.iter().enumerate() {
        let angle = values[joint.first_value + k].to_radians();
        q *= match channel {
            Channel::RotationX => Quat::from_rotation_x(angle),
            Channel::RotationY => Quat::from_rotation_y(angle),
            Channel::RotationZ => Quat::from_rotation_z(angle),
            Channel::Position => Quat::IDENTITY,
        };
    }
    q
}

/// Other names the model joints go by in common BVH files (lower case, without prefixes).
const ALIASES: [&[&str]; JOINT_COUNT] = [
    &["spine", "abdomen", "spine0", "b_spine0", "lowerback"],
    &[
        "spine1",
        "chest",
        "spine2",
        "b_spine1",
        "upperback",
        "thorax",
    ],
    &["neck", "neck1", "b_neck0", "lowerneck"],
    &["head", "b_head"],
    &[
        "leftshoulder",
        "lcollar",
        "leftcollar",
        "lclavicle",
        "b_l_shoulder",
    ],
    &["leftarm", "lshldr", "leftupperarm", "lhumerus", "b_l_arm"],
    &[
        "leftforearm",
        "lforearm",
        "leftlowerarm",
        "lradius",
        "b_l_forearm",
    ],
    &["lefthand", "lhand", "lwrist", "b_l_wrist"],
    &[
        "rightshoulder",
        "rcollar",
        "rightcollar",
        "rclavicle",
        "b_r_shoulder",
    ],
    &["rightarm", "rshldr", "rightupperarm", "rhumerus", "b_r_arm"],
    &[
        "rightforearm",
        "rforearm",
        "rightlowerarm",
        "rradius",
        "b_r_forearm",
    ],
    &["righthand", "rhand", "rwrist", "b_r_wrist"],
];

/// A joint name without namespace prefixes (`mixamorig:LeftArm` -> `leftarm`), lower case.
fn normalised(name: &str) -> String {
    let base = name.rsplit([':', '|']).next().unwrap_or(name);
    base.to_ascii_lowercase()
}

fn find_joint(joints: &[BvhJoint], names: &[&str]) -> Option<usize> {
    names
        .iter()
        .find_map(|n| joints.iter().position(|j| normalised(&j.name) == *n))
}

fn map_model_joints(joints: &[BvhJoint]) -> [Option<usize>; JOINT_COUNT] {
    let mut sources = [None; JOINT_COUNT];
    for j in 0..JOINT_COUNT {
        // The exact model name first, so a Takeuchi file never maps through an alias.
        let exact = MODEL_JOINTS[j].to_ascii_lowercase();
        sources[j] =
            find_joint(joints, &[exact.as_str()]).or_else(|| find_joint(joints, ALIASES[j]));
    }
    // An alias may pick a joint already taken by the exact name of another (e.g. `Spine1`
    // listed for Spine1 and as an alias); keep each BVH joint for one model joint only.
    for j in 0..JOINT_COUNT {
        if let Some(s) = sources[j] {
            if sources[..j].contains(&Some(s)) {
                sources[j] = None;
            }
        }
    }
    sources
}

/// For each model joint, the BVH joint of its nearest mapped model ancestor (`hips` for the
/// joints under the root).
fn model_parent_sources(
    sources: &[Option<usize>; JOINT_COUNT],
    hips: usize,
) -> [Option<usize>; JOINT_COUNT] {
    std::array::from_fn(|j| {
        let mut parent = SKELETON[j + 1].parent;
        while let Some(p) = parent {
            if p == 0 {
                return Some(hips);
            }
            if let Some(s) = sources[p - 1] {
                return Some(s);
            }
            parent = SKELETON[p].parent;
        }
        Some(hips)
    })
}

fn parse_hierarchy(tokens: &mut Tokens<'_>) -> Result<Vec<BvhJoint>, BvhError> {
    tokens.expect("HIERARCHY")?;
    tokens.expect("ROOT")?;
    let mut joints = Vec::new();
    let mut value_count = 0;
    parse_joint(tokens, None, &mut joints, &mut value_count)?;
    Ok(joints)
}

fn parse_joint(
    tokens: &mut Tokens<'_>,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    value_count: &mut usize,
) -> Result<(), BvhError> {
    let name = tokens.word("a joint name")?.to_string();
    tokens.expect("{")?;
    tokens.expect("OFFSET")?;
    for _ in 0..3 {
        tokens.number()?;
    }
    tokens.expect("CHANNELS")?;
    let n = tokens.number()?;
    if !(0.0..=64.0).contains(&n) || n.fract() != 0.0 {
        return Err(tokens.error(format!("bad channel count {n}")));
    }
    let mut channels = Vec::with_capacity(n as usize);
    for _ in 0..n as usize {
        let c = tokens.word("a channel name")?;
        channels.push(match c.to_ascii_lowercase().as_str() {
            "xposition" | "yposition" | "zposition" => Channel::Position,
            "xrotation" => Channel::RotationX,
            "yrotation" => Channel::RotationY,
            "zrotation" => Channel::RotationZ,
            _ => {
                return Err(BvhError::UnsupportedChannel {
                    joint: name,
                    channel: c.to_string(),
                })
            }
        });
    }
    let index = joints.len();
    joints.push(BvhJoint {
        name,
        parent,
        first_value: *value_count,
        channels,
    });
    *value_count += n as usize;
    loop {
        match tokens.word("JOINT, End Site or }")? {
            "JOINT" => parse_joint(tokens, Some(index), joints, value_count)?,
            "End" => {
                tokens.expect("Site")?;
                tokens.expect("{")?;
                tokens.expect("OFFSET")?;
                for _ in 0..3 {
                    tokens.number()?;
                }
                tokens.expect("}")?;
            }
            "}" => return Ok(()),
            other => {
                return Err(tokens.error(format!("expected JOINT, End Site or }}, found {other:?}")))
            }
        }
    }
}

/// Whitespace-separated tokens with line numbers for error messages.
struct Tokens<'a> {
    rest: &'a str,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Self {
            rest: text,
            line: 1,
        }
    }

    fn next(&mut self) -> Option<&'a str> {
        let trimmed = self.rest.trim_start_matches(|c: char| {
            if c == '\n' {
                self.line += 1;
            }
            c.is_whitespace()
        });
        if trimmed.is_empty() {
            self.rest = trimmed;
            return None;
        }
        let end = trimmed.find(char::is_whitespace).unwrap_or(trimmed.len());
        let (token, rest) = trimmed.split_at(end);
        self.rest = rest;
        Some(token)
    }

    fn error(&self, message: String) -> BvhError {
        BvhError::Syntax {
            line: self.line,
            message,
        }
    }

    fn word(&mut self, what: &str) -> Result<&'a str, BvhError> {
        self.next()
            .ok_or_else(|| self.error(format!("expected {what}, found the end of the file")))
    }

    fn expect(&mut self, keyword: &str) -> Result<(), BvhError> {
        let found = self.word(keyword)?;
        if found.eq_ignore_ascii_case(keyword) {
            Ok(())
        } else {
            Err(self.error(format!("expected {keyword:?}, found {found:?}")))
        }
    }

    fn number(&mut self) -> Result<f64, BvhError> {
        let found = self.word("a number")?;
        found
            .parse::<f64>()
            .map_err(|_| self.error(format!("expected a number, found {found:?}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_frames() -> Vec<[f32; POSE_DIM]> {
        (0..7)
            .map(|f| {
                std::array::from_fn(|i| {
                    let t = f as f32 * 0.3 + i as f32 * 0.7;
                    0.9 * (t.sin() * 0.8 + (1.3 * t).cos() * 0.3)
                })
            })
            .collect()
    }

    fn max_rotation_error(a: &[f32; POSE_DIM], b: &[f32; POSE_DIM]) -> f32 {
        (0..JOINT_COUNT)
            .map(|j| {
                let qa = rotvec_to_quat(Vec3::from_slice(&a[3 * j..3 * j + 3]));
                let qb = rotvec_to_quat(Vec3::from_slice(&b[3 * j..3 * j + 3]));
                // The rotation vector of the difference (acos of a dot product is too coarse).
                quat_to_rotvec(qa.inverse() * qb).length()
            })
            .fold(0.0, f32::max)
    }

    #[test]
    fn zxy_euler_means_rz_rx_ry() {
        // Channels apply right to left: Y first, then X, then Z. With X = 90 and Z = 90, +Y goes
        // to +Z (X first) and stays there (Z); the other order would give -X.
        let q = zxy_degrees_to_quat([90.0, 90.0, 0.0]);
        assert!((q * Vec3::Y - Vec3::Z).length() < 1e-6, "{}", q * Vec3::Y);
        let q = zxy_degrees_to_quat([0.0, 0.0, 90.0]);
        assert!((q * Vec3::Z - Vec3::X).length() < 1e-6);
        let q = zxy_degrees_to_quat([30.0, -50.0, 70.0]);
        let back = quat_to_zxy_degrees(q);
        for (a, b) in back.iter().zip([30.0, -50.0, 70.0]) {
            assert!((a - b).abs() < 1e-3, "{back:?}");
        }
    }

    #[test]
    fn write_then_read_round_trips() {
        let frames = sample_frames();
        let text = write_motion(&frames, 20.0);
        let motion = read_motion(&text).expect("own output parses");
        assert_eq!(motion.frames.len(), frames.len());
        assert!((motion.fps - 20.0).abs() < 1e-3);
        for (source, name) in motion.sources.iter().zip(MODEL_JOINTS) {
            assert_eq!(source.as_deref(), Some(name));
        }
        for (a, b) in frames.iter().zip(&motion.frames) {
            let err = max_rotation_error(a, b);
            assert!(err < 1e-4, "round trip error {err} rad");
        }
    }

    #[test]
    fn written_hierarchy_matches_the_takeuchi_upper_body() {
        let text = write_motion(&[], 20.0);
        for name in MODEL_JOINTS {
            assert!(text.contains(&format!("JOINT {name}\n")), "{name} missing");
        }
        assert!(text.contains("ROOT Hips\n"));
        assert!(text.contains("OFFSET -15.301900 0.000000 0.000000"));
        assert_eq!(
            text.matches("CHANNELS 3 Zrotation Xrotation Yrotation")
                .count(),
            13
        );
        assert!(read_motion(&text).is_ok_and(|m| m.frames.is_empty()));
    }

    #[test]
    fn intermediate_joints_fold_into_the_mapped_child() {
        // Spine -> Spine2 (not a model joint) -> Spine1: Spine1's local rotation must include
        // Spine2's rotation.
        let text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
            JOINT Spine\n{\nOFFSET 0 5 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
            JOINT Extra\n{\nOFFSET 0 5 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
            JOINT Spine1\n{\nOFFSET 0 5 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
            End Site\n{\nOFFSET 0 1 0\n}\n}\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.05\n\
            1 2 3 90 0 0 10 0 0 20 0 0 5 0 0\n";
        let motion = read_motion(text).expect("parses");
        let spine = Vec3::from_slice(&motion.frames[0][0..3]);
        let spine1 = Vec3::from_slice(&motion.frames[0][3..6]);
        // The root's 90 degrees are dropped; Spine keeps 10; Spine1 gets 20 + 5.
        assert!((spine - Vec3::new(0.0, 0.0, 10f32.to_radians())).length() < 1e-5);
        assert!((spine1 - Vec3::new(0.0, 0.0, 25f32.to_radians())).length() < 1e-5);
        assert_eq!(motion.sources[2], None);
    }

    #[test]
    fn bad_files_give_errors_not_panics() {
        let good = write_motion(&sample_frames()[..2], 20.0);
        let truncated = &good[..good.len() - 30];
        assert!(matches!(
            read_motion(truncated),
            Err(BvhError::FrameLength { frame: 1, .. })
        ));
        let fewer = good.replace("Frames: 2", "Frames: 3");
        assert!(matches!(
            read_motion(&fewer),
            Err(BvhError::FrameCount {
                declared: 3,
                found: 2
            })
        ));
        let more = good.replace("Frames: 2", "Frames: 1");
        assert!(matches!(read_motion(&more), Err(BvhError::Syntax { .. })));
        assert!(matches!(
            read_motion(&good.replace("Zrotation", "Wrotation")),
            Err(BvhError::UnsupportedChannel { .. })
        ));
        assert!(matches!(
            read_motion(&good.replace("Frame Time: 0.05000000", "Frame Time: 0")),
            Err(BvhError::FrameTime(_))
        ));
        assert!(read_motion("").is_err());
        assert!(read_motion("HIERARCHY\nROOT").is_err());
        for cut in (0..good.len()).step_by(97) {
            let _ = read_motion(&good[..cut]);
        }
    }

    #[test]
    fn a_file_without_model_joints_is_rejected_by_name() {
        let text =
            "HIERARCHY\nROOT Foo\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n\
            End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 0\nFrame Time: 0.05\n";
        let err = read_motion(text).expect_err("no model joints");
        assert!(err.to_string().contains("Foo"), "{err}");
    }

    /// The shared asset's text, or `None` (the test returns) where it is absent.
    fn shared_asset(relative: &str) -> Option<String> {
        let path = test_support::shared_asset(relative)?;
        Some(std::fs::read_to_string(&path).expect("shared asset reads"))
    }

    #[test]
    fn reads_a_real_cmu_capture_by_alias() {
        let Some(text) = shared_asset("motion/cmu_pirouette.bvh") else {
            return;
        };
        let motion = read_motion(&text).expect("CMU BVH parses");
        assert_eq!(motion.frames.len(), 592);
        assert!((motion.fps - 120.0).abs() < 0.01, "fps {}", motion.fps);
        let expected = [
            "abdomen", "chest", "neck", "head", "lCollar", "lShldr", "lForeArm", "lHand",
            "rCollar", "rShldr", "rForeArm", "rHand",
        ];
        for (j, name) in expected.iter().enumerate() {
            assert_eq!(
                motion.sources[j].as_deref(),
                Some(*name),
                "{}",
                MODEL_JOINTS[j]
            );
        }
        // A pirouette moves the arms: the upper arms turn well away from the first frame.
        let arm = model_joint_index_of("LeftArm");
        let first = rotvec_to_quat(Vec3::from_slice(&motion.frames[0][3 * arm..3 * arm + 3]));
        let widest = motion
            .frames
            .iter()
            .map(|f| {
                rotvec_to_quat(Vec3::from_slice(&f[3 * arm..3 * arm + 3])).angle_between(first)
            })
            .fold(0.0, f32::max);
        assert!(widest > 0.3, "left arm moved only {widest} rad");
        assert!(motion.frames.iter().flatten().all(|v| v.is_finite()));
    }

    fn model_joint_index_of(name: &str) -> usize {
        crate::skeleton::model_joint_index(name).unwrap_or(usize::MAX)
    }
}

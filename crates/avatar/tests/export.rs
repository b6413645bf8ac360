//! Animated glTF export: the take as a clip on the avatar's own file, read back with the
//! `gltf` crate.

mod support;

use avatar::export::{animated_glb, ExportError};
use avatar::Retarget;
use gesture_model::skeleton::POSE_DIM;
use gesture_model::synth::{pose_quaternions, Pose};
use glam::Quat;

const FPS: f32 = 20.0;
/// Largest difference of a read-back key from the retargeted rotation (quaternion components).
const KEY_TOLERANCE: f32 = 1e-4;

/// Two seconds of smooth motion across every joint.
fn motion() -> Vec<Pose> {
    (0..41)
        .map(|f| std::array::from_fn(|i| 0.5 * (f as f32 * 0.21 + i as f32 * 0.7).sin()))
        .collect()
}

fn check(name: &str, glb: &[u8]) {
    let avatar = avatar::load_glb(glb).expect("avatar loads");
    let retarget = Retarget::new(&avatar, None).expect("retargets");
    let motion = motion();
    let out = animated_glb(glb, &avatar, &retarget, &motion, FPS, "take").expect("exports");
    let (document, buffers, _) = gltf::import_slice(&out).expect("the export is valid glTF");
    let before = gltf::Gltf::from_slice(glb)
        .expect("source")
        .animations()
        .count();
    assert_eq!(
        document.animations().count(),
        before + 1,
        "{name}: clips kept"
    );
    let clip = document
        .animations()
        .find(|a| a.name() == Some("take"))
        .expect("the take's clip");
    let driven = retarget.driven_nodes();
    assert_eq!(
        clip.channels().count(),
        driven.len(),
        "{name}: a channel per bone"
    );
    let expected: Vec<Vec<avatar::model::Transform>> = motion
        .iter()
        .map(|p| retarget.pose(&avatar, &pose_quaternions(p)))
        .collect();
    for channel in clip.channels() {
        let reader = channel.reader(|b| Some(&buffers[b.index()]));
        let times: Vec<f32> = reader.read_inputs().expect("times").collect();
        assert_eq!(times.len(), motion.len());
        let length_s = times[times.len() - 1];
        assert!(
            (length_s - (motion.len() - 1) as f32 / FPS).abs() < 1e-6,
            "{name}: {length_s} s"
        );
        let Some(gltf::animation::util::ReadOutputs::Rotations(rotations)) = reader.read_outputs()
        else {
            panic!("{name}: not a rotation channel");
        };
        let target = channel.target().node().index();
        let node = avatar
            .nodes
            .iter()
            .position(|n| n.gltf_index == target)
            .expect("a node of the avatar");
        assert!(driven.contains(&node));
        for (f, q) in rotations.into_f32().enumerate() {
            let got = Quat::from_array(q);
            let want = expected[f][node].rotation;
            let d = (got - want).length().min((got + want).length());
            assert!(
                d < KEY_TOLERANCE,
                "{name}: node {node} frame {f} off by {d}"
            );
        }
    }
    // The export is still the avatar: it loads and retargets the same.
    let again = avatar::load_glb(&out).expect("the export loads as an avatar");
    assert_eq!(again.nodes.len(), avatar.nodes.len());
}

#[test]
fn the_take_exports_as_a_clip_that_reads_back() {
    check("mannequin", avatar::MANNEQUIN_GLB);
    for name in support::SHARED_AVATARS {
        if let Some(path) = support::shared_asset(name) {
            check(name, &std::fs::read(path).expect("read"));
        }
    }
}

#[test]
fn bad_inputs_are_errors() {
    let glb = avatar::MANNEQUIN_GLB;
    let avatar = avatar::load_glb(glb).expect("avatar loads");
    let retarget = Retarget::new(&avatar, None).expect("retargets");
    let motion = motion();
    let not_glb = animated_glb(b"not a glb", &avatar, &retarget, &motion, FPS, "x");
    assert!(matches!(not_glb, Err(ExportError::Glb(_))), "{not_glb:?}");
    let truncated = animated_glb(&glb[..100], &avatar, &retarget, &motion, FPS, "x");
    assert!(truncated.is_err());
    let empty = animated_glb(glb, &avatar, &retarget, &[], FPS, "x");
    assert!(matches!(empty, Err(ExportError::EmptyMotion)));
    let mut nan = motion.clone();
    nan[3][POSE_DIM - 1] = f32::NAN;
    let bad = animated_glb(glb, &avatar, &retarget, &nan, FPS, "x");
    assert!(matches!(bad, Err(ExportError::BadFrame(3))), "{bad:?}");
    let rate = animated_glb(glb, &avatar, &retarget, &motion, 0.0, "x");
    assert!(matches!(rate, Err(ExportError::BadFrameRate(_))));
}

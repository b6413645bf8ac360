//! `gesticulate synth` end to end: formats, seeds, GPU against CPU, models and errors.

use std::path::Path;

mod support;
use support::{gesticulate, speech, temp_dir};

fn synth(wav: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "synth",
        wav.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    let result = gesticulate(&args);
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert!(result.status.success(), "synth failed: {stderr}");
    stderr
}

/// Rows of a motion CSV (after the header), checking the header.
fn read_csv(path: &Path) -> Vec<Vec<f32>> {
    let text = std::fs::read_to_string(path).expect("CSV written");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(header.len(), 37);
    assert_eq!(header[..4], ["time_s", "Spine_x", "Spine_y", "Spine_z"]);
    assert_eq!(header[36], "RightHand_z");
    lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect()
}

#[test]
fn csv_has_a_row_per_model_frame_and_seeds_reproduce() {
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let dir = temp_dir("synth", "csv");
    let (a, b, c) = (dir.join("a.csv"), dir.join("b.csv"), dir.join("c.csv"));
    synth(&wav, &a, &["--seed", "7", "--cpu"]);
    synth(&wav, &b, &["--seed", "7", "--cpu"]);
    synth(&wav, &c, &["--seed", "8", "--cpu"]);
    let rows = read_csv(&a);
    // 3.095 s of audio at 20 fps.
    assert!((61..=63).contains(&rows.len()), "{} rows", rows.len());
    for (i, row) in rows.iter().enumerate() {
        assert!((row[0] - i as f32 * 0.05).abs() < 1e-4);
        assert!(row[1..].iter().all(|v| v.is_finite() && v.abs() < 10.0));
    }
    assert_eq!(
        std::fs::read(&a).ok(),
        std::fs::read(&b).ok(),
        "same seed, same motion"
    );
    assert_ne!(
        std::fs::read(&a).ok(),
        std::fs::read(&c).ok(),
        "another seed, another motion"
    );
}

#[test]
fn gpu_and_cpu_give_the_same_motion() {
    let Some(wav) = speech("arctic_a0007.wav") else {
        return;
    };
    let dir = temp_dir("synth", "gpu");
    let (gpu, cpu) = (dir.join("gpu.csv"), dir.join("cpu.csv"));
    let log = synth(&wav, &gpu, &["--seed", "3"]);
    synth(&wav, &cpu, &["--seed", "3", "--cpu"]);
    if log.contains("falling back") {
        eprintln!("no GPU adapter: both runs used the fast CPU generator");
    }
    let (g, c) = (read_csv(&gpu), read_csv(&cpu));
    assert_eq!(g.len(), c.len());
    let worst = g
        .iter()
        .flatten()
        .zip(c.iter().flatten())
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    // Radians after de-normalisation, chained over chunks through the seed poses.
    assert!(worst < 1e-3, "GPU and CPU motion differ by {worst} rad");
}

#[test]
fn fast_cpu_and_reference_give_the_same_motion() {
    let Some(wav) = speech("arctic_a0007.wav") else {
        return;
    };
    let dir = temp_dir("synth", "reference");
    let (fast, reference) = (dir.join("fast.csv"), dir.join("reference.csv"));
    let fast_log = synth(&wav, &fast, &["--seed", "4", "--cpu"]);
    let reference_log = synth(&wav, &reference, &["--seed", "4", "--reference"]);
    assert!(fast_log.contains("fast CPU generator"), "{fast_log}");
    assert!(reference_log.contains("CPU reference"), "{reference_log}");
    let (f, r) = (read_csv(&fast), read_csv(&reference));
    assert_eq!(f.len(), r.len());
    let worst = f
        .iter()
        .flatten()
        .zip(r.iter().flatten())
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        worst < 1e-4,
        "fast and reference motion differ by {worst} rad"
    );
}

#[test]
fn json_output_and_an_explicit_model() {
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let dir = temp_dir("synth", "json");
    let out = dir.join("m.json");
    let tiny = Path::new(env!("CARGO_MANIFEST_DIR")).join("../gesture-model/tests/data/tiny.json");
    synth(
        &wav,
        &out,
        &[
            "--model",
            tiny.to_str().expect("utf-8"),
            "--cpu",
            "--cutoff-hz",
            "0",
        ],
    );
    let value: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).expect("written")).expect("valid JSON");
    assert_eq!(value["fps"], 20);
    assert_eq!(value["joints"].as_array().map(Vec::len), Some(12));
    let frames = value["frames"].as_array().expect("frames");
    assert!((61..=63).contains(&frames.len()));
    assert!(frames
        .iter()
        .all(|f| f.as_array().map(Vec::len) == Some(36)));
}

#[test]
fn bvh_output_reads_back_as_the_same_motion() {
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let dir = temp_dir("synth", "bvh");
    let (bvh, csv) = (dir.join("m.bvh"), dir.join("m.csv"));
    synth(&wav, &bvh, &["--seed", "5", "--cpu"]);
    synth(&wav, &csv, &["--seed", "5", "--cpu"]);
    let text = std::fs::read_to_string(&bvh).expect("BVH written");
    let motion = gesture_model::bvh::read_motion(&text).expect("our BVH parses");
    assert!((motion.fps - 20.0).abs() < 1e-3);
    let rows = read_csv(&csv);
    assert_eq!(motion.frames.len(), rows.len());
    for (pose, row) in motion.frames.iter().zip(&rows) {
        for (j, joint) in pose.chunks(3).enumerate() {
            let want = glam::Vec3::from_slice(&row[1 + 3 * j..4 + 3 * j]);
            let got = glam::Vec3::from_slice(joint);
            let q = gesture_model::rotation::rotvec_to_quat(want);
            let r = gesture_model::rotation::rotvec_to_quat(got);
            // Euler degrees are written with limited precision.
            assert!(q.angle_between(r) < 1e-3, "joint {j}: {want} vs {got}");
        }
    }
}

#[test]
fn bad_arguments_are_errors() {
    let dir = temp_dir("synth", "errors");
    let out = dir.join("x.txt");
    let result = gesticulate(&[
        "synth",
        "missing.wav",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains(".csv, .json, .bvh or .glb"));
    let csv = dir.join("x.csv");
    let result = gesticulate(&[
        "synth",
        "missing.wav",
        "--out",
        csv.to_str().expect("utf-8"),
    ]);
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains("missing.wav"));
    let bad_model = dir.join("nope.json");
    std::fs::write(&bad_model, "{}").expect("write");
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let result = gesticulate(&[
        "synth",
        wav.to_str().expect("utf-8"),
        "--out",
        csv.to_str().expect("utf-8"),
        "--model",
        bad_model.to_str().expect("utf-8"),
    ]);
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains("loading model"));
}

#[test]
fn energy_zero_is_the_rest_pose_and_bad_energies_are_refused() {
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let dir = temp_dir("synth", "energy");
    let (still, default, one) = (dir.join("0.csv"), dir.join("d.csv"), dir.join("1.csv"));
    synth(&wav, &still, &["--seed", "2", "--cpu", "--energy", "0"]);
    synth(&wav, &default, &["--seed", "2", "--cpu"]);
    synth(&wav, &one, &["--seed", "2", "--cpu", "--energy", "1"]);
    assert_eq!(std::fs::read(&default).ok(), std::fs::read(&one).ok());
    let rest = gesture_model::rest_pose::rest_rotations();
    for row in read_csv(&still) {
        for (j, r) in rest.iter().enumerate() {
            let v = glam::Vec3::from_slice(&row[1 + 3 * j..4 + 3 * j]);
            let q = gesture_model::rotation::rotvec_to_quat(v);
            let off = gesture_model::rotation::quat_to_rotvec(r.inverse() * q).length();
            // The CSV's six decimals, through the low-pass of a constant.
            assert!(off < 1e-4, "joint {j} is {off} rad from rest at energy 0");
        }
    }
    for bad in ["3", "-1", "NaN"] {
        let result = gesticulate(&[
            "synth",
            wav.to_str().expect("utf-8"),
            "--out",
            still.to_str().expect("utf-8"),
            &format!("--energy={bad}"),
        ]);
        assert!(!result.status.success(), "--energy {bad} accepted");
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(stderr.contains("energy"), "{stderr}");
    }
}

#[test]
fn glb_output_is_the_avatar_with_the_take_as_a_clip() {
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let dir = temp_dir("synth", "glb");
    let (glb, csv) = (dir.join("take.glb"), dir.join("take.csv"));
    synth(&wav, &glb, &["--seed", "3", "--cpu"]);
    synth(&wav, &csv, &["--seed", "3", "--cpu"]);
    let rows = read_csv(&csv);
    let bytes = std::fs::read(&glb).expect("glb written");
    let (document, _, _) = gltf::import_slice(&bytes).expect("valid glTF");
    let clip = document.animations().next().expect("a clip");
    assert_eq!(clip.name(), Some("arctic_a0009 seed 3"));
    let sampler = clip.samplers().next().expect("a sampler");
    assert_eq!(
        sampler.input().count(),
        rows.len(),
        "a key per motion frame"
    );
    assert!(
        clip.channels().count() >= 12,
        "every mapped bone is animated"
    );
    // Another avatar, and a text file that is not one.
    if let Some(suit) = support::shared_asset("avatars/quaternius_male_suit.glb") {
        let out = dir.join("suit.glb");
        synth(
            &wav,
            &out,
            &["--cpu", "--avatar", suit.to_str().expect("utf-8")],
        );
        let (document, _, _) =
            gltf::import_slice(std::fs::read(&out).expect("written")).expect("valid glTF");
        // Its own clips stay beside the take's.
        assert!(document.animations().count() > 1);
        assert!(document
            .animations()
            .any(|a| a.name() == Some("arctic_a0009 seed 0")));
    }
    let bad = dir.join("bad.glb");
    std::fs::write(&bad, "not an avatar").expect("write");
    let result = gesticulate(&[
        "synth",
        wav.to_str().expect("utf-8"),
        "--out",
        glb.to_str().expect("utf-8"),
        "--avatar",
        bad.to_str().expect("utf-8"),
    ]);
    assert!(!result.status.success());
    assert!(String::from_utf8_lossy(&result.stderr).contains("bad.glb"));
}

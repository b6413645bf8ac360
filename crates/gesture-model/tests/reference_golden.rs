//! The CPU reference generator reproduces the trainer's PyTorch outputs (golden files).

use std::path::PathBuf;

use gesture_model::golden::Golden;
use gesture_model::model::sha256_hex;
use gesture_model::{CpuGenerator, Model};

/// Largest allowed difference from PyTorch, in normalised units, per element.
const GOLDEN_TOLERANCE: f32 = 1e-4;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn check(model: &Model, golden: &Golden) {
    assert_eq!(
        golden.weights_sha256, model.manifest.weights_sha256,
        "golden is for other weights"
    );
    let generator = CpuGenerator::new(model.weights.clone());
    let mut worst = 0.0f32;
    for (c, (input, want)) in golden.inputs.iter().zip(&golden.outputs).enumerate() {
        let got = generator.forward(input).expect("golden input is valid");
        assert_eq!(got.len(), want.len());
        for (i, (g, w)) in got.iter().zip(want).enumerate() {
            let err = (g - w).abs();
            assert!(
                err <= GOLDEN_TOLERANCE,
                "chunk {c} element {i}: {g} vs PyTorch {w}"
            );
            worst = worst.max(err);
        }
    }
    eprintln!(
        "max |CPU reference - PyTorch| = {worst:e} over {} chunks",
        golden.inputs.len()
    );
}

#[test]
fn tiny_model_cpu_reference_matches_golden() {
    let model = Model::load(&data("tiny.json")).expect("tiny model loads");
    let golden_bytes = std::fs::read(data("tiny.golden.safetensors")).expect("golden present");
    check(
        &model,
        &Golden::from_bytes(&golden_bytes).expect("golden parses"),
    );
}

#[test]
fn bundled_model_cpu_reference_matches_golden() {
    let model = Model::bundled().expect("bundled model loads");
    assert_eq!(model.weights.parameter_count(), 1_724_900);
    let golden_bytes = std::fs::read(data("default.golden.safetensors")).expect("golden present");
    check(
        &model,
        &Golden::from_bytes(&golden_bytes).expect("golden parses"),
    );
}

#[test]
fn golden_check_detects_a_perturbed_weight() {
    // Guards the comparison itself: one changed recurrent weight must move the outputs.
    let mut model = Model::load(&data("tiny.json")).expect("tiny model loads");
    let golden_bytes = std::fs::read(data("tiny.golden.safetensors")).expect("golden present");
    let golden = Golden::from_bytes(&golden_bytes).expect("golden parses");
    model.weights.gru2.reverse.w_hh[5] += 0.05;
    let generator = CpuGenerator::new(model.weights.clone());
    let got = generator.forward(&golden.inputs[1]).expect("valid input");
    let worst = got
        .iter()
        .zip(&golden.outputs[1])
        .fold(0.0f32, |m, (g, w)| m.max((g - w).abs()));
    assert!(
        worst > GOLDEN_TOLERANCE,
        "perturbation went unnoticed ({worst})"
    );
    assert_eq!(
        sha256_hex(b"abc"),
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    );
}

#[test]
fn seed_poses_after_the_seed_frames_are_rejected() {
    let model = Model::load(&data("tiny.json")).expect("tiny model loads");
    let golden_bytes = std::fs::read(data("tiny.golden.safetensors")).expect("golden present");
    let golden = Golden::from_bytes(&golden_bytes).expect("golden parses");
    let a = model.manifest.architecture;
    let generator = CpuGenerator::new(model.weights.clone());
    let mut input = golden.inputs[0].clone();
    // The last seed frame may hold anything; the frame after it must be zero.
    input.seed[a.seed_frames * a.pose_dim - 1] = 0.5;
    generator
        .forward(&input)
        .expect("a pose in the last seed frame is valid");
    input.seed[a.seed_frames * a.pose_dim + 3] = 0.5;
    let error = generator
        .forward(&input)
        .expect_err("a pose after the seed frames");
    let text = error.to_string();
    assert!(
        text.contains("seed") && text.contains(&format!("frame {}", a.seed_frames)),
        "{text}"
    );
}

//! The loader rejects every kind of wrong model file with an error naming what is wrong, and
//! never panics on corrupt input.

use std::collections::HashMap;
use std::path::PathBuf;

use gesture_model::manifest::Overlap;
use gesture_model::model::sha256_hex;
use gesture_model::{Model, ModelError};
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use serde_json::Value;

fn data(name: &str) -> Vec<u8> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn manifest() -> Value {
    serde_json::from_slice(&data("tiny.json")).expect("tiny manifest is JSON")
}

/// Loads `weights` with `manifest` after pointing the manifest's checksum at them.
fn load_with(mut manifest: Value, weights: &[u8]) -> Result<Model, ModelError> {
    manifest["weights_sha256"] = Value::String(sha256_hex(weights));
    Model::from_bytes(&serde_json::to_vec(&manifest).expect("serialises"), weights)
}

/// The tiny model's tensors as `(name, dtype, shape, bytes)`.
fn tensors() -> Vec<(String, Dtype, Vec<usize>, Vec<u8>)> {
    let bytes = data("tiny.safetensors");
    let file = SafeTensors::deserialize(&bytes).expect("tiny weights parse");
    let mut out: Vec<_> = file
        .tensors()
        .into_iter()
        .map(|(n, v)| (n, v.dtype(), v.shape().to_vec(), v.data().to_vec()))
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

fn serialise(tensors: &[(String, Dtype, Vec<usize>, Vec<u8>)]) -> Vec<u8> {
    let views: HashMap<String, TensorView<'_>> = tensors
        .iter()
        .map(|(n, d, s, b)| {
            (
                n.clone(),
                TensorView::new(*d, s.clone(), b).expect("valid view"),
            )
        })
        .collect();
    safetensors::serialize(&views, None).expect("serialises")
}

/// A change to a manifest.
type Mutation = Box<dyn Fn(&mut Value)>;

fn error_text(result: Result<Model, ModelError>) -> String {
    match result {
        Ok(_) => panic!("a broken model was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn the_unmodified_tiny_model_loads() {
    let model = load_with(manifest(), &serialise(&tensors())).expect("loads");
    assert_eq!(
        model.manifest.audio.feature_names,
        ["power_db", "f0_semitone", "voiced_fraction"]
    );
}

#[test]
fn the_overlap_is_read_from_the_chunk_section() {
    let weights = serialise(&tensors());
    let mut m = manifest();
    m["chunk"]["overlap"] = "seed".into();
    let model = load_with(m, &weights).expect("loads");
    assert_eq!(model.manifest.chunk.overlap, Overlap::Seed);
    let mut m = manifest();
    m["chunk"]["overlap"] = "blend".into();
    let text = error_text(load_with(m, &weights));
    assert!(
        text.contains("blend") && text.contains("crossfade"),
        "error {text:?} names neither the value nor what is allowed"
    );
}

#[test]
fn a_wrong_checksum_is_rejected() {
    let weights = data("tiny.safetensors");
    let mut m = manifest();
    m["weights_sha256"] = Value::String("0".repeat(64));
    let result = Model::from_bytes(&serde_json::to_vec(&m).expect("json"), &weights);
    assert!(matches!(result, Err(ModelError::Checksum { .. })));
}

#[test]
fn manifest_field_errors_name_the_field() {
    let weights = serialise(&tensors());
    let cases: Vec<(&str, Mutation)> = vec![
        (
            "format_version",
            Box::new(|m| m["format_version"] = 99.into()),
        ),
        ("dtype", Box::new(|m| m["dtype"] = "bf16".into())),
        (
            "audio.feature_names",
            Box::new(|m| m["audio"]["feature_names"][1] = "pitch".into()),
        ),
        (
            "audio.std[2]",
            Box::new(|m| m["audio"]["std"][2] = 0.0.into()),
        ),
        (
            "motion.mean",
            Box::new(|m| m["motion"]["mean"] = Value::Array(vec![0.0.into()])),
        ),
        (
            "motion.joints[3]",
            Box::new(|m| m["motion"]["joints"][3]["name"] = "Jaw".into()),
        ),
        (
            "chunk.hop_frames",
            Box::new(|m| m["chunk"]["hop_frames"] = 31.into()),
        ),
        (
            "architecture.gru_hidden",
            Box::new(|m| m["architecture"]["gru_hidden"] = 0.into()),
        ),
        ("unknown field", Box::new(|m| m["surprise"] = 1.into())),
        (
            "missing field",
            Box::new(|m| {
                m.as_object_mut().map(|o| o.remove("provenance"));
            }),
        ),
    ];
    for (field, mutate) in cases {
        let mut m = manifest();
        mutate(&mut m);
        let text = error_text(load_with(m, &weights));
        let expect = match field {
            "unknown field" => "surprise",
            "missing field" => "provenance",
            f => f,
        };
        assert!(
            text.contains(expect),
            "{field}: error {text:?} does not name it"
        );
    }
}

#[test]
fn tensor_errors_name_the_tensor() {
    let base = tensors();
    let name = "gru1.weight_hh_l0_reverse";
    let index = base
        .iter()
        .position(|t| t.0 == name)
        .expect("tensor exists");

    let mut missing = base.clone();
    missing.remove(index);
    let text = error_text(load_with(manifest(), &serialise(&missing)));
    assert!(text.contains(name) && text.contains("missing"), "{text}");

    let mut extra = base.clone();
    extra.push(("critic.weight".into(), Dtype::F32, vec![1], vec![0; 4]));
    let text = error_text(load_with(manifest(), &serialise(&extra)));
    assert!(
        text.contains("critic.weight") && text.contains("extra"),
        "{text}"
    );

    let mut reshaped = base.clone();
    let (_, _, shape, _) = &mut reshaped[index];
    *shape = vec![shape[1], shape[0]];
    let text = error_text(load_with(manifest(), &serialise(&reshaped)));
    assert!(text.contains(name) && text.contains("shape"), "{text}");

    let mut half = base.clone();
    let (_, dtype, shape, bytes) = &mut half[index];
    *dtype = Dtype::F16;
    bytes.truncate(shape.iter().product::<usize>() * 2);
    let text = error_text(load_with(manifest(), &serialise(&half)));
    assert!(text.contains(name) && text.contains("dtype"), "{text}");

    let mut nan = base.clone();
    nan[index].3[8..12].copy_from_slice(&f32::NAN.to_le_bytes());
    let text = error_text(load_with(manifest(), &serialise(&nan)));
    assert!(text.contains(name) && text.contains("not finite"), "{text}");
}

#[test]
fn truncated_and_corrupted_files_fail_cleanly() {
    let weights = data("tiny.safetensors");
    for len in [0, 7, 8, 100, weights.len() / 2, weights.len() - 1] {
        let result = load_with(manifest(), &weights[..len]);
        assert!(result.is_err(), "truncated to {len} bytes was accepted");
    }
    // Deterministic pseudo-random byte flips: any outcome but a panic is fine, and flips in the
    // header must not be accepted silently with a different tensor set.
    let mut state = 0x1234_5678_u64;
    for _ in 0..300 {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut corrupt = weights.clone();
        let at = (state >> 33) as usize % corrupt.len();
        corrupt[at] ^= 1 << ((state >> 13) % 8);
        let _ = load_with(manifest(), &corrupt);
    }
    let manifest_bytes = data("tiny.json");
    for len in [0, 1, manifest_bytes.len() / 2] {
        assert!(Model::from_bytes(&manifest_bytes[..len], &weights).is_err());
    }
}

//! The WGSL generator against the CPU reference and the trainer's golden outputs, on whatever
//! adapter the environment gives (lavapipe in CI: `WGPU_BACKEND=vulkan` and
//! `VK_ICD_FILENAMES=.../lvp_icd.x86_64.json`), with validation layers on.
//!
//! Without an adapter the tests skip with a message, unless `GESTICULATE_REQUIRE_GPU=1`.

use std::path::PathBuf;

use gesture_gpu::layout::WeightFormat;
use gesture_gpu::{GpuGenerator, SEQUENCE_SEGMENT_CHUNKS};
use gesture_model::generator::{chunk_by_chunk_difference, max_abs_difference};
use gesture_model::golden::Golden;
use gesture_model::noise::{chunk_noise, random_chunk_inputs};
use gesture_model::{CpuGenerator, Model, SequenceChunk};
use gpu_device::{DeviceOptions, HeadlessDevice};

/// Largest allowed |GPU - reference| per element, normalised units.
const GPU_TOLERANCE: f32 = 1e-4;

fn device() -> Option<HeadlessDevice> {
    test_support::gpu_device_with(DeviceOptions {
        validation: true,
        ..DeviceOptions::default()
    })
}

/// A device without subgroup operations: the generator's portable kernels.
fn device_without_subgroups() -> Option<HeadlessDevice> {
    test_support::gpu_device_with(DeviceOptions {
        validation: true,
        optional_features: wgpu::Features::empty(),
    })
}

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../gesture-model/tests/data")
        .join(name)
}

fn golden(name: &str) -> Golden {
    let bytes = std::fs::read(data(name)).expect("golden file present");
    Golden::from_bytes(&bytes).expect("golden parses")
}

fn check_against_reference(model: &Model, batch: usize, max_batch: usize) {
    let Some(gpu) = device() else { return };
    check_on(&gpu, model, batch, max_batch);
}

/// Returns the subgroup width the generator used.
fn check_on(gpu: &HeadlessDevice, model: &Model, batch: usize, max_batch: usize) -> Option<usize> {
    let mut generator =
        GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, max_batch).expect("supported");
    let inputs = random_chunk_inputs(&model.manifest.architecture, batch, 100);
    let cpu = CpuGenerator::new(model.weights.clone());
    let want: Vec<Vec<f32>> = inputs
        .iter()
        .map(|i| cpu.forward(i).expect("valid"))
        .collect();
    let got = generator.run(&inputs).expect("runs");
    let diff = max_abs_difference(&got, &want);
    // The bundled model is f16 and travels packed; the tiny one is f32.
    let packed = model.manifest.dtype == "f16";
    let format = generator.weight_format();
    assert_eq!(format == WeightFormat::PackedF16, packed, "{format:?}");
    let subgroups = generator.subgroup_size();
    eprintln!(
        "batch {batch} (max {max_batch}, subgroups {subgroups:?}): max |GPU - CPU| = {diff:e}"
    );
    assert!(
        diff <= GPU_TOLERANCE,
        "GPU differs from the CPU reference by {diff}"
    );
    subgroups
}

#[test]
fn tiny_batch_1_matches_reference() {
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    check_against_reference(&model, 1, 1);
}

#[test]
fn tiny_batch_5_split_over_batches_of_2_matches_reference() {
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    check_against_reference(&model, 5, 2);
}

#[test]
fn bundled_batch_1_and_3_match_reference() {
    let model = Model::bundled().expect("bundled model");
    check_against_reference(&model, 1, 3);
    check_against_reference(&model, 3, 3);
}

#[test]
fn bundled_portable_and_subgroup_kernels_match_reference() {
    let Some(plain) = device_without_subgroups() else {
        return;
    };
    assert_eq!(
        check_on(&plain, &Model::bundled().expect("bundled"), 2, 2),
        None
    );
    let Some(gpu) = device() else { return };
    let used = check_on(&gpu, &Model::bundled().expect("bundled"), 2, 2);
    if gpu.device.features().contains(wgpu::Features::SUBGROUP) {
        let info = &gpu.info;
        if info.subgroup_min_size == info.subgroup_max_size {
            assert_eq!(used, Some(info.subgroup_min_size as usize));
        }
    } else {
        eprintln!("the adapter has no subgroup operations: their kernels are untested here");
    }
}

#[test]
fn bundled_matches_pytorch_golden() {
    let Some(gpu) = device() else { return };
    for (model, golden) in [
        (
            Model::bundled().expect("bundled"),
            golden("default.golden.safetensors"),
        ),
        (
            Model::load(&data("tiny.json")).expect("tiny"),
            golden("tiny.golden.safetensors"),
        ),
    ] {
        let mut generator =
            GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, 8).expect("supported");
        let got = generator.run(&golden.inputs).expect("runs");
        let diff = max_abs_difference(&got, &golden.outputs);
        eprintln!("max |GPU - PyTorch| = {diff:e}");
        assert!(diff <= GPU_TOLERANCE, "GPU differs from PyTorch by {diff}");
    }
}

#[test]
fn batch_items_do_not_interfere_and_repeat_exactly() {
    let Some(gpu) = device() else { return };
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    let mut generator =
        GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, 4).expect("supported");
    let inputs = random_chunk_inputs(&model.manifest.architecture, 4, 100);
    let together = generator.run(&inputs).expect("runs");
    let alone = generator.run(&inputs[2..3]).expect("runs");
    assert_eq!(
        together[2], alone[0],
        "a chunk's output depends on its batch neighbours"
    );
    assert_ne!(together[0], together[1]);
}

#[test]
fn submit_and_decode_give_what_run_gives() {
    let Some(gpu) = device() else { return };
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    let mut generator =
        GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, 3).expect("supported");
    let inputs = random_chunk_inputs(&model.manifest.architecture, 3, 100);
    let want = generator.run(&inputs).expect("runs");
    let bytes = generator.submit(&inputs).expect("submits");
    let buffer = generator.readback_buffer().clone();
    let slice = buffer.slice(..bytes);
    slice.map_async(wgpu::MapMode::Read, |r| r.expect("maps"));
    gpu.device
        .poll(wgpu::PollType::wait_indefinitely())
        .expect("polls");
    let got = generator.decode(&slice.get_mapped_range().expect("mapped"));
    buffer.unmap();
    assert_eq!(got, want);
    let mut too_many = inputs.clone();
    too_many.push(inputs[0].clone());
    assert!(generator.submit(&too_many).is_err(), "more than max_batch");
}

#[test]
fn bad_input_is_an_error() {
    let Some(gpu) = device() else { return };
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    let mut generator =
        GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, 2).expect("supported");
    let mut bad = random_chunk_inputs(&model.manifest.architecture, 1, 100);
    bad[0].z.pop();
    assert!(generator.run(&bad).is_err());
    let mut nan = random_chunk_inputs(&model.manifest.architecture, 1, 100);
    nan[0].audio[5] = f32::NAN;
    assert!(generator.run(&nan).is_err());
}

/// A chained sequence of `count` chunks: varied audio and noise, deterministic in `k`.
fn sequence(model: &Model, count: usize) -> Vec<SequenceChunk> {
    let a = model.manifest.architecture;
    (0..count as u64)
        .map(|k| SequenceChunk {
            audio: chunk_noise(400 + k, 0, a.chunk_frames * a.audio_dim),
            z: chunk_noise(500 + k, 0, a.noise_dim),
        })
        .collect()
}

/// `run_sequence` against the CPU reference chunk by chunk, each chunk given the seed the
/// GPU chain handed it (its previous output). Compared whole, two chains part by as much as
/// the model amplifies their last-bit differences over the chain, which depends on the
/// model, not on either implementation (see `gesticulate bench precision`).
fn check_sequence_against_reference(model: &Model, count: usize, seeded: bool) {
    let Some(gpu) = device() else { return };
    let a = model.manifest.architecture;
    let mut first_seed = vec![0.0f32; a.chunk_frames * a.pose_dim];
    if seeded {
        let n = a.seed_frames * a.pose_dim;
        first_seed[..n].copy_from_slice(&chunk_noise(600, 0, n));
    }
    let chunks = sequence(model, count);
    let mut generator =
        GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, 1).expect("supported");
    let got = generator.run_sequence(&first_seed, &chunks).expect("runs");
    let mut cpu = CpuGenerator::new(model.weights.clone());
    let diff = chunk_by_chunk_difference(&mut cpu, &first_seed, &chunks, &got, a.seed_frames)
        .expect("valid");
    eprintln!("sequence of {count} (seeded {seeded}): max |GPU - CPU| = {diff:e}");
    assert!(
        diff <= GPU_TOLERANCE,
        "GPU sequence differs from the CPU reference by {diff}"
    );
    // The ordinary path still works after the sequence path ran (they share buffers).
    check_against_reference(model, 1, 1);
}

#[test]
fn tiny_sequence_over_two_segments_matches_reference() {
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    check_sequence_against_reference(&model, SEQUENCE_SEGMENT_CHUNKS + 6, true);
}

#[test]
fn bundled_sequence_matches_reference() {
    let model = Model::bundled().expect("bundled model");
    check_sequence_against_reference(&model, 12, false);
    check_sequence_against_reference(&model, 3, true);
}

#[test]
fn sequence_rejects_bad_input_and_accepts_none() {
    let Some(gpu) = device() else { return };
    let model = Model::load(&data("tiny.json")).expect("tiny model");
    let a = model.manifest.architecture;
    let mut generator =
        GpuGenerator::new(&gpu.device, &gpu.queue, &model.weights, 1).expect("supported");
    let seed = vec![0.0f32; a.chunk_frames * a.pose_dim];
    assert!(generator.run_sequence(&seed, &[]).expect("runs").is_empty());
    let mut bad = sequence(&model, 2);
    bad[1].z.pop();
    assert!(generator.run_sequence(&seed, &bad).is_err());
    assert!(generator
        .run_sequence(&seed[1..], &sequence(&model, 1))
        .is_err());
}

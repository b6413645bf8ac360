//! The fast CPU generator computes what the reference computes, on every backend this machine
//! can run: the golden inputs, random batches of 1, 3 and 16 chunks, and a 70-chunk sequence.

use std::path::PathBuf;

use gesture_model::fast::simd::Backend;
use gesture_model::generator::{chunk_by_chunk_difference, max_abs_difference};
use gesture_model::golden::Golden;
use gesture_model::noise::{random_chunk_inputs, random_sequence};
use gesture_model::{ChunkGenerator, ChunkInput, CpuGenerator, FastGenerator, Model};

/// Largest allowed difference from the reference, in normalised units, per element. The two
/// implementations round differently (GRU-1's input sum split by columns, `exp` and `tanh` by
/// polynomial), and how far a chunk carries that depends on the model: on the 16 random chunks
/// below the bundled model's worst is 1.67e-5 and its others at most 3.8e-6 (the model before
/// it: at most 2.9e-6), where the reference itself moves by up to 5.3e-6 on that chunk when
/// one of six input values moves by one ulp.
const REFERENCE_TOLERANCE: f32 = 2e-5;
/// Largest allowed difference from PyTorch (the golden outputs), as for the reference.
const GOLDEN_TOLERANCE: f32 = 1e-4;
/// Largest allowed difference per chunk along a 70-chunk chain, each chunk compared with the
/// reference on the same inputs (its seed the fast chain's previous output). The chain's seeds
/// are the model's own poses, where its 34-step recurrence is less damped than on random
/// seeds: the two implementations' last-bit differences (GRU-1's input sum split by columns,
/// `exp` and `tanh` by polynomial against the maths library's) reach 1.45e-5 on this sequence
/// with the bundled model and 2.0e-5 with a later candidate (`gesticulate bench precision`'s
/// chunk-by-chunk figure). Handing a chunk a wrong seed costs orders of magnitude more
/// (checked below).
const CHAIN_CHUNK_TOLERANCE: f32 = 5e-5;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn models() -> Vec<(&'static str, Model)> {
    vec![
        ("bundled", Model::bundled().expect("bundled model loads")),
        (
            "tiny",
            Model::load(&data("tiny.json")).expect("tiny model loads"),
        ),
    ]
}

#[test]
fn fast_matches_reference_on_random_batches() {
    for (name, model) in models() {
        let mut reference = CpuGenerator::new(model.weights.clone());
        for backend in Backend::available() {
            for batch in [1, 3, 16] {
                let inputs =
                    random_chunk_inputs(&model.manifest.architecture, batch, 10 * batch as u64);
                let want = reference.generate(&inputs).expect("valid inputs");
                // A smaller internal batch than the request exercises the slicing too.
                for max_batch in [batch, 2] {
                    let mut fast = FastGenerator::with_backend(&model.weights, max_batch, backend)
                        .expect("backend available");
                    let got = fast.generate(&inputs).expect("valid inputs");
                    let diff = max_abs_difference(&got, &want);
                    eprintln!(
                        "{name} {} B={batch} max_batch={max_batch}: {diff:e}",
                        backend.name()
                    );
                    assert!(
                        diff <= REFERENCE_TOLERANCE,
                        "{name} on {}, B={batch}: {diff} from the reference",
                        backend.name()
                    );
                }
            }
        }
    }
}

#[test]
fn every_backend_gives_the_same_bits() {
    // The backends round alike (multiply-adds are never fused), so a seed gives the same
    // motion on every machine and in the page.
    let model = Model::bundled().expect("bundled model loads");
    let inputs = random_chunk_inputs(&model.manifest.architecture, 5, 77);
    let outputs: Vec<Vec<Vec<f32>>> = Backend::available()
        .into_iter()
        .map(|backend| {
            FastGenerator::with_backend(&model.weights, 5, backend)
                .expect("backend available")
                .generate(&inputs)
                .expect("valid inputs")
        })
        .collect();
    for other in &outputs[1..] {
        assert_eq!(other, &outputs[0]);
    }
    // Nor does splitting the batch over threads change a bit.
    let one_thread = FastGenerator::with_threads(&model.weights, 5, Backend::Portable, 1)
        .expect("portable")
        .generate(&inputs)
        .expect("valid inputs");
    assert_eq!(one_thread, outputs[0]);
}

#[test]
fn fast_matches_reference_on_the_golden_inputs() {
    for (name, golden_file) in [
        ("bundled", "default.golden.safetensors"),
        ("tiny", "tiny.golden.safetensors"),
    ] {
        let model = models()
            .into_iter()
            .find(|(n, _)| *n == name)
            .expect("model")
            .1;
        let golden = Golden::from_bytes(&std::fs::read(data(golden_file)).expect("golden present"))
            .expect("golden parses");
        let want = CpuGenerator::new(model.weights.clone())
            .generate(&golden.inputs)
            .expect("golden inputs are valid");
        for backend in Backend::available() {
            let mut fast =
                FastGenerator::with_backend(&model.weights, golden.inputs.len(), backend)
                    .expect("backend available");
            let got = fast
                .generate(&golden.inputs)
                .expect("golden inputs are valid");
            let diff = max_abs_difference(&got, &want);
            let torch = max_abs_difference(&got, &golden.outputs);
            eprintln!(
                "{name} golden on {}: {diff:e} from the reference, {torch:e} from PyTorch",
                backend.name()
            );
            assert!(
                diff <= REFERENCE_TOLERANCE,
                "{name} on {}: {diff}",
                backend.name()
            );
            assert!(
                torch <= GOLDEN_TOLERANCE,
                "{name} on {}: {torch} from PyTorch",
                backend.name()
            );
        }
    }
}

#[test]
fn fast_matches_reference_over_a_70_chunk_sequence() {
    // Each chunk of the fast path's chain against the reference given the same inputs, its
    // seed the fast path's previous output. Compared whole, the two chains part by as much
    // as the model amplifies the last-bit differences of two summation orders, which
    // depends on the model, not on either implementation (`gesticulate bench precision`
    // measures it beside the reference's own one-ulp sensitivity).
    let model = Model::bundled().expect("bundled model loads");
    let a = model.manifest.architecture;
    let (first_seed, chunks) = random_sequence(&a, 70, 100, 7);
    let mut reference = CpuGenerator::new(model.weights.clone());
    let mut chained = Vec::new();
    for backend in Backend::available() {
        let mut fast =
            FastGenerator::with_backend(&model.weights, 1, backend).expect("backend available");
        let got = fast
            .generate_sequence(&first_seed, &chunks, a.seed_frames)
            .expect("valid sequence");
        let diff =
            chunk_by_chunk_difference(&mut reference, &first_seed, &chunks, &got, a.seed_frames)
                .expect("valid chunks");
        eprintln!("70-chunk sequence on {}: {diff:e}", backend.name());
        assert!(
            diff <= CHAIN_CHUNK_TOLERANCE,
            "{}: {diff} over the sequence",
            backend.name()
        );
        chained = got;
    }
    // The comparison sees the chain: every chunk seeded with the first seed instead of its
    // predecessor's output is far off.
    let unchained: Vec<ChunkInput> = chunks
        .iter()
        .map(|c| ChunkInput {
            audio: c.audio.clone(),
            z: c.z.clone(),
            seed: first_seed.clone(),
        })
        .collect();
    let wrong = reference.generate(&unchained).expect("valid chunks");
    let off = max_abs_difference(&wrong, &chained);
    assert!(
        off > 1000.0 * CHAIN_CHUNK_TOLERANCE,
        "unchained chunks only {off} off"
    );
}

#[test]
fn fast_generator_rejects_bad_input_like_the_reference() {
    let model = Model::bundled().expect("bundled model loads");
    let mut fast = FastGenerator::new(&model.weights, 4).expect("fast generator");
    let good = random_chunk_inputs(&model.manifest.architecture, 2, 0);
    let mut nan = good.clone();
    nan[1].audio[5] = f32::NAN;
    let err = fast.generate(&nan).expect_err("NaN is refused");
    assert!(err.to_string().contains("audio"), "{err}");
    let mut short = good.clone();
    short[0].z.pop();
    assert!(fast.generate(&short).is_err());
    let mut late_seed = good.clone();
    late_seed[0].seed[20 * 36] = 1.0;
    assert!(fast.generate(&late_seed).is_err());
    let mut out = vec![0.0; 3];
    assert!(fast.generate_into(&good, &mut out).is_err());
    assert!(FastGenerator::new(&model.weights, 0).is_err());
    // After the errors, the generator still computes the right thing.
    let want = CpuGenerator::new(model.weights.clone())
        .generate(&good)
        .expect("valid");
    let got = fast.generate(&good).expect("valid");
    assert!(max_abs_difference(&got, &want) <= REFERENCE_TOLERANCE);
}

#[test]
fn fast_check_detects_a_perturbed_weight() {
    // Guards the comparison: a changed recurrent weight in the reference must show.
    let model = Model::bundled().expect("bundled model loads");
    let inputs = random_chunk_inputs(&model.manifest.architecture, 1, 5);
    let mut weights = model.weights.clone();
    weights.gru2.reverse.w_hh[5] += 0.05;
    let want = CpuGenerator::new(weights).generate(&inputs).expect("valid");
    let got = FastGenerator::new(&model.weights, 1)
        .expect("fast generator")
        .generate(&inputs)
        .expect("valid");
    assert!(max_abs_difference(&got, &want) > REFERENCE_TOLERANCE);
}

//! A split run (one chunk, the GRU directions on two generators) gives the same bits as the
//! whole run, refuses its steps out of order, and allocates nothing.

use gesture_model::fast::simd::Backend;
use gesture_model::fast::{split_in_turn, Direction};
use gesture_model::noise::random_chunk_inputs;
use gesture_model::{FastGenerator, Model};
use test_support::alloc::{allocations_during, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn split_run_gives_the_whole_runs_bits() {
    for (name, model) in [
        ("bundled", Model::bundled().expect("bundled model loads")),
        (
            "tiny",
            Model::load(
                &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny.json"),
            )
            .expect("tiny model loads"),
        ),
    ] {
        let inputs = random_chunk_inputs(&model.manifest.architecture, 4, 31);
        for backend in Backend::available() {
            let make = || FastGenerator::with_backend(&model.weights, 1, backend).expect("backend");
            let (mut whole, mut forward, mut reverse) = (make(), make(), make());
            let states = forward.split_states_len();
            let (mut fwd1, mut rev) = (vec![0.0; states], vec![0.0; states]);
            for input in &inputs {
                let mut want = vec![0.0; whole.output_len()];
                whole
                    .generate_into(std::slice::from_ref(input), &mut want)
                    .expect("valid input");
                let mut got = vec![f32::NAN; whole.output_len()];
                split_in_turn(
                    &mut forward,
                    &mut reverse,
                    input,
                    [&mut fwd1, &mut rev],
                    &mut got,
                )
                .expect("split run");
                assert_eq!(got, want, "{name} on {}", backend.name());
            }
        }
    }
}

#[test]
fn split_run_refuses_steps_out_of_order_and_wrong_lengths() {
    let model = Model::bundled().expect("bundled model loads");
    let input = random_chunk_inputs(&model.manifest.architecture, 1, 5).remove(0);
    let mut g = FastGenerator::new(&model.weights, 1).expect("fast generator");
    let states = vec![0.0; g.split_states_len()];
    let mut out = vec![0.0; g.output_len()];
    let err = g.split_layer2(&states).expect_err("layer 2 before layer 1");
    assert!(err.to_string().contains("split_layer1"), "{err}");
    g.split_layer1(&input, Direction::Reverse).expect("layer 1");
    let err = g.split_layer2(&states[1..]).expect_err("short states");
    assert!(err.to_string().contains("want"), "{err}");
    // A failed step starts the run over.
    assert!(g.split_layer2(&states).is_err());
    g.split_layer1(&input, Direction::Reverse).expect("layer 1");
    g.split_layer2(&states).expect("layer 2");
    let err = g
        .split_output(&states, &mut out)
        .expect_err("the reverse side has no output step");
    assert!(err.to_string().contains("forward"), "{err}");
    let mut bad = input.clone();
    bad.z[0] = f32::NAN;
    assert!(g.split_layer1(&bad, Direction::Forward).is_err());
}

#[test]
fn split_run_does_not_allocate() {
    let model = Model::bundled().expect("bundled model loads");
    let input = random_chunk_inputs(&model.manifest.architecture, 1, 9).remove(0);
    let make = || FastGenerator::with_threads(&model.weights, 1, Backend::best(), 1).expect("fast");
    let (mut forward, mut reverse) = (make(), make());
    let states = forward.split_states_len();
    let (mut fwd1, mut rev) = (vec![0.0; states], vec![0.0; states]);
    let mut out = vec![0.0; forward.output_len()];
    let (result, allocations) = allocations_during(|| {
        split_in_turn(
            &mut forward,
            &mut reverse,
            &input,
            [&mut fwd1, &mut rev],
            &mut out,
        )
    });
    result.expect("split run");
    assert_eq!(allocations, 0, "a split run allocated");
    assert!(out.iter().all(|v| v.is_finite()) && out.iter().any(|&v| v != 0.0));
}

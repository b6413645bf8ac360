//! The fast generator allocates everything at construction: `generate_into` allocates nothing.

use gesture_model::fast::simd::Backend;
use gesture_model::noise::random_chunk_inputs;
use gesture_model::{FastGenerator, Model};
use test_support::alloc::{allocations_during, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn generate_into_does_not_allocate() {
    let model = Model::bundled().expect("bundled model loads");
    let a = model.manifest.architecture;
    let inputs = random_chunk_inputs(&a, 5, 0);
    // A batch of 2 runs the 5 chunks in three slices, the last one partial.
    // One thread: starting scoped threads allocates (their stacks), nothing else does.
    let mut fast =
        FastGenerator::with_threads(&model.weights, 2, Backend::best(), 1).expect("fast generator");
    let mut out = vec![0.0; inputs.len() * fast.output_len()];
    let (result, allocations) = allocations_during(|| fast.generate_into(&inputs, &mut out));
    result.expect("valid inputs");
    assert_eq!(allocations, 0, "generate_into allocated");
    assert!(out.iter().all(|v| v.is_finite()) && out.iter().any(|&v| v != 0.0));
}

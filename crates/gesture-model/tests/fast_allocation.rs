//! The fast generator allocates everything at construction: `generate_into` allocates nothing.
#![allow(unsafe_code)] // A counting global allocator needs `unsafe impl GlobalAlloc`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use gesture_model::fast::simd::Backend;
use gesture_model::noise::random_chunk_inputs;
use gesture_model::{FastGenerator, Model};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call to the system allocator unchanged; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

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
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let result = fast.generate_into(&inputs, &mut out);
    COUNTING.store(false, Ordering::SeqCst);
    result.expect("valid inputs");
    assert_eq!(
        ALLOCATIONS.load(Ordering::SeqCst),
        0,
        "generate_into allocated"
    );
    assert!(out.iter().all(|v| v.is_finite()) && out.iter().any(|&v| v != 0.0));
}

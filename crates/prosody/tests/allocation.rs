//! The streaming extractor does not allocate after construction.
#![allow(unsafe_code)] // A counting global allocator needs `unsafe impl GlobalAlloc`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use prosody::{ProsodyConfig, StreamingModelExtractor};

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
fn push_and_finish_do_not_allocate() {
    for rate_hz in [16_000, 44_100, 48_000] {
        let mut extractor =
            StreamingModelExtractor::new(rate_hz, &ProsodyConfig::default()).expect("valid rate");
        let signal: Vec<f32> = (0..3 * rate_hz as usize)
            .map(|i| 0.3 * (i as f32 * 2.0 * std::f32::consts::PI * 180.0 / rate_hz as f32).sin())
            .collect();
        let mut frames = 0usize;
        ALLOCATIONS.store(0, Ordering::SeqCst);
        COUNTING.store(true, Ordering::SeqCst);
        for block in signal.chunks(128) {
            extractor.push(block, &mut |_| frames += 1).expect("finite");
        }
        extractor.finish(&mut |_| frames += 1);
        COUNTING.store(false, Ordering::SeqCst);
        assert_eq!(frames, 60, "3 s give 60 model frames");
        assert_eq!(
            ALLOCATIONS.load(Ordering::SeqCst),
            0,
            "allocations at {rate_hz} Hz"
        );
    }
}

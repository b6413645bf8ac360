//! A global allocator that counts allocations while asked to, for tests that prove a hot path
//! allocates nothing after construction. A test binary installs it with
//! `#[global_allocator] static GLOBAL: CountingAllocator = CountingAllocator;` and measures
//! with [`allocations_during`]. Only the calling thread's allocations count: the test harness's
//! own thread keeps book on the running test (and allocates for it) while that test starts, so
//! a process-wide count would be a race. Threads that the measured code spawns are not counted;
//! measure such code with one thread.
#![allow(unsafe_code)] // A global allocator is an `unsafe impl GlobalAlloc`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

thread_local! {
    // `const` initialisers without destructors: reading them never allocates, so the
    // allocator itself may use them.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count_if_asked() {
    if COUNTING.with(Cell::get) {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
    }
}

/// The system allocator, counting the `alloc` and `realloc` calls that a thread makes while it
/// runs [`allocations_during`].
pub struct CountingAllocator;

// SAFETY: forwards every call to the system allocator unchanged; it only counts.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_if_asked();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_if_asked();
        System.realloc(ptr, layout, new_size)
    }
}

/// Runs `f` and returns its result with the number of allocations this thread made meanwhile,
/// as counted by a [`CountingAllocator`] installed as the global allocator.
pub fn allocations_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    ALLOCATIONS.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    let out = f();
    COUNTING.with(|c| c.set(false));
    (out, ALLOCATIONS.with(Cell::get))
}

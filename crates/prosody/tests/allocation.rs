//! The streaming extractor does not allocate after construction.

use prosody::{ProsodyConfig, StreamingModelExtractor};
use test_support::alloc::{allocations_during, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn push_and_finish_do_not_allocate() {
    for rate_hz in [16_000, 44_100, 48_000] {
        let mut extractor =
            StreamingModelExtractor::new(rate_hz, &ProsodyConfig::default()).expect("valid rate");
        let signal: Vec<f32> = (0..3 * rate_hz as usize)
            .map(|i| 0.3 * (i as f32 * 2.0 * std::f32::consts::PI * 180.0 / rate_hz as f32).sin())
            .collect();
        let mut frames = 0usize;
        let ((), allocations) = allocations_during(|| {
            for block in signal.chunks(128) {
                extractor.push(block, &mut |_| frames += 1).expect("finite");
            }
            extractor.finish(&mut |_| frames += 1);
        });
        assert_eq!(frames, 60, "3 s give 60 model frames");
        assert_eq!(allocations, 0, "allocations at {rate_hz} Hz");
    }
}

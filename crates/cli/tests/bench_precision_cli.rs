//! `gesticulate bench precision`: a short run reports the fast path's, the one-ulp baseline's
//! and the chunk-by-chunk differences as finite, small numbers, and bad counts are refused.

mod support;

use support::gesticulate;

#[test]
fn precision_bench_reports_both_differences() {
    let out = gesticulate(&[
        "bench",
        "precision",
        "--sequences",
        "1",
        "--chunks",
        "3",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("one JSON object on stdout");
    let fast = report["fast_max"].as_f64().expect("fast_max");
    let ulp = report["reference_one_ulp_max"]
        .as_f64()
        .expect("reference_one_ulp_max");
    // Three chunks of two correct f32 implementations: a few ulps of unit-scale values apart,
    // and not identical (the summation orders differ).
    assert!(
        fast > 0.0 && fast < 1e-4,
        "fast path {fast} from the reference"
    );
    assert!((0.0..1e-4).contains(&ulp), "one-ulp baseline {ulp}");
    // Chunk by chunk on the same seeds the fast path stays near single chunks' bound.
    let per_chunk = report["fast_chunk_by_chunk_max"]
        .as_f64()
        .expect("fast_chunk_by_chunk_max");
    assert!(
        (0.0..=5e-5).contains(&per_chunk),
        "chunk by chunk {per_chunk}"
    );
    assert_eq!(report["sequences"].as_array().map(Vec::len), Some(1));
}

#[test]
fn precision_bench_refuses_zero_sequences() {
    let out = gesticulate(&["bench", "precision", "--sequences", "0"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--sequences"), "{stderr}");
}

//! `gesticulate bench live` end to end: the live path streams real speech and its shown
//! frames stay near the file path's motion and about as smooth.

mod support;
use support::{gesticulate, speech};

/// The live path's goals: shown frames within this many degrees RMS of the file path's, and
/// at most this much jerkier.
const RMS_DEG_BOUND: f64 = 1.5;
const JERK_RATIO_BOUND: f64 = 1.15;

#[test]
fn bench_live_streams_speech_and_reports_its_figures() {
    let Some(wav) = speech("jfk_ask_not_16k.wav") else {
        return;
    };
    let wav = wav.to_str().expect("utf-8");
    // A fixed H makes the shown frames independent of the machine's speed.
    let result = gesticulate(&[
        "bench",
        "live",
        wav,
        "--cpu",
        "--every-frames",
        "1",
        "--json",
    ]);
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "bench live failed: {stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&result.stdout).expect("one JSON object");
    assert_eq!(report["hop_frames"], 1);
    assert!(
        report["onsets"].as_u64().is_some_and(|n| n >= 1),
        "{report}"
    );
    for key in ["onset_latency_p50_s", "onset_latency_p90_s"] {
        // At least the prosody look-ahead and the smoother's delay; never negative.
        let v = report[key].as_f64().expect(key);
        assert!(v > 0.2, "{key} = {v}");
    }
    let rms = report["rms_deg_vs_file"].as_f64().expect("rms");
    assert!(
        rms > 0.0 && rms <= RMS_DEG_BOUND,
        "shown frames {rms} degrees from the file path"
    );
    let jerk = report["jerk_ratio"].as_f64().expect("jerk");
    assert!(
        jerk > 0.5 && jerk <= JERK_RATIO_BOUND,
        "live motion {jerk}x as jerky as the file path's"
    );

    let bad = gesticulate(&["bench", "live", "no-such-file.wav", "--cpu"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no-such-file.wav"));
}

//! Pitch tracking on signals whose F0 is known exactly.

use prosody::{extract_pitch_frames, hz_to_semitone, PitchFrame, ProsodyConfig};

const RATE_HZ: u32 = 16_000;
/// Tracking tolerance on pure tones and glides, in semitones.
const TONE_TOLERANCE_ST: f32 = 0.1;

fn synth(seconds: f64, rate_hz: u32, sample: impl Fn(f64) -> f64) -> Vec<f32> {
    let n = (seconds * f64::from(rate_hz)) as usize;
    (0..n)
        .map(|i| sample(i as f64 / f64::from(rate_hz)) as f32)
        .collect()
}

fn frames(samples: &[f32], rate_hz: u32) -> Vec<PitchFrame> {
    extract_pitch_frames(samples, rate_hz, &ProsodyConfig::default()).expect("extraction runs")
}

/// Frames at least 30 ms away from either end (their windows hold only signal).
fn interior(frames: &[PitchFrame]) -> &[PitchFrame] {
    &frames[3..frames.len() - 3]
}

#[test]
fn pure_tones_from_70_to_500_hz_are_tracked_within_a_tenth_of_a_semitone() {
    for f0 in [70.0, 85.0, 100.0, 150.0, 220.0, 330.0, 440.0, 500.0] {
        for rate_hz in [RATE_HZ, 44_100] {
            let tone = synth(0.5, rate_hz, |t| {
                0.5 * (2.0 * std::f64::consts::PI * f0 * t).sin()
            });
            let frames = frames(&tone, rate_hz);
            let want = hz_to_semitone(f0 as f32);
            for frame in interior(&frames) {
                let got = frame.f0_semitone().unwrap_or_else(|| {
                    panic!("{f0} Hz at {rate_hz} Hz: frame {} unvoiced", frame.index)
                });
                assert!(
                    (got - want).abs() < TONE_TOLERANCE_ST,
                    "{f0} Hz at {rate_hz} Hz, frame {}: {got:.3} st, want {want:.3}",
                    frame.index
                );
            }
        }
    }
}

#[test]
fn glides_are_tracked_within_a_tenth_of_a_semitone() {
    // Exponential glides up and down between 70 and 500 Hz over 3 s (11 semitones a second).
    let (lo, hi, seconds) = (70.0f64, 500.0f64, 3.0f64);
    for rising in [true, false] {
        let f_at = move |t: f64| {
            let x = if rising {
                t / seconds
            } else {
                1.0 - t / seconds
            };
            lo * (hi / lo).powf(x)
        };
        // Phase is the integral of the instantaneous frequency.
        let k = (hi / lo).ln() / seconds;
        let phase = move |t: f64| {
            let p = lo / k * ((k * t).exp() - 1.0);
            if rising {
                p
            } else {
                let total = lo / k * ((k * seconds).exp() - 1.0);
                total - lo / k * ((k * (seconds - t)).exp() - 1.0)
            }
        };
        let signal = synth(seconds, RATE_HZ, |t| {
            0.5 * (2.0 * std::f64::consts::PI * phase(t)).sin()
        });
        let frames = frames(&signal, RATE_HZ);
        let mut worst = 0.0f32;
        for frame in interior(&frames) {
            let want = hz_to_semitone(f_at(frame.time_s()) as f32);
            let got = frame
                .f0_semitone()
                .unwrap_or_else(|| panic!("glide frame {} unvoiced", frame.index));
            worst = worst.max((got - want).abs());
        }
        assert!(
            worst < TONE_TOLERANCE_ST,
            "rising={rising}: worst error {worst:.3} st"
        );
    }
}

#[test]
fn silence_is_unvoiced() {
    let silence = vec![0.0f32; RATE_HZ as usize];
    let frames = frames(&silence, RATE_HZ);
    assert_eq!(frames.len(), 100);
    assert!(frames.iter().all(|f| f.f0_hz.is_none()));
    assert!(frames.iter().all(|f| f.power_db <= -99.0));
}

#[test]
fn white_noise_is_unvoiced() {
    // A fixed linear congruential generator keeps the test deterministic.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let noise: Vec<f32> = (0..2 * RATE_HZ as usize)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.6
        })
        .collect();
    let frames = frames(&noise, RATE_HZ);
    let voiced = frames.iter().filter(|f| f.f0_hz.is_some()).count();
    assert_eq!(
        voiced,
        0,
        "{voiced} of {} noise frames voiced",
        frames.len()
    );
}

#[test]
fn missing_fundamental_gives_the_fundamental() {
    // Harmonics 2..=6 of 120 Hz, no energy at 120 Hz itself.
    let f0 = 120.0;
    let signal = synth(0.6, RATE_HZ, |t| {
        (2..=6)
            .map(|h| 0.12 * (2.0 * std::f64::consts::PI * f0 * h as f64 * t + h as f64).sin())
            .sum()
    });
    let frames = frames(&signal, RATE_HZ);
    let want = hz_to_semitone(f0 as f32);
    for frame in interior(&frames) {
        let got = frame.f0_semitone().expect("harmonic frames are voiced");
        assert!(
            (got - want).abs() < 0.5,
            "frame {}: {got:.2} st, want {want:.2} (octave error?)",
            frame.index
        );
    }
}

#[test]
fn power_of_a_sine_is_its_mean_square() {
    // A sine of amplitude 0.5 has mean square 0.125: -9.03 dB.
    let tone = synth(0.5, RATE_HZ, |t| {
        0.5 * (2.0 * std::f64::consts::PI * 200.0 * t).sin()
    });
    for frame in interior(&frames(&tone, RATE_HZ)) {
        assert!(
            (frame.power_db - (-9.031)).abs() < 0.1,
            "power {}",
            frame.power_db
        );
    }
}

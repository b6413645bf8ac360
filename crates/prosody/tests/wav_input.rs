//! WAV decoding: every supported format decodes, every kind of bad input is a typed error.

use std::io::Cursor;

use prosody::wav::{read_mono_from, WavDecoder};
use prosody::{ProsodyError, WavError};

const LIMIT_S: f64 = 3600.0;

fn wav_bytes(spec: hound::WavSpec, frames: usize, value: impl Fn(usize, u16) -> f64) -> Vec<u8> {
    let mut cursor = Cursor::new(Vec::new());
    {
        let mut writer = hound::WavWriter::new(&mut cursor, spec).expect("spec is writable");
        for i in 0..frames {
            for c in 0..spec.channels {
                let v = value(i, c);
                match (spec.sample_format, spec.bits_per_sample) {
                    (hound::SampleFormat::Float, _) => writer.write_sample(v as f32),
                    (_, 8) => writer.write_sample((v * 127.0) as i8),
                    (_, 16) => writer.write_sample((v * 32_767.0) as i16),
                    (_, bits) => {
                        writer.write_sample((v * ((1i64 << (bits - 1)) - 1) as f64) as i32)
                    }
                }
                .expect("sample writes");
            }
        }
        writer.finalize().expect("finalizes");
    }
    cursor.into_inner()
}

fn spec(channels: u16, rate: u32, bits: u16, float: bool) -> hound::WavSpec {
    hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format: if float {
            hound::SampleFormat::Float
        } else {
            hound::SampleFormat::Int
        },
    }
}

#[test]
fn every_sample_format_decodes_to_the_same_signal() {
    let signal = |i: usize, _c: u16| 0.5 * (i as f64 * 0.05).sin();
    for (bits, float, tolerance) in [
        (8, false, 2e-2),
        (16, false, 1e-4),
        (24, false, 1e-6),
        (32, false, 1e-6),
        (32, true, 1e-7),
    ] {
        let bytes = wav_bytes(spec(1, 16_000, bits, float), 4000, signal);
        let audio = read_mono_from(Cursor::new(bytes), LIMIT_S).expect("decodes");
        assert_eq!(audio.samples.len(), 4000);
        assert_eq!(audio.sample_rate_hz, 16_000);
        let max_err = audio
            .samples
            .iter()
            .enumerate()
            .map(|(i, &x)| (f64::from(x) - signal(i, 0)).abs())
            .fold(0.0, f64::max);
        assert!(
            max_err < tolerance,
            "{bits}-bit float={float}: error {max_err}"
        );
    }
}

#[test]
fn channels_are_averaged_to_mono() {
    let bytes = wav_bytes(spec(3, 48_000, 16, false), 100, |_, c| {
        [0.3, -0.1, 0.1][c as usize]
    });
    let audio = read_mono_from(Cursor::new(bytes), LIMIT_S).expect("decodes");
    assert_eq!(audio.samples.len(), 100);
    assert!(audio.samples.iter().all(|&x| (x - 0.1).abs() < 1e-3));
}

#[test]
fn every_rate_from_8_to_192_khz_is_accepted() {
    for rate in [
        8_000, 11_025, 16_000, 22_050, 32_000, 44_100, 48_000, 88_200, 96_000, 192_000,
    ] {
        let bytes = wav_bytes(spec(2, rate, 16, false), rate as usize / 10, |i, _| {
            (i as f64 * 0.01).sin() * 0.2
        });
        let audio = read_mono_from(Cursor::new(bytes), LIMIT_S).expect("decodes");
        let frames =
            prosody::extract_model_frames(&audio.samples, rate, &prosody::ProsodyConfig::default())
                .expect("extracts");
        assert_eq!(frames.len(), 2, "0.1 s at {rate} Hz gives two model frames");
    }
}

#[test]
fn absurd_sample_rates_are_rejected_by_name() {
    for rate in [1, 4_000, 7_999, 192_001, 1_000_000] {
        let bytes = wav_bytes(spec(1, rate, 16, false), 10, |_, _| 0.0);
        match read_mono_from(Cursor::new(bytes), LIMIT_S) {
            Err(WavError::Audio(ProsodyError::UnsupportedSampleRate { sample_rate_hz })) => {
                assert_eq!(sample_rate_hz, rate)
            }
            other => panic!("rate {rate}: {other:?}"),
        }
    }
}

#[test]
fn bad_bytes_are_typed_errors() {
    let good = wav_bytes(spec(1, 16_000, 16, false), 1000, |i, _| {
        (i as f64).sin() * 0.1
    });
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty file", Vec::new()),
        (
            "text",
            b"this is not a wav file at all, just some text".to_vec(),
        ),
        ("header only", good[..20].to_vec()),
        (
            "mp3-like",
            [b"ID3\x03\x00".as_slice(), &[0u8; 200]].concat(),
        ),
    ];
    for (what, bytes) in cases {
        let err = read_mono_from(Cursor::new(bytes), LIMIT_S).expect_err(what);
        assert!(matches!(err, WavError::NotWav(_)), "{what}: {err:?}");
        assert!(
            err.to_string().starts_with("not a readable WAV file"),
            "{what}: {err}"
        );
    }
}

#[test]
fn truncated_data_is_reported_with_counts() {
    let good = wav_bytes(spec(1, 16_000, 16, false), 1000, |i, _| {
        (i as f64).sin() * 0.1
    });
    let cut = good[..good.len() - 501].to_vec();
    match read_mono_from(Cursor::new(cut), LIMIT_S) {
        Err(WavError::Truncated { declared, read }) => {
            assert_eq!(declared, 1000);
            assert!(read < 1000 && read > 700, "read {read}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn zero_length_audio_is_empty() {
    let bytes = wav_bytes(spec(1, 16_000, 16, false), 0, |_, _| 0.0);
    assert!(matches!(
        read_mono_from(Cursor::new(bytes), LIMIT_S),
        Err(WavError::Empty)
    ));
    assert!(matches!(
        prosody::extract_pitch_frames(&[], 16_000, &prosody::ProsodyConfig::default()),
        Err(ProsodyError::Empty)
    ));
}

#[test]
fn non_finite_float_samples_are_rejected_with_their_index() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let bytes = wav_bytes(spec(1, 16_000, 32, true), 100, |i, _| {
            if i >= 37 {
                bad
            } else {
                0.0
            }
        });
        match read_mono_from(Cursor::new(bytes), LIMIT_S) {
            Err(WavError::Audio(ProsodyError::NonFiniteSample { index, .. })) => {
                assert_eq!(index, 37)
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
}

#[test]
fn too_long_files_are_refused_before_decoding() {
    let bytes = wav_bytes(spec(1, 16_000, 16, false), 16_000, |_, _| 0.0);
    let err = read_mono_from(Cursor::new(bytes), 0.5).expect_err("1 s > 0.5 s");
    assert!(matches!(err, WavError::TooLong { .. }), "{err:?}");
}

#[test]
fn decoder_reports_the_header() {
    let bytes = wav_bytes(spec(2, 44_100, 24, false), 441, |_, _| 0.0);
    let info = WavDecoder::new(Cursor::new(bytes)).expect("decodes").info();
    assert_eq!(
        (
            info.sample_rate_hz,
            info.channels,
            info.bits_per_sample,
            info.is_float,
            info.frames
        ),
        (44_100, 2, 24, false, 441)
    );
}

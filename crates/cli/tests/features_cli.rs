//! `gesticulate features` end to end: CSV layout, rates, stdout, and errors on bad input.

use std::process::Command;

mod support;
use support::{gesticulate, speech, temp_dir};

#[test]
fn ten_ms_rows_with_empty_f0_when_unvoiced() {
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let out = gesticulate(&["features", wav.to_str().expect("utf-8 path"), "--out", "-"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8 CSV");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("time_s,power_db,f0_hz,f0_semitone,voiced")
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // 3.1 s of audio: ceil(3.1 s / 10 ms) rows.
    assert!((309..=311).contains(&rows.len()), "{} rows", rows.len());
    let mut voiced = 0;
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row.len(), 5);
        let t: f64 = row[0].parse().expect("time");
        assert!((t - i as f64 * 0.01).abs() < 1e-6);
        let _: f32 = row[1].parse().expect("power");
        match row[4] {
            "1" => {
                voiced += 1;
                let hz: f32 = row[2].parse().expect("f0_hz");
                let st: f32 = row[3].parse().expect("f0_semitone");
                assert!((prosody::hz_to_semitone(hz) - st).abs() < 1e-3);
                assert!((60.0..=600.0).contains(&hz));
            }
            "0" => assert!(row[2].is_empty() && row[3].is_empty()),
            other => panic!("voiced column {other}"),
        }
    }
    assert!(
        voiced > 50 && voiced < rows.len() - 20,
        "{voiced} voiced rows"
    );
}

#[test]
fn model_rate_rows_go_to_a_file() {
    let Some(wav) = speech("arctic_a0007.wav") else {
        return;
    };
    let dir = temp_dir("cli", "model");
    let csv = dir.join("features.csv");
    let out = gesticulate(&[
        "features",
        wav.to_str().expect("utf-8 path"),
        "--rate",
        "20",
        "--out",
        csv.to_str().expect("utf-8 path"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).expect("CSV written");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("time_s,power_db,f0_semitone,voiced_fraction")
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 80, "4.0 s at 20 fps");
    for (k, row) in rows.iter().enumerate() {
        let cols: Vec<f64> = row.split(',').map(|c| c.parse().expect("number")).collect();
        assert_eq!(cols.len(), 4);
        assert!((cols[0] - k as f64 * 0.05).abs() < 1e-6);
        assert!((0.0..=1.0).contains(&cols[3]));
    }
}

#[test]
fn bad_input_fails_with_a_message_and_leaves_no_output() {
    let dir = temp_dir("cli", "bad");
    let not_wav = dir.join("notes.wav");
    std::fs::write(&not_wav, "definitely not audio").expect("write");
    let csv = dir.join("out.csv");
    for (input, expect) in [
        (not_wav.clone(), "not a readable WAV file"),
        (dir.join("missing.wav"), "cannot read"),
    ] {
        let out = gesticulate(&[
            "features",
            input.to_str().expect("utf-8 path"),
            "--out",
            csv.to_str().expect("utf-8 path"),
        ]);
        assert!(!out.status.success());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(expect), "stderr: {stderr}");
        assert!(!stderr.contains("panicked"), "stderr: {stderr}");
        assert!(!csv.exists(), "no partial output");
    }
}

#[test]
fn every_subcommand_has_help() {
    for args in [
        vec!["--help"],
        vec!["features", "--help"],
        vec!["bench", "--help"],
    ] {
        let out = gesticulate(&args);
        assert!(out.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{args:?}"
        );
    }
}

#[cfg(unix)]
#[test]
fn writing_to_a_named_pipe_streams_into_it_and_leaves_it_in_place() {
    // Renaming a finished file onto the target would replace a pipe or a device such as
    // /dev/null with a regular file; special files must be written in place.
    use std::os::unix::fs::FileTypeExt;
    let Some(wav) = speech("arctic_a0009.wav") else {
        return;
    };
    let dir = temp_dir("cli", "fifo");
    let fifo = dir.join("features.pipe");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipping: mkfifo is not available");
        return;
    }
    let reader_path = fifo.clone();
    let reader =
        std::thread::spawn(move || std::fs::read_to_string(reader_path).expect("read pipe"));
    let out = gesticulate(&[
        "features",
        wav.to_str().expect("utf-8 path"),
        "--out",
        fifo.to_str().expect("utf-8 path"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Checked before joining: a replaced pipe would leave the reader blocked for ever.
    let kind = std::fs::metadata(&fifo)
        .expect("pipe still exists")
        .file_type();
    assert!(kind.is_fifo(), "the pipe was replaced by a regular file");
    let text = reader.join().expect("reader thread");
    assert!(text.starts_with("time_s,power_db,f0_hz,f0_semitone,voiced\n"));
}

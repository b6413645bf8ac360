//! `gesticulate bench features`: x-real-time of our extractor (native and wasm) against Praat.
//!
//! All three run in the same invocation on the same file: ours natively in this process, ours
//! compiled to wasm under Node.js (the code path the browser runs), and Praat's pitch +
//! intensity through parselmouth in the trainer's Python environment.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use prosody::{ProsodyConfig, StreamingModelExtractor};

/// Benchmark prosody extraction against Praat (parselmouth), natively and in wasm.
///
/// Run from the repository root, so the trainer's Python environment (`trainer/.venv`) and the
/// wasm build can be found. Each figure is the median of `--repeats` runs.
#[derive(Debug, Args)]
pub struct BenchFeaturesArgs {
    /// WAV file to analyse (e.g. a 50 s speech clip).
    pub input: PathBuf,
    /// Runs of each extractor; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// Python with parselmouth installed [default: trainer/.venv/bin/python].
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Skip the wasm measurement (it builds the `bench-wasm` crate and needs Node.js).
    #[arg(long)]
    pub no_wasm: bool,
}

pub fn run(args: &BenchFeaturesArgs) -> Result<()> {
    if args.repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let audio = prosody::wav::read_mono(&args.input, 4.0 * 3600.0)
        .with_context(|| format!("reading {}", args.input.display()))?;
    let duration_s = audio.duration_s();
    println!(
        "prosody extraction on {} ({duration_s:.1} s at {} Hz), median of {} runs",
        args.input.display(),
        audio.sample_rate_hz,
        args.repeats
    );

    let native_s = median(
        (0..args.repeats)
            .map(|_| time_native(&audio.samples, audio.sample_rate_hz))
            .collect::<Result<Vec<_>>>()?,
    );
    report("ours, native", native_s, duration_s);

    if args.no_wasm {
        println!("  {:<24} skipped (--no-wasm)", "ours, wasm (Node.js)");
    } else {
        match time_wasm(&args.input, args.repeats) {
            Ok(s) => report("ours, wasm (Node.js)", s, duration_s),
            Err(e) => println!("  {:<24} skipped: {e:#}", "ours, wasm (Node.js)"),
        }
    }

    let python = args
        .python
        .clone()
        .unwrap_or_else(|| PathBuf::from("trainer/.venv/bin/python"));
    match time_praat(&python, &args.input, args.repeats) {
        Ok(praat_s) => {
            report("Praat (parselmouth)", praat_s, duration_s);
            println!("  native speed-up over Praat: {:.1}x", praat_s / native_s);
        }
        Err(e) => println!("  {:<24} skipped: {e:#}", "Praat (parselmouth)"),
    }
    Ok(())
}

fn report(name: &str, seconds: f64, duration_s: f64) {
    println!(
        "  {name:<24} {:>9.2} ms {:>9.0}x real time",
        seconds * 1e3,
        duration_s / seconds
    );
}

fn time_native(samples: &[f32], sample_rate_hz: u32) -> Result<f64> {
    let start = Instant::now();
    let mut extractor = StreamingModelExtractor::new(sample_rate_hz, &ProsodyConfig::default())?;
    let mut frames = 0usize;
    extractor.push(samples, &mut |_| frames += 1)?;
    extractor.finish(&mut |_| frames += 1);
    let elapsed = start.elapsed().as_secs_f64();
    std::hint::black_box(frames);
    Ok(elapsed)
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

/// Runs a helper that prints one JSON line with `times_s`, and returns their median.
fn median_from_json(mut command: Command, what: &str) -> Result<f64> {
    let output = command
        .output()
        .with_context(|| format!("cannot start {what}"))?;
    if !output.status.success() {
        bail!(
            "{what} failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        );
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    let line = stdout.lines().last().unwrap_or_default();
    let times = line
        .split("\"times_s\":")
        .nth(1)
        .and_then(|rest| rest.split(']').next())
        .map(|list| list.trim_start_matches([' ', '[']).to_string())
        .with_context(|| format!("{what} printed no times: {line}"))?;
    let values = times
        .split(',')
        .map(|v| v.trim().parse::<f64>())
        .collect::<std::result::Result<Vec<_>, _>>()
        .with_context(|| format!("{what} printed unreadable times: {line}"))?;
    if values.is_empty() {
        bail!("{what} printed no times");
    }
    Ok(median(values))
}

fn time_praat(python: &Path, input: &Path, repeats: usize) -> Result<f64> {
    if !python.exists() {
        bail!(
            "{} not found (set up the trainer venv or pass --python)",
            python.display()
        );
    }
    let mut command = Command::new(python);
    command
        .args(["-m", "gesticulate_trainer.bench_praat"])
        .arg(input)
        .args(["--repeats", &repeats.to_string()])
        .env("PYTHONPATH", "trainer");
    median_from_json(command, "parselmouth")
}

fn time_wasm(input: &Path, repeats: usize) -> Result<f64> {
    let crate_dir = Path::new("crates/bench-wasm");
    if !crate_dir.is_dir() {
        bail!("run from the repository root (crates/bench-wasm not found)");
    }
    let status = Command::new("cargo")
        .args([
            "build",
            "--quiet",
            "--release",
            "--target",
            "wasm32-unknown-unknown",
            "-p",
            "bench-wasm",
        ])
        .status()
        .context("cannot run cargo to build the wasm module")?;
    if !status.success() {
        bail!("building bench-wasm for wasm32-unknown-unknown failed");
    }
    let pkg = Path::new("target/bench-wasm-pkg");
    let status = Command::new("wasm-bindgen")
        .args(["--target", "nodejs", "--out-dir"])
        .arg(pkg)
        .arg("target/wasm32-unknown-unknown/release/bench_wasm.wasm")
        .status()
        .context("cannot run wasm-bindgen (install wasm-bindgen-cli)")?;
    if !status.success() {
        bail!("wasm-bindgen failed");
    }
    let mut command = Command::new("node");
    command
        .arg("web/bench/prosody_bench.mjs")
        .arg(pkg)
        .arg(input)
        .arg(repeats.to_string());
    median_from_json(command, "node")
}

//! `gesticulate bench generator`: the generators (WGSL on the GPU, the fast CPU path, the CPU
//! reference) against PyTorch.
//!
//! All in one run on the same machine and the same weights: per-chunk latency at batch 1,
//! throughput at batch `--batch` (default 16), the fast CPU generator (a batch split over two
//! threads where the machine has them) and the CPU reference (one thread), and PyTorch on CPU
//! through the trainer's Python environment (its default thread count); the threads of each
//! are printed; then a whole `--file-s` second file as
//! `gesticulate synth` does it (on the GPU one chained sequence, `GpuGenerator::run_sequence`;
//! also one submission per chunk, for comparison).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use gesture_gpu::layout::WeightFormat;
use gesture_gpu::{
    GpuGenerator, DISPATCHES_PER_BATCH, SEQUENCE_DISPATCHES_PER_CHUNK,
    SEQUENCE_DISPATCHES_PER_SEGMENT, SEQUENCE_SEGMENT_CHUNKS,
};
use gesture_model::noise::random_chunk_inputs;
use gesture_model::synth::{chunk_count, synthesize, Smoothing};
use gesture_model::{ChunkGenerator, ChunkInput, CpuGenerator, FastGenerator, Model, ModelError};
use gpu_device::{headless_device, DeviceOptions};
use serde_json::{json, Map, Value};

/// Benchmark the generator: WGSL on the adapter found, the fast CPU path, the CPU reference,
/// PyTorch CPU.
///
/// Run from the repository root, so the trainer's Python environment and the bundled model's
/// manifest (`crates/gesture-model/assets/default.json`) are found.
#[derive(Debug, Args)]
pub struct BenchGeneratorArgs {
    /// Model manifest [default: the bundled model].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Batch size of the throughput figures.
    #[arg(long, default_value_t = 16)]
    pub batch: usize,
    /// Timed repetitions of each measurement (the median is printed; for B=1 also the 10th
    /// and 90th percentiles).
    #[arg(long, default_value_t = 30)]
    pub repeats: usize,
    /// Length of the whole-file measurement, in seconds of audio.
    #[arg(long, default_value_t = 60.0)]
    pub file_s: f64,
    /// Python with torch and the trainer installed [default: trainer/.venv/bin/python].
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Skip the PyTorch baseline.
    #[arg(long)]
    pub no_torch: bool,
    /// Skip the WGSL generator (no GPU adapter is opened).
    #[arg(long)]
    pub no_gpu: bool,
    /// Also time each GPU kernel alone (B=1 and B=--batch): 21 dispatches of it back to back
    /// in one pass minus one, so the submission around it cancels out.
    #[arg(long)]
    pub stages: bool,
    /// Instead of benchmarking, run GPU kernel N (1-8, in the order `--stages` prints them)
    /// back to back at B=1 for --profile-s seconds and print its mean time: a steady load for
    /// a sampling profiler (`perf record -p PID`; see DEVELOPERS.md).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(1..=8))]
    pub profile_stage: Option<u8>,
    /// Seconds of --profile-stage.
    #[arg(long, default_value_t = 10.0)]
    pub profile_s: f64,
    /// Print the figures as one JSON object on standard output (the table goes to standard
    /// error).
    #[arg(long)]
    pub json: bool,
}

/// Timed repetitions of each whole-file measurement (the median is printed).
const FILE_REPEATS: usize = 3;

const BUNDLED_MANIFEST: &str = "crates/gesture-model/assets/default.json";

/// Seconds each latency and throughput measurement first runs untimed. On lavapipe the first
/// ~50 runs of a generator after start-up take ~1.5x longer (4 against 6-7 ms a chunk, then a
/// steady 4.0-4.1 ms); one warm-up call left the median in between.
const WARM_UP_S: f64 = 1.0;

/// Runs `f` for [`WARM_UP_S`] seconds (at least twice), untimed.
fn warm_up(mut f: impl FnMut() -> Result<()>) -> Result<()> {
    let start = Instant::now();
    let mut runs = 0;
    while runs < 2 || start.elapsed().as_secs_f64() < WARM_UP_S {
        f()?;
        runs += 1;
    }
    Ok(())
}

/// The 10th, 50th and 90th percentiles of repeated timings, in seconds.
#[derive(Clone, Copy)]
struct Spread {
    p10: f64,
    median: f64,
    p90: f64,
}

fn timed_s(repeats: usize, mut f: impl FnMut() -> Result<()>) -> Result<Spread> {
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let start = Instant::now();
        f()?;
        times.push(start.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    Ok(Spread {
        p10: at(0.1),
        median: at(0.5),
        p90: at(0.9),
    })
}

fn median_s(repeats: usize, f: impl FnMut() -> Result<()>) -> Result<f64> {
    Ok(timed_s(repeats, f)?.median)
}

/// Prints a line of the human-readable report: on standard output, or on standard error when
/// standard output carries the JSON object.
macro_rules! say {
    ($json:expr, $($arg:tt)*) => {
        if $json { eprintln!($($arg)*) } else { println!($($arg)*) }
    };
}

fn row(
    json: bool,
    name: &str,
    latency_s: Option<f64>,
    batch_s: Option<f64>,
    batch: usize,
    note: &str,
) {
    let ms = |v: Option<f64>| v.map_or("-".into(), |s| format!("{:9.2}", s * 1e3));
    let per_s = batch_s.map_or("-".into(), |s| format!("{:9.1}", batch as f64 / s));
    say!(
        json,
        "{name:<26} {:>12} {:>14} {note}",
        ms(latency_s),
        per_s
    );
}

/// Records a generator's B=1 milliseconds and B=--batch chunks per second under `key`.
fn record(figures: &mut Map<String, Value>, key: &str, latency_s: f64, batch_s: f64, batch: usize) {
    figures.insert(format!("{key}_b1_ms"), json!(latency_s * 1e3));
    figures.insert(
        format!("{key}_b{batch}_chunks_per_s"),
        json!(batch as f64 / batch_s),
    );
}

pub fn run(args: &BenchGeneratorArgs) -> Result<()> {
    if args.batch == 0 {
        bail!("--batch must be at least 1");
    }
    let model = super::synth::load_model(args.model.as_deref())?;
    let manifest_path = args
        .model
        .clone()
        .unwrap_or_else(|| PathBuf::from(BUNDLED_MANIFEST));
    let batch = args.batch;
    let one = random_chunk_inputs(&model.manifest.architecture, 1, 0);
    if let Some(n) = args.profile_stage {
        if !(args.profile_s.is_finite() && args.profile_s > 0.0) {
            bail!("--profile-s must be a positive number of seconds");
        }
        return profile_stage(&model, &one, usize::from(n) - 1, args.profile_s);
    }
    let many = random_chunk_inputs(&model.manifest.architecture, batch, 0);
    let js = args.json;
    let mut figures = Map::new();
    figures.insert("batch".into(), json!(batch));
    figures.insert("repeats".into(), json!(args.repeats));
    say!(
        js,
        "generator: {} parameters, chunk {} frames; B = {batch} for throughput; median of {} \
         after {WARM_UP_S} s of warm-up",
        model.weights.parameter_count(),
        model.manifest.chunk.chunk_frames,
        args.repeats
    );
    if let Some(load) = load_average() {
        say!(js, "load average (1, 5, 15 min): {load}");
    }
    say!(
        js,
        "{:<26} {:>12} {:>14}",
        "",
        "ms/chunk B=1",
        format!("chunks/s B={batch}")
    );

    // B=1 latency percentiles of the GPU and PyTorch rows, printed after the table.
    let mut spreads: Vec<(&str, Spread)> = Vec::new();
    // None with --no-gpu.
    let device = (!args.no_gpu).then(|| headless_device(DeviceOptions::default()));
    match &device {
        None => {}
        Some(Ok(d)) => {
            let mut gpu1 = GpuGenerator::new(&d.device, &d.queue, &model.weights, 1)?;
            let mut gpu_b = GpuGenerator::new(&d.device, &d.queue, &model.weights, batch)?;
            // Shader compilation happens on first use, and the warm-up covers it.
            warm_up(|| Ok(gpu1.run(&one).map(drop)?))?;
            let spread = timed_s(args.repeats, || Ok(gpu1.run(&one).map(drop)?))?;
            spreads.push(("WGSL", spread));
            let latency = spread.median;
            warm_up(|| Ok(gpu_b.run(&many).map(drop)?))?;
            let batch_s = median_s(args.repeats, || Ok(gpu_b.run(&many).map(drop)?))?;
            let subgroups = match gpu1.subgroup_size() {
                Some(n) => format!("subgroups of {n}"),
                None => "no subgroups".to_string(),
            };
            let weights = match gpu1.weight_format() {
                WeightFormat::PackedF16 => "weights packed f16",
                WeightFormat::F32 => "weights f32",
            };
            let note = format!(
                "{DISPATCHES_PER_BATCH} dispatches per batch, on {} ({subgroups}, {weights})",
                d.info.name
            );
            record(&mut figures, "wgsl", latency, batch_s, batch);
            figures.insert("wgsl_adapter".into(), json!(d.info.name));
            row(
                js,
                "WGSL generator (GPU)",
                Some(latency),
                Some(batch_s),
                batch,
                &note,
            );
            if args.stages {
                stage_times(&mut gpu1, &mut gpu_b, &one, &many, args.repeats)?;
            }
        }
        Some(Err(error)) => say!(js, "WGSL generator (GPU): skipped, {error}"),
    }

    // The fast CPU generator: B=1 on one thread, B=--batch as one call split over its threads.
    let mut fast1 = FastGenerator::new(&model.weights, 1)?;
    let mut fast_b = FastGenerator::new(&model.weights, batch)?;
    let mut out1 = vec![0.0; fast1.output_len()];
    let mut out_b = vec![0.0; batch * fast_b.output_len()];
    warm_up(|| Ok(fast1.generate_into(&one, &mut out1)?))?;
    let spread = timed_s(args.repeats, || Ok(fast1.generate_into(&one, &mut out1)?))?;
    spreads.push(("fast CPU", spread));
    warm_up(|| Ok(fast_b.generate_into(&many, &mut out_b)?))?;
    let batch_s = median_s(
        args.repeats,
        || Ok(fast_b.generate_into(&many, &mut out_b)?),
    )?;
    record(&mut figures, "cpu_fast", spread.median, batch_s, batch);
    figures.insert("cpu_fast_threads".into(), json!(fast_b.threads()));
    figures.insert("cpu_fast_backend".into(), json!(fast1.backend().name()));
    row(
        js,
        &format!("fast CPU (B=16: {} threads)", fast_b.threads()),
        Some(spread.median),
        Some(batch_s),
        batch,
        fast1.backend().name(),
    );

    let cpu = CpuGenerator::new(model.weights.clone());
    warm_up(|| Ok(cpu.forward(&one[0]).map(drop)?))?;
    let latency = median_s(args.repeats, || Ok(cpu.forward(&one[0]).map(drop)?))?;
    let batch_s = median_s(args.repeats.div_ceil(4), || {
        many.iter().try_for_each(|i| cpu.forward(i).map(drop))?;
        Ok(())
    })?;
    record(&mut figures, "cpu_reference", latency, batch_s, batch);
    row(
        js,
        "CPU reference (1 thread)",
        Some(latency),
        Some(batch_s),
        batch,
        "",
    );

    if !args.no_torch {
        let python = args
            .python
            .clone()
            .unwrap_or_else(|| PathBuf::from("trainer/.venv/bin/python"));
        match time_torch(&python, &manifest_path, batch, args.repeats) {
            Ok((spread, batch_s, threads)) => {
                spreads.push(("PyTorch", spread));
                record(&mut figures, "pytorch", spread.median, batch_s, batch);
                figures.insert("pytorch_threads".into(), json!(threads));
                row(
                    js,
                    "PyTorch CPU (eval)",
                    Some(spread.median),
                    Some(batch_s),
                    batch,
                    &format!("{threads} threads"),
                )
            }
            Err(error) => say!(js, "PyTorch CPU: skipped, {error:#}"),
        }
    }
    if !spreads.is_empty() {
        let text: Vec<String> = spreads
            .iter()
            .map(|(name, t)| {
                format!(
                    "{name} {:.2} / {:.2} / {:.2}",
                    t.p10 * 1e3,
                    t.median * 1e3,
                    t.p90 * 1e3
                )
            })
            .collect();
        say!(
            js,
            "B=1 ms/chunk p10 / median / p90 of {} runs: {}",
            args.repeats,
            text.join("; ")
        );
    }

    // A whole file, chunk by chunk (seeds depend on the previous chunk, so B = 1).
    let frames = (args.file_s * 20.0).round() as usize;
    let features: Vec<[f32; 3]> = (0..frames)
        .map(|t| {
            [
                -30.0 + 10.0 * (t as f32 * 0.3).sin(),
                55.0 + 3.0 * (t as f32 * 0.1).cos(),
                0.6,
            ]
        })
        .collect();
    let chunks = chunk_count(
        frames,
        model.manifest.chunk.chunk_frames,
        model.manifest.chunk.hop_frames,
    );
    let smoothing = Smoothing::ZeroPhase { cutoff_hz: 2.5 };
    let mut file_row = |key: &str, name: &str, generator: &mut dyn ChunkGenerator| -> Result<()> {
        let cpu_start = process_cpu_s();
        let s = median_s(FILE_REPEATS, || {
            synthesize(&model.manifest, &mut *generator, &features, &[0], smoothing)?;
            Ok(())
        })?;
        let cpu = match (cpu_start, process_cpu_s()) {
            (Some(a), Some(b)) => format!(", {:.2} s CPU", (b - a) / FILE_REPEATS as f64),
            _ => String::new(),
        };
        say!(
            js,
            "{name:<26} {:.3} s for a {:.0} s file ({chunks} chunks, {:.0}x real time{cpu})",
            s,
            args.file_s,
            args.file_s / s
        );
        figures.insert(format!("file_{key}_s"), json!(s));
        Ok(())
    };
    if let Some(Ok(d)) = &device {
        let mut gpu = GpuGenerator::new(&d.device, &d.queue, &model.weights, 1)?;
        gpu.run(&one)?;
        // Warm-up of the sequence path: its buffers are created on first use.
        synthesize(&model.manifest, &mut gpu, &features[..1], &[0], smoothing)?;
        say!(
            js,
            "whole file on the GPU as one chained sequence: {SEQUENCE_DISPATCHES_PER_SEGMENT} \
             dispatches up front per {SEQUENCE_SEGMENT_CHUNKS} chunks, \
             {SEQUENCE_DISPATCHES_PER_CHUNK} per chunk"
        );
        file_row(
            "wgsl_per_chunk",
            "whole file, GPU per chunk",
            &mut ChunkByChunk(&mut gpu),
        )?;
        file_row("wgsl_sequence", "whole file, GPU sequence", &mut gpu)?;
    }
    file_row(
        "cpu_fast",
        "whole file, fast CPU",
        &mut FastGenerator::new(&model.weights, 1)?,
    )?;
    file_row(
        "cpu_reference",
        "whole file, CPU reference",
        &mut CpuGenerator::new(model.weights.clone()),
    )?;
    figures.insert("file_audio_s".into(), json!(args.file_s));
    if js {
        println!("{}", Value::Object(figures));
    }
    Ok(())
}

/// A generator seen only through [`ChunkGenerator::generate`], so a sequence runs one chunk
/// (one submission and read-back) at a time: the path before the sequence kernels, for
/// comparison.
struct ChunkByChunk<'a>(&'a mut GpuGenerator);

impl ChunkGenerator for ChunkByChunk<'_> {
    fn generate(&mut self, inputs: &[ChunkInput]) -> Result<Vec<Vec<f32>>, ModelError> {
        self.0.generate(inputs)
    }
}

/// CPU time (user + system, all threads) this process has used, where the OS reports it
/// (Linux, 10 ms resolution): less sensitive than wall time to what else the machine runs.
fn process_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = text.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / CLOCK_TICKS_PER_S)
}

/// `sysconf(_SC_CLK_TCK)` on Linux.
const CLOCK_TICKS_PER_S: f64 = 100.0;

/// The system's load averages where the OS reports them (Linux): every figure here depends
/// on what else the machine is running.
fn load_average() -> Option<String> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    Some(
        text.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(", "),
    )
}

/// Dispatches each kernel runs back to back in the per-kernel timings.
const STAGE_REPEATS: usize = 21;

/// The generator's dispatches, in order.
const STAGE_NAMES: [&str; 8] = [
    "input MLPs",
    "GRU-1 projection",
    "GRU-1 recurrence",
    "LayerNorm 1",
    "GRU-2 projection",
    "GRU-2 recurrence",
    "LayerNorm 2",
    "output MLP",
];

/// `--profile-stage`: dispatch `stage` (0-based) back to back at B=1 for `seconds`, printing
/// its mean time per dispatch.
fn profile_stage(model: &Model, one: &[ChunkInput], stage: usize, seconds: f64) -> Result<()> {
    let d = headless_device(DeviceOptions::default())?;
    let mut gpu = GpuGenerator::new(&d.device, &d.queue, &model.weights, 1)?;
    warm_up(|| Ok(gpu.run_stage_repeated(one, stage, 1)?))?;
    let name = STAGE_NAMES[stage];
    println!(
        "running the {name} kernel (process {}) back to back for {seconds} s",
        std::process::id()
    );
    let start = Instant::now();
    let mut dispatches = 0usize;
    while start.elapsed().as_secs_f64() < seconds {
        gpu.run_stage_repeated(one, stage, STAGE_REPEATS)?;
        dispatches += STAGE_REPEATS;
    }
    let ms = start.elapsed().as_secs_f64() * 1e3 / dispatches as f64;
    println!("{name}: {ms:.3} ms per dispatch (B=1, {dispatches} dispatches)");
    Ok(())
}

/// Time of each dispatch alone: the kernel submitted [`STAGE_REPEATS`] times in one pass
/// against once, so the submission and wait around it cancel out.
fn stage_times(
    gpu1: &mut GpuGenerator,
    gpu_b: &mut GpuGenerator,
    one: &[ChunkInput],
    many: &[ChunkInput],
    repeats: usize,
) -> Result<()> {
    println!("  per dispatch ({STAGE_REPEATS} back to back in one pass, minus one):");
    let mut total = [0.0f64; 2];
    for (k, name) in STAGE_NAMES.iter().enumerate() {
        let mut per_dispatch = [0.0f64; 2];
        for (slot, (gpu, batch)) in [(&mut *gpu1, one), (&mut *gpu_b, many)]
            .into_iter()
            .enumerate()
        {
            let single = median_s(repeats, || Ok(gpu.run_stage_repeated(batch, k, 1)?))?;
            let many_s = median_s(repeats, || {
                Ok(gpu.run_stage_repeated(batch, k, STAGE_REPEATS)?)
            })?;
            per_dispatch[slot] = (many_s - single) / (STAGE_REPEATS - 1) as f64;
            total[slot] += per_dispatch[slot];
        }
        println!(
            "  {name:<24} {:>9.2} ms (B=1) {:>9.2} ms (B={})",
            per_dispatch[0] * 1e3,
            per_dispatch[1] * 1e3,
            many.len()
        );
    }
    println!(
        "  {:<24} {:>9.2} ms (B=1) {:>9.2} ms (B={})",
        "sum of the dispatches",
        total[0] * 1e3,
        total[1] * 1e3,
        many.len()
    );
    Ok(())
}

/// PyTorch latency (B=1), median batch time and thread count, measured by the trainer's
/// Python.
fn time_torch(
    python: &Path,
    manifest: &Path,
    batch: usize,
    repeats: usize,
) -> Result<(Spread, f64, u32)> {
    let script = r#"
import sys, time, torch
from pathlib import Path
from gesticulate_trainer.export import load_exported
model, _ = load_exported(Path(sys.argv[1]))
batch, repeats, warm_up_s = int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
c = model.config
def timed(b):
    audio = torch.randn(b, c.chunk_frames, c.audio_dim)
    z = torch.randn(b, c.noise_dim)
    seed = torch.zeros(b, c.chunk_frames, c.pose_dim)
    with torch.inference_mode():
        start, runs = time.perf_counter(), 0
        while runs < 2 or time.perf_counter() - start < warm_up_s:
            model(audio, z, seed); runs += 1
        times = []
        for _ in range(repeats):
            t = time.perf_counter(); model(audio, z, seed); times.append(time.perf_counter() - t)
    times.sort()
    return [times[round((len(times) - 1) * q)] for q in (0.1, 0.5, 0.9)]
one = timed(1)
print(*one, timed(batch)[1], torch.get_num_threads())
"#;
    let output = Command::new(python)
        .args(["-c", script])
        .arg(manifest)
        .arg(batch.to_string())
        .arg(repeats.to_string())
        .arg(WARM_UP_S.to_string())
        .env("PYTHONPATH", "trainer")
        .output()
        .with_context(|| format!("running {}", python.display()))?;
    if !output.status.success() {
        bail!("{}", String::from_utf8_lossy(&output.stderr).trim());
    }
    let text = String::from_utf8_lossy(&output.stdout);
    let fields: Vec<&str> = text.split_whitespace().collect();
    let [p10, median, p90, batch_s, threads] = fields[..] else {
        bail!("unexpected output from the PyTorch timing: {text:?}");
    };
    let spread = Spread {
        p10: p10.parse()?,
        median: median.parse()?,
        p90: p90.parse()?,
    };
    Ok((spread, batch_s.parse()?, threads.parse()?))
}

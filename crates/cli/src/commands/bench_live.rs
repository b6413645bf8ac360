//! `gesticulate bench live`: the live path at real-time pace, voice onset to motion.
//!
//! Streams a WAV through the streaming prosody extractor and [`LiveSynthesis`] (the code the
//! page's live mode runs) in blocks of `--block-samples`, each pushed when its last sample
//! would have arrived from a microphone, and records when each motion frame is shown. Then:
//! - the latency from each speech onset (half a second of unvoiced frames, then a voiced one)
//!   to the onset frame's motion on screen: the wall time it was shown minus its audio time,
//!   plus the live smoother's group delay at 1 Hz, the gestures' band (p50, p90);
//! - the shown frames against the file path's motion for the same audio (both unsmoothed):
//!   RMS difference in degrees of rotation-vector components, and the jerk ratio;
//! - `every_frames` (H), chosen from the generator's measured time unless given, and raised
//!   on the fly if the generator falls behind.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args;
use gesture_model::filter::{Biquad, DEFAULT_CUTOFF_HZ};
use gesture_model::noise::chunk_noise;
use gesture_model::synth::live::{LiveSynthesis, DEFAULT_LOOKAHEAD_FRAMES};
use gesture_model::synth::{mean_abs_jerk, synthesize, Pose, Smoothing};
use gesture_model::{ChunkInput, MOTION_FPS};
use prosody::{ProsodyConfig, StreamingModelExtractor};
use serde_json::json;

use super::synth::{generator, load_model, GeneratorChoice};

/// Share of real time the provisional runs may take; H is chosen to stay below it.
const GENERATOR_BUDGET: f64 = 0.5;
/// Unvoiced model frames (0.5 s) before a voiced one that make it a speech onset.
const ONSET_SILENCE_FRAMES: usize = 10;
/// Frequency at which the smoother's delay is counted (the band of the gestures).
const GESTURE_HZ: f64 = 1.0;

/// Stream a WAV through the live path at real-time pace and measure voice-to-motion latency.
///
/// Run from the repository root. Uses the GPU adapter found unless `--cpu` (the fast CPU
/// generator).
#[derive(Debug, Args)]
pub struct BenchLiveArgs {
    /// Input WAV file (speech with pauses).
    pub input: PathBuf,
    /// Use the fast CPU generator even when a GPU adapter exists.
    #[arg(long)]
    pub cpu: bool,
    /// Model manifest [default: the bundled model].
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Frames a shown frame trails the newest heard one.
    #[arg(long, default_value_t = DEFAULT_LOOKAHEAD_FRAMES)]
    pub lookahead_frames: usize,
    /// Re-run the provisional chunk every H new frames [default: from the generator's speed].
    #[arg(long, value_name = "H")]
    pub every_frames: Option<usize>,
    /// Samples per pushed block (a microphone worklet's message).
    #[arg(long, default_value_t = 256)]
    pub block_samples: usize,
    /// Noise seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print the figures as one JSON object on standard output.
    #[arg(long)]
    pub json: bool,
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

pub fn run(args: &BenchLiveArgs) -> Result<()> {
    if args.block_samples == 0 {
        bail!("--block-samples must be at least 1");
    }
    let audio = prosody::wav::read_mono(&args.input, 3600.0)
        .with_context(|| format!("reading {}", args.input.display()))?;
    let model = load_model(args.model.as_deref())?;
    let choice = if args.cpu {
        GeneratorChoice::Cpu
    } else {
        GeneratorChoice::Auto
    };
    let (mut generator, backend) = generator(&model, choice, 1, None)?;

    // The generator's time per chunk, measured before streaming.
    let a = model.manifest.architecture;
    let probe = vec![ChunkInput {
        audio: chunk_noise(1, 0, a.chunk_frames * a.audio_dim),
        z: chunk_noise(2, 0, a.noise_dim),
        seed: vec![0.0; a.chunk_frames * a.pose_dim],
    }];
    let mut probe_s = Vec::new();
    for i in 0..8 {
        let start = Instant::now();
        generator.generate(&probe)?;
        if i >= 3 {
            probe_s.push(start.elapsed().as_secs_f64());
        }
    }
    probe_s.sort_by(f64::total_cmp);
    let chunk_s = probe_s[probe_s.len() / 2];
    let fps = f64::from(MOTION_FPS);
    let every_for = |chunk_s: f64| ((fps * chunk_s / GENERATOR_BUDGET).ceil() as usize).max(1);
    let mut every = args.every_frames.unwrap_or_else(|| every_for(chunk_s));

    let config = ProsodyConfig::default();
    let mut extractor = StreamingModelExtractor::new(audio.sample_rate_hz, &config)?;
    let mut live = LiveSynthesis::new(&model.manifest, args.seed, args.lookahead_frames, every);
    let mut features: Vec<[f32; 3]> = Vec::new();
    let mut shown: Vec<Pose> = Vec::new();
    let mut shown_at_s: Vec<f64> = Vec::new();
    let mut run_s = 0.0f64;
    let mut runs = 0usize;
    let rate = f64::from(audio.sample_rate_hz);
    let start = Instant::now();
    for (i, block) in audio.samples.chunks(args.block_samples).enumerate() {
        let arrives_s = (i * args.block_samples + block.len()) as f64 / rate;
        let now_s = start.elapsed().as_secs_f64();
        if arrives_s > now_s {
            std::thread::sleep(Duration::from_secs_f64(arrives_s - now_s));
        }
        let mut fresh = Vec::new();
        extractor.push(block, &mut |f| fresh.push(f.to_array()))?;
        features.extend_from_slice(&fresh);
        live.push_features(&fresh)?;
        loop {
            let frames = live.take_shown();
            let t = start.elapsed().as_secs_f64();
            shown_at_s.extend(std::iter::repeat_n(t, frames.len()));
            shown.extend(frames);
            let Some(run) = live.next_run() else { break };
            let t0 = Instant::now();
            let outputs = generator.generate(&run.inputs)?;
            run_s += t0.elapsed().as_secs_f64();
            runs += 1;
            live.accept(run.kind, &outputs)?;
        }
        // Falling behind: the runs of the last second took more than the budget.
        let elapsed = start.elapsed().as_secs_f64();
        if args.every_frames.is_none() && runs > 0 && elapsed > 1.0 {
            let want = every_for(run_s / runs as f64);
            if want > every {
                every = want;
                live.set_every_frames(every);
            }
        }
    }
    let behind_s = start.elapsed().as_secs_f64() - audio.samples.len() as f64 / rate;

    // Speech onsets in the live features.
    let voiced: Vec<bool> = features.iter().map(|f| f[2] >= 0.5).collect();
    let onsets: Vec<usize> = (ONSET_SILENCE_FRAMES..voiced.len())
        .filter(|&f| voiced[f] && voiced[f - ONSET_SILENCE_FRAMES..f].iter().all(|v| !v))
        .filter(|&f| f < shown_at_s.len())
        .collect();
    let filter_delay_s = Biquad::butterworth_lowpass(DEFAULT_CUTOFF_HZ, MOTION_FPS as f32)
        .group_delay_s(GESTURE_HZ, fps);
    let mut latencies: Vec<f64> = onsets
        .iter()
        .map(|&f| shown_at_s[f] - f as f64 / fps + filter_delay_s)
        .collect();
    latencies.sort_by(f64::total_cmp);

    // The file path's motion for the same features, unsmoothed like the shown frames.
    let file = synthesize(
        &model.manifest,
        generator.as_mut(),
        &features,
        &[args.seed],
        Smoothing::None,
    )?
    .remove(0);
    let compared = shown.len().min(file.len());
    let sq: f64 = shown[..compared]
        .iter()
        .zip(&file[..compared])
        .flat_map(|(a, b)| {
            a.iter()
                .zip(b)
                .map(|(x, y)| f64::from((x - y).to_degrees()).powi(2))
        })
        .sum();
    let rms_deg = (sq / (compared.max(1) * a.pose_dim) as f64).sqrt();
    let jerk_ratio =
        mean_abs_jerk(&shown[..compared]) / mean_abs_jerk(&file[..compared]).max(1e-12);

    let (p50, p90) = if latencies.is_empty() {
        (f64::NAN, f64::NAN)
    } else {
        (percentile(&latencies, 0.5), percentile(&latencies, 0.9))
    };
    let report = json!({
        "generator": backend,
        "generator_ms_per_chunk": chunk_s * 1e3,
        "hop_frames": every,
        "lookahead_frames": args.lookahead_frames,
        "onsets": latencies.len(),
        "onset_latency_p50_s": p50,
        "onset_latency_p90_s": p90,
        "filter_delay_s": filter_delay_s,
        "rms_deg_vs_file": rms_deg,
        "jerk_ratio": jerk_ratio,
        "generator_runs": runs,
        "generator_busy_share": run_s / (audio.samples.len() as f64 / rate),
        "behind_s": behind_s,
    });
    if args.json {
        println!("{report}");
        return Ok(());
    }
    println!(
        "live path on the {backend} ({:.2} ms a chunk): a provisional run every {every} frames, \
         shown {} frames behind the audio",
        chunk_s * 1e3,
        args.lookahead_frames
    );
    println!(
        "onset to motion over {} onsets: p50 {p50:.3} s, p90 {p90:.3} s (incl. the smoother's \
         {filter_delay_s:.3} s at {GESTURE_HZ} Hz)",
        latencies.len()
    );
    println!(
        "shown frames vs the file path: {rms_deg:.2} degrees RMS, jerk x{jerk_ratio:.3}; \
         {runs} generator runs, {:.0}% of real time; finished {behind_s:.3} s after the audio",
        100.0 * run_s / (audio.samples.len() as f64 / rate)
    );
    Ok(())
}

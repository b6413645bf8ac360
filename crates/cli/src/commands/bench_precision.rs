//! `gesticulate bench precision`: how far the fast CPU generator drifts from the reference over
//! chained sequences, beside the reference's own sensitivity to rounding.
//!
//! A sequence chains chunks through their seed poses, so a rounding difference early on is
//! carried through every later chunk. Two f32 implementations that sum in different orders
//! (the fast path's blocked products against the reference's plain dot products) differ by a
//! few ulps per chunk; what a chain makes of that is a property of the model, not of either
//! implementation. The baseline measures it on the reference alone: the same sequence with one
//! value of the first seed moved by one ulp. The fast path's own error is the third figure:
//! each chunk of its chain against the reference run on the same inputs (the fast chain's
//! seeds), which no chain amplifies.

use anyhow::{bail, Context, Result};
use clap::Args;
use gesture_model::fast::simd::Backend;
use gesture_model::generator::{chunk_by_chunk_difference, max_abs_difference};
use gesture_model::noise::random_sequence;
use gesture_model::{ChunkGenerator, CpuGenerator, FastGenerator};

/// Measure the fast CPU generator's difference from the reference over random chained
/// sequences, beside the reference's difference from itself after a one-ulp change of its
/// first seed (max abs, normalised pose units).
#[derive(Debug, Args)]
pub struct BenchPrecisionArgs {
    /// Random sequences to draw (each with its own audio, noise and first seed).
    #[arg(long, default_value_t = 8)]
    pub sequences: usize,
    /// Chunks per sequence.
    #[arg(long, default_value_t = 70)]
    pub chunks: usize,
    /// Model manifest (JSON, with its safetensors beside it) [default: the bundled model].
    #[arg(long)]
    pub model: Option<std::path::PathBuf>,
    /// Print the figures as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// One sequence's figures.
struct Row {
    salt: u64,
    /// Per backend: the largest difference from the reference's chain over the sequence.
    fast: Vec<(Backend, f32)>,
    /// Per backend: the largest difference, chunk by chunk, from the reference on the fast
    /// chain's own inputs.
    per_chunk: Vec<(Backend, f32)>,
    /// The reference against itself with one ulp more in the first seed's first value.
    one_ulp: f32,
}

pub fn run(args: &BenchPrecisionArgs) -> Result<()> {
    if args.sequences == 0 || args.chunks == 0 {
        bail!("--sequences and --chunks must be at least 1");
    }
    let model = super::synth::load_model(args.model.as_deref())?;
    let a = model.manifest.architecture;
    let mut reference = CpuGenerator::new(model.weights.clone());
    let mut fast: Vec<(Backend, FastGenerator)> = Backend::available()
        .into_iter()
        .map(|b| FastGenerator::with_backend(&model.weights, 1, b).map(|g| (b, g)))
        .collect::<Result<_, _>>()
        .context("building the fast CPU generator")?;
    let mut rows = Vec::with_capacity(args.sequences);
    for k in 0..args.sequences as u64 {
        let salt = 100 * (k + 1);
        let (first_seed, chunks) = random_sequence(&a, args.chunks, salt, salt + 7);
        let want = reference.generate_sequence(&first_seed, &chunks, a.seed_frames)?;
        let mut bumped = first_seed.clone();
        if let Some(first) = bumped.first_mut() {
            *first = f32::from_bits(first.to_bits() + 1);
        }
        let moved = reference.generate_sequence(&bumped, &chunks, a.seed_frames)?;
        let mut row = Row {
            salt,
            fast: Vec::new(),
            per_chunk: Vec::new(),
            one_ulp: max_abs_difference(&moved, &want),
        };
        for (backend, generator) in &mut fast {
            let got = generator.generate_sequence(&first_seed, &chunks, a.seed_frames)?;
            row.fast.push((*backend, max_abs_difference(&got, &want)));
            let per_chunk = chunk_by_chunk_difference(
                &mut reference,
                &first_seed,
                &chunks,
                &got,
                a.seed_frames,
            )?;
            row.per_chunk.push((*backend, per_chunk));
        }
        if !args.json {
            let text = |figures: &[(Backend, f32)]| {
                figures
                    .iter()
                    .map(|(b, d)| format!("{} {d:.2e}", b.name()))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            eprintln!(
                "  sequence {k} (salt {salt}): fast {} | reference, one ulp moved {:.2e} | \
                 fast chunk by chunk {}",
                text(&row.fast),
                row.one_ulp,
                text(&row.per_chunk)
            );
        }
        rows.push(row);
    }
    let worst_fast = rows
        .iter()
        .flat_map(|r| r.fast.iter().map(|(_, d)| *d))
        .fold(0.0f32, f32::max);
    let worst_ulp = rows.iter().map(|r| r.one_ulp).fold(0.0f32, f32::max);
    let worst_chunk = rows
        .iter()
        .flat_map(|r| r.per_chunk.iter().map(|(_, d)| *d))
        .fold(0.0f32, f32::max);
    let over = |limit: f32| {
        rows.iter()
            .filter(|r| r.fast.iter().any(|(_, d)| *d > limit))
            .count()
    };
    if args.json {
        let by_backend =
            |figures: &[(Backend, f32)]| -> serde_json::Map<String, serde_json::Value> {
                figures
                    .iter()
                    .map(|(b, d)| (b.name().to_string(), serde_json::json!(d)))
                    .collect()
            };
        let sequences: Vec<serde_json::Value> = rows
            .iter()
            .map(|r| {
                serde_json::json!({
                    "salt": r.salt,
                    "fast": by_backend(&r.fast),
                    "fast_chunk_by_chunk": by_backend(&r.per_chunk),
                    "reference_one_ulp": r.one_ulp,
                })
            })
            .collect();
        let out = serde_json::json!({
            "chunks": args.chunks,
            "sequences": sequences,
            "fast_max": worst_fast,
            "reference_one_ulp_max": worst_ulp,
            "fast_chunk_by_chunk_max": worst_chunk,
            "sequences_over_1e-5": over(1e-5),
        });
        println!("{out}");
    } else {
        println!(
            "{} chained sequences of {} chunks, max abs difference (normalised units):",
            args.sequences, args.chunks
        );
        println!("  fast CPU path against the reference:     {worst_fast:.2e} (worst sequence)");
        println!("  reference against itself, one ulp moved: {worst_ulp:.2e} (worst sequence)");
        println!("  fast path chunk by chunk, same seeds:    {worst_chunk:.2e} (worst sequence)");
        println!(
            "  sequences where the fast path is beyond 1e-5: {} of {}",
            over(1e-5),
            args.sequences
        );
    }
    Ok(())
}

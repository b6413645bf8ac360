//! `gesticulate bench`: speed measurements printed beside a baseline measured in the same run.

use anyhow::Result;
use clap::Subcommand;

/// What to benchmark.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Prosody extraction: ours natively (and in wasm when built) against Praat (parselmouth).
    Features(super::bench_features::BenchFeaturesArgs),
    /// The generator: WGSL on the GPU (B=1 latency, batched throughput) against the CPU
    /// reference and PyTorch on CPU.
    Generator(super::bench_generator::BenchGeneratorArgs),
}

pub fn run(command: &BenchCommand) -> Result<()> {
    match command {
        BenchCommand::Features(args) => super::bench_features::run(args),
        BenchCommand::Generator(args) => super::bench_generator::run(args),
    }
}

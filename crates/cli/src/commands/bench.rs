//! `gesticulate bench`: speed measurements printed beside a baseline measured in the same run.

use anyhow::Result;
use clap::Subcommand;

/// What to benchmark.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Prosody extraction: ours natively (and in wasm when built) against Praat (parselmouth).
    Features(super::bench_features::BenchFeaturesArgs),
    /// The generators: WGSL on the GPU, the fast CPU path and the CPU reference (B=1 latency,
    /// batched throughput) against PyTorch on CPU.
    Generator(super::bench_generator::BenchGeneratorArgs),
    /// The fast CPU generator's difference from the reference over chained sequences, beside
    /// the reference's own sensitivity to a one-ulp change of its input.
    Precision(super::bench_precision::BenchPrecisionArgs),
    /// The live path at real-time pace: voice onset to motion, and the shown frames against
    /// the file path's.
    Live(super::bench_live::BenchLiveArgs),
}

pub fn run(command: &BenchCommand) -> Result<()> {
    match command {
        BenchCommand::Features(args) => super::bench_features::run(args),
        BenchCommand::Generator(args) => super::bench_generator::run(args),
        BenchCommand::Live(args) => super::bench_live::run(args),
        BenchCommand::Precision(args) => super::bench_precision::run(args),
    }
}

//! `gesticulate bench`: speed measurements printed beside a baseline measured in the same run.

use anyhow::Result;
use clap::Subcommand;

/// What to benchmark.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Prosody extraction: ours natively (and in wasm when built) against Praat (parselmouth).
    Features(super::bench_features::BenchFeaturesArgs),
}

pub fn run(command: &BenchCommand) -> Result<()> {
    match command {
        BenchCommand::Features(args) => super::bench_features::run(args),
    }
}

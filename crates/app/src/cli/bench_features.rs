//! `gesticulate bench features`: x-real-time of our extractor against Praat.

use anyhow::Result;
use clap::Args;

/// Benchmark prosody extraction.
#[derive(Debug, Args)]
pub struct BenchFeaturesArgs {}

pub fn run(_args: &BenchFeaturesArgs) -> Result<()> {
    anyhow::bail!("not yet")
}

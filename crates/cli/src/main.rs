//! `gesticulate`: the native command-line program of Gesticulate.
//!
//! Subcommands turn speech into prosody features (`features`) and motion (`synth`), render
//! the avatar (`render`) and measure the pipeline (`bench`). Every subcommand has `--help`.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod commands;

/// Speech-driven gesture synthesis: prosody features, motion, rendering and benchmarks.
#[derive(Debug, Parser)]
#[command(name = "gesticulate", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Extract prosody (power and F0) from a WAV file as CSV.
    Features(commands::features::FeaturesArgs),
    /// Generate gestures (motion as CSV, JSON or BVH) for a WAV file.
    Synth(commands::synth::SynthArgs),
    /// Render the avatar (a pose, a BVH clip or gestures for speech) to PNG, headless.
    Render(commands::render::RenderArgs),
    /// Measure the speed of parts of the pipeline against baselines.
    #[command(subcommand)]
    Bench(commands::bench::BenchCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Features(args) => commands::features::run(&args),
        Command::Synth(args) => commands::synth::run(&args),
        Command::Render(args) => commands::render::run(&args),
        Command::Bench(command) => commands::bench::run(&command),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("gesticulate: {error:#}");
            ExitCode::FAILURE
        }
    }
}

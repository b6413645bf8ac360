//! `gesticulate features`: prosody of a WAV file as CSV.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use prosody::wav::WavDecoder;
use prosody::{ModelFrameAggregator, PitchFrame, ProsodyConfig, StreamingExtractor};

/// Frame rate of the CSV rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Rate {
    /// 10 ms analysis frames: `time_s,power_db,f0_hz,f0_semitone,voiced`.
    #[value(name = "100")]
    Analysis,
    /// 50 ms model frames: `time_s,power_db,f0_semitone,voiced_fraction`.
    #[value(name = "20")]
    Model,
}

/// Extract prosody from a WAV file.
///
/// Reads 8/16/24/32-bit PCM or 32-bit float WAV at 8-192 kHz (channels are averaged) and
/// writes one CSV row per frame. With `--rate 100` (default) each row is a 10 ms frame
/// (`time_s,power_db,f0_hz,f0_semitone,voiced`; F0 columns are empty when unvoiced); with
/// `--rate 20` each row is a 50 ms model frame (`time_s,power_db,f0_semitone,voiced_fraction`).
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// Input WAV file.
    pub input: PathBuf,
    /// Output CSV file, or `-` for standard output.
    #[arg(long, short, default_value = "-")]
    pub out: String,
    /// Frames per second of the output rows: 100 (10 ms frames) or 20 (model frames).
    #[arg(long, value_enum, default_value = "100")]
    pub rate: Rate,
    /// F0 (MIDI semitones) given to model frames before the first voiced frame.
    #[arg(long, default_value_t = ProsodyConfig::default().initial_f0_semitone)]
    pub initial_f0_semitone: f32,
}

/// Frames decoded and pushed per block; keeps memory flat for files of any length.
const BLOCK_FRAMES: usize = 8192;

pub fn run(args: &FeaturesArgs) -> Result<()> {
    let config = ProsodyConfig {
        initial_f0_semitone: args.initial_f0_semitone,
        ..ProsodyConfig::default()
    };
    let mut decoder = WavDecoder::open(&args.input)
        .with_context(|| format!("reading {}", args.input.display()))?;
    let info = decoder.info();
    let mut extractor = StreamingExtractor::new(info.sample_rate_hz, &config)
        .with_context(|| format!("analysing {}", args.input.display()))?;

    let mut sink = CsvSink::new(args.rate, config.initial_f0_semitone);
    let mut block = vec![0.0f32; BLOCK_FRAMES];
    loop {
        let n = decoder
            .read_block(&mut block)
            .with_context(|| format!("reading {}", args.input.display()))?;
        if n == 0 {
            break;
        }
        extractor.push(&block[..n], &mut |f| sink.frame(&f))?;
    }
    extractor.finish(&mut |f| sink.frame(&f));
    sink.finish();
    super::write_output(&args.out, sink.text.as_bytes())
}

/// Formats frames as CSV rows at the requested rate.
struct CsvSink {
    rate: Rate,
    aggregator: ModelFrameAggregator,
    text: String,
}

impl CsvSink {
    fn new(rate: Rate, initial_f0_semitone: f32) -> Self {
        let header = match rate {
            Rate::Analysis => "time_s,power_db,f0_hz,f0_semitone,voiced\n",
            Rate::Model => "time_s,power_db,f0_semitone,voiced_fraction\n",
        };
        Self {
            rate,
            aggregator: ModelFrameAggregator::new(initial_f0_semitone),
            text: header.to_string(),
        }
    }

    fn frame(&mut self, frame: &PitchFrame) {
        use std::fmt::Write as _;
        match self.rate {
            Rate::Analysis => {
                let _ = match frame.f0_hz {
                    Some(f0) => writeln!(
                        self.text,
                        "{:.2},{:.3},{:.3},{:.4},1",
                        frame.time_s(),
                        frame.power_db,
                        f0,
                        prosody::hz_to_semitone(f0)
                    ),
                    None => writeln!(self.text, "{:.2},{:.3},,,0", frame.time_s(), frame.power_db),
                };
            }
            Rate::Model => {
                if let Some(m) = self.aggregator.push(frame) {
                    self.model_row(&m);
                }
            }
        }
    }

    fn finish(&mut self) {
        if self.rate == Rate::Model {
            if let Some(m) = self.aggregator.finish() {
                self.model_row(&m);
            }
        }
    }

    fn model_row(&mut self, m: &prosody::ModelFrame) {
        use std::fmt::Write as _;
        let _ = writeln!(
            self.text,
            "{:.2},{:.3},{:.4},{:.1}",
            m.time_s(),
            m.power_db,
            m.f0_semitone,
            m.voiced_fraction
        );
    }
}

//! One module per subcommand, and the few helpers they share.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};

pub mod bench;
pub mod bench_features;
pub mod bench_generator;
pub mod features;
pub mod synth;

/// Writes `bytes` to `out`, or to standard output when `out` is `-`.
///
/// A file is written next to its target and renamed into place, so a failure never leaves a
/// half-written file (or destroys an older one).
pub fn write_output(out: &str, bytes: &[u8]) -> Result<()> {
    if out == "-" {
        let mut stdout = std::io::stdout().lock();
        stdout
            .write_all(bytes)
            .context("writing to standard output")?;
        return stdout.flush().context("writing to standard output");
    }
    let path = Path::new(out);
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("moving output into {}", path.display()))
}

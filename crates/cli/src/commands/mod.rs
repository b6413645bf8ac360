//! One module per subcommand, and the few helpers they share.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, Result};

pub mod bench;
pub mod bench_features;
pub mod bench_generator;
pub mod bench_live;
pub mod bench_precision;
pub mod features;
pub mod render;
pub mod synth;

/// Writes `bytes` to `out`, or to standard output when `out` is `-`.
///
/// A regular file is written next to its target and renamed into place, so a failure never
/// leaves a half-written file (or destroys an older one). Anything else that already exists
/// (`/dev/null`, a named pipe) is written to directly: renaming onto it would replace it.
pub fn write_output(out: &str, bytes: &[u8]) -> Result<()> {
    if out == "-" {
        let mut stdout = std::io::stdout().lock();
        stdout
            .write_all(bytes)
            .context("writing to standard output")?;
        return stdout.flush().context("writing to standard output");
    }
    let path = Path::new(out);
    let special = std::fs::metadata(path).is_ok_and(|m| !m.is_file());
    if special {
        return std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()));
    }
    let mut tmp_name = path.as_os_str().to_owned();
    tmp_name.push(".partial");
    let tmp = std::path::PathBuf::from(tmp_name);
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| {
        let _ = std::fs::remove_file(&tmp);
        format!("moving output into {}", path.display())
    })
}

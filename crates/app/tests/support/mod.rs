//! Helpers shared by the CLI integration tests: run the binary, find shared speech, temp dirs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs the `gesticulate` binary built for these tests.
pub fn gesticulate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gesticulate"))
        .args(args)
        .output()
        .expect("the gesticulate binary runs")
}

/// A clip from `../shared/data/speech`, or `None` (with a message) when the assets are absent.
pub fn speech(name: &str) -> Option<PathBuf> {
    shared_asset(&format!("speech/{name}"))
}

/// `../shared/data/<relative>`, or `None` (with a message) when the assets are absent.
pub fn shared_asset(relative: &str) -> Option<PathBuf> {
    let data = std::env::var_os("GESTICULATE_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let path = data.join(relative);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!("skipping: shared test asset {relative} is absent");
        None
    }
}

/// A fresh folder for one test's files (`suite` and `name` keep tests apart).
#[allow(dead_code)] // Each test crate compiles this module; not every one writes files.
pub fn temp_dir(suite: &str, name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("gesticulate-{suite}-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

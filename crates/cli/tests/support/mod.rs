//! Helpers shared by the CLI integration tests: run the binary, find shared speech.
#![allow(dead_code)] // Each test crate compiles this module and uses part of it.

use std::path::PathBuf;
use std::process::{Command, Output};

#[allow(unused_imports)] // Each test crate compiles this module; not every one writes files.
pub use test_support::{shared_asset, temp_dir};

/// Runs the `gesticulate` binary built for these tests.
pub fn gesticulate(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gesticulate"))
        .args(args)
        .output()
        .expect("the gesticulate binary runs")
}

/// A clip from the shared speech, or `None` (the test returns) when the assets are absent.
pub fn speech(name: &str) -> Option<PathBuf> {
    shared_asset(format!("speech/{name}"))
}

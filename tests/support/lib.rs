//! Helpers shared by the workspace-level integration tests in `tests/`.

use std::path::{Path, PathBuf};

/// The repository root (where the workspace `Cargo.toml` lives).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shared test-asset folder (`../shared/data` next to the repository), if present.
///
/// Tests that need real assets call this and skip with a message when it returns `None`,
/// so a checkout without the assets still passes.
pub fn shared_data_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("GESTICULATE_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("..").join("shared").join("data"));
    dir.is_dir().then_some(dir)
}

/// A file under the shared data folder, or `None` (with a message on stderr) when absent.
pub fn shared_asset(relative: impl AsRef<Path>) -> Option<PathBuf> {
    let relative = relative.as_ref();
    match shared_data_dir().map(|d| d.join(relative)) {
        Some(path) if path.is_file() => Some(path),
        _ => {
            eprintln!(
                "skipping: shared test asset {} is absent",
                relative.display()
            );
            None
        }
    }
}

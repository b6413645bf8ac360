//! What the workspace's tests share, in one place:
//!
//! - [`shared_asset`]: the real test assets (speech, avatars, motion capture), which live
//!   outside the repository in `../shared/data` next to it, or under `GESTICULATE_DATA_DIR`;
//! - [`gpu_device`] (feature `gpu`): a headless device, or a skip where there is none;
//! - [`alloc::CountingAllocator`]: a global allocator that counts, for the tests that prove a
//!   hot path allocates nothing;
//! - [`temp_dir`]: a fresh folder per test.
//!
//! Two environment variables turn skips into failures, so that CI cannot pass by skipping:
//! `GESTICULATE_REQUIRE_DATA=1` (a missing shared asset fails the test) and
//! `GESTICULATE_REQUIRE_GPU=1` (a missing adapter fails it). `scripts/test.sh` sets both.

use std::path::{Path, PathBuf};

pub mod alloc;

/// The repository root (where the workspace `Cargo.toml` lives).
pub fn repo_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `GESTICULATE_DATA_DIR`, else `../shared/data` next to the repository.
pub fn shared_data_dir() -> PathBuf {
    std::env::var_os("GESTICULATE_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("../shared/data"))
}

fn flag(name: &str) -> bool {
    std::env::var_os(name).is_some_and(|v| v == "1")
}

/// Whether a missing shared asset is a failure (`GESTICULATE_REQUIRE_DATA=1`).
pub fn data_required() -> bool {
    flag("GESTICULATE_REQUIRE_DATA")
}

/// Whether a missing GPU adapter is a failure (`GESTICULATE_REQUIRE_GPU=1`).
pub fn gpu_required() -> bool {
    flag("GESTICULATE_REQUIRE_GPU")
}

/// The shared asset `relative` (a file or a folder, e.g. `speech/jfk_ask_not_16k.wav`), or
/// `None` with a message on stderr when it is absent, so that the calling test can return
/// early. Panics instead under `GESTICULATE_REQUIRE_DATA=1`.
pub fn shared_asset(relative: impl AsRef<Path>) -> Option<PathBuf> {
    let relative = relative.as_ref();
    let path = shared_data_dir().join(relative);
    if path.exists() {
        return Some(path);
    }
    let message = format!(
        "shared test asset {} is absent (looked in {})",
        relative.display(),
        shared_data_dir().display()
    );
    assert!(!data_required(), "GESTICULATE_REQUIRE_DATA=1 but {message}");
    eprintln!("skipping: {message}");
    None
}

/// A headless device with the default options (see [`gpu_device_with`]).
#[cfg(feature = "gpu")]
pub fn gpu_device() -> Option<gpu_device::HeadlessDevice> {
    gpu_device_with(gpu_device::DeviceOptions::default())
}

/// A headless device, or `None` with a message when there is no adapter; panics instead under
/// `GESTICULATE_REQUIRE_GPU=1`.
#[cfg(feature = "gpu")]
pub fn gpu_device_with(options: gpu_device::DeviceOptions) -> Option<gpu_device::HeadlessDevice> {
    match gpu_device::headless_device(options) {
        Ok(device) => {
            eprintln!("adapter: {} ({:?})", device.info.name, device.info.backend);
            Some(device)
        }
        Err(error) => {
            assert!(!gpu_required(), "GESTICULATE_REQUIRE_GPU=1 but {error}");
            eprintln!("skipping: {error}");
            None
        }
    }
}

/// A fresh, empty folder for one test's files (`suite` and `name` keep tests apart; the process
/// id keeps concurrent runs apart). It is removed when the test passes and kept, for a look at
/// what went wrong, when it panics.
pub fn temp_dir(suite: &str, name: &str) -> TestDir {
    let dir =
        std::env::temp_dir().join(format!("gesticulate-{suite}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir)
        .unwrap_or_else(|e| panic!("creating test folder {}: {e}", dir.display()));
    TestDir(dir)
}

/// A test's folder from [`temp_dir`]; it derefs to its path.
#[derive(Debug)]
pub struct TestDir(PathBuf);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TestDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

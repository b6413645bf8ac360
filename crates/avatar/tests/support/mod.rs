//! Helpers shared by the avatar crate's integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

/// `../shared/data/<relative>` next to the repository (or under `GESTICULATE_DATA_DIR`), or
/// `None` with a message on stderr when absent, so a checkout without the assets still passes.
pub fn shared_asset(relative: &str) -> Option<PathBuf> {
    let dir = std::env::var_os("GESTICULATE_DATA_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data"));
    let path = dir.join(relative);
    if path.is_file() {
        Some(path)
    } else {
        eprintln!("skipping: shared test asset {relative} is absent");
        None
    }
}

/// The shared avatars (`avatars/*.glb`), by file name.
pub const SHARED_AVATARS: [&str; 4] = [
    "avatars/quaternius_male_suit.glb",
    "avatars/quaternius_female_casual.glb",
    "avatars/robot_expressive.glb",
    "avatars/genea_model.glb",
];

/// The committed default avatar.
pub fn mannequin_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/mannequin.glb")
}

/// A headless device, or `None` (with a message) when there is no adapter; set
/// `GESTICULATE_REQUIRE_GPU=1` to make a missing adapter a failure instead (CI does).
pub fn device() -> Option<(wgpu::Device, wgpu::Queue)> {
    match avatar::headless::device() {
        Ok((device, queue, info)) => {
            eprintln!("adapter: {} ({:?})", info.name, info.backend);
            Some((device, queue))
        }
        Err(error) => {
            if std::env::var_os("GESTICULATE_REQUIRE_GPU").is_some_and(|v| v == "1") {
                panic!("GESTICULATE_REQUIRE_GPU=1 but {error}");
            }
            eprintln!("skipping: {error}");
            None
        }
    }
}

/// A folder for pictures the tests write for people to look at.
pub fn picture_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("avatar-renders");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

//! Helpers shared by the avatar crate's integration tests.
#![allow(dead_code, unused_imports)] // Each test crate compiles this module and uses part of it.

use std::path::PathBuf;

pub use test_support::shared_asset;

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

/// A headless device, or `None` (with a message) when there is no adapter; a failure under
/// `GESTICULATE_REQUIRE_GPU=1` (CI).
pub fn device() -> Option<(wgpu::Device, wgpu::Queue)> {
    test_support::gpu_device().map(|d| (d.device, d.queue))
}

/// A folder for pictures the tests write for people to look at.
pub fn picture_dir() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("avatar-renders");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

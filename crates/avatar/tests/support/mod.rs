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

/// Per pixel, whether it differs from the backdrop, taken at each row's left edge (the
/// renderers' backdrops are constant, or nearly so, along a row: a vertical gradient with a
/// gentle vignette, or a flat clear colour).
pub fn silhouette(image: &avatar::headless::Image) -> Vec<bool> {
    let (w, h) = (image.width as usize, image.height as usize);
    let px = |x: usize, y: usize| &image.rgba8[(y * w + x) * 4..(y * w + x) * 4 + 3];
    let mut mask = Vec::with_capacity(w * h);
    for y in 0..h {
        let bg = px(0, y);
        for x in 0..w {
            let d: i32 = px(x, y)
                .iter()
                .zip(bg)
                .map(|(&a, &b)| (i32::from(a) - i32::from(b)).abs())
                .sum();
            mask.push(d > 45);
        }
    }
    mask
}

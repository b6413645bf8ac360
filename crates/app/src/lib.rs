//! The Gesticulate browser app (built for wasm32 by `scripts/build-web.sh`).
//!
//! The page itself ([`web`], wasm32 only) is the one place that touches web-sys and egui. The
//! chunk-at-a-time synthesis it drives is plain Rust, so it is built and tested natively too.

#[path = "web/synthesis.rs"]
pub mod synthesis;

#[cfg(target_arch = "wasm32")]
mod web;

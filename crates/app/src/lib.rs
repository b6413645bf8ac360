//! The Gesticulate browser app (built for wasm32 by `scripts/build-web.sh`).
//!
//! The page itself ([`web`], wasm32 only) is the one place that touches web-sys and egui; on
//! native targets the library is empty.

#[cfg(target_arch = "wasm32")]
mod web;

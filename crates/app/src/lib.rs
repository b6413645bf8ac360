//! The Gesticulate browser app (built for wasm32 by `scripts/build-web.sh`).
//!
//! The page itself ([`web`], wasm32 only) is the one place that touches web-sys and egui; the
//! live mode's timing decisions ([`live_pacing`]) are pure and also build natively, for their
//! unit tests.

pub mod live_pacing;
#[cfg(target_arch = "wasm32")]
mod web;

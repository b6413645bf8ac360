//! The Gesticulate browser app, built for wasm32 by `scripts/build-web.sh`: eframe (egui on
//! wgpu) in one canvas, the avatar crate's renderer, the prosody extractor and the generator.
//! This is the one crate that touches web-sys and egui.
//!
//! The same module runs twice: on the page's main thread (drawing and the UI, from
//! `api::start`) and in a dedicated Web Worker (analysis and generation, from
//! `gen_worker::gen_worker_message`).
//!
//! - [`live_pacing`]: the live mode's timing decisions, pure, so they also build natively for
//!   their unit tests;
//! - [`split_choice`]: whether the CPU generator's next chunk runs on one worker or two, pure
//!   for the same reason;
//! - `api`: start-up and the automation API behind `window.gesticulate`;
//! - `app`: the egui panel and the avatar view, one frame at a time;
//! - `scene`, `view_blit`: the avatar drawn into a texture (by the avatar crate's WebGPU
//!   renderer, or its WebGL2 fallback) and shown in egui's pass;
//! - `gen_worker`: the worker's side: the generators, file takes and live chunks;
//! - `split`: the CPU generator's single chunks over two workers, one per GRU direction;
//! - `gen_client`: the page's side: posts audio and requests, applies the replies;
//! - `protocol`: the messages between the two;
//! - `audio`, `mic`: Web Audio decoding, playback, the microphone's AudioWorklet;
//! - `recorder`, `frame_capture`: the Record button's MediaRecorder and the avatar view's
//!   frames it encodes;
//! - `actions`: what the panel and the automation API can ask for;
//! - `state`: the page's shared state;
//! - `clock`: time and yielding on either thread.

pub mod live_pacing;
pub mod split_choice;

/// Declares the page's modules, which exist on wasm32 only.
macro_rules! page_modules {
    ($($module:ident),* $(,)?) => {
        $(
            #[cfg(target_arch = "wasm32")]
            mod $module;
        )*
    };
}

page_modules!(
    actions,
    api,
    app,
    audio,
    clock,
    frame_capture,
    gen_client,
    gen_worker,
    mic,
    protocol,
    recorder,
    scene,
    split,
    state,
    view_blit,
);

//! Time and yielding that work on the page's main thread and in the generation worker alike:
//! both globals have `performance.now()` and `setTimeout`, where `web_sys::window()` exists
//! only in the page.

use wasm_bindgen::prelude::*;
use wasm_bindgen_futures::JsFuture;

#[wasm_bindgen]
extern "C" {
    #[wasm_bindgen(js_namespace = performance, js_name = now)]
    fn performance_now() -> f64;
    #[wasm_bindgen(js_name = setTimeout)]
    fn set_timeout(handler: &js_sys::Function, ms: i32) -> JsValue;
}

/// `performance.now()` in ms (relative to the page's or the worker's start).
pub fn now_ms() -> f64 {
    performance_now()
}

/// Calls `handler` once after `ms` milliseconds.
pub fn set_timeout_ms(handler: &js_sys::Function, ms: i32) {
    let _ = set_timeout(handler, ms);
}

/// Resolves after `ms` milliseconds: lets the page draw and the audio callbacks run, or lets
/// the worker take in the messages that arrived meanwhile.
pub async fn sleep_ms(ms: i32) {
    let promise = js_sys::Promise::new(&mut |resolve, _| {
        set_timeout_ms(&resolve, ms);
    });
    let _ = JsFuture::from(promise).await;
}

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
fn set_timeout_ms(handler: &js_sys::Function, ms: i32) {
    let _ = set_timeout(handler, ms);
}

/// Resolves once the `resolve` function handed to `park` is called ([`wake`]), or after
/// `timeout_ms` where given: an async loop sleeps on it, without polling, until an event
/// handler wakes it.
pub async fn wait_until_woken(park: impl FnOnce(js_sys::Function), timeout_ms: Option<i32>) {
    let mut park = Some(park);
    let promise = js_sys::Promise::new(&mut |resolve, _| {
        if let Some(ms) = timeout_ms {
            set_timeout_ms(&resolve, ms);
        }
        if let Some(park) = park.take() {
            park(resolve);
        }
    });
    let _ = JsFuture::from(promise).await;
}

/// Wakes a [`wait_until_woken`] whose `resolve` was parked, if there is one.
pub fn wake(waker: Option<js_sys::Function>) {
    if let Some(resolve) = waker {
        let _ = resolve.call0(&JsValue::UNDEFINED);
    }
}

/// Resolves after `ms` milliseconds: lets the page draw and the audio callbacks run, or lets
/// the worker take in the messages that arrived meanwhile.
pub async fn sleep_ms(ms: i32) {
    let promise = js_sys::Promise::new(&mut |resolve, _| {
        set_timeout_ms(&resolve, ms);
    });
    let _ = JsFuture::from(promise).await;
}

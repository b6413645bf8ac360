//! Mapping a `MAP_READ` buffer for reading, awaited.
//!
//! wgpu reports a finished mapping through a callback that must be `Send`; the future here
//! parks the result and the waker behind a mutex so that one implementation serves native
//! code (which polls the device, then blocks on the future) and the browser (whose event loop
//! fires the callback, waking the awaiting task).

use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Mutex, PoisonError};
use std::task::{Context, Poll, Waker};

/// Why a read-back failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadbackError {
    #[error("waiting for the GPU failed: {0}")]
    Poll(String),
    #[error("mapping the read-back buffer failed: {0}")]
    Map(String),
}

#[derive(Default)]
struct Pending {
    result: Option<Result<(), wgpu::BufferAsyncError>>,
    waker: Option<Waker>,
}

struct Mapped(Arc<Mutex<Pending>>);

impl Future for Mapped {
    type Output = Result<(), ReadbackError>;

    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let mut pending = self.0.lock().unwrap_or_else(PoisonError::into_inner);
        match pending.result.take() {
            Some(result) => Poll::Ready(result.map_err(|e| ReadbackError::Map(e.to_string()))),
            None => {
                pending.waker = Some(cx.waker().clone());
                Poll::Pending
            }
        }
    }
}

/// Maps `slice` (of a `MAP_READ` buffer the submitted work has written) and resolves once it
/// is mapped; read it with `slice.get_mapped_range()` and `unmap` the buffer afterwards.
///
/// Natively the device is polled until the GPU is done, so the future is ready at its first
/// poll; on the web the browser completes the mapping when the work is done.
pub async fn map_read(
    device: &wgpu::Device,
    slice: wgpu::BufferSlice<'_>,
) -> Result<(), ReadbackError> {
    let pending = Arc::new(Mutex::new(Pending::default()));
    let sink = Arc::clone(&pending);
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let mut pending = sink.lock().unwrap_or_else(PoisonError::into_inner);
        pending.result = Some(result);
        if let Some(waker) = pending.waker.take() {
            waker.wake();
        }
    });
    #[cfg(not(target_arch = "wasm32"))]
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| ReadbackError::Poll(e.to_string()))?;
    #[cfg(target_arch = "wasm32")]
    let _ = device;
    Mapped(pending).await
}

/// [`map_read`], blocking until the mapping is done: for native code (a browser thread must not
/// block; it awaits [`map_read`]).
pub fn map_read_blocking(
    device: &wgpu::Device,
    slice: wgpu::BufferSlice<'_>,
) -> Result<(), ReadbackError> {
    pollster::block_on(map_read(device, slice))
}

/// The whole of a `MAP_READ` buffer's contents, copied out (blocking); the buffer is unmapped
/// again afterwards. Native code only, as [`map_read_blocking`].
pub fn read_bytes(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<Vec<u8>, ReadbackError> {
    let slice = buffer.slice(..);
    map_read_blocking(device, slice)?;
    let bytes = slice
        .get_mapped_range()
        .map_err(|e| ReadbackError::Map(e.to_string()))?
        .to_vec();
    buffer.unmap();
    Ok(bytes)
}

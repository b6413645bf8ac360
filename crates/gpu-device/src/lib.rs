//! The wgpu seam shared by the GPU crates (`gesture-gpu`'s generator, `avatar`'s renderer):
//!
//! - [`headless_device`]: one device without a window for the CLI, the benchmarks and the
//!   tests (the web app brings its own device from the page);
//! - [`map_read`]: the one buffer read-back. It is async so that the browser can await it
//!   without blocking its worker (WebGPU resolves a mapping only after control returns to the
//!   event loop); native callers block on it with [`map_read_blocking`] or [`read_bytes`].
//!
//! GPU modules take `(device, queue)` from their caller; only this crate creates them.

mod device;
mod readback;

pub use device::{headless_device, DeviceError, DeviceOptions, HeadlessDevice};
pub use readback::{map_read, map_read_blocking, read_bytes, ReadbackError};

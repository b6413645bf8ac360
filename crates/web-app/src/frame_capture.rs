//! The frames of a recording: the avatar view's own texture, copied out after each frame is
//! drawn and read back asynchronously, then painted into a 2D canvas whose stream the recorder
//! encodes.
//!
//! Why not the page canvas's own stream: capturing a WebGPU canvas makes the browser read the
//! whole canvas back every frame, synchronously, and on a software adapter that halves the
//! page's frame rate even with no encoder attached, while a 2D canvas fed with `putImageData`
//! costs next to nothing to capture. The view texture is already drawn at the render scale, the
//! read-back is asynchronous (a frame is skipped rather than waited for), and the take shows the
//! avatar without the control panel.

use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;

use wasm_bindgen::{Clamped, JsCast};

/// Read-back buffers in flight: on a software adapter a map takes longer than a frame, and
/// with two buffers about a third of the frames found both busy; with three, none did.
const SLOTS: usize = 3;

/// A read-back buffer's state (an atomic: wgpu wants the map callback `Send`).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(u8)]
enum SlotState {
    Free,
    /// Copied into, waiting for its map.
    Pending,
    Mapped,
    Failed,
}

/// A [`SlotState`] shared with the map callback.
#[derive(Debug, Clone, Default)]
struct SharedState(Arc<AtomicU8>);

impl SharedState {
    fn get(&self) -> SlotState {
        match self.0.load(Ordering::Acquire) {
            1 => SlotState::Pending,
            2 => SlotState::Mapped,
            3 => SlotState::Failed,
            _ => SlotState::Free,
        }
    }

    fn set(&self, state: SlotState) {
        self.0.store(state as u8, Ordering::Release);
    }
}

struct Slot {
    buffer: wgpu::Buffer,
    /// The frame size the buffer holds, and its rows' stride in bytes.
    size_px: (u32, u32),
    padded_row: u32,
    state: SharedState,
    /// Order of the frame it holds, to paint frames in order.
    frame: u64,
}

/// The canvas a recording's video comes from and the read-backs that feed it.
///
/// The video keeps the size the view had when the recording started; a frame of another size
/// (the window or the panel changed) is scaled into it, its aspect kept.
pub struct FrameCapture {
    pub canvas: web_sys::HtmlCanvasElement,
    ctx: web_sys::CanvasRenderingContext2d,
    /// Where a frame lands before it is scaled into `canvas`.
    scratch: web_sys::HtmlCanvasElement,
    scratch_ctx: web_sys::CanvasRenderingContext2d,
    size_px: (u32, u32),
    slots: Vec<Slot>,
    frames: u64,
    /// The slot copied into by the frame being drawn, mapped once it is submitted.
    copied: Option<usize>,
    /// Frames that could not be captured (every read-back still busy, or a failed map).
    pub skipped: u64,
    /// Frames painted into the canvas.
    pub painted: u64,
}

impl FrameCapture {
    /// A capture of frames of `size_px` (the avatar view's texture as drawn now).
    pub fn new(size_px: (u32, u32)) -> Result<Self, String> {
        let size_px = (size_px.0.max(1), size_px.1.max(1));
        let (canvas, ctx) = canvas_2d(size_px)?;
        let (scratch, scratch_ctx) = canvas_2d(size_px)?;
        Ok(Self {
            canvas,
            ctx,
            scratch,
            scratch_ctx,
            size_px,
            slots: Vec::new(),
            frames: 0,
            copied: None,
            skipped: 0,
            painted: 0,
        })
    }

    /// Paints every frame whose read-back has arrived, oldest first, then records a copy of
    /// `texture` (`size_px`, the view's format) into `encoder` when a read-back buffer is free.
    pub fn copy(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        size_px: (u32, u32),
    ) {
        self.paint_arrived();
        self.copied = None;
        let (w, h) = (size_px.0.max(1), size_px.1.max(1));
        let padded_row = avatar::headless::padded_row_bytes(w);
        let buffer = || {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("recording frame"),
                size: u64::from(padded_row) * u64::from(h),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let free = self
            .slots
            .iter()
            .position(|s| matches!(s.state.get(), SlotState::Free | SlotState::Failed));
        let slot = match free {
            Some(i) => i,
            None if self.slots.len() < SLOTS => {
                self.slots.push(Slot {
                    buffer: buffer(),
                    size_px: (w, h),
                    padded_row,
                    state: SharedState::default(),
                    frame: 0,
                });
                self.slots.len() - 1
            }
            None => {
                self.skipped += 1;
                return;
            }
        };
        if self.slots[slot].size_px != (w, h) {
            self.slots[slot].buffer = buffer();
            self.slots[slot].size_px = (w, h);
            self.slots[slot].padded_row = padded_row;
        }
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &self.slots[slot].buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.frames += 1;
        self.slots[slot].frame = self.frames;
        self.slots[slot].state.set(SlotState::Pending);
        self.copied = Some(slot);
    }

    /// The size of the frames recorded (the view's when the recording started).
    pub fn size_px(&self) -> (u32, u32) {
        self.size_px
    }

    /// Frames copied out of the view so far.
    pub fn copied_frames(&self) -> u64 {
        self.frames
    }

    /// Asks for the map of the frame [`Self::copy`] recorded, after its encoder was submitted.
    pub fn submitted(&mut self) {
        let Some(slot) = self.copied.take() else {
            return;
        };
        let state = self.slots[slot].state.clone();
        self.slots[slot]
            .buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |result| {
                state.set(if result.is_ok() {
                    SlotState::Mapped
                } else {
                    SlotState::Failed
                });
            });
    }

    /// Paints the mapped frames into the canvas in order and frees their buffers.
    fn paint_arrived(&mut self) {
        let mut ready: Vec<usize> = (0..self.slots.len())
            .filter(|&i| self.slots[i].state.get() == SlotState::Mapped)
            .collect();
        ready.sort_by_key(|&i| self.slots[i].frame);
        for i in ready {
            let slot = &self.slots[i];
            let (w, h) = slot.size_px;
            let rgba: Option<Vec<u8>> =
                slot.buffer.slice(..).get_mapped_range().ok().map(|view| {
                    avatar::headless::unpad_rows(&view, slot.size_px, slot.padded_row)
                });
            slot.buffer.unmap();
            slot.state.set(SlotState::Free);
            match rgba.map(|rgba| self.paint((w, h), &rgba)) {
                Some(Ok(())) => self.painted += 1,
                _ => self.skipped += 1,
            }
        }
    }

    /// Puts one frame of `size_px` into the scratch canvas and scales it into the recording's.
    fn paint(&self, (w, h): (u32, u32), rgba: &[u8]) -> Result<(), wasm_bindgen::JsValue> {
        let image = web_sys::ImageData::new_with_u8_clamped_array_and_sh(Clamped(rgba), w, h)?;
        if (w, h) == self.size_px {
            return self.ctx.put_image_data(&image, 0.0, 0.0);
        }
        if (self.scratch.width(), self.scratch.height()) != (w, h) {
            self.scratch.set_width(w);
            self.scratch.set_height(h);
        }
        self.scratch_ctx.put_image_data(&image, 0.0, 0.0)?;
        let (cw, ch) = (f64::from(self.size_px.0), f64::from(self.size_px.1));
        let scale = (cw / f64::from(w)).min(ch / f64::from(h));
        let (dw, dh) = (f64::from(w) * scale, f64::from(h) * scale);
        self.ctx.set_fill_style_str("#090a0d");
        self.ctx.fill_rect(0.0, 0.0, cw, ch);
        self.ctx
            .draw_image_with_html_canvas_element_and_dw_and_dh(
                &self.scratch,
                (cw - dw) / 2.0,
                (ch - dh) / 2.0,
                dw,
                dh,
            )
    }
}

/// A detached 2D canvas of `size_px` and its context.
fn canvas_2d(
    (w, h): (u32, u32),
) -> Result<(web_sys::HtmlCanvasElement, web_sys::CanvasRenderingContext2d), String> {
    let document = web_sys::window()
        .and_then(|w| w.document())
        .ok_or("recording: no document")?;
    let canvas = document
        .create_element("canvas")
        .ok()
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        .ok_or("recording: cannot create a canvas")?;
    canvas.set_width(w);
    canvas.set_height(h);
    let ctx = canvas
        .get_context("2d")
        .ok()
        .flatten()
        .and_then(|c| c.dyn_into::<web_sys::CanvasRenderingContext2d>().ok())
        .ok_or("recording: no 2D canvas context")?;
    Ok((canvas, ctx))
}

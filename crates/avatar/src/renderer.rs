//! Either of the avatar's renderers behind one call: [`crate::gpu::AvatarRenderer`] where the
//! device has compute shaders, [`crate::fallback::FallbackRenderer`] where it has not (WebGL2).
//! The page and the headless frames both draw through it.

use glam::Mat4;

use crate::camera::View;
use crate::fallback::FallbackRenderer;
use crate::gpu::{AvatarRenderer, RenderError};
use crate::model::Avatar;

/// How the avatar is skinned and drawn (boxed: both are large).
pub enum Renderer {
    /// Compute skinning, textures and MSAA (WebGPU).
    Gpu(Box<AvatarRenderer>),
    /// CPU skinning and base colours in a plain pipeline (WebGL2).
    Fallback(Box<FallbackRenderer>),
}

impl Renderer {
    /// The WebGPU renderer with `samples` per pixel (see [`AvatarRenderer::with_samples`]).
    pub fn gpu(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        avatar: &Avatar,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Result<Self, RenderError> {
        AvatarRenderer::with_samples(device, queue, avatar, format, samples)
            .map(|r| Self::Gpu(Box::new(r)))
    }

    /// The fallback renderer.
    pub fn fallback(
        device: &wgpu::Device,
        avatar: &Avatar,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        FallbackRenderer::new(device, avatar, format).map(|r| Self::Fallback(Box::new(r)))
    }

    /// Records drawing `avatar` skinned with `palette` ([`Avatar::palette_matrices`]) seen
    /// through `view` into `target` (a view of a `size_px` texture of the renderer's format).
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        size_px: (u32, u32),
        avatar: &Avatar,
        palette: &[Mat4],
        view: &View,
    ) -> Result<(), RenderError> {
        match self {
            Renderer::Gpu(renderer) => {
                renderer.set_palette(queue, palette)?;
                let aspect = size_px.0 as f32 / size_px.1.max(1) as f32;
                renderer.set_view(queue, view, aspect);
                renderer.encode(device, encoder, target, size_px.0, size_px.1);
            }
            Renderer::Fallback(renderer) => renderer.encode(
                device, queue, encoder, target, size_px, avatar, palette, view,
            ),
        }
        Ok(())
    }
}

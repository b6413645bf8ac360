//! The avatar drawn into an offscreen texture that a paint callback shows in egui's pass
//! ([`crate::view_blit`]).
//!
//! Why render-to-texture rather than drawing in the callback: the avatar crate's renderer opens
//! its own render pass (MSAA, depth, resolve into the caller's view), which a paint callback
//! (handed egui's already-open pass) cannot host. The texture has the avatar crate's headless
//! format (`Rgba8UnormSrgb`). Without compute shaders (WebGL2) the avatar is skinned on the
//! CPU instead ([`avatar::fallback`]).

use std::rc::Rc;

use avatar::camera::View;
use avatar::pose::JointRotations;
use avatar::renderer::Renderer;
use avatar::{Avatar, Retarget};

use crate::frame_capture::FrameCapture;
use crate::view_blit::Picture;

/// Colour format of the offscreen target.
const FORMAT: wgpu::TextureFormat = avatar::headless::FORMAT;
/// Largest side of the offscreen target, so a huge window cannot request a huge texture.
const MAX_SIDE_PX: u32 = 2048;

/// The offscreen colour target of one size, bound for the paint callback.
struct Target {
    size_px: (u32, u32),
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    picture: Picture,
}

/// An avatar file as loaded: its bytes (for the animated glTF export), the avatar and its
/// retargeting.
pub struct AvatarFile {
    pub bytes: Vec<u8>,
    pub avatar: Avatar,
    pub retarget: Retarget,
}

/// One loaded avatar: geometry on the GPU, its retargeting and framing.
pub struct Scene {
    file: Rc<AvatarFile>,
    renderer: Renderer,
    /// Camera for the current aspect ratio (recomputed when the aspect changes).
    view: Option<(f32, View)>,
    target: Option<Target>,
}

impl Scene {
    /// Loads a `.glb`, retargets the model's joints onto it and uploads it; `compute` picks
    /// GPU skinning, drawn with `samples` per pixel (1 or 4). Every failure is a readable
    /// message (bad file, no skin, unmappable skeleton, too-large textures).
    pub fn load(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        glb: &[u8],
        name: &str,
        compute: bool,
        samples: u32,
    ) -> Result<Self, String> {
        let avatar =
            avatar::load_glb(glb).map_err(|e| format!("{name}: not a usable avatar: {e}"))?;
        let retarget = Retarget::new(&avatar, None)
            .map_err(|e| format!("{name}: cannot retarget the gesture skeleton: {e}"))?;
        let renderer = if compute {
            Renderer::gpu(device, queue, &avatar, FORMAT, samples)
        } else {
            Renderer::fallback(device, &avatar, FORMAT)
        }
        .map_err(|e| format!("{name}: cannot draw it: {e}"))?;
        Ok(Self {
            file: Rc::new(AvatarFile {
                bytes: glb.to_vec(),
                avatar,
                retarget,
            }),
            renderer,
            view: None,
            target: None,
        })
    }

    /// The avatar file shown (shared with the exports).
    pub fn file(&self) -> Rc<AvatarFile> {
        self.file.clone()
    }

    /// Skins and draws the avatar in `rotations` at `width_px` x `height_px` (clamped to the
    /// device's limit) and returns the picture for the paint callback (valid until the next
    /// call) with the size it was drawn at; a recording's `capture` gets a copy of the frame.
    pub fn render(
        &mut self,
        state: &egui_wgpu::RenderState,
        rotations: &JointRotations,
        width_px: u32,
        height_px: u32,
        mut capture: Option<&mut FrameCapture>,
    ) -> Result<(Picture, (u32, u32)), String> {
        let (w, h) = (
            width_px.clamp(1, MAX_SIDE_PX),
            height_px.clamp(1, MAX_SIDE_PX),
        );
        let device = &state.device;
        let aspect = w as f32 / h as f32;
        let view = match self.view {
            Some((a, v)) if (a - aspect).abs() < 1e-3 => v,
            _ => {
                let v = avatar::headless::rest_view(&self.file.avatar, &self.file.retarget, aspect);
                self.view = Some((aspect, v));
                v
            }
        };
        if self.target.as_ref().is_none_or(|t| t.size_px != (w, h)) {
            self.target = Some(Self::make_target(state, w, h)?);
        }
        let Some(target) = self.target.as_ref() else {
            return Err("no render target".to_string());
        };
        let locals = self.file.retarget.pose(&self.file.avatar, rotations);
        let world = self.file.avatar.world_matrices(&locals);
        let palette = self.file.avatar.palette_matrices(&world);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("avatar frame"),
        });
        self.renderer
            .encode(
                device,
                &state.queue,
                &mut encoder,
                &target.view,
                (w, h),
                &self.file.avatar,
                &palette,
                &view,
            )
            .map_err(|e| e.to_string())?;
        if let Some(capture) = capture.as_deref_mut() {
            capture.copy(device, &mut encoder, &target.texture, (w, h));
        }
        state.queue.submit([encoder.finish()]);
        if let Some(capture) = capture {
            capture.submitted();
        }
        Ok((target.picture.clone(), (w, h)))
    }

    fn make_target(state: &egui_wgpu::RenderState, w: u32, h: u32) -> Result<Target, String> {
        let texture = state.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("avatar view"),
            size: wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            // COPY_SRC: a recording copies the frames out (`FrameCapture`).
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let picture = Picture::new(
            &state.device,
            &state.renderer.read().callback_resources,
            &view,
        )
        .ok_or("the view's blit pipeline is not installed")?;
        Ok(Target {
            size_px: (w, h),
            texture,
            view,
            picture,
        })
    }
}

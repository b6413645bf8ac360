//! Headless rendering: offscreen frames read back as RGBA, PNG encoding and contact sheets (a
//! grid of frames in one image). The device comes from the caller (`gpu_device::headless_device`
//! natively).

use std::path::Path;

use crate::camera::View;
use crate::gpu::RenderError;
use crate::model::Avatar;
use crate::pose::JointRotations;
use crate::renderer::Renderer;
use crate::retarget::Retarget;

/// The offscreen colour format (sRGB, so the shader's linear colours are encoded for PNG).
pub const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// An 8-bit RGBA image, rows top to bottom.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba8: Vec<u8>,
}

impl Image {
    /// PNG bytes of the image.
    pub fn to_png(&self) -> Vec<u8> {
        let mut out = Vec::new();
        let mut encoder = png::Encoder::new(&mut out, self.width, self.height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Best);
        // Writing to memory cannot fail for a well-formed image.
        if let Ok(mut writer) = encoder.write_header() {
            let _ = writer.write_image_data(&self.rgba8);
        }
        out
    }

    /// Decodes an 8-bit RGB or RGBA PNG file.
    pub fn read_png(path: &Path) -> Result<Self, String> {
        let file = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
        decoder.set_transformations(png::Transformations::EXPAND);
        let mut reader = decoder
            .read_info()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader
            .next_frame(&mut buf)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        buf.truncate(info.buffer_size());
        let rgba8 = match info.color_type {
            png::ColorType::Rgba => buf,
            png::ColorType::Rgb => buf
                .chunks_exact(3)
                .flat_map(|c| [c[0], c[1], c[2], 255])
                .collect(),
            other => {
                return Err(format!(
                    "{}: unsupported PNG colour type {other:?}",
                    path.display()
                ))
            }
        };
        Ok(Self {
            width: info.width,
            height: info.height,
            rgba8,
        })
    }

    /// A grid of equally sized images, `columns` wide, on a dark background.
    pub fn contact_sheet(frames: &[Image], columns: usize) -> Option<Image> {
        let first = frames.first()?;
        let columns = columns.clamp(1, frames.len());
        let rows = frames.len().div_ceil(columns);
        let (w, h) = (first.width as usize, first.height as usize);
        let gap = 2;
        let width = columns * w + (columns - 1) * gap;
        let height = rows * h + (rows - 1) * gap;
        let mut rgba8 = [20u8, 20, 24, 255].repeat(width * height);
        for (i, frame) in frames.iter().enumerate() {
            if frame.width as usize != w || frame.height as usize != h {
                return None;
            }
            let (cx, cy) = ((i % columns) * (w + gap), (i / columns) * (h + gap));
            for y in 0..h {
                let src = &frame.rgba8[y * w * 4..(y + 1) * w * 4];
                let at = ((cy + y) * width + cx) * 4;
                rgba8[at..at + w * 4].copy_from_slice(src);
            }
        }
        Some(Image {
            width: width as u32,
            height: height as u32,
            rgba8,
        })
    }
}

/// A view framing the avatar's upper body for speech gestures: the figure in the rest pose
/// (arms at the sides, hanging hands included), widened so that both arms raised straight to
/// shoulder height, halfway between sideways and forward, still fit across. Arms stretched
/// further sideways (the T-pose) may reach past the picture's sides.
pub fn rest_view(avatar: &Avatar, retarget: &Retarget, aspect: f32) -> View {
    let skinned = |rotations: &JointRotations| -> Vec<glam::Vec3> {
        let locals = retarget.pose(avatar, rotations);
        let palette = avatar.palette_matrices(&avatar.world_matrices(&locals));
        avatar
            .primitives
            .iter()
            .flat_map(|p| crate::skin_cpu::skin(&p.vertices, &palette))
            .map(|s| s.position)
            .collect()
    };
    let rest = skinned(&crate::pose::rest());
    // The picture's bottom: a quarter torso below the hips, or lower where the hanging hands
    // reach further down.
    let torso = retarget.hips.distance(retarget.head).max(1e-4);
    let arm = arm_vertices(avatar, retarget);
    let lowest_hand = rest
        .iter()
        .zip(&arm)
        .filter(|(_, &on_arm)| on_arm)
        .map(|(p, _)| (*p - retarget.hips).dot(retarget.up))
        .fold(f32::MAX, f32::min);
    let floor = (-0.25 * torso).min(lowest_hand);
    // The reach widens the picture but does not push the camera back: its hands are moved
    // onto the plane of the hips (a gesture's hands come forward, not out of the picture).
    let mut points = rest;
    points.extend(
        skinned(&reach_pose())
            .into_iter()
            .map(|p| p - retarget.forward * (p - retarget.hips).dot(retarget.forward)),
    );
    View::fit_above(retarget, &points, floor, aspect)
}

/// Both arms straight at shoulder height, each halfway between sideways and forward: the reach
/// of a broad gesture that [`rest_view`] keeps in the picture.
fn reach_pose() -> JointRotations {
    let mut r = crate::pose::T_POSE;
    let forward = std::f32::consts::FRAC_PI_4;
    for (name, angle) in [("LeftArm", -forward), ("RightArm", forward)] {
        if let Some(j) = gesture_model::skeleton::model_joint_index(name) {
            // R_y(-a) turns the left arm (-X) toward -Z (forward); the right arm mirrors it.
            r[j] = glam::Quat::from_rotation_y(angle);
        }
    }
    r
}

/// Per vertex of all primitives, in order: whether it mostly follows an upper arm or a bone
/// below one (forearm, hand, fingers).
fn arm_vertices(avatar: &Avatar, retarget: &Retarget) -> Vec<bool> {
    let roots: Vec<usize> = ["LeftArm", "RightArm"]
        .iter()
        .filter_map(|name| gesture_model::skeleton::model_joint_index(name))
        .filter_map(|j| retarget.map[j])
        .collect();
    let on_arm: Vec<bool> = (0..avatar.nodes.len())
        .map(|mut node| loop {
            if roots.contains(&node) {
                break true;
            }
            match avatar.nodes[node].parent {
                Some(p) if p != node => node = p,
                _ => break false,
            }
        })
        .collect();
    avatar
        .primitives
        .iter()
        .flat_map(|p| p.vertices.iter())
        .map(|v| {
            let (k, _) = v
                .weights
                .iter()
                .enumerate()
                .fold(
                    (0, f32::MIN),
                    |best, (k, &w)| if w > best.1 { (k, w) } else { best },
                );
            let last = avatar.palette.len().saturating_sub(1);
            avatar
                .palette
                .get((v.joints[k] as usize).min(last))
                .is_some_and(|entry| on_arm.get(entry.node).copied().unwrap_or(false))
        })
        .collect()
}

/// Bytes per row of a texture copy of `width_px` RGBA8 pixels, padded to wgpu's alignment.
pub fn padded_row_bytes(width_px: u32) -> u32 {
    (width_px * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// The RGBA8 pixels of a `size_px` picture copied out with rows `padded_row` bytes apart,
/// rows packed.
pub fn unpad_rows(bytes: &[u8], (width_px, height_px): (u32, u32), padded_row: u32) -> Vec<u8> {
    let row = (width_px * 4) as usize;
    let mut rgba8 = Vec::with_capacity(row * height_px as usize);
    for y in 0..height_px as usize {
        let start = y * padded_row as usize;
        rgba8.extend_from_slice(&bytes[start..start + row]);
    }
    rgba8
}

/// An offscreen colour texture of [`FORMAT`] and the buffer its pixels are read back through.
pub struct OffscreenTarget {
    width: u32,
    height: u32,
    texture: wgpu::Texture,
    readback: wgpu::Buffer,
    padded_row: u32,
}

impl OffscreenTarget {
    /// A `width` x `height` target.
    pub fn new(device: &wgpu::Device, (width, height): (u32, u32)) -> Self {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen avatar"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let padded_row = padded_row_bytes(width);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("offscreen readback"),
            size: u64::from(padded_row) * u64::from(height),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            width,
            height,
            texture,
            readback,
            padded_row,
        }
    }

    /// Width and height in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Width over height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height.max(1) as f32
    }

    /// A view to draw into.
    pub fn view(&self) -> wgpu::TextureView {
        self.texture.create_view(&Default::default())
    }

    /// Submits `encoder` (which drew into [`Self::view`]) with a copy of the picture, and reads
    /// the picture back.
    pub fn read(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        mut encoder: wgpu::CommandEncoder,
    ) -> Result<Image, RenderError> {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.padded_row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
        queue.submit([encoder.finish()]);
        let bytes = gpu_device::read_bytes(device, &self.readback)?;
        let rgba8 = unpad_rows(&bytes, (self.width, self.height), self.padded_row);
        Ok(Image {
            width: self.width,
            height: self.height,
            rgba8,
        })
    }
}

/// An avatar ready to render offscreen: renderer, retargeting and a colour target.
pub struct OffscreenAvatar {
    pub avatar: Avatar,
    pub retarget: Retarget,
    pub renderer: Renderer,
    pub view: View,
    target: OffscreenTarget,
}

impl OffscreenAvatar {
    /// Sets up rendering of `avatar` at `width` x `height`, framed on its upper body.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        avatar: Avatar,
        retarget: Retarget,
        width: u32,
        height: u32,
    ) -> Result<Self, RenderError> {
        Self::with_samples(
            device,
            queue,
            avatar,
            retarget,
            (width, height),
            crate::gpu::MSAA_SAMPLES,
        )
    }

    /// As [`Self::new`], drawn with `samples` per pixel (see [`crate::gpu::AvatarRenderer::with_samples`]).
    pub fn with_samples(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        avatar: Avatar,
        retarget: Retarget,
        size: (u32, u32),
        samples: u32,
    ) -> Result<Self, RenderError> {
        let renderer = Renderer::gpu(device, queue, &avatar, FORMAT, samples)?;
        Ok(Self::framed(device, avatar, retarget, size, renderer))
    }

    /// As [`Self::new`], drawn by the WebGL2 fallback ([`crate::fallback::FallbackRenderer`]), as the page
    /// draws where there are no compute shaders.
    pub fn fallback(
        device: &wgpu::Device,
        avatar: Avatar,
        retarget: Retarget,
        size: (u32, u32),
    ) -> Result<Self, RenderError> {
        let renderer = Renderer::fallback(device, &avatar, FORMAT)?;
        Ok(Self::framed(device, avatar, retarget, size, renderer))
    }

    fn framed(
        device: &wgpu::Device,
        avatar: Avatar,
        retarget: Retarget,
        size: (u32, u32),
        renderer: Renderer,
    ) -> Self {
        let target = OffscreenTarget::new(device, size);
        let view = rest_view(&avatar, &retarget, target.aspect());
        Self {
            avatar,
            retarget,
            renderer,
            view,
            target,
        }
    }

    /// Renders the avatar in the model pose `rotations` and reads the picture back.
    pub fn render(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        rotations: &JointRotations,
    ) -> Result<Image, RenderError> {
        let locals = self.retarget.pose(&self.avatar, rotations);
        let world = self.avatar.world_matrices(&locals);
        let palette = self.avatar.palette_matrices(&world);
        let view = self.target.view();
        let size = self.target.size();
        let mut encoder = device.create_command_encoder(&Default::default());
        self.renderer.encode(
            device,
            queue,
            &mut encoder,
            &view,
            size,
            &self.avatar,
            &palette,
            &self.view,
        )?;
        self.target.read(device, queue, encoder)
    }
}

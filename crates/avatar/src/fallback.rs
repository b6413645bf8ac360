//! The avatar for devices without compute shaders (WebGL2): skinned on the CPU
//! ([`crate::skin_cpu`], the GPU kernel's reference) and drawn with one plain render pipeline
//! (`shaders/avatar_fallback.wgsl`).
//!
//! [`crate::gpu::AvatarRenderer`] skins in a compute shader, which WebGL2 lacks. This path keeps
//! the page animating in browsers without WebGPU; it draws base colours only (no textures, no
//! MSAA, no backdrop), which is enough to see the gestures.

use bytemuck::{Pod, Zeroable};
use glam::Mat4;
use wgpu::util::DeviceExt;

use crate::camera::View;
use crate::gpu::{
    attachment, begin_pass, depth_state, opaque_target, uniform_group, ColorTarget, RenderError,
};
use crate::model::Avatar;

const SHADER: &str = include_str!("../../../shaders/avatar_fallback.wgsl");
/// The colour the picture is cleared to (linear RGB), behind the avatar.
pub const CLEAR_COLOR: wgpu::Color = wgpu::Color {
    r: 0.035,
    g: 0.04,
    b: 0.05,
    a: 1.0,
};

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct FallbackVertex {
    position: [f32; 3],
    normal: [f32; 3],
    /// Base colour (rgb) and whether it is lit (w: 1 lit, 0 unlit).
    color: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct SceneUniform {
    view_proj: [[f32; 4]; 4],
    key_dir: [f32; 4],
    fill_dir: [f32; 4],
    up: [f32; 4],
}

/// GPU resources of the CPU-skinned avatar.
pub struct FallbackRenderer {
    pipeline: wgpu::RenderPipeline,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    scene: wgpu::Buffer,
    scene_group: wgpu::BindGroup,
    /// Base colour and lighting of every vertex, in upload order.
    colors: Vec<[f32; 4]>,
    depth: Option<((u32, u32), wgpu::TextureView)>,
    upload: Vec<FallbackVertex>,
}

impl FallbackRenderer {
    /// Uploads the avatar's triangles and base colours and builds the pipeline for colour
    /// targets of `format`.
    pub fn new(
        device: &wgpu::Device,
        avatar: &Avatar,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        let mut colors = Vec::with_capacity(avatar.vertex_count());
        let mut indices: Vec<u32> = Vec::new();
        for primitive in &avatar.primitives {
            let base = colors.len() as u32;
            let c = avatar
                .materials
                .get(primitive.material)
                .map_or([0.8, 0.8, 0.8, 1.0], |m| {
                    let lit = if m.unlit { 0.0 } else { 1.0 };
                    [m.base_color[0], m.base_color[1], m.base_color[2], lit]
                });
            colors.extend(std::iter::repeat_n(c, primitive.vertices.len()));
            indices.extend(primitive.indices.iter().map(|i| base + i));
        }
        if colors.is_empty() || indices.is_empty() {
            return Err(RenderError::Empty);
        }
        let vertices = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("fallback avatar vertices"),
            size: (colors.len() * std::mem::size_of::<FallbackVertex>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let index_buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("fallback avatar indices"),
            contents: bytemuck::cast_slice(&indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let scene = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("fallback scene"),
            size: std::mem::size_of::<SceneUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("avatar_fallback"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let (layout, scene_group) = uniform_group(device, "fallback scene", &scene);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("fallback avatar"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("fallback avatar"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<FallbackVertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
                })],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &opaque_target(format),
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(depth_state(true, wgpu::CompareFunction::Less)),
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        Ok(Self {
            pipeline,
            vertices,
            indices: index_buf,
            index_count: indices.len() as u32,
            scene,
            scene_group,
            upload: Vec::with_capacity(colors.len()),
            colors,
            depth: None,
        })
    }

    /// Skins the avatar with `palette` ([`Avatar::palette_matrices`]) on the CPU and records its
    /// drawing into `target` (a view of a `size_px` texture of the renderer's format).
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
    ) {
        self.upload.clear();
        let mut colors = self.colors.iter();
        for primitive in &avatar.primitives {
            for v in &primitive.vertices {
                let s = crate::skin_cpu::skin_vertex(v, palette);
                self.upload.push(FallbackVertex {
                    position: s.position.to_array(),
                    normal: s.normal.to_array(),
                    color: colors.next().copied().unwrap_or([0.8, 0.8, 0.8, 1.0]),
                });
            }
        }
        queue.write_buffer(&self.vertices, 0, bytemuck::cast_slice(&self.upload));
        let aspect = size_px.0 as f32 / size_px.1.max(1) as f32;
        let uniform = SceneUniform {
            view_proj: view.view_proj(aspect).to_cols_array_2d(),
            key_dir: view.key_dir.extend(0.0).to_array(),
            fill_dir: view.fill_dir.extend(0.0).to_array(),
            up: view.up.extend(0.0).to_array(),
        };
        queue.write_buffer(&self.scene, 0, bytemuck::bytes_of(&uniform));
        if self.depth.as_ref().is_none_or(|(s, _)| *s != size_px) {
            let depth = attachment(
                device,
                size_px,
                1,
                crate::gpu::DEPTH_FORMAT,
                "fallback depth",
            );
            self.depth = Some((size_px, depth));
        }
        let Some((_, depth)) = self.depth.as_ref() else {
            return;
        };
        let color = ColorTarget {
            view: target,
            resolve_target: None,
            clear: CLEAR_COLOR,
            store: wgpu::StoreOp::Store,
        };
        let mut pass = begin_pass(encoder, "fallback avatar", color, depth);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.scene_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..self.index_count, 0, 0..1);
    }
}

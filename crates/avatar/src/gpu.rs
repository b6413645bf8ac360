//! Skinning and drawing the avatar with wgpu; the caller owns the device, queue and target.
//!
//! Each frame: the joint-matrix palette goes to a storage buffer, a compute pass
//! (`shaders/skin_lbs.wgsl`, one thread per vertex) writes skinned positions and normals into a
//! buffer, and a render pass draws the gradient backdrop and then the avatar from that buffer
//! (`shaders/avatar_mesh.wgsl`) with 4x MSAA and a depth buffer, resolving into the caller's
//! view. The renderer takes the colour format from the caller, so the same code draws to a
//! browser canvas or to an offscreen texture (see [`crate::headless`]).

use bytemuck::{Pod, Zeroable};
use glam::Mat4;
use wgpu::util::DeviceExt;

use crate::camera::View;
use crate::model::Avatar;
use crate::skin_cpu::Skinned;

/// Samples per pixel of the colour and depth targets by default ([`AvatarRenderer::new`]).
pub const MSAA_SAMPLES: u32 = 4;
pub(crate) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Vertices per skinning workgroup (`@workgroup_size` in the shader).
const SKIN_WORKGROUP: u32 = 64;
const MAX_GROUPS_X: u32 = 65535;

const SKIN_WGSL: &str = include_str!("../../../shaders/skin_lbs.wgsl");
const MESH_WGSL: &str = include_str!("../../../shaders/avatar_mesh.wgsl");
const BACKGROUND_WGSL: &str = include_str!("../../../shaders/avatar_background.wgsl");

/// Why the renderer could not be built or used.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("the avatar has no vertices to draw")]
    Empty,
    #[error("palette has {given} matrices, the avatar needs {expected}")]
    PaletteLength { given: usize, expected: usize },
    #[error("texture {index} is {width}x{height}, beyond the device limit {limit}")]
    TextureTooLarge {
        index: usize,
        width: u32,
        height: u32,
        limit: u32,
    },
    #[error(transparent)]
    Readback(#[from] gpu_device::ReadbackError),
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct GpuSourceVertex {
    position: [f32; 4],
    normal: [f32; 4],
    joints: [u32; 4],
    weights: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct GpuSkinnedVertex {
    position: [f32; 4],
    normal: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct SkinParams {
    vertex_count: u32,
    palette_len: u32,
    _pad: [u32; 2],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct SceneUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    key_dir: [f32; 4],
    fill_dir: [f32; 4],
    rim_dir: [f32; 4],
    up: [f32; 4],
}

/// A material's uniform (`MaterialParams` in `avatar_mesh.wgsl`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct MaterialParams {
    /// Linear RGBA factor.
    base_color: [f32; 4],
    /// x: 1 to light the material, 0 to draw its base colour as it is ([`Material::unlit`]).
    ///
    /// [`Material::unlit`]: crate::model::Material::unlit
    lit: [f32; 4],
}

/// One indexed draw of a primitive.
struct Draw {
    first_index: u32,
    index_count: u32,
    base_vertex: i32,
    material: wgpu::BindGroup,
}

/// Colour (multisampled, resolved into the caller's view; none with one sample) and depth
/// targets of one size and format.
struct Targets {
    size: (u32, u32),
    color: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
}

/// GPU resources to skin and draw one avatar.
pub struct AvatarRenderer {
    format: wgpu::TextureFormat,
    samples: u32,
    vertex_count: u32,
    palette_len: usize,
    palette: wgpu::Buffer,
    skinned: wgpu::Buffer,
    uvs: wgpu::Buffer,
    indices: wgpu::Buffer,
    scene: wgpu::Buffer,
    skin_pipeline: wgpu::ComputePipeline,
    skin_group: wgpu::BindGroup,
    mesh_pipeline: wgpu::RenderPipeline,
    background_pipeline: wgpu::RenderPipeline,
    scene_group: wgpu::BindGroup,
    draws: Vec<Draw>,
    targets: Option<Targets>,
}

fn mat4_cols(m: Mat4) -> [[f32; 4]; 4] {
    m.to_cols_array_2d()
}

impl AvatarRenderer {
    /// Uploads the avatar's geometry, materials and textures and builds the pipelines for
    /// colour targets of `format`, drawn with [`MSAA_SAMPLES`] samples per pixel.
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        avatar: &Avatar,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        Self::with_samples(device, queue, avatar, format, MSAA_SAMPLES)
    }

    /// As [`Self::new`], with `samples` per pixel (1 or 4: what every WebGPU device supports).
    /// On software rasterisers each sample costs nearly as much as a pixel, so they draw with
    /// one.
    pub fn with_samples(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        avatar: &Avatar,
        format: wgpu::TextureFormat,
        samples: u32,
    ) -> Result<Self, RenderError> {
        let samples = if samples <= 1 { 1 } else { MSAA_SAMPLES };
        let mut source = Vec::with_capacity(avatar.vertex_count());
        let mut uvs: Vec<[f32; 2]> = Vec::with_capacity(avatar.vertex_count());
        let mut indices = Vec::new();
        let mut ranges = Vec::new();
        for primitive in &avatar.primitives {
            let base_vertex = source.len() as i32;
            let first_index = indices.len() as u32;
            for v in &primitive.vertices {
                source.push(GpuSourceVertex {
                    position: v.position.extend(1.0).to_array(),
                    normal: v.normal.extend(0.0).to_array(),
                    joints: v.joints,
                    weights: v.weights,
                });
                uvs.push(v.uv);
            }
            indices.extend_from_slice(&primitive.indices);
            ranges.push((
                first_index,
                primitive.indices.len() as u32,
                base_vertex,
                primitive.material,
            ));
        }
        if source.is_empty() || indices.is_empty() {
            return Err(RenderError::Empty);
        }
        let vertex_count = source.len() as u32;
        let palette_len = avatar.palette.len().max(1);

        let storage = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let source_buf = storage(
            "avatar source vertices",
            bytemuck::cast_slice(&source),
            wgpu::BufferUsages::STORAGE,
        );
        let palette = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("avatar joint palette"),
            size: (palette_len * 64) as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let identity = vec![mat4_cols(Mat4::IDENTITY); palette_len];
        queue.write_buffer(&palette, 0, bytemuck::cast_slice(&identity));
        let skinned = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("avatar skinned vertices"),
            size: u64::from(vertex_count) * std::mem::size_of::<GpuSkinnedVertex>() as u64,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::VERTEX
                | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let params = SkinParams {
            vertex_count,
            palette_len: palette_len as u32,
            _pad: [0; 2],
        };
        let params_buf = storage(
            "avatar skin params",
            bytemuck::bytes_of(&params),
            wgpu::BufferUsages::UNIFORM,
        );
        let uv_buf = storage(
            "avatar uvs",
            bytemuck::cast_slice(&uvs),
            wgpu::BufferUsages::VERTEX,
        );
        let index_buf = storage(
            "avatar indices",
            bytemuck::cast_slice(&indices),
            wgpu::BufferUsages::INDEX,
        );
        let scene = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("avatar scene"),
            size: std::mem::size_of::<SceneUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });

        // Skinning pipeline.
        let skin_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("skin_lbs.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SKIN_WGSL.into()),
        });
        let skin_pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("avatar skinning"),
            layout: None,
            module: &skin_module,
            entry_point: Some("skin"),
            compilation_options: Default::default(),
            cache: None,
        });
        let skin_layout = skin_pipeline.get_bind_group_layout(0);
        let skin_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("avatar skinning"),
            layout: &skin_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: palette.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: source_buf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: skinned.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: params_buf.as_entire_binding(),
                },
            ],
        });

        // Mesh pipeline.
        let (scene_layout, scene_group) = uniform_group(device, "avatar scene", &scene);
        let [texture_entry, sampler_entry] = sampled_texture_entries(1);
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("avatar material"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture_entry,
                sampler_entry,
            ],
        });
        let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("avatar mesh"),
            bind_group_layouts: &[Some(&scene_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let mesh_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("avatar_mesh.wgsl"),
            source: wgpu::ShaderSource::Wgsl(MESH_WGSL.into()),
        });
        let multisample = wgpu::MultisampleState {
            count: samples,
            mask: !0,
            alpha_to_coverage_enabled: false,
        };
        let mesh_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("avatar mesh"),
            layout: Some(&mesh_layout),
            vertex: wgpu::VertexState {
                module: &mesh_module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<GpuSkinnedVertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4],
                    }),
                    Some(wgpu::VertexBufferLayout {
                        array_stride: 8,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![2 => Float32x2],
                    }),
                ],
            },
            // Double-sided: many avatars have open or single-sided parts; the shader flips
            // back-facing normals.
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(depth_state(true, wgpu::CompareFunction::Less)),
            multisample,
            fragment: Some(wgpu::FragmentState {
                module: &mesh_module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &opaque_target(format),
            }),
            multiview_mask: None,
            cache: None,
        });
        let background_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("avatar_background.wgsl"),
            source: wgpu::ShaderSource::Wgsl(BACKGROUND_WGSL.into()),
        });
        let background_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("avatar background"),
            bind_group_layouts: &[],
            immediate_size: 0,
        });
        let background_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("avatar background"),
            layout: Some(&background_layout),
            vertex: wgpu::VertexState {
                module: &background_module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: Default::default(),
            depth_stencil: Some(depth_state(false, wgpu::CompareFunction::Always)),
            multisample,
            fragment: Some(wgpu::FragmentState {
                module: &background_module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &opaque_target(format),
            }),
            multiview_mask: None,
            cache: None,
        });

        // Materials: a white 1x1 texture stands in where a material has none.
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("avatar base colour"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let limit = device.limits().max_texture_dimension_2d;
        let mut texture_views = Vec::with_capacity(avatar.textures.len() + 1);
        let white = crate::model::Texture {
            width: 1,
            height: 1,
            rgba8: vec![255; 4],
        };
        for (index, texture) in avatar
            .textures
            .iter()
            .chain(std::iter::once(&white))
            .enumerate()
        {
            if texture.width > limit || texture.height > limit {
                return Err(RenderError::TextureTooLarge {
                    index,
                    width: texture.width,
                    height: texture.height,
                    limit,
                });
            }
            let tex = device.create_texture_with_data(
                queue,
                &wgpu::TextureDescriptor {
                    label: Some("avatar texture"),
                    size: wgpu::Extent3d {
                        width: texture.width,
                        height: texture.height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::Rgba8UnormSrgb,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                },
                wgpu::util::TextureDataOrder::LayerMajor,
                &texture.rgba8,
            );
            texture_views.push(tex.create_view(&Default::default()));
        }
        let white_view = texture_views.len() - 1;
        let draws = ranges
            .into_iter()
            .map(|(first_index, index_count, base_vertex, material)| {
                let m = avatar.materials.get(material).cloned().unwrap_or_default();
                let view = m
                    .base_color_texture
                    .filter(|&t| t < white_view)
                    .unwrap_or(white_view);
                let params = MaterialParams {
                    base_color: m.base_color,
                    lit: [if m.unlit { 0.0 } else { 1.0 }, 0.0, 0.0, 0.0],
                };
                let uniform = storage(
                    "avatar material",
                    bytemuck::bytes_of(&params),
                    wgpu::BufferUsages::UNIFORM,
                );
                let material = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("avatar material"),
                    layout: &material_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: uniform.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&texture_views[view]),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::Sampler(&sampler),
                        },
                    ],
                });
                Draw {
                    first_index,
                    index_count,
                    base_vertex,
                    material,
                }
            })
            .collect();

        Ok(Self {
            format,
            samples,
            vertex_count,
            palette_len,
            palette,
            skinned,
            uvs: uv_buf,
            indices: index_buf,
            scene,
            skin_pipeline,
            skin_group,
            mesh_pipeline,
            background_pipeline,
            scene_group,
            draws,
            targets: None,
        })
    }

    /// Number of vertices skinned per frame.
    pub fn vertex_count(&self) -> u32 {
        self.vertex_count
    }

    /// Uploads the joint-matrix palette ([`Avatar::palette_matrices`]) for the next frame.
    pub fn set_palette(&self, queue: &wgpu::Queue, palette: &[Mat4]) -> Result<(), RenderError> {
        if palette.len() != self.palette_len {
            return Err(RenderError::PaletteLength {
                given: palette.len(),
                expected: self.palette_len,
            });
        }
        let cols: Vec<[[f32; 4]; 4]> = palette.iter().map(|&m| mat4_cols(m)).collect();
        queue.write_buffer(&self.palette, 0, bytemuck::cast_slice(&cols));
        Ok(())
    }

    /// Sets the camera and lights for the next frame.
    pub fn set_view(&self, queue: &wgpu::Queue, view: &View, aspect: f32) {
        let uniform = SceneUniform {
            view_proj: mat4_cols(view.view_proj(aspect)),
            eye: view.eye.extend(1.0).to_array(),
            key_dir: view.key_dir.extend(0.0).to_array(),
            fill_dir: view.fill_dir.extend(0.0).to_array(),
            rim_dir: view.rim_dir.extend(0.0).to_array(),
            up: view.up.extend(0.0).to_array(),
        };
        queue.write_buffer(&self.scene, 0, bytemuck::bytes_of(&uniform));
    }

    /// Records the skinning pass alone (used by [`Self::encode`] and by the numeric tests).
    pub fn encode_skinning(&self, encoder: &mut wgpu::CommandEncoder) {
        let groups = self.vertex_count.div_ceil(SKIN_WORKGROUP);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("avatar skinning"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.skin_pipeline);
        pass.set_bind_group(0, &self.skin_group, &[]);
        pass.dispatch_workgroups(groups.min(MAX_GROUPS_X), groups.div_ceil(MAX_GROUPS_X), 1);
    }

    /// Records skinning and drawing into `target` (a view of a `width` x `height` texture of
    /// the renderer's format).
    pub fn encode(
        &mut self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        width: u32,
        height: u32,
    ) {
        self.encode_skinning(encoder);
        if self
            .targets
            .as_ref()
            .is_none_or(|t| t.size != (width, height))
        {
            self.targets = Some(self.make_targets(device, width, height));
        }
        let Some(targets) = self.targets.as_ref() else {
            return;
        };
        // Multisampled: draw into the MSAA target and resolve into `target`; else straight in.
        let (view, resolve_target, store) = match &targets.color {
            Some(msaa) => (msaa, Some(target), wgpu::StoreOp::Discard),
            None => (target, None, wgpu::StoreOp::Store),
        };
        let color = ColorTarget {
            view,
            resolve_target,
            clear: wgpu::Color::BLACK,
            store,
        };
        let mut pass = begin_pass(encoder, "avatar", color, &targets.depth);
        pass.set_pipeline(&self.background_pipeline);
        pass.draw(0..3, 0..1);
        pass.set_pipeline(&self.mesh_pipeline);
        pass.set_bind_group(0, &self.scene_group, &[]);
        pass.set_vertex_buffer(0, self.skinned.slice(..));
        pass.set_vertex_buffer(1, self.uvs.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        for draw in &self.draws {
            pass.set_bind_group(1, &draw.material, &[]);
            pass.draw_indexed(
                draw.first_index..draw.first_index + draw.index_count,
                draw.base_vertex,
                0..1,
            );
        }
    }

    fn make_targets(&self, device: &wgpu::Device, width: u32, height: u32) -> Targets {
        let size = (width, height);
        Targets {
            size,
            color: (self.samples > 1).then(|| {
                attachment(
                    device,
                    size,
                    self.samples,
                    self.format,
                    "avatar msaa colour",
                )
            }),
            depth: attachment(device, size, self.samples, DEPTH_FORMAT, "avatar depth"),
        }
    }

    /// Reads the skinned vertices back (after a submitted skinning pass), in upload order:
    /// the primitives' vertices one after another.
    pub fn read_skinned(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<Vec<Skinned>, RenderError> {
        let size = self.skinned.size();
        let staging = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("avatar skinned readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(&self.skinned, 0, &staging, 0, size);
        queue.submit([encoder.finish()]);
        let bytes = gpu_device::read_bytes(device, &staging)?;
        let vertices: &[GpuSkinnedVertex] = bytemuck::cast_slice(&bytes);
        Ok(vertices
            .iter()
            .map(|v| Skinned {
                position: glam::Vec4::from_array(v.position).truncate(),
                normal: glam::Vec4::from_array(v.normal).truncate(),
            })
            .collect())
    }
}

/// A bind group of one uniform buffer at binding 0, seen by the vertex and fragment stages (the
/// scene's camera and lights), and its layout.
pub(crate) fn uniform_group(
    device: &wgpu::Device,
    label: &str,
    buffer: &wgpu::Buffer,
) -> (wgpu::BindGroupLayout, wgpu::BindGroup) {
    let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout: &layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    });
    (layout, group)
}

/// The depth test of the avatar's pipelines ([`DEPTH_FORMAT`]).
pub(crate) fn depth_state(write: bool, compare: wgpu::CompareFunction) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// One colour target of `format`, written without blending.
pub(crate) fn opaque_target(format: wgpu::TextureFormat) -> [Option<wgpu::ColorTargetState>; 1] {
    [Some(wgpu::ColorTargetState {
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })]
}

/// A render attachment of `size` pixels, `samples` per pixel, viewed whole.
pub(crate) fn attachment(
    device: &wgpu::Device,
    (width, height): (u32, u32),
    samples: u32,
    format: wgpu::TextureFormat,
    label: &str,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: samples,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

/// The bind-group layout entries of a filterable 2D texture at `binding` and its sampler at
/// `binding + 1`, both read by the fragment stage (the avatar's base colour, the page's view
/// of the avatar picture).
pub fn sampled_texture_entries(binding: u32) -> [wgpu::BindGroupLayoutEntry; 2] {
    [
        wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: binding + 1,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
    ]
}

/// The colour attachment of an avatar pass: drawn into `view` (resolved into `resolve_target`
/// where multisampled), cleared to `clear` first.
pub(crate) struct ColorTarget<'a> {
    pub view: &'a wgpu::TextureView,
    pub resolve_target: Option<&'a wgpu::TextureView>,
    pub clear: wgpu::Color,
    pub store: wgpu::StoreOp,
}

/// Begins a render pass into `color` with the depth attachment `depth` (cleared, not kept).
pub(crate) fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    color: ColorTarget<'_>,
    depth: &wgpu::TextureView,
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color.view,
            depth_slice: None,
            resolve_target: color.resolve_target,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(color.clear),
                store: color.store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Discard,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}

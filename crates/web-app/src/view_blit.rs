//! The avatar's offscreen picture shown in egui's pass by a paint callback with a shader of
//! its own (`shaders/view_blit.wgsl`) rather than as an egui image.
//!
//! Why: egui's shader carries a second texture-filtering path behind a uniform branch, and
//! software rasterisers (SwiftShader, the adapter of every browser without GPU acceleration)
//! run both sides of it for every fragment; the avatar's picture covers two thirds of the
//! canvas, so drawing it through egui cost more than drawing the avatar. The figures are in
//! docs/PERFORMANCE.md.

use std::sync::Arc;

use egui::PaintCallbackInfo;
use egui_wgpu::{CallbackResources, CallbackTrait};

const BLIT_WGSL: &str = include_str!("../../../shaders/view_blit.wgsl");

/// The pipeline for egui's target format and the sampler, built once and kept in egui's
/// callback resources.
pub struct BlitPipeline {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl BlitPipeline {
    /// Builds the pipeline for `target_format` (egui's) and stores it in `resources`.
    pub fn install(
        device: &wgpu::Device,
        target_format: wgpu::TextureFormat,
        resources: &mut CallbackResources,
    ) {
        resources.insert(Self::new(device, target_format));
    }

    fn new(device: &wgpu::Device, target_format: wgpu::TextureFormat) -> Self {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view blit"),
            entries: &avatar::gpu::sampled_texture_entries(0),
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("view_blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(BLIT_WGSL.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("view blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let fragment_entry = if target_format.is_srgb() {
            "fs_linear_target"
        } else {
            "fs_gamma_target"
        };
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("view blit"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some(fragment_entry),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: target_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("view blit"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self {
            pipeline,
            layout,
            sampler,
        }
    }
}

/// The bind group that shows one picture (a view of an sRGB colour texture).
#[derive(Clone)]
pub struct Picture(Arc<wgpu::BindGroup>);

impl Picture {
    /// Binds `view`; `None` before [`BlitPipeline::install`] ran.
    pub fn new(
        device: &wgpu::Device,
        resources: &CallbackResources,
        view: &wgpu::TextureView,
    ) -> Option<Self> {
        let blit: &BlitPipeline = resources.get()?;
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view blit picture"),
            layout: &blit.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&blit.sampler),
                },
            ],
        });
        Some(Self(Arc::new(group)))
    }

    /// The paint callback that draws this picture over `rect`.
    pub fn paint(&self, rect: egui::Rect) -> egui::PaintCallback {
        egui_wgpu::Callback::new_paint_callback(rect, self.clone())
    }
}

impl CallbackTrait for Picture {
    fn paint(
        &self,
        _info: PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &CallbackResources,
    ) {
        // egui has set the viewport to the callback's rect: the triangle covers exactly it.
        let Some(blit) = resources.get::<BlitPipeline>() else {
            return;
        };
        render_pass.set_pipeline(&blit.pipeline);
        render_pass.set_bind_group(0, Some(self.0.as_ref()), &[]);
        render_pass.draw(0..3, 0..1);
    }
}

//! The batch path's dispatches as data: [`table`] lists the eight stages in order (kernel,
//! weight texture, buffers, grid), and [`build`] turns the list into pipelines and bind groups.
//! To add or reorder a stage, change the table (and [`crate::DISPATCHES_PER_BATCH`]).

use gesture_model::manifest::Architecture;

use crate::codegen::Form;
use crate::layout::{self, WeightFormat};
use crate::resources::bind_group;
use crate::{input, output, project, shaders};

/// Which generated kernel a stage runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Kernel {
    /// The input MLPs and GRU-1's folded noise and seed terms ([`crate::input`]).
    Input,
    /// A GRU layer's input projection ([`crate::project`]).
    Project(project::Shape),
    /// A GRU layer's recurrence, both directions ([`crate::recurrent`]).
    Recurrent,
    /// The direction sum and LayerNorm ([`crate::norm`]).
    LayerNorm,
    /// The output MLP ([`crate::output`]).
    Output,
}

impl Kernel {
    fn label(self) -> &'static str {
        match self {
            Kernel::Input => "generator_input",
            Kernel::Project(_) => "gru_project",
            Kernel::Recurrent => "gru_recurrent",
            Kernel::LayerNorm => "layer_norm",
            Kernel::Output => "generator_output",
        }
    }

    /// Whether the kernel streams its weights (and so reads the packed f16 texture where there
    /// is one). The recurrence, which loads its weights once into registers, stays on f32:
    /// with packed weights LLVM (lavapipe) redid the unpacking in every step.
    fn streams_weights(self) -> bool {
        !matches!(self, Kernel::Recurrent | Kernel::LayerNorm)
    }

    /// The kernel's WGSL, prelude included, for the model `a`.
    fn source(self, a: &Architecture, form: Form, subgroup_size: Option<usize>) -> String {
        match self {
            Kernel::Input => shaders::input(input::Widths::of(a), form),
            Kernel::Project(shape) => shaders::project(shape, form),
            Kernel::Recurrent => shaders::recurrent(a.gru_hidden, subgroup_size),
            Kernel::LayerNorm => shaders::layer_norm(a.chunk_frames, a.gru_hidden),
            Kernel::Output => shaders::output(a.gru_hidden, a.out_hidden, form),
        }
    }
}

/// A stage's grid: `x` workgroups along x and, along y, `ceil(y_per_chunk * batch / y_block)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Grid {
    pub x: u32,
    pub y_per_chunk: u32,
    pub y_block: u32,
}

impl Grid {
    /// `x` workgroups per chunk along x, one row of them per chunk.
    fn per_chunk(x: usize) -> Self {
        Self {
            x: x as u32,
            y_per_chunk: 1,
            y_block: 1,
        }
    }
}

/// One row of the stage table: the kernel, the buffers bound from binding 2 on (0 is the dims
/// uniform, 1 the weight texture) and the grid.
pub(crate) struct StageSpec<'a> {
    pub kernel: Kernel,
    pub buffers: Vec<&'a wgpu::Buffer>,
    pub grid: Grid,
}

/// The buffers the batch path's stages read and write.
pub(crate) struct StageBuffers<'a> {
    /// The two layers' `Layer` uniforms.
    pub layers: [&'a wgpu::Buffer; 2],
    /// The packed inputs (audio, noise, seed poses).
    pub inputs: &'a wgpu::Buffer,
    /// The audio MLP's per-frame features.
    pub x0: &'a wgpu::Buffer,
    /// GRU-1's folded noise and seed terms.
    pub gc: &'a wgpu::Buffer,
    /// The GRU input projections (both layers in turn).
    pub g: &'a wgpu::Buffer,
    /// The GRU outputs, both directions.
    pub hid: &'a wgpu::Buffer,
    /// The normalised GRU outputs.
    pub xn: &'a wgpu::Buffer,
    /// The normalised poses.
    pub poses: &'a wgpu::Buffer,
}

/// The eight dispatches of a batch, in order (see the crate docs for what each does).
pub(crate) fn table<'a>(a: &Architecture, b: &StageBuffers<'a>) -> Vec<StageSpec<'a>> {
    let (t, h) = (a.chunk_frames, a.gru_hidden);
    // The projection: one invocation per 4 rows x 17 frames of a chunk.
    let projection_grid = Grid {
        x: (6 * h / project::ROW_BLOCK).div_ceil(project::WORKGROUP) as u32,
        y_per_chunk: t.div_ceil(project::FRAME_BLOCK) as u32,
        y_block: 1,
    };
    let mut stages = vec![StageSpec {
        kernel: Kernel::Input,
        buffers: vec![b.inputs, b.x0, b.layers[0], b.gc],
        grid: Grid::per_chunk(t.div_ceil(input::FRAMES_PER_GROUP)), // frame blocks
    }];
    let layers = [
        (
            project::Shape::first_layer(a),
            vec![b.layers[0], b.x0, b.g, b.gc],
        ),
        (
            project::Shape::second_layer(a),
            vec![b.layers[1], b.xn, b.g],
        ),
    ];
    for ((shape, projection_buffers), layer) in layers.into_iter().zip(b.layers) {
        stages.push(StageSpec {
            kernel: Kernel::Project(shape),
            buffers: projection_buffers,
            grid: projection_grid,
        });
        stages.push(StageSpec {
            kernel: Kernel::Recurrent,
            buffers: vec![layer, b.g, b.hid],
            grid: Grid::per_chunk(2), // directions
        });
        stages.push(StageSpec {
            kernel: Kernel::LayerNorm,
            buffers: vec![layer, b.hid, b.xn],
            grid: Grid::per_chunk(1),
        });
    }
    stages.push(StageSpec {
        kernel: Kernel::Output,
        buffers: vec![b.xn, b.poses],
        grid: Grid::per_chunk(t.div_ceil(output::FRAMES_PER_GROUP)), // frame blocks
    });
    stages
}

/// One dispatch: its pipeline, bindings and grid.
pub(crate) struct Stage {
    pub pipeline: wgpu::ComputePipeline,
    pub bind_group: wgpu::BindGroup,
    pub grid: Grid,
}

impl Stage {
    /// Records this dispatch for a batch of `chunks`, with `bind` in place of the stage's own
    /// bind group where given.
    pub fn record(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        chunks: u32,
        bind: Option<&wgpu::BindGroup>,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind.unwrap_or(&self.bind_group), &[]);
        let y = (self.grid.y_per_chunk * chunks).div_ceil(self.grid.y_block);
        pass.dispatch_workgroups(self.grid.x, y, 1);
    }
}

/// What [`build`] needs of the device and the uploaded weights.
pub(crate) struct Build<'a> {
    pub device: &'a wgpu::Device,
    pub dims: &'a wgpu::Buffer,
    /// The f32 weight texture (every kernel can read it).
    pub weight_view: &'a wgpu::TextureView,
    /// What the weight-streaming kernels read: the packed f16 texture, or `weight_view`.
    pub stream_view: &'a wgpu::TextureView,
    pub weight_format: WeightFormat,
    /// The generated kernels' loop form.
    pub form: Form,
    /// The device's fixed subgroup width, if any (the recurrence falls back to its portable
    /// form where its shape does not fit).
    pub subgroup_size: Option<usize>,
}

impl Build<'_> {
    /// A compute pipeline of `source` (entry point `main`), reading weights of `format`.
    pub fn pipeline(
        &self,
        label: &str,
        source: &str,
        format: WeightFormat,
    ) -> wgpu::ComputePipeline {
        let source = layout::with_weight_format(source, format);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        self.device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            })
    }

    /// Pipelines and bind groups for every row of `specs`; a kernel that appears twice (the
    /// recurrence and LayerNorm of both layers) is compiled once.
    pub fn stages(&self, a: &Architecture, specs: Vec<StageSpec<'_>>) -> Vec<Stage> {
        let mut compiled: Vec<(Kernel, wgpu::ComputePipeline)> = Vec::new();
        specs
            .into_iter()
            .map(|spec| {
                let streams = spec.kernel.streams_weights();
                let pipeline = match compiled.iter().find(|(k, _)| *k == spec.kernel) {
                    Some((_, pipeline)) => pipeline.clone(),
                    None => {
                        let format = if streams {
                            self.weight_format
                        } else {
                            WeightFormat::F32
                        };
                        let source = spec.kernel.source(a, self.form, self.subgroup_size);
                        let pipeline = self.pipeline(spec.kernel.label(), &source, format);
                        compiled.push((spec.kernel, pipeline.clone()));
                        pipeline
                    }
                };
                let view = if streams {
                    self.stream_view
                } else {
                    self.weight_view
                };
                Stage {
                    bind_group: bind_group(self.device, &pipeline, self.dims, view, &spec.buffers),
                    pipeline,
                    grid: spec.grid,
                }
            })
            .collect()
    }
}

//! The generator's GPU resources: storage buffers, the weight texture, bind groups, and the
//! command-recording helpers the batch and sequence paths share.

use gesture_model::manifest::Architecture;

use crate::error::GpuError;
use crate::layout;

/// A new command encoder labelled `label`.
pub(crate) fn encoder(device: &wgpu::Device, label: &str) -> wgpu::CommandEncoder {
    device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
}

/// Records one compute pass into `encoder`, its commands issued by `record`.
pub(crate) fn record_pass(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    record: impl FnOnce(&mut wgpu::ComputePass<'_>),
) {
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(label),
        timestamp_writes: None,
    });
    record(&mut pass);
}

/// The subgroup width the kernels may rely on: only where the device has the `subgroups`
/// feature enabled and its adapter reports one fixed width (lavapipe: 8), since the generated
/// code shares data among exactly that many lanes.
pub(crate) fn fixed_subgroup_size(device: &wgpu::Device) -> Option<usize> {
    if !device.features().contains(wgpu::Features::SUBGROUP) {
        return None;
    }
    let info = device.adapter_info();
    (info.subgroup_min_size == info.subgroup_max_size).then_some(info.subgroup_min_size as usize)
}

/// A bind group for a generator kernel: binding 0 the dims uniform, 1 the weight texture,
/// then `buffers` from binding 2 on.
pub(crate) fn bind_group(
    device: &wgpu::Device,
    pipeline: &wgpu::ComputePipeline,
    dims: &wgpu::Buffer,
    weight_view: &wgpu::TextureView,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let layout = pipeline.get_bind_group_layout(0);
    let mut entries = vec![
        wgpu::BindGroupEntry {
            binding: 0,
            resource: dims.as_entire_binding(),
        },
        wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::TextureView(weight_view),
        },
    ];
    entries.extend(
        buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: i as u32 + 2,
                resource: b.as_entire_binding(),
            }),
    );
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &layout,
        entries: &entries,
    })
}

/// Floats per chunk of the input kernel's folded GRU-1 terms (`gc`): 6H rows for each seed
/// frame and one more slot for every later frame (see `input.rs`).
pub(crate) fn folded_floats(a: &Architecture) -> usize {
    (a.seed_frames + 1) * 6 * a.gru_hidden
}

pub(crate) fn storage(
    device: &wgpu::Device,
    label: &str,
    floats: usize,
    extra: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: (floats.max(4) * 4) as u64,
        usage: wgpu::BufferUsages::STORAGE | extra,
        mapped_at_creation: false,
    })
}

/// The buffers GRU-1's input kernel works with for `chunks` chunks: the packed inputs it reads
/// (`inputs_floats` long), the audio MLP's per-frame features it writes (`x0`) and the folded
/// noise and seed terms (`gc`). The batch path and the sequence path each own one set.
pub(crate) struct InputBuffers {
    pub inputs: wgpu::Buffer,
    pub x0: wgpu::Buffer,
    pub gc: wgpu::Buffer,
}

impl InputBuffers {
    pub(crate) fn new(
        device: &wgpu::Device,
        a: &Architecture,
        chunks: usize,
        inputs_floats: usize,
        prefix: &str,
    ) -> Self {
        let none = wgpu::BufferUsages::empty();
        let audio_floats = chunks * a.chunk_frames * a.audio_out;
        Self {
            inputs: storage(
                device,
                &format!("{prefix}inputs"),
                inputs_floats,
                wgpu::BufferUsages::COPY_DST,
            ),
            x0: storage(
                device,
                &format!("{prefix}gru1 audio features"),
                audio_floats,
                none,
            ),
            gc: storage(
                device,
                &format!("{prefix}gru1 folded terms"),
                chunks * folded_floats(a),
                none,
            ),
        }
    }
}

/// A storage buffer of `floats` normalised poses that the output kernel writes, and the
/// `MAP_READ` buffer they are copied into to be read back.
pub(crate) fn pose_buffers(
    device: &wgpu::Device,
    floats: usize,
    prefix: &str,
) -> (wgpu::Buffer, wgpu::Buffer) {
    let copy_dst = wgpu::BufferUsages::COPY_DST;
    let poses = storage(
        device,
        &format!("{prefix}poses"),
        floats,
        wgpu::BufferUsages::COPY_SRC | copy_dst,
    );
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(&format!("{prefix}poses readback")),
        size: (floats * 4) as u64,
        usage: wgpu::BufferUsages::MAP_READ | copy_dst,
        mapped_at_creation: false,
    });
    (poses, staging)
}

/// Uploads `words` (four 32-bit words per texel) as a weight texture of `format` (see
/// `layout`).
pub(crate) fn weight_texture(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    mut words: Vec<u32>,
    format: wgpu::TextureFormat,
) -> Result<wgpu::TextureView, GpuError> {
    let width = layout::WEIGHT_TEXTURE_WIDTH;
    let height = layout::weight_texture_height(words.len());
    let max = device.limits().max_texture_dimension_2d;
    if height > max {
        return Err(GpuError::Unsupported(format!(
            "the weights need a texture {height} texels high, the device allows {max}"
        )));
    }
    words.resize((width * height * 4) as usize, 0);
    let size = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: 1,
    };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("generator weights"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        bytemuck::cast_slice(&words),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(width * 16),
            rows_per_image: Some(height),
        },
        size,
    );
    Ok(texture.create_view(&Default::default()))
}

//! How the generator's weights and activations are laid out in GPU buffers.
//!
//! All weights go into one rgba32float texture, [`WEIGHT_TEXTURE_WIDTH`] texels per row (a single
//! binding per kernel, whatever the number of tensors; texel fetches are far cheaper than
//! storage-buffer loads on lavapipe, see `generator_common.wgsl`), each tensor starting on a
//! 4-float boundary so kernels can read rows as `vec4` texels.
//! Forward and reverse GRU tensors are stacked (`[6H x in]`, `[6H]`, ...) so one projection
//! dispatch and one recurrence dispatch cover both directions. [`Dims`] and [`Layer`] are
//! declared once, here: the WGSL structs of the same names are generated from them.

use bytemuck::{Pod, Zeroable};
use gesture_model::manifest::Architecture;
use gesture_model::weights::{BiGru, GeneratorWeights};

use crate::error::GpuError;

/// Widest hidden layer the kernels support (their workgroup size).
pub const MAX_HIDDEN: usize = 256;
/// Widest pose the sequence path's seed kernel (`gru_seed.wgsl`, its `MAX_POSE_QUADS`) takes:
/// the 36 rotation-vector columns of docs/DESIGN.md's motion representation.
pub const MAX_POSE_DIM: usize = 36;

/// Texels (quads of floats) per row of the weight texture; `WEIGHT_ROW_SHIFT` in
/// `generator_common.wgsl` is its base-2 logarithm.
pub const WEIGHT_TEXTURE_WIDTH: u32 = 2048;

/// The weight texture's height for `words` 32-bit words (four per texel; at least one row).
pub fn weight_texture_height(words: usize) -> u32 {
    (words.div_ceil(4) as u32)
        .div_ceil(WEIGHT_TEXTURE_WIDTH)
        .max(1)
}

/// Declares a uniform struct of `u32` fields for Rust (`#[repr(C)]`, `Pod`) and, as its `WGSL`
/// constant, the WGSL struct of the same name and fields, so the two cannot drift apart (the
/// kernels' prelude, [`crate::shaders::common`], starts with the WGSL text).
macro_rules! uniform_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $($(#[$field_meta:meta])* pub $field:ident: u32,)*
        }
    ) => {
        $(#[$meta])*
        #[repr(C)]
        #[derive(Debug, Clone, Copy, Default, PartialEq, Pod, Zeroable)]
        pub struct $name {
            $($(#[$field_meta])* pub $field: u32,)*
        }

        impl $name {
            /// The WGSL declaration of this struct, generated from the Rust one.
            pub const WGSL: &'static str = concat!(
                "struct ", stringify!($name), " {\n",
                $("    ", stringify!($field), ": u32,\n",)*
                "}\n"
            );
        }
    };
}

uniform_struct! {
    /// The `Dims` uniform of every generator shader; offsets are in floats.
    pub struct Dims {
        pub batch: u32,
        pub frames: u32,
        pub audio_dim: u32,
        pub noise_dim: u32,
        pub audio_hidden: u32,
        pub audio_out: u32,
        pub noise_hidden: u32,
        pub noise_out: u32,
        pub pose_dim: u32,
        pub gru_in: u32,
        pub hidden: u32,
        pub out_hidden: u32,
        pub a1_w: u32,
        pub a1_b: u32,
        pub a2_w: u32,
        pub a2_b: u32,
        pub n1_w: u32,
        pub n1_b: u32,
        pub n2_w: u32,
        pub n2_b: u32,
        pub o1_w: u32,
        pub o1_b: u32,
        pub o2_w: u32,
        pub o2_b: u32,
        pub in_audio: u32,
        pub in_z: u32,
        pub in_seed: u32,
        pub seed_frames: u32,
    }
}

uniform_struct! {
    /// The `Layer` uniform of one bi-GRU layer and the LayerNorm after it.
    pub struct Layer {
        pub in_width: u32,
        pub w_ih: u32,
        pub b_ih: u32,
        pub w_hh: u32,
        pub b_hh: u32,
        pub gamma: u32,
        pub beta: u32,
        /// Quads per row of `w_ih` ([`w_ih_row_quads`]): the input's, rounded up to even.
        pub w_ih_row_quads: u32,
    }
}

/// Quads per row of a GRU layer's packed `w_ih`: the input width's, rounded up to even so that
/// every row starts on an even quad and the projection can fetch its quads in pairs.
pub fn w_ih_row_quads(in_width: usize) -> usize {
    in_width.div_ceil(4).next_multiple_of(2)
}

/// The prelude's weight-access section for packed f16 texels (rgba32uint, two quads of halves
/// per texel), which replaces the f32 one between its `begin weight access` and
/// `end weight access` lines (see [`with_weight_format`]).
pub const PACKED_F16_ACCESS: &str = "\
// begin weight access (packed f16 texels: quads 2t and 2t + 1 in texel t)
@group(0) @binding(1) var weights: texture_2d<u32>;

fn halves(u: vec2<u32>) -> vec4<f32> {
    return vec4<f32>(unpack2x16float(u.x), unpack2x16float(u.y));
}

fn wq(q: u32) -> vec4<f32> {
    let t = textureLoad(weights, texel(q >> 1u), 0);
    return halves(select(t.xy, t.zw, (q & 1u) == 1u));
}

// Quads 2p and 2p + 1, one texel fetch.
fn wq2(p: u32) -> mat2x4<f32> {
    let t = textureLoad(weights, texel(p), 0);
    return mat2x4<f32>(halves(t.xy), halves(t.zw));
}
// end weight access
";

/// How the weights are stored in the texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightFormat {
    /// rgba32float, one quad per texel.
    F32,
    /// rgba32uint, two quads of f16 per texel: only when every weight is exactly an f16.
    PackedF16,
}

/// `source` (a kernel with the f32 prelude) for weights stored as `format`.
pub fn with_weight_format(source: &str, format: WeightFormat) -> String {
    const BEGIN: &str = "// begin weight access";
    const END: &str = "// end weight access\n";
    match (format, source.find(BEGIN), source.find(END)) {
        (WeightFormat::PackedF16, Some(begin), Some(end)) if begin < end => format!(
            "{}{PACKED_F16_ACCESS}{}",
            &source[..begin],
            &source[end + END.len()..]
        ),
        _ => source.to_string(),
    }
}

/// The f16 bits of `x` if it is exactly representable as an f16 (finite), else `None`.
pub fn exact_f16(x: f32) -> Option<u16> {
    let bits = x.to_bits();
    let sign = ((bits >> 16) & 0x8000) as u16;
    let exponent = ((bits >> 23) & 0xff) as i32 - 127;
    let mantissa = bits & 0x7f_ffff;
    let half = if x == 0.0 {
        sign
    } else if (-14..=15).contains(&exponent) {
        sign | (((exponent + 15) as u16) << 10) | (mantissa >> 13) as u16
    } else if (-24..-14).contains(&exponent) {
        // Subnormal: x = m * 2^-24 with m = (1.mantissa) * 2^(exponent + 24).
        sign | ((mantissa | 0x80_0000) >> (-exponent - 1) as u32) as u16
    } else {
        return None;
    };
    (gesture_model::weights::f16_to_f32(half).to_bits() == bits).then_some(half)
}

/// The packed floats as f16 texels (rgba32uint, quads 2t and 2t + 1 in texel t), if every
/// one of them is exactly an f16.
pub fn pack_f16_texels(data: &[f32]) -> Option<Vec<u32>> {
    let mut out = Vec::with_capacity(data.len().div_ceil(2));
    for pair in data.chunks(2) {
        let lo = exact_f16(pair[0])? as u32;
        let hi = match pair.get(1) {
            Some(&x) => exact_f16(x)? as u32,
            None => 0,
        };
        out.push(lo | (hi << 16));
    }
    Some(out)
}

/// Packed weights and the offsets of each tensor.
pub struct PackedWeights {
    pub data: Vec<f32>,
    pub dims: Dims,
    pub layers: [Layer; 2],
}

/// Floats a tensor's offset is a multiple of: an even quad, so quad pairs share a texel of the
/// packed-f16 texture.
const TENSOR_ALIGN: usize = 8;

fn push(data: &mut Vec<f32>, values: &[f32]) -> u32 {
    let offset = data.len() as u32;
    data.extend_from_slice(values);
    data.resize(data.len().next_multiple_of(TENSOR_ALIGN), 0.0);
    offset
}

fn push_pair(data: &mut Vec<f32>, a: &[f32], b: &[f32]) -> u32 {
    let offset = push(data, a);
    data.truncate(offset as usize + a.len());
    push(data, b);
    offset
}

/// Both directions' `w_ih` (rows of `in_width`), each row padded with zeros to
/// [`w_ih_row_quads`] quads.
fn push_w_ih(data: &mut Vec<f32>, gru: &BiGru) -> u32 {
    let stride = 4 * w_ih_row_quads(gru.input);
    let offset = data.len() as u32;
    for matrix in [&gru.forward.w_ih, &gru.reverse.w_ih] {
        for row in matrix.chunks_exact(gru.input) {
            let start = data.len();
            data.extend_from_slice(row);
            data.resize(start + stride, 0.0);
        }
    }
    data.resize(data.len().next_multiple_of(TENSOR_ALIGN), 0.0);
    offset
}

fn pack_layer(data: &mut Vec<f32>, gru: &BiGru, gamma: &[f32], beta: &[f32]) -> Layer {
    Layer {
        in_width: gru.input as u32,
        w_ih_row_quads: w_ih_row_quads(gru.input) as u32,
        w_ih: push_w_ih(data, gru),
        b_ih: push_pair(data, &gru.forward.b_ih, &gru.reverse.b_ih),
        w_hh: push_pair(data, &gru.forward.w_hh, &gru.reverse.w_hh),
        b_hh: push_pair(data, &gru.forward.b_hh, &gru.reverse.b_hh),
        gamma: push(data, gamma),
        beta: push(data, beta),
    }
}

/// Checks that the kernels can run this architecture (vec4 rows, workgroup-sized layers).
pub fn check_supported(w: &GeneratorWeights) -> Result<(), GpuError> {
    let a = &w.arch;
    for (name, width) in [
        ("audio_hidden", a.audio_hidden),
        ("noise_hidden", a.noise_hidden),
        ("gru input", a.gru_input()),
        ("gru_hidden", a.gru_hidden),
        ("out_hidden", a.out_hidden),
    ] {
        if width % 4 != 0 {
            return Err(GpuError::Unsupported(format!(
                "{name} {width} is not a multiple of 4"
            )));
        }
    }
    let widest = [
        a.gru_hidden,
        a.out_hidden,
        a.pose_dim,
        a.audio_hidden + a.noise_hidden,
    ];
    // The input kernel writes the audio features as quads and folds the noise and seed
    // columns of W_ih quad by quad (src/input.rs).
    if !a.audio_out.is_multiple_of(4)
        || !a.noise_out.is_multiple_of(4)
        || !a.pose_dim.is_multiple_of(4)
    {
        return Err(GpuError::Unsupported(format!(
            "audio_out ({}), noise_out ({}) and pose_dim ({}) must be multiples of 4",
            a.audio_out, a.noise_out, a.pose_dim
        )));
    }
    if a.pose_dim > MAX_POSE_DIM {
        return Err(GpuError::Unsupported(format!(
            "pose_dim {} (at most {MAX_POSE_DIM})",
            a.pose_dim
        )));
    }
    if widest.iter().any(|&w| w > MAX_HIDDEN) {
        return Err(GpuError::Unsupported(format!(
            "layers wider than {MAX_HIDDEN}"
        )));
    }
    // The input kernel gives each unit of the input MLPs' layers an invocation (src/input.rs).
    for (name, width) in [
        ("audio_hidden", a.audio_hidden),
        ("audio_out", a.audio_out),
        ("noise_hidden", a.noise_hidden),
        ("noise_out", a.noise_out),
    ] {
        if width > crate::input::WORKGROUP {
            return Err(GpuError::Unsupported(format!(
                "{name} {width} (at most {})",
                crate::input::WORKGROUP
            )));
        }
    }
    // It keeps a block of frames' hidden layers in workgroup memory.
    let input_bytes = crate::input::Widths::of(a).workgroup_bytes();
    if input_bytes > 16384 {
        return Err(GpuError::Unsupported(format!(
            "audio_hidden {} and noise_hidden {} need {input_bytes} bytes of workgroup memory \
             in the input kernel, more than the 16384 WebGPU guarantees",
            a.audio_hidden, a.noise_hidden
        )));
    }
    // The output MLP gives each hidden unit an invocation and holds a block of frames' hidden
    // layers in workgroup memory (src/output.rs).
    if a.out_hidden > crate::output::WORKGROUP {
        return Err(GpuError::Unsupported(format!(
            "out_hidden {} (at most {})",
            a.out_hidden,
            crate::output::WORKGROUP
        )));
    }
    Ok(())
}

/// Packs the weights; `max_batch` sizes the input regions whose offsets go into [`Dims`].
pub fn pack(w: &GeneratorWeights, max_batch: usize) -> Result<PackedWeights, GpuError> {
    check_supported(w)?;
    let a = &w.arch;
    let mut data = Vec::new();
    let mut dims = Dims {
        batch: 0,
        frames: a.chunk_frames as u32,
        audio_dim: a.audio_dim as u32,
        noise_dim: a.noise_dim as u32,
        audio_hidden: a.audio_hidden as u32,
        audio_out: a.audio_out as u32,
        noise_hidden: a.noise_hidden as u32,
        noise_out: a.noise_out as u32,
        pose_dim: a.pose_dim as u32,
        gru_in: a.gru_input() as u32,
        hidden: a.gru_hidden as u32,
        out_hidden: a.out_hidden as u32,
        seed_frames: a.seed_frames as u32,
        ..Dims::default()
    };
    dims.a1_w = push(&mut data, &w.audio1.weight);
    dims.a1_b = push(&mut data, &w.audio1.bias);
    dims.a2_w = push(&mut data, &w.audio2.weight);
    dims.a2_b = push(&mut data, &w.audio2.bias);
    dims.n1_w = push(&mut data, &w.noise1.weight);
    dims.n1_b = push(&mut data, &w.noise1.bias);
    dims.n2_w = push(&mut data, &w.noise2.weight);
    dims.n2_b = push(&mut data, &w.noise2.bias);
    dims.o1_w = push(&mut data, &w.out1.weight);
    dims.o1_b = push(&mut data, &w.out1.bias);
    dims.o2_w = push(&mut data, &w.out2.weight);
    dims.o2_b = push(&mut data, &w.out2.bias);
    let layers = [
        pack_layer(&mut data, &w.gru1, &w.norm1.gamma, &w.norm1.beta),
        pack_layer(&mut data, &w.gru2, &w.norm2.gamma, &w.norm2.beta),
    ];
    let inputs = input_layout(a, max_batch);
    dims.in_audio = inputs.audio as u32;
    dims.in_z = inputs.z as u32;
    dims.in_seed = inputs.seed as u32;
    Ok(PackedWeights { data, dims, layers })
}

/// Offsets (floats) of the three input regions and the total length.
#[derive(Debug, Clone, Copy)]
pub struct InputLayout {
    pub audio: usize,
    pub z: usize,
    pub seed: usize,
    pub len: usize,
}

/// Where the inputs of `max_batch` chunks go in the inputs buffer.
pub fn input_layout(a: &Architecture, max_batch: usize) -> InputLayout {
    let audio = 0;
    let z = (max_batch * a.chunk_frames * a.audio_dim).next_multiple_of(4);
    let seed = z + (max_batch * a.noise_dim).next_multiple_of(4);
    let len = seed + max_batch * a.chunk_frames * a.pose_dim;
    InputLayout {
        audio,
        z,
        seed,
        len,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_model::weights::f16_to_f32;

    #[test]
    fn every_finite_f16_packs_exactly_and_other_floats_do_not() {
        for bits in 0..=u16::MAX {
            let x = f16_to_f32(bits);
            if x.is_finite() {
                assert_eq!(exact_f16(x), Some(bits), "{bits:#06x} = {x}");
            } else {
                assert_eq!(exact_f16(x), None, "{bits:#06x}");
            }
        }
        for x in [0.1f32, 1e-9, 70000.0, 1.0 + f32::EPSILON, f32::NAN] {
            assert_eq!(exact_f16(x), None, "{x}");
        }
        assert_eq!(
            pack_f16_texels(&[1.0, -2.0, 0.5]),
            Some(vec![0xc000_3c00, 0x3800])
        );
        assert_eq!(pack_f16_texels(&[1.0, 0.1]), None);
    }

    #[test]
    fn the_packed_format_swaps_the_prelude_weight_section_only() {
        let f32_source = &crate::shaders::seed();
        assert!(f32_source.contains("texture_2d<f32>"));
        let packed = with_weight_format(f32_source, WeightFormat::PackedF16);
        assert!(packed.contains("texture_2d<u32>") && !packed.contains("texture_2d<f32>"));
        assert!(packed.contains("fn main(") && packed.contains("struct Layer {"));
        assert_eq!(
            &with_weight_format(f32_source, WeightFormat::F32),
            f32_source
        );
    }
}

//! The generated recurrence, projection, LayerNorm, input and output kernels parse and validate with naga (no
//! GPU needed) for the widths the models use, portable and subgroup variants, like the WGSL
//! files under `shaders/` do in the workspace test.

use gesture_gpu::input::Widths;
use gesture_gpu::project::Shape;
use gesture_gpu::shaders;
use gesture_gpu::Form;

/// Both forms of the kernels with written-out loops.
const FORMS: [Form; 2] = [Form::WrittenOut, Form::Compact];
use gesture_model::manifest::Architecture;

fn validate(source: &str) -> Result<(), String> {
    validate_with(source, naga::valid::Capabilities::default())
}

fn validate_with(source: &str, capabilities: naga::valid::Capabilities) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), capabilities)
        .subgroup_stages(naga::valid::ShaderStages::COMPUTE)
        .subgroup_operations(naga::valid::SubgroupOperationSet::all())
        .validate(&module)
        .map(drop)
        .map_err(|e| format!("{e:?}"))
}

#[test]
fn recurrent_kernel_validates_for_tiny_and_default_widths() {
    for hidden in [4, 16, 256] {
        if let Err(error) = validate(&shaders::recurrent(hidden, None)) {
            panic!("recurrent kernel for hidden {hidden}: {error}");
        }
    }
}

/// The subgroup variant a generator gives for a width and subgroup width is one (it reads
/// the lane builtin) and validates with naga's subgroup capability.
fn check_subgroup_variant(kernel: &str, source: String, what: &str) {
    assert!(
        source.contains("subgroup_invocation_id"),
        "{kernel} kernel ({what}): not the subgroup variant"
    );
    if let Err(error) = validate_with(&source, naga::valid::Capabilities::SUBGROUP) {
        panic!("{kernel} kernel ({what}): {error}");
    }
}

/// (hidden width, subgroup width) pairs of the recurrence's subgroup tests.
const SUBGROUP_CASES: [(usize, usize); 5] = [(64, 8), (256, 4), (256, 8), (256, 16), (256, 32)];

#[test]
fn recurrent_subgroup_kernel_validates_for_common_subgroup_widths() {
    for (hidden, n) in SUBGROUP_CASES {
        let what = format!("hidden {hidden}, subgroups of {n}");
        check_subgroup_variant("recurrent", shaders::recurrent(hidden, Some(n)), &what);
    }
    // Widths the subgroups do not divide, and workgroups (8 units per invocation) that are
    // not whole subgroups, get the portable kernel.
    for (hidden, n) in [(16, 8), (32, 8), (256, 64)] {
        let source = shaders::recurrent(hidden, Some(n));
        assert!(
            !source.contains("subgroup_invocation_id"),
            "hidden {hidden}, subgroups of {n}"
        );
    }
}

/// The tiny and bundled models' widths.
fn architectures() -> [Architecture; 2] {
    let tiny = Architecture {
        audio_dim: 3,
        pose_dim: 36,
        noise_dim: 20,
        chunk_frames: 34,
        seed_frames: 4,
        audio_hidden: 8,
        audio_out: 8,
        noise_hidden: 8,
        noise_out: 8,
        gru_hidden: 16,
        out_hidden: 8,
        dropout: 0.2,
    };
    let default = Architecture {
        audio_hidden: 64,
        audio_out: 128,
        noise_hidden: 64,
        noise_out: 128,
        gru_hidden: 256,
        out_hidden: 128,
        ..tiny
    };
    [tiny, default]
}

#[test]
fn projection_kernel_validates_for_tiny_and_default_widths() {
    // GRU-1 (audio features, the rest folded) and GRU-2 (hidden), an odd input width, and
    // more seed frames than a block of frames holds.
    let odd = Shape {
        input_quads: 3,
        row_quads: 4,
        folded: false,
        seed_frames: 4,
    };
    for a in architectures() {
        let many_seeds = Shape {
            seed_frames: 20,
            ..Shape::first_layer(&a)
        };
        for shape in [
            Shape::first_layer(&a),
            Shape::second_layer(&a),
            odd,
            many_seeds,
        ] {
            for form in FORMS {
                if let Err(error) = validate(&shaders::project(shape, form)) {
                    panic!("projection kernel for {shape:?} ({form:?}): {error}");
                }
            }
        }
    }
}

#[test]
fn layer_norm_kernel_validates_for_tiny_and_default_blocks() {
    // 34 x 16: one quad per invocation, some left out; 34 x 256: 9, the last partly.
    for a in architectures() {
        let source = shaders::layer_norm(a.chunk_frames, a.gru_hidden);
        if let Err(error) = validate(&source) {
            panic!(
                "LayerNorm kernel for {} x {}: {error}",
                a.chunk_frames, a.gru_hidden
            );
        }
    }
}

#[test]
fn output_kernel_validates_for_tiny_and_default_widths() {
    // The last pair: widths past one staging tile of the input.
    let widths = architectures()
        .map(|a| (a.gru_hidden, a.out_hidden))
        .into_iter()
        .chain([(512, 128)]);
    for (hidden, out_hidden) in widths {
        for form in FORMS {
            if let Err(error) = validate(&shaders::output(hidden, out_hidden, form)) {
                panic!("output kernel for {hidden} -> {out_hidden} ({form:?}): {error}");
            }
        }
    }
}

#[test]
fn input_kernel_validates_for_tiny_and_default_widths() {
    for a in architectures() {
        let widths = Widths::of(&a);
        for form in FORMS {
            if let Err(error) = validate(&shaders::input(widths, form)) {
                panic!("input kernel for {widths:?} ({form:?}): {error}");
            }
        }
    }
}

#[test]
fn every_kernel_validates_with_packed_f16_weights() {
    use gesture_gpu::layout::{with_weight_format, WeightFormat};
    let [_, default] = architectures();
    let mut sources: Vec<(String, String)> = shaders::files()
        .into_iter()
        .map(|(name, source)| (name.to_string(), source))
        .collect();
    for form in FORMS {
        sources.push((
            format!("projection 1 ({form:?})"),
            shaders::project(Shape::first_layer(&default), form),
        ));
        sources.push((
            format!("projection 2 ({form:?})"),
            shaders::project(Shape::second_layer(&default), form),
        ));
        sources.push((
            format!("input ({form:?})"),
            shaders::input(Widths::of(&default), form),
        ));
        sources.push((
            format!("output ({form:?})"),
            shaders::output(default.gru_hidden, default.out_hidden, form),
        ));
    }
    sources.push(("recurrent".into(), shaders::recurrent(256, None)));
    sources.push(("layer norm".into(), shaders::layer_norm(34, 256)));
    for (name, source) in sources {
        let packed = with_weight_format(&source, WeightFormat::PackedF16);
        assert!(packed.contains("texture_2d<u32>"), "{name}");
        // unpack2x16float: core WGSL, a naga capability every compute backend grants.
        let capabilities = naga::valid::Capabilities::SHADER_FLOAT16_IN_FLOAT32;
        if let Err(error) = validate_with(&packed, capabilities) {
            panic!("{name} with packed f16 weights: {error}");
        }
    }
}

/// Bytes of workgroup memory a kernel declares.
fn workgroup_bytes(source: &str) -> u32 {
    let module = naga::front::wgsl::parse_str(source).expect("parses");
    module
        .global_variables
        .iter()
        .filter(|(_, var)| var.space == naga::AddressSpace::WorkGroup)
        .map(|(_, var)| module.types[var.ty].inner.size(module.to_ctx()))
        .sum()
}

#[test]
fn every_kernel_fits_webgpus_default_workgroup_memory() {
    // WebGPU's maxComputeWorkgroupStorageSize default, what the browser's device has; going
    // past it is not always an error there (SwiftShader computed garbage).
    const LIMIT: u32 = 16384;
    for a in architectures() {
        let mut sources = vec![
            (
                "projection 1",
                shaders::project(Shape::first_layer(&a), Form::WrittenOut),
            ),
            (
                "projection 2",
                shaders::project(Shape::second_layer(&a), Form::WrittenOut),
            ),
            ("recurrent", shaders::recurrent(a.gru_hidden, None)),
            (
                "recurrent (subgroups)",
                shaders::recurrent(a.gru_hidden, Some(8)),
            ),
            (
                "layer norm",
                shaders::layer_norm(a.chunk_frames, a.gru_hidden),
            ),
            ("input", shaders::input(Widths::of(&a), Form::WrittenOut)),
            (
                "output",
                shaders::output(a.gru_hidden, a.out_hidden, Form::WrittenOut),
            ),
        ];
        sources.extend(shaders::files());
        for (name, source) in sources {
            let bytes = workgroup_bytes(&source);
            assert!(
                bytes > 0 || name.ends_with(".wgsl"),
                "{name}: no workgroup memory?"
            );
            assert!(
                bytes <= LIMIT,
                "{name} for hidden {}: {bytes} bytes of workgroup memory, WebGPU guarantees {LIMIT}",
                a.gru_hidden
            );
        }
    }
}

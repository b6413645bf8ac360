//! The generator's shaders share one declaration of the uniform structs, generated from the
//! Rust ones (`layout::uniform_struct!`): naga lays each out with the field names, order,
//! offsets and size that `#[repr(C)]` gives the Rust struct.

use gesture_gpu::layout::{Dims, Layer};
use gesture_gpu::project::Shape;
use gesture_gpu::shaders;

/// (field name, byte offset) of each field of a Rust struct, in declaration order.
macro_rules! fields {
    ($ty:ty: $($field:ident),* $(,)?) => {
        vec![$((stringify!($field).to_string(), std::mem::offset_of!($ty, $field) as u32)),*]
    };
}

/// (member name, byte offset) of WGSL struct `name` as naga lays it out, and its size.
fn wgsl_fields(file: &str, source: &str, name: &str) -> (Vec<(String, u32)>, u32) {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{file} does not parse: {}", e.emit_to_string(source)));
    let ty = module
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .map(|(_, t)| t)
        .unwrap_or_else(|| panic!("{file} has no struct {name}"));
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => (
            members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                .collect(),
            *span,
        ),
        other => panic!("{file}: {name} is not a struct but {other:?}"),
    }
}

#[test]
fn every_shader_gets_the_uniform_structs_once_and_they_match_rust() {
    let arch = gesture_model::Model::bundled()
        .expect("bundled model")
        .manifest
        .architecture;
    let rust = [
        (
            "Dims",
            size_of::<Dims>(),
            fields!(Dims: batch, frames, audio_dim, noise_dim, audio_hidden, audio_out,
                noise_hidden, noise_out, pose_dim, gru_in, hidden, out_hidden, a1_w, a1_b, a2_w,
                a2_b, n1_w, n1_b, n2_w, n2_b, o1_w, o1_b, o2_w, o2_b, in_audio, in_z, in_seed,
                seed_frames),
        ),
        (
            "Layer",
            size_of::<Layer>(),
            fields!(Layer: in_width, w_ih, b_ih, w_hh, b_hh, gamma, beta, w_ih_row_quads),
        ),
    ];
    for (name, size, want) in &rust {
        // Every Rust field is listed above (the sizes agree only then).
        assert_eq!(
            want.len() * 4,
            *size,
            "{name}: a field is missing from this test's list"
        );
        let generated = [
            ("recurrent (generated)", shaders::recurrent(256, None)),
            (
                "projection (generated)",
                shaders::project(Shape::first_layer(&arch), gesture_gpu::Form::Compact),
            ),
        ];
        let all = shaders::files();
        for (file, src) in all.into_iter().chain(generated) {
            let declared = src.matches(&format!("struct {name} {{")).count();
            assert_eq!(declared, 1, "{file} declares {name} {declared} times");
            let (got, span) = wgsl_fields(file, &src, name);
            assert_eq!(
                &got, want,
                "{file}: {name}'s fields (names, order, offsets) differ from Rust's"
            );
            assert_eq!(
                span as usize, *size,
                "{file}: {name} size differs from Rust"
            );
        }
    }
}

#[test]
fn the_seed_kernel_takes_the_widest_pose_the_layout_allows() {
    let quads = gesture_gpu::layout::MAX_POSE_DIM / 4;
    let declared = format!("const MAX_POSE_QUADS: u32 = {quads}u;");
    let seed = shaders::seed();
    assert!(
        seed.contains(&declared),
        "gru_seed.wgsl should declare `{declared}`"
    );
    // Its written-out loop reads every one of those quads.
    for k in 0..quads {
        assert!(seed.contains(&format!("* seed[{k}]")), "quad {k}");
    }
}

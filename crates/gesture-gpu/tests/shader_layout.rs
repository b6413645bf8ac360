//! The generator's shaders share one declaration of the uniform structs, matching Rust's.

use gesture_gpu::layout::{Dims, Layer};
use gesture_gpu::project::Shape;
use gesture_gpu::shaders;

fn struct_text<'a>(source: &'a str, name: &str) -> Option<&'a str> {
    let start = source.find(&format!("struct {name} {{"))?;
    let end = source[start..].find('}')? + start;
    Some(&source[start..=end])
}

fn field_count(text: &str) -> usize {
    text.lines()
        .filter(|l| l.trim_end().ends_with("u32,"))
        .count()
}

#[test]
fn every_shader_gets_the_uniform_structs_once_and_they_match_rust() {
    let arch = gesture_model::Model::bundled()
        .expect("bundled model")
        .manifest
        .architecture;
    for (name, size) in [("Dims", size_of::<Dims>()), ("Layer", size_of::<Layer>())] {
        let generated = [
            ("recurrent (generated)", shaders::recurrent(256, None)),
            (
                "projection (generated)",
                shaders::project(Shape::first_layer(&arch), gesture_gpu::Form::Compact),
            ),
        ];
        let all = shaders::ALL.iter().map(|&(f, s)| (f, s.to_string()));
        for (file, src) in all.chain(generated) {
            let declared = src.matches(&format!("struct {name} {{")).count();
            assert_eq!(declared, 1, "{file} declares {name} {declared} times");
            let text = struct_text(&src, name).unwrap_or_default();
            assert_eq!(
                field_count(text) * 4,
                size,
                "{file}: {name} size differs from Rust"
            );
        }
    }
}

#[test]
fn the_seed_kernel_takes_the_widest_pose_the_layout_allows() {
    let quads = gesture_gpu::layout::MAX_POSE_DIM / 4;
    let declared = format!("const MAX_POSE_QUADS: u32 = {quads}u;");
    assert!(
        shaders::SEED.contains(&declared),
        "gru_seed.wgsl should declare `{declared}`"
    );
    // Its written-out loop reads every one of those quads.
    for k in 0..quads {
        assert!(shaders::SEED.contains(&format!("* seed[{k}]")), "quad {k}");
    }
}

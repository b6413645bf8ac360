//! The generator's shaders agree with each other and with the Rust uniform structs.

use gesture_gpu::layout::{Dims, Layer};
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
fn every_shader_declares_the_same_uniform_structs() {
    for (name, size) in [("Dims", size_of::<Dims>()), ("Layer", size_of::<Layer>())] {
        let texts: Vec<(&str, &str)> = shaders::ALL
            .iter()
            .filter_map(|(file, src)| struct_text(src, name).map(|t| (*file, t)))
            .collect();
        assert!(!texts.is_empty(), "no shader declares {name}");
        for (file, text) in &texts {
            assert_eq!(*text, texts[0].1, "{file} declares a different {name}");
            assert_eq!(
                field_count(text) * 4,
                size,
                "{file}: {name} size differs from Rust"
            );
        }
    }
}

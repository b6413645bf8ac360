//! Every WGSL file under `shaders/` parses and validates with naga (no GPU needed), each as
//! its crate compiles it: the generator's files (`generator_common.wgsl` and the kernels whose
//! first line names it as their prelude) through `gesture_gpu::shaders`, which puts the
//! uniform structs generated from Rust before them; every other file as it is.

use std::path::{Path, PathBuf};

use test_support::repo_root;

fn wgsl_files() -> Vec<PathBuf> {
    let dir = repo_root().join("shaders");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()))
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|ext| ext == "wgsl"))
        .collect();
    files.sort();
    files
}

/// A shader's source as its crate compiles it (see the module docs).
fn compiled_source(path: &Path) -> String {
    let source = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or_default();
    let generator = gesture_gpu::shaders::files()
        .into_iter()
        .find(|(file, _)| *file == name);
    match generator {
        Some((_, compiled)) => {
            assert!(
                compiled.ends_with(&source),
                "{name}: gesture_gpu::shaders does not compile the file as it is on disk"
            );
            compiled
        }
        None => {
            assert!(
                !source.starts_with("// prelude: "),
                "{name} names a prelude, but no crate loads it with one"
            );
            source
        }
    }
}

#[test]
fn every_shader_parses_and_validates() {
    let files = wgsl_files();
    assert!(!files.is_empty(), "no WGSL files found under shaders/");
    let mut failures = Vec::new();
    for path in &files {
        let source = compiled_source(path);
        let module = match naga::front::wgsl::parse_str(&source) {
            Ok(module) => module,
            Err(error) => {
                failures.push(format!(
                    "{}: {}",
                    path.display(),
                    error.emit_to_string(&source)
                ));
                continue;
            }
        };
        let mut validator = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        );
        if let Err(error) = validator.validate(&module) {
            failures.push(format!(
                "{}: {}",
                path.display(),
                error.emit_to_string(&source)
            ));
        }
        eprintln!("validated {}", path.display());
    }
    assert!(
        failures.is_empty(),
        "invalid shaders:\n{}",
        failures.join("\n")
    );
}

#[test]
fn validation_rejects_a_broken_shader() {
    // Guards the test above against passing vacuously: a type error must be caught.
    let source = "@compute @workgroup_size(1) fn main() { let x: f32 = 1u; }";
    let parsed = naga::front::wgsl::parse_str(source);
    let rejected = match parsed {
        Err(_) => true,
        Ok(module) => naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .is_err(),
    };
    assert!(rejected);
}

//! Every WGSL file under `shaders/` parses and validates with naga (no GPU needed).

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

/// A shader's source, with the file its first line names as `// prelude: FILE` prepended
/// (WGSL has no includes; the generator's kernels share their declarations this way, and
/// gesture-gpu concatenates them the same way).
fn with_prelude(path: &Path) -> String {
    let read = |p: &Path| {
        std::fs::read_to_string(p).unwrap_or_else(|e| panic!("cannot read {}: {e}", p.display()))
    };
    let source = read(path);
    match source
        .lines()
        .next()
        .and_then(|l| l.strip_prefix("// prelude: "))
    {
        Some(prelude) => format!("{}{source}", read(&path.with_file_name(prelude.trim()))),
        None => source,
    }
}

#[test]
fn every_shader_parses_and_validates() {
    let files = wgsl_files();
    assert!(!files.is_empty(), "no WGSL files found under shaders/");
    let mut failures = Vec::new();
    for path in &files {
        let source = with_prelude(path);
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

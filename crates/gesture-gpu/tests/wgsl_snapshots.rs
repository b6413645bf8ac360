//! The generated kernels for the bundled model's shape, committed under `snapshots/`: a change
//! to the code generators shows in review as a WGSL diff, and this test fails until the
//! snapshots are regenerated with `GESTICULATE_UPDATE_SNAPSHOTS=1 cargo test -p gesture-gpu
//! --test wgsl_snapshots`.
//!
//! The snapshots hold each kernel's own part, without the shared prelude
//! (`shaders/generator_common.wgsl`, a file reviewed as it is) and with f32 weight access (the
//! packed-f16 variant swaps one marked block of the prelude).

use std::path::PathBuf;

use gesture_gpu::input::Widths;
use gesture_gpu::project::Shape;
use gesture_gpu::{input, norm, output, project, recurrent, Form};
use gesture_model::manifest::Manifest;

/// Subgroup width of the recurrence's subgroup variant in the snapshots (lavapipe's).
const SNAPSHOT_SUBGROUP: usize = 8;

fn snapshot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("snapshots")
}

/// Every generated kernel of the bundled model, by snapshot file name.
fn generated() -> Vec<(String, String)> {
    let manifest =
        Manifest::from_json(gesture_model::model::BUNDLED_MANIFEST).expect("bundled manifest");
    let a = manifest.architecture;
    let mut kernels = Vec::new();
    for (form, tag) in [
        (Form::WrittenOut, "written_out"),
        (Form::Compact, "compact"),
    ] {
        kernels.push((
            format!("input_{tag}.wgsl"),
            input::source(Widths::of(&a), form),
        ));
        kernels.push((
            format!("project_gru1_{tag}.wgsl"),
            project::source(Shape::first_layer(&a), form),
        ));
        kernels.push((
            format!("project_gru2_{tag}.wgsl"),
            project::source(Shape::second_layer(&a), form),
        ));
        kernels.push((
            format!("output_{tag}.wgsl"),
            output::source(a.gru_hidden, a.out_hidden, form),
        ));
    }
    kernels.push((
        "recurrent.wgsl".into(),
        recurrent::source(a.gru_hidden, None),
    ));
    kernels.push((
        format!("recurrent_subgroups_{SNAPSHOT_SUBGROUP}.wgsl"),
        recurrent::source(a.gru_hidden, Some(SNAPSHOT_SUBGROUP)),
    ));
    kernels.push((
        "layer_norm.wgsl".into(),
        norm::source(a.chunk_frames, a.gru_hidden),
    ));
    kernels
}

#[test]
fn generated_kernels_match_their_snapshots() {
    let dir = snapshot_dir();
    let update = std::env::var_os("GESTICULATE_UPDATE_SNAPSHOTS").is_some_and(|v| v == "1");
    let kernels = generated();
    if update {
        std::fs::create_dir_all(&dir).expect("snapshot folder");
        for (name, source) in &kernels {
            std::fs::write(dir.join(name), source).expect("write snapshot");
        }
    }
    let mut stale = Vec::new();
    for (name, source) in &kernels {
        let path = dir.join(name);
        match std::fs::read_to_string(&path) {
            Ok(committed) if committed == *source => {}
            Ok(_) => stale.push(format!("{name} differs")),
            Err(e) => stale.push(format!("{name}: {e}")),
        }
    }
    // A snapshot no kernel produces any more is stale too.
    let names: Vec<&str> = kernels.iter().map(|(n, _)| n.as_str()).collect();
    for entry in std::fs::read_dir(&dir).expect("snapshot folder").flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.ends_with(".wgsl") && !names.contains(&name.as_str()) {
            stale.push(format!("{name} is no longer generated"));
        }
    }
    assert!(
        stale.is_empty(),
        "generated WGSL differs from crates/gesture-gpu/snapshots/ ({}); review the change and \
         regenerate with GESTICULATE_UPDATE_SNAPSHOTS=1 cargo test -p gesture-gpu --test \
         wgsl_snapshots",
        stale.join("; ")
    );
}

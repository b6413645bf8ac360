//! Regenerates the default avatar, `crates/avatar/assets/mannequin.glb`.
//!
//! Usage: `cargo run -p avatar --bin make-mannequin [OUT.glb]`.

use std::process::ExitCode;

fn main() -> ExitCode {
    let out = std::env::args().nth(1).unwrap_or_else(|| {
        concat!(env!("CARGO_MANIFEST_DIR"), "/assets/mannequin.glb").to_string()
    });
    let mesh = avatar::mannequin::build_mesh();
    let glb = avatar::mannequin::write_glb(&mesh);
    match std::fs::write(&out, &glb) {
        Ok(()) => {
            println!(
                "wrote {out}: {} vertices, {} triangles, {} bytes",
                mesh.positions_cm.len(),
                mesh.indices.len() / 3,
                glb.len()
            );
            ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("make-mannequin: writing {out}: {error}");
            ExitCode::FAILURE
        }
    }
}

//! The generated recurrence and projection kernels parse and validates with naga (no GPU needed) for the
//! widths the models use, like the WGSL files under `shaders/` do in the workspace test.

use gesture_gpu::shaders;

fn validate(source: &str) -> Result<(), String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::default(),
    )
    .validate(&module)
    .map(drop)
    .map_err(|e| format!("{e:?}"))
}

#[test]
fn recurrent_kernel_validates_for_tiny_and_default_widths() {
    for hidden in [4, 16, 256] {
        if let Err(error) = validate(&shaders::recurrent(hidden)) {
            panic!("recurrent kernel for hidden {hidden}: {error}");
        }
    }
}

#[test]
fn projection_kernel_validates_for_tiny_and_default_widths() {
    // GRU-1 inputs (tiny 8 + 8 + 36, default 128 + 128 + 36) and GRU-2 inputs (hidden).
    for in_width in [4, 16, 52, 256, 292] {
        if let Err(error) = validate(&shaders::project(in_width)) {
            panic!("projection kernel for input width {in_width}: {error}");
        }
    }
}

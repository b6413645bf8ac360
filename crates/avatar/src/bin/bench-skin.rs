//! Benchmark of skinning and rendering: the GPU kernel beside the CPU reference (the
//! baseline), measured in the same run on the same avatar and poses.
//!
//! Usage: `cargo run --release -p avatar --bin bench-skin [AVATAR.glb] [ITERATIONS]`
//! (default: the bundled mannequin, 50 iterations). Set `WGPU_BACKEND=vulkan` for lavapipe.

use std::process::ExitCode;
use std::time::Instant;

use avatar::gpu::AvatarRenderer;
use avatar::headless::{OffscreenAvatar, FORMAT};
use avatar::pose::NamedPose;
use avatar::{skin_cpu, Retarget};

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("bench-skin: {error}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let path = args.next();
    let iterations: usize = match args.next() {
        Some(n) => n
            .parse()
            .map_err(|_| format!("bad iteration count {n:?}"))?,
        None => 50,
    };
    let avatar = match &path {
        Some(p) => avatar::load_file(std::path::Path::new(p)).map_err(|e| e.to_string())?,
        None => avatar::load_glb(avatar::MANNEQUIN_GLB).map_err(|e| e.to_string())?,
    };
    let retarget = Retarget::new(&avatar, None).map_err(|e| e.to_string())?;
    let gpu_device::HeadlessDevice {
        device,
        queue,
        info,
    } = gpu_device::headless_device(gpu_device::DeviceOptions::default())
        .map_err(|e| e.to_string())?;
    let palettes: Vec<Vec<glam::Mat4>> = NamedPose::ALL
        .iter()
        .map(|p| {
            avatar.palette_matrices(&avatar.world_matrices(&retarget.pose(&avatar, &p.rotations())))
        })
        .collect();
    println!(
        "avatar: {} ({} vertices, {} joints); adapter: {} ({:?}); {iterations} iterations",
        path.as_deref().unwrap_or("bundled mannequin"),
        avatar.vertex_count(),
        avatar.palette.len(),
        info.name,
        info.backend
    );

    // Baseline: the CPU reference, one thread.
    let start = Instant::now();
    let mut checksum = 0.0f32;
    for i in 0..iterations {
        let palette = &palettes[i % palettes.len()];
        for p in &avatar.primitives {
            checksum += skin_cpu::skin(&p.vertices, palette)[0].position.x;
        }
    }
    let cpu_ms = start.elapsed().as_secs_f64() * 1e3 / iterations as f64;

    // GPU skinning: upload the palette, dispatch, wait.
    let renderer =
        AvatarRenderer::new(&device, &queue, &avatar, FORMAT).map_err(|e| e.to_string())?;
    let skin_once = |i: usize| -> Result<(), String> {
        renderer
            .set_palette(&queue, &palettes[i % palettes.len()])
            .map_err(|e| e.to_string())?;
        let mut encoder = device.create_command_encoder(&Default::default());
        renderer.encode_skinning(&mut encoder);
        queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| e.to_string())?;
        Ok(())
    };
    skin_once(0)?; // warm-up (pipeline compilation)
    let start = Instant::now();
    for i in 0..iterations {
        skin_once(i)?;
    }
    let gpu_ms = start.elapsed().as_secs_f64() * 1e3 / iterations as f64;

    // A whole frame: skinning, 4x MSAA drawing at 640x360 and reading the picture back.
    let mut off = OffscreenAvatar::new(&device, &queue, avatar, retarget, 640, 360)
        .map_err(|e| e.to_string())?;
    let poses: Vec<_> = NamedPose::ALL.iter().map(|p| p.rotations()).collect();
    off.render(&device, &queue, &poses[0])
        .map_err(|e| e.to_string())?;
    let frames = iterations.clamp(1, 20);
    let start = Instant::now();
    for i in 0..frames {
        off.render(&device, &queue, &poses[i % poses.len()])
            .map_err(|e| e.to_string())?;
    }
    let frame_ms = start.elapsed().as_secs_f64() * 1e3 / frames as f64;

    println!("cpu reference skinning (baseline): {cpu_ms:8.3} ms/pose");
    println!(
        "gpu skinning (upload + dispatch + wait): {gpu_ms:8.3} ms/pose  ({:.1}x the baseline)",
        cpu_ms / gpu_ms
    );
    println!("gpu frame 640x360 4x MSAA incl. readback: {frame_ms:8.3} ms/frame");
    if !checksum.is_finite() {
        return Err("CPU skinning produced non-finite positions".to_string());
    }
    Ok(())
}

//! GPU skinning and rendering on a headless device (lavapipe in CI): the WGSL skinning kernel
//! matches the CPU reference, and the mannequin's pictures match the golden images.

mod support;

use std::path::PathBuf;

use avatar::gpu::AvatarRenderer;
use avatar::headless::{Image, OffscreenAvatar, FORMAT};
use avatar::pose::NamedPose;
use avatar::{skin_cpu, Avatar, Retarget};

/// Skinned positions may differ from the CPU by this fraction of the torso length (f32 FMA
/// and summation order differ between the two).
const POSITION_TOLERANCE_PER_TORSO: f32 = 1e-5;
/// Largest difference between GPU and CPU unit normals.
const NORMAL_TOLERANCE: f32 = 1e-4;
/// Golden comparison: mean absolute difference per channel (0-255 scale), and the share of
/// pixels allowed to differ by more than [`GOLDEN_PIXEL_STEP`] in some channel.
const GOLDEN_MEAN_TOLERANCE: f64 = 1.5;
const GOLDEN_OUTLIER_SHARE: f64 = 0.01;
const GOLDEN_PIXEL_STEP: i32 = 24;
const GOLDEN_SIZE: (u32, u32) = (256, 144);

fn check_skinning(device: &wgpu::Device, queue: &wgpu::Queue, name: &str, avatar: &Avatar) {
    let retarget = Retarget::new(avatar, None).expect("retarget");
    let torso = retarget.hips.distance(retarget.head);
    let renderer = AvatarRenderer::new(device, queue, avatar, FORMAT).expect("renderer");
    for pose in NamedPose::ALL {
        let world = avatar.world_matrices(&retarget.pose(avatar, &pose.rotations()));
        let palette = avatar.palette_matrices(&world);
        renderer.set_palette(queue, &palette).expect("palette");
        let mut encoder = device.create_command_encoder(&Default::default());
        renderer.encode_skinning(&mut encoder);
        queue.submit([encoder.finish()]);
        let gpu = renderer.read_skinned(device, queue).expect("readback");
        let cpu: Vec<skin_cpu::Skinned> = avatar
            .primitives
            .iter()
            .flat_map(|p| skin_cpu::skin(&p.vertices, &palette))
            .collect();
        assert_eq!(gpu.len(), cpu.len());
        let (mut worst_p, mut worst_n) = (0.0f32, 0.0f32);
        for (g, c) in gpu.iter().zip(&cpu) {
            worst_p = worst_p.max(g.position.distance(c.position));
            worst_n = worst_n.max(g.normal.distance(c.normal));
        }
        eprintln!(
            "{name} {}: {} vertices, max position error {:.2e} torso, normal {worst_n:.2e}",
            pose.name(),
            gpu.len(),
            worst_p / torso
        );
        assert!(
            worst_p <= POSITION_TOLERANCE_PER_TORSO * torso,
            "{name}: positions off by {worst_p}"
        );
        assert!(
            worst_n <= NORMAL_TOLERANCE,
            "{name}: normals off by {worst_n}"
        );
        // Posing really moved the surface (the test is not comparing the T-pose with itself).
        if pose != NamedPose::TPose {
            let t_pose = avatar.palette_matrices(
                &avatar.world_matrices(&retarget.pose(avatar, &avatar::pose::T_POSE)),
            );
            let moved = avatar
                .primitives
                .iter()
                .flat_map(|p| skin_cpu::skin(&p.vertices, &t_pose))
                .zip(&cpu)
                .filter(|(a, b)| a.position.distance(b.position) > 0.05 * torso)
                .count();
            assert!(
                moved > cpu.len() / 20,
                "{name} {}: only {moved} vertices moved",
                pose.name()
            );
        }
    }
}

#[test]
fn skinning_matches_reference() {
    let Some((device, queue)) = support::device() else {
        return;
    };
    let mannequin = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    check_skinning(&device, &queue, "mannequin", &mannequin);
    for name in support::SHARED_AVATARS {
        if let Some(path) = support::shared_asset(name) {
            check_skinning(
                &device,
                &queue,
                name,
                &avatar::load_file(&path).expect(name),
            );
        }
    }
}

fn golden_path(pose: NamedPose) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(format!("mannequin_{}.png", pose.name()))
}

/// (mean absolute channel difference, share of pixels beyond the step).
fn compare(a: &Image, b: &Image) -> (f64, f64) {
    let mut sum = 0u64;
    let mut outliers = 0usize;
    for (pa, pb) in a.rgba8.chunks_exact(4).zip(b.rgba8.chunks_exact(4)) {
        let mut worst = 0;
        for k in 0..3 {
            let d = (i32::from(pa[k]) - i32::from(pb[k])).abs();
            sum += d as u64;
            worst = worst.max(d);
        }
        if worst > GOLDEN_PIXEL_STEP {
            outliers += 1;
        }
    }
    let pixels = (a.width * a.height) as f64;
    (sum as f64 / (pixels * 3.0), outliers as f64 / pixels)
}

#[test]
fn mannequin_matches_golden_images() {
    let Some((device, queue)) = support::device() else {
        return;
    };
    let bless = std::env::var_os("GESTICULATE_BLESS").is_some_and(|v| v == "1");
    let avatar = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    let retarget = Retarget::new(&avatar, None).expect("retarget");
    let (w, h) = GOLDEN_SIZE;
    let mut off = OffscreenAvatar::new(&device, &queue, avatar, retarget, w, h).expect("renderer");
    let mut frames = Vec::new();
    for pose in NamedPose::ALL {
        let image = off
            .render(&device, &queue, &pose.rotations())
            .expect("render");
        let path = golden_path(pose);
        if bless {
            std::fs::create_dir_all(path.parent().expect("folder")).expect("golden folder");
            std::fs::write(&path, image.to_png()).expect("write golden");
            eprintln!("blessed {}", path.display());
        } else {
            let golden = Image::read_png(&path).unwrap_or_else(|e| {
                panic!("{e}; run with GESTICULATE_BLESS=1 to write the golden images")
            });
            assert_eq!((golden.width, golden.height), (w, h));
            let (mean, share) = compare(&image, &golden);
            eprintln!(
                "{}: mean diff {mean:.3}, outliers {:.3}%",
                pose.name(),
                share * 100.0
            );
            let actual = support::picture_dir().join(format!("golden_actual_{}.png", pose.name()));
            let _ = std::fs::write(&actual, image.to_png());
            assert!(
                mean <= GOLDEN_MEAN_TOLERANCE && share <= GOLDEN_OUTLIER_SHARE,
                "{} differs from {} (mean {mean:.2}, {:.2}% pixels); see {}",
                pose.name(),
                path.display(),
                share * 100.0,
                actual.display()
            );
        }
        frames.push(image);
    }
    // The poses are told apart: each differs clearly from the rest pose.
    for (pose, frame) in NamedPose::ALL.iter().zip(&frames).skip(1) {
        let (mean, _) = compare(frame, &frames[0]);
        assert!(
            mean > 2.0,
            "{} looks like the rest pose (mean diff {mean:.2})",
            pose.name()
        );
    }
}

/// Share of pixels that may differ beyond the step between one sample and four: the edges,
/// where MSAA blends avatar and backdrop (about 2% of the picture at this size).
const ONE_SAMPLE_OUTLIER_SHARE: f64 = 0.05;

#[test]
fn one_sample_draws_the_same_picture_but_its_edges() {
    let Some((device, queue)) = support::device() else {
        return;
    };
    let avatar = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    let retarget = Retarget::new(&avatar, None).expect("retarget");
    let size = GOLDEN_SIZE;
    let mut four =
        OffscreenAvatar::with_samples(&device, &queue, avatar.clone(), retarget.clone(), size, 4)
            .expect("4 samples");
    let mut one =
        OffscreenAvatar::with_samples(&device, &queue, avatar, retarget, size, 1).expect("1");
    let pose = NamedPose::ALL[1].rotations();
    let a = four.render(&device, &queue, &pose).expect("render 4");
    let b = one.render(&device, &queue, &pose).expect("render 1");
    let (mean, share) = compare(&a, &b);
    eprintln!(
        "1 against 4 samples: mean diff {mean:.3}, {:.2}% pixels",
        share * 100.0
    );
    assert!(share > 0.0, "one sample should alias some edge pixels");
    assert!(
        share <= ONE_SAMPLE_OUTLIER_SHARE && mean <= GOLDEN_MEAN_TOLERANCE,
        "one sample differs from four beyond the edges: mean {mean:.2}, {:.2}% pixels",
        share * 100.0
    );
}

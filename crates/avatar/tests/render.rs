//! Rendering on the GPU (lavapipe in CI): every shared avatar (and the mannequin) retargeted
//! into the test poses is drawn, and the poses are told apart; the contact sheets are kept for
//! looking at.

mod support;

use avatar::headless::{Image, OffscreenAvatar};
use avatar::pose::NamedPose;
use avatar::Retarget;

const SIZE: (u32, u32) = (320, 180);
/// Least share of the picture the avatar covers in every pose.
const MIN_FOREGROUND: f64 = 0.02;
/// Least mean channel difference between the rest pose and every other pose.
const MIN_POSE_DIFFERENCE: f64 = 0.5;

/// Share of pixels that differ from the backdrop ([`support::silhouette`]).
fn foreground(image: &Image) -> f64 {
    let mask = support::silhouette(image);
    mask.iter().filter(|&&x| x).count() as f64 / mask.len() as f64
}

fn mean_difference(a: &Image, b: &Image) -> f64 {
    let sum: u64 = a
        .rgba8
        .iter()
        .zip(&b.rgba8)
        .map(|(&x, &y)| u64::from(x.abs_diff(y)))
        .sum();
    sum as f64 / a.rgba8.len() as f64
}

fn render_all(device: &wgpu::Device, queue: &wgpu::Queue, avatar: avatar::Avatar) -> Vec<Image> {
    let retarget = Retarget::new(&avatar, None).expect("retarget");
    let mut off =
        OffscreenAvatar::new(device, queue, avatar, retarget, SIZE.0, SIZE.1).expect("renderer");
    NamedPose::ALL
        .iter()
        .map(|p| off.render(device, queue, &p.rotations()).expect("render"))
        .collect()
}

#[test]
fn shared_avatars_render_in_the_test_poses() {
    let Some((device, queue)) = support::device() else {
        return;
    };
    let mut sources = vec![("mannequin".to_string(), support::mannequin_path())];
    for name in support::SHARED_AVATARS {
        if let Some(path) = support::shared_asset(name) {
            sources.push((
                name.trim_start_matches("avatars/")
                    .trim_end_matches(".glb")
                    .to_string(),
                path,
            ));
        }
    }
    for (name, path) in sources {
        let avatar = avatar::load_file(&path).expect("load");
        let frames = render_all(&device, &queue, avatar);
        for (pose, frame) in NamedPose::ALL.iter().zip(&frames) {
            let share = foreground(frame);
            assert!(
                share > MIN_FOREGROUND,
                "{name} in {}: the avatar covers only {:.1}% of the picture",
                pose.name(),
                share * 100.0
            );
        }
        for (pose, frame) in NamedPose::ALL.iter().zip(&frames).skip(1) {
            let d = mean_difference(frame, &frames[0]);
            assert!(
                d > MIN_POSE_DIFFERENCE,
                "{name}: {} looks like the rest pose (mean difference {d:.2})",
                pose.name()
            );
        }
        let sheet = Image::contact_sheet(&frames, 3).expect("sheet");
        let out = support::picture_dir().join(format!("{name}.png"));
        std::fs::write(&out, sheet.to_png()).expect("write png");
        eprintln!("wrote {}", out.display());
    }
}

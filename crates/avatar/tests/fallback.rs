//! The WebGL2 fallback renderer (CPU skinning, base colours) on a headless device (lavapipe in
//! CI): it draws the avatar where the WebGPU renderer does, pose by pose.

mod support;

use avatar::fallback::FallbackRenderer;
use avatar::headless::{OffscreenAvatar, FORMAT};
use avatar::pose::NamedPose;
use avatar::{Avatar, Retarget};

const SIZE: (u32, u32) = (192, 108);
/// Least intersection over union of the two renderers' silhouettes. They skin the same way
/// (the fallback with the reference the GPU kernel is tested against) and use the same camera,
/// so only edge pixels may differ: about 2-4% of a silhouette at this size.
const MIN_SILHOUETTE_IOU: f64 = 0.9;

fn iou(a: &[bool], b: &[bool]) -> f64 {
    let both = a.iter().zip(b).filter(|(&x, &y)| x && y).count();
    let either = a.iter().zip(b).filter(|(&x, &y)| x || y).count();
    both as f64 / either.max(1) as f64
}

fn check(device: &wgpu::Device, queue: &wgpu::Queue, name: &str, avatar: Avatar) {
    let retarget = Retarget::new(&avatar, None).expect("retarget");
    let mut reference =
        OffscreenAvatar::with_samples(device, queue, avatar.clone(), retarget.clone(), SIZE, 1)
            .expect("WebGPU renderer");
    let mut fallback =
        OffscreenAvatar::fallback(device, avatar, retarget, SIZE).expect("fallback renderer");
    for pose in NamedPose::ALL {
        let rotations = pose.rotations();
        let want = reference.render(device, queue, &rotations).expect("render");
        let got = fallback.render(device, queue, &rotations).expect("render");
        let (a, b) = (support::silhouette(&want), support::silhouette(&got));
        let cover = b.iter().filter(|&&x| x).count() as f64 / b.len() as f64;
        let overlap = iou(&a, &b);
        eprintln!(
            "{name} {}: fallback covers {:.1}%, silhouette IoU {overlap:.3}",
            pose.name(),
            cover * 100.0
        );
        assert!(
            cover > 0.02,
            "{name} {}: the fallback drew nothing",
            pose.name()
        );
        assert!(
            overlap >= MIN_SILHOUETTE_IOU,
            "{name} {}: the fallback's silhouette overlaps the WebGPU renderer's by {overlap:.3}",
            pose.name()
        );
    }
}

#[test]
fn fallback_draws_the_avatar_where_the_renderer_does() {
    let Some((device, queue)) = support::device() else {
        return;
    };
    let mannequin = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    check(&device, &queue, "mannequin", mannequin);
    if let Some(path) = support::shared_asset(support::SHARED_AVATARS[0]) {
        let avatar = avatar::load_file(&path).expect("shared avatar");
        check(&device, &queue, support::SHARED_AVATARS[0], avatar);
    }
}

#[test]
fn fallback_refuses_an_avatar_without_triangles() {
    let Some((device, _queue)) = support::device() else {
        return;
    };
    let mut avatar = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    avatar.primitives.clear();
    let error = FallbackRenderer::new(&device, &avatar, FORMAT)
        .err()
        .expect("an empty avatar is refused");
    assert!(matches!(error, avatar::gpu::RenderError::Empty), "{error}");
}

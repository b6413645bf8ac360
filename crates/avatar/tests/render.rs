//! Rendering on the GPU (lavapipe in CI): golden images of the default mannequin, and every
//! shared avatar retargeted into the same poses.

mod support;

use avatar::headless::{Image, OffscreenAvatar};
use avatar::pose::NamedPose;
use avatar::Retarget;

const SIZE: (u32, u32) = (320, 180);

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
        let sheet = Image::contact_sheet(&frames, 3).expect("sheet");
        let out = support::picture_dir().join(format!("{name}.png"));
        std::fs::write(&out, sheet.to_png()).expect("write png");
        eprintln!("wrote {}", out.display());
    }
}

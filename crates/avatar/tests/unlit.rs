//! Unlit materials (KHR_materials_unlit, VRM 1.0 MToon, VRM 0.x MToon and unlit shaders): the
//! loader finds them, and both renderers draw them as their base colour, without the lighting
//! that shades every other material.

mod support;

use avatar::glb::{join_glb, split_glb};
use avatar::headless::{Image, OffscreenAvatar};
use avatar::pose::NamedPose;
use avatar::{Avatar, Retarget};
use serde_json::json;

const SIZE: (u32, u32) = (192, 108);
/// Shades (colours quantised to 4 bits a channel) a lit mannequin shows at least: the lights
/// grade its surface (34 on the WebGPU renderer at this size).
const MIN_LIT_SHADES: usize = 12;
/// Shades an unlit one may show: its one base colour, and edge pixels blended with the
/// backdrop.
const MAX_UNLIT_SHARE_OFF_COLOUR: f64 = 0.08;

/// The mannequin's file with its one material marked unlit by `mark`.
fn mannequin_with(mark: impl Fn(&mut serde_json::Value)) -> Vec<u8> {
    let (mut doc, bin) = split_glb(avatar::MANNEQUIN_GLB).expect("mannequin glb");
    mark(&mut doc);
    join_glb(&doc, bin).expect("joined")
}

fn khr_unlit() -> Vec<u8> {
    mannequin_with(|doc| {
        doc["materials"][0]["extensions"] = json!({ "KHR_materials_unlit": {} });
        doc["extensionsUsed"] = json!(["KHR_materials_unlit"]);
    })
}

#[test]
fn unlit_materials_are_found_in_every_form() {
    let mtoon1 = mannequin_with(|doc| {
        doc["materials"][0]["extensions"] =
            json!({ "VRMC_materials_mtoon": { "specVersion": "1.0" } });
    });
    let mtoon0 = mannequin_with(|doc| {
        let name = doc["materials"][0]["name"].clone();
        doc["extensions"] = json!({ "VRM": { "materialProperties": [
            { "name": name, "shader": "VRM/MToon" }
        ]}});
    });
    let standard0 = mannequin_with(|doc| {
        let name = doc["materials"][0]["name"].clone();
        doc["extensions"] = json!({ "VRM": { "materialProperties": [
            { "name": name, "shader": "VRM_USE_GLTFSHADER" }
        ]}});
    });
    for (what, bytes, unlit) in [
        ("KHR_materials_unlit", khr_unlit(), true),
        ("VRMC_materials_mtoon", mtoon1, true),
        ("VRM 0.x MToon", mtoon0, true),
        ("VRM 0.x glTF shader", standard0, false),
        ("plain glTF", avatar::MANNEQUIN_GLB.to_vec(), false),
    ] {
        let avatar = avatar::load_glb(&bytes).expect("loads");
        assert_eq!(avatar.materials[0].unlit, unlit, "{what}");
    }
    // The shared VRM 0.x sample asks for glTF's own (lit) shading.
    if let Some(path) = support::shared_asset("avatars/cryptovoxels.vrm") {
        let vrm = avatar::load_file(&path).expect("cryptovoxels.vrm");
        assert!(vrm.materials.iter().all(|m| !m.unlit));
    }
}

/// The foreground's distinct colours (channels quantised to 4 bits), and the share of its
/// pixels that are not its most common colour.
fn shades(image: &Image) -> (usize, f64) {
    let mask = support::silhouette(image);
    let mut counts = std::collections::HashMap::new();
    for (px, &fg) in image.rgba8.chunks_exact(4).zip(&mask) {
        if fg {
            *counts
                .entry([px[0] >> 4, px[1] >> 4, px[2] >> 4])
                .or_insert(0usize) += 1;
        }
    }
    let total: usize = counts.values().sum();
    let top = counts.values().copied().max().unwrap_or(0);
    (counts.len(), 1.0 - top as f64 / total.max(1) as f64)
}

fn draw_both(device: &wgpu::Device, queue: &wgpu::Queue, avatar: Avatar) -> [Image; 2] {
    let retarget = Retarget::new(&avatar, None).expect("retarget");
    let rotations = NamedPose::ALL[0].rotations();
    let mut webgpu =
        OffscreenAvatar::with_samples(device, queue, avatar.clone(), retarget.clone(), SIZE, 1)
            .expect("WebGPU renderer");
    let mut fallback =
        OffscreenAvatar::fallback(device, avatar, retarget, SIZE).expect("fallback renderer");
    [
        webgpu.render(device, queue, &rotations).expect("render"),
        fallback.render(device, queue, &rotations).expect("render"),
    ]
}

#[test]
fn unlit_materials_are_drawn_as_their_base_colour() {
    let Some((device, queue)) = support::device() else {
        return;
    };
    let lit = avatar::load_glb(avatar::MANNEQUIN_GLB).expect("mannequin");
    let unlit = avatar::load_glb(&khr_unlit()).expect("unlit mannequin");
    for (renderer, (lit_image, unlit_image)) in ["WebGPU", "fallback"].iter().zip(
        draw_both(&device, &queue, lit)
            .into_iter()
            .zip(draw_both(&device, &queue, unlit)),
    ) {
        let (lit_shades, lit_off) = shades(&lit_image);
        let (unlit_shades, off) = shades(&unlit_image);
        eprintln!(
            "{renderer}: lit {lit_shades} shades ({lit_off:.3} off the commonest), \
             unlit {unlit_shades} ({off:.3} off its colour)"
        );
        assert!(
            lit_off > 0.5,
            "{renderer}: the lit figure is nearly one colour"
        );
        assert!(
            lit_shades >= MIN_LIT_SHADES,
            "{renderer}: lit shows {lit_shades} shades"
        );
        assert!(
            off <= MAX_UNLIT_SHARE_OFF_COLOUR,
            "{renderer}: {off:.3} of the unlit figure is not its base colour"
        );
    }
}

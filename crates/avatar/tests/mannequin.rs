//! The default mannequin: regenerated here and validated, and the committed asset is what the
//! generator writes.

mod support;

use avatar::mannequin;
use gesture_model::skeleton::SKELETON;

#[test]
fn regenerated_mannequin_is_a_valid_skinned_gltf() {
    let mesh = mannequin::build_mesh();
    let glb = mannequin::write_glb(&mesh);
    // The gltf crate accepts it (with its own validation).
    let (document, _buffers, _images) = gltf::import_slice(&glb).expect("valid glTF 2.0");
    assert_eq!(document.skins().count(), 1);
    let skin = document.skins().next().expect("skin");
    let joint_names: Vec<&str> = skin.joints().filter_map(|n| n.name()).collect();
    let expected: Vec<&str> = SKELETON.iter().map(|j| j.name).collect();
    assert_eq!(joint_names, expected, "rigged on the Takeuchi skeleton");

    let avatar = avatar::load_glb(&glb).expect("loads");
    assert!(avatar.warnings.is_empty(), "{:?}", avatar.warnings);
    let vertices = &avatar.primitives[0].vertices;
    assert!(vertices.len() > 2_000, "{} vertices", vertices.len());
    for (i, v) in vertices.iter().enumerate() {
        let sum: f32 = v.weights.iter().sum();
        assert!((sum - 1.0).abs() < 1e-5, "vertex {i}: weights sum to {sum}");
        assert!(
            v.weights[0] > 0.25,
            "vertex {i} is barely bound: {:?}",
            v.weights
        );
        assert!(v.weights.iter().all(|&w| (0.0..=1.0).contains(&w)));
        assert!(v.joints.iter().all(|&j| (j as usize) < SKELETON.len()));
    }
    // Every joint moves some skin, so every bone bends the surface.
    for (j, joint) in SKELETON.iter().enumerate() {
        let bound = vertices
            .iter()
            .filter(|v| {
                v.joints
                    .iter()
                    .zip(v.weights)
                    .any(|(&k, w)| k as usize == j && w > 0.5)
            })
            .count();
        assert!(bound > 20, "{} drives only {bound} vertices", joint.name);
    }
    // A closed surface: every edge is shared by exactly two triangles (no seams, no holes).
    let mut edges = std::collections::HashMap::new();
    for t in mesh.indices.chunks_exact(3) {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_insert(0u32) += 1;
        }
    }
    let open = edges.values().filter(|&&n| n != 2).count();
    assert_eq!(open, 0, "{open} edges are not shared by two triangles");

    // The committed asset is this generator's output (regenerate with
    // `cargo run -p avatar --bin make-mannequin` after changing the generator).
    let committed = avatar::load_file(&support::mannequin_path()).expect("committed asset loads");
    let old = &committed.primitives[0].vertices;
    assert_eq!(old.len(), vertices.len(), "assets/mannequin.glb is stale");
    let worst = old
        .iter()
        .zip(vertices)
        .map(|(a, b)| a.position.distance(b.position))
        .fold(0.0, f32::max);
    assert!(
        worst < 1e-5,
        "assets/mannequin.glb is stale (moved {worst} m)"
    );
    assert_eq!(
        avatar::MANNEQUIN_GLB.len(),
        std::fs::read(support::mannequin_path()).map_or(0, |b| b.len())
    );
}

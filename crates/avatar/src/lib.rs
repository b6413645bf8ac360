//! Gesticulate's avatar: the default mannequin, glTF loading, retargeting of the model's 12
//! joints, skinning (CPU reference and wgpu) and headless rendering.
//!
//! - [`mannequin`]: the generated default avatar (bundled as [`MANNEQUIN_GLB`]);
//! - [`load`]: glTF 2.0 files into an [`Avatar`] (nodes, palette, primitives, materials);
//! - [`retarget`]: the model's joints onto any avatar skeleton, in world space;
//! - [`pose`]: 36-D poses to joint rotations, motion sampled by slerp, the rest pose of silence
//!   (arms at the sides) and the T-pose, named test poses;
//! - [`skin_cpu`] / [`gpu`]: linear blend skinning on the CPU (reference) and with wgpu, and
//!   [`gpu::AvatarRenderer`], which skins and draws with wgpu;
//! - [`fallback`]: the renderer for devices without compute shaders (WebGL2): CPU skinning,
//!   base colours; [`renderer`]: either of the two behind one call;
//! - [`export`]: a take as an animated glTF binary (the avatar's file plus a clip);
//! - [`camera`]: framing and lights; [`headless`]: offscreen frames, PNG, contact sheets, and
//!   [`headless::rest_view`], the framing of the rest pose with room for gestures.

pub mod camera;
pub mod export;
pub mod fallback;
pub mod glb;
pub mod gpu;
pub mod headless;
pub mod humanoid;
pub mod load;
#[cfg(not(target_arch = "wasm32"))]
pub mod mannequin;
pub mod model;
pub mod pose;
pub mod renderer;
pub mod retarget;
pub mod skin_cpu;

pub use load::{load_file, load_glb, LoadError};
pub use model::Avatar;
pub use retarget::{Retarget, RetargetError};

/// The default avatar (regenerate with `cargo run -p avatar --bin make-mannequin`).
pub const MANNEQUIN_GLB: &[u8] = include_bytes!("../assets/mannequin.glb");

//! The Gesticulate model contract (DESIGN.md sections 4-7), free of GPU and browser code.
//!
//! - [`skeleton`]: the 12 joints the model drives, on the Takeuchi et al. 2017 BVH skeleton;
//! - [`rotation`]: rotation vectors (axis * angle) and quaternions.

pub mod rotation;
pub mod skeleton;

/// Motion frames per second.
pub const MOTION_FPS: u32 = 20;

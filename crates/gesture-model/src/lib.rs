//! The Gesticulate model contract (docs/DESIGN.md sections 4-7), free of GPU and browser code.
//!
//! - [`skeleton`]: the 12 joints the model drives, on the Takeuchi et al. 2017 BVH skeleton;
//! - [`rest_pose`]: the pose of silence (arms at the sides), shared with the trainer;
//! - [`rotation`]: rotation vectors (axis * angle) and quaternions;
//! - [`bvh`]: reading any BVH file into model motion, writing motion as Takeuchi BVH;
//! - [`manifest`], [`weights`], [`model`]: the weights contract (docs/DESIGN.md 7), strictly
//!   checked;
//! - [`generator`]: the CPU reference generator (docs/DESIGN.md 5), the ground truth for GPU paths;
//! - [`fast`]: the fast CPU generator (batched, SIMD), which the page and the CLI run;
//! - [`synth`], [`noise`], [`filter`]: chunked synthesis of any length, seeded noise, smoothing;
//! - [`golden`]: the trainer's golden outputs that the generators are tested against.

pub mod bvh;
pub mod energy;
pub mod error;
pub mod fast;
pub mod filter;
pub mod generator;
pub mod golden;
pub mod manifest;
pub mod model;
pub mod noise;
pub mod rest_pose;
pub mod rotation;
pub mod skeleton;
pub mod synth;
pub mod weights;

pub use error::ModelError;
pub use fast::FastGenerator;
pub use generator::{ChunkGenerator, ChunkInput, CpuGenerator, SequenceChunk};
pub use manifest::Manifest;
pub use model::Model;

/// Motion frames per second.
pub const MOTION_FPS: u32 = 20;

//! WGSL sources of the generator's kernels, each with the shared prelude before it (WGSL has
//! no includes): the uniform structs generated from [`crate::layout`], then
//! `shaders/generator_common.wgsl`. The seed kernel is a file under `shaders/`; the others are
//! generated for the model's shape by their modules (committed as snapshots under
//! `crates/gesture-gpu/snapshots/`, so a change to a generator shows as a WGSL diff).

use crate::layout::{Dims, Layer};

/// `shaders/generator_common.wgsl`: the declarations every kernel shares, after the uniform
/// structs.
const COMMON_FILE: &str = include_str!("../../../shaders/generator_common.wgsl");
/// `shaders/gru_seed.wgsl`: the sequence path's seed-pose term.
const SEED_FILE: &str = include_str!("../../../shaders/gru_seed.wgsl");

/// The prelude of every generator kernel: the uniform structs generated from
/// [`Dims`] and [`Layer`], then `generator_common.wgsl`.
pub fn common() -> String {
    format!("{}\n{}\n{COMMON_FILE}", Dims::WGSL, Layer::WGSL)
}

/// The sequence path's seed-pose kernel (`gru_seed.wgsl`), prelude included.
pub fn seed() -> String {
    format!("{}{SEED_FILE}", common())
}

/// The generator's WGSL files under `shaders/`, by file name, each as the GPU compiles it:
/// the prelude alone, and every kernel file with the prelude before it.
pub fn files() -> [(&'static str, String); 2] {
    [
        ("generator_common.wgsl", common()),
        ("gru_seed.wgsl", seed()),
    ]
}

/// The GRU input-projection kernel for `shape`, prelude included: generated, not a file
/// (see [`crate::project`]), its loop in `form`.
pub fn project(shape: crate::project::Shape, form: crate::Form) -> String {
    format!("{}{}", common(), crate::project::source(shape, form))
}

/// The input-MLP kernel for these layer widths, prelude included: generated, not a file
/// (see [`crate::input`]), its loops in `form`.
pub fn input(widths: crate::input::Widths, form: crate::Form) -> String {
    format!("{}{}", common(), crate::input::source(widths, form))
}

/// The output-MLP kernel for GRU width `hidden` and hidden-layer width `out_hidden`,
/// prelude included: generated, not a file (see [`crate::output`]), its loops in `form`.
pub fn output(hidden: usize, out_hidden: usize, form: crate::Form) -> String {
    format!(
        "{}{}",
        common(),
        crate::output::source(hidden, out_hidden, form)
    )
}

/// The LayerNorm kernel for chunks of `frames` x `hidden`, prelude included: generated,
/// not a file (see [`crate::norm`]).
pub fn layer_norm(frames: usize, hidden: usize) -> String {
    format!("{}{}", common(), crate::norm::source(frames, hidden))
}

/// The GRU recurrence kernel for hidden width `hidden`, prelude included: generated, not
/// a file (see [`crate::recurrent`]). With `subgroup_size` (a device whose subgroups are
/// always that wide, and the `subgroups` feature enabled) the variant that shares the
/// hidden state through subgroup broadcasts, where the width allows it.
pub fn recurrent(hidden: usize, subgroup_size: Option<usize>) -> String {
    // No `enable subgroups;`: naga 30 rejects the directive and takes the builtins with
    // the device feature alone (browsers, which want it, get the variant without them).
    format!(
        "{}{}",
        common(),
        crate::recurrent::source(hidden, subgroup_size)
    )
}

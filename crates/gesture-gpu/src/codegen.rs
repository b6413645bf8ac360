//! Pieces of WGSL text the generated kernels share.

use std::fmt::Write;

/// The extra entry-point parameter of a kernel's subgroup variant (empty for the portable one).
pub(crate) fn lane_parameter(subgroup_size: Option<usize>) -> &'static str {
    if subgroup_size.is_some() {
        ", @builtin(subgroup_invocation_id) lane: u32"
    } else {
        ""
    }
}

/// The WGSL expression for weight quad `k` of a row starting at quad `row` (a WGSL expression,
/// an even quad). With `pairs`, quads are fetched two at a time with `wq2` (one texel where the
/// weights are packed f16): at each even `k` the pair `wp{k}` is declared into `s` first, at
/// `indent`; the odd `k` after it reuses it.
pub(crate) fn weight_quad(
    s: &mut String,
    indent: &str,
    row: &str,
    k: usize,
    pairs: bool,
) -> String {
    if !pairs {
        return format!("wq({row} + {k}u)");
    }
    let first = k - k % 2;
    if k.is_multiple_of(2) {
        // Writing into a String cannot fail.
        let _ = writeln!(s, "{indent}let wp{k} = wq2(({row}) / 2u + {}u);", k / 2);
    }
    format!("wp{first}[{}]", k % 2)
}

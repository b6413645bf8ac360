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

/// How a generated kernel's loops over its inputs are emitted.
///
/// Written out, every read of workgroup memory is at a compile-time-constant address in
/// straight-line code, which is what makes the kernels fast on llvmpipe (see DEVELOPERS.md).
/// Compact, they are WGSL loops: the code is a fraction of the size, which is what the browser
/// needs (SwiftShader compiles every pipeline when the page starts, and the written-out kernels
/// take many times longer there; docs/PERFORMANCE.md has the figures) and what real GPUs'
/// compilers expect.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    WrittenOut,
    Compact,
}

impl Form {
    /// Written out where the device has subgroups of one fixed width (lavapipe, natively;
    /// the measurements behind the written-out kernels come from there), compact elsewhere
    /// (the browser's devices, which are not asked for subgroups).
    pub fn for_subgroups(subgroup_size: Option<usize>) -> Self {
        if subgroup_size.is_some() {
            Form::WrittenOut
        } else {
            Form::Compact
        }
    }
}

/// One accumulation of a [`dot`]: `{acc} += W[row, quad] . {array}[base + quad]`.
pub(crate) struct Term<'a> {
    pub acc: String,
    pub array: &'a str,
    pub base: usize,
}

impl Term<'_> {
    /// The WGSL statement adding `weight` times the vector at `{array}[{index}]`.
    fn add(&self, weight: &str, index: &str) -> String {
        format!(
            "{acc} = {acc} + {weight} * {a}[{index}];",
            acc = self.acc,
            a = self.array
        )
    }
}

/// A dot product over `quads` weight quads of the row at quad `row` (a WGSL expression, an
/// even quad where `pairs`) with vectors in workgroup memory, each weight fetch feeding every
/// term; where `pairs`, the weights come two quads at a time (one texel where they are packed
/// f16). Written out, in a block of its own at `indent`, every read is at a constant address;
/// compact, it is a WGSL loop (see [`Form`]).
pub(crate) fn dot(
    s: &mut String,
    form: Form,
    indent: &str,
    row: &str,
    quads: usize,
    pairs: bool,
    terms: &[Term],
) {
    if form == Form::WrittenOut {
        let inner = format!("{indent}    ");
        let _ = writeln!(s, "{indent}{{");
        for k in 0..quads {
            let fetch = weight_quad(s, &inner, row, k, pairs);
            let _ = writeln!(s, "{inner}let wk{k} = {fetch};");
            for t in terms {
                let _ = writeln!(
                    s,
                    "{inner}{}",
                    t.add(&format!("wk{k}"), &format!("{}u", t.base + k))
                );
            }
        }
        let _ = writeln!(s, "{indent}}}");
        return;
    }
    let whole = if pairs { quads - quads % 2 } else { quads };
    let step = if pairs { 2 } else { 1 };
    if whole > 0 {
        let _ = writeln!(
            s,
            "{indent}for (var k = 0u; k < {whole}u; k = k + {step}u) {{"
        );
        if pairs {
            let _ = writeln!(s, "{indent}    let wp = wq2(({row} + k) / 2u);");
        } else {
            let _ = writeln!(s, "{indent}    let wk = wq({row} + k);");
        }
        for t in terms {
            let line = if pairs {
                format!(
                    "{} {}",
                    t.add("wp[0]", &format!("{}u + k", t.base)),
                    t.add("wp[1]", &format!("{}u + k + 1u", t.base))
                )
            } else {
                t.add("wk", &format!("{}u + k", t.base))
            };
            let _ = writeln!(s, "{indent}    {line}");
        }
        let _ = writeln!(s, "{indent}}}");
    }
    // An odd last quad of a paired row: its pair's second quad is the row's padding.
    if whole < quads {
        let _ = writeln!(s, "{indent}{{\n{indent}    let wk = wq({row} + {whole}u);");
        for t in terms {
            let _ = writeln!(
                s,
                "{indent}    {}",
                t.add("wk", &format!("{}u", t.base + whole))
            );
        }
        let _ = writeln!(s, "{indent}}}");
    }
}

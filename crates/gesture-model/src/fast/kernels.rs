//! The fast generator's kernels, generic over the SIMD backend: a cache-blocked GEMM over
//! packed weights, the GRU gate update and LayerNorm.
//!
//! Every function here is `#[inline(always)]`: they must inline into the backend's
//! `#[target_feature]` entry ([`super::simd::dispatch`]) to be compiled for its instruction
//! set; an out-of-line copy would be compiled for the baseline target and call each intrinsic.

use super::pack::{Packed, PANEL};
use super::simd::{Simd, LANES};
use crate::generator::LEAKY_SLOPE;
use crate::weights::LAYER_NORM_EPS;

/// Rows of `a` per cache block: 64 rows of up to 256 inputs (64 KiB) stay in L2 while every
/// weight panel streams past them once.
const BLOCK_ROWS: usize = 64;

/// What a GEMM does with `a W^T`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Epilogue {
    /// `c = a W^T + b`.
    Bias,
    /// `c = leaky(a W^T + b)`.
    BiasLeaky,
    /// `c += a W^T` (the packed bias is not used).
    Accumulate,
}

/// The left operand of a GEMM: `rows` rows of a row-major matrix, `stride` values apart.
#[derive(Debug, Clone, Copy)]
pub struct Lhs<'a> {
    pub data: &'a [f32],
    pub stride: usize,
    pub rows: usize,
}

impl<'a> Lhs<'a> {
    pub fn new(data: &'a [f32], stride: usize, rows: usize) -> Self {
        Self { data, stride, rows }
    }
}

/// `c (a.rows x w.out_dim) ∘= a (a.rows x w.in_dim) W^T`, per `epilogue`.
///
/// `c` holds rows of `c_stride` values, which must cover `w.out_dim`; only the first
/// `w.out_dim` columns of each row are written.
///
/// Rows go [`Simd::MR`] at a time against one panel, so each weight load serves `MR` rows. A
/// single row (the recurrence at batch 1) has nothing to share a load with; it takes
/// [`Simd::ROW_PANELS`] panels at once instead, so that enough independent accumulator
/// chains are in flight to hide the latency of the multiply-adds.
#[inline(always)]
pub fn gemm<S: Simd>(
    s: S,
    a: Lhs<'_>,
    w: &Packed,
    c: &mut [f32],
    c_stride: usize,
    epilogue: Epilogue,
) {
    gemm_panels(s, a, w, 0..w.panel_count(), c, c_stride, epilogue);
}

/// [`gemm`] over the outputs of panels `panels` only (e.g. one GRU direction's half of a
/// projection packed with [`Packed::concat`]); the other columns of `c` are left as they are.
#[inline(always)]
pub fn gemm_panels<S: Simd>(
    s: S,
    a: Lhs<'_>,
    w: &Packed,
    panels: std::ops::Range<usize>,
    c: &mut [f32],
    c_stride: usize,
    epilogue: Epilogue,
) {
    debug_assert!(c_stride >= w.out_dim && a.stride >= w.in_dim);
    debug_assert!(panels.end <= w.panel_count());
    let mut out = Out {
        c,
        stride: c_stride,
        epilogue,
    };
    let (first_panel, panels) = (panels.start, panels.end);
    let mut block = 0;
    while block < a.rows {
        let block_end = (block + BLOCK_ROWS).min(a.rows);
        if block_end - block == 1 {
            let mut p = first_panel;
            while p < panels {
                p += if S::ROW_PANELS >= 4 && panels - p >= 4 {
                    tile::<S, 1, 4>(s, a, block, w, p, &mut out)
                } else if S::ROW_PANELS >= 2 && panels - p >= 2 {
                    tile::<S, 1, 2>(s, a, block, w, p, &mut out)
                } else {
                    tile::<S, 1, 1>(s, a, block, w, p, &mut out)
                };
            }
        } else {
            for p in first_panel..panels {
                let mut r = block;
                while r < block_end {
                    let left = block_end - r;
                    r += if S::MR >= 4 && left >= 4 {
                        tile::<S, 4, 1>(s, a, r, w, p, &mut out)
                    } else if left >= 2 {
                        tile::<S, 2, 1>(s, a, r, w, p, &mut out)
                    } else {
                        tile::<S, 1, 1>(s, a, r, w, p, &mut out)
                    };
                }
            }
        }
        block = block_end;
    }
}

/// Where and how a GEMM writes.
struct Out<'a> {
    c: &'a mut [f32],
    stride: usize,
    epilogue: Epilogue,
}

/// The microkernel: `MR` rows from `row` on times `NP` panels from `first` on, with
/// `MR x NP x 2` vector accumulators. Returns the rows (`NP == 1`) or panels (`MR == 1`) done.
#[inline(always)]
// Index loops over the const-sized accumulator arrays: after unrolling, each index is a register.
#[allow(clippy::needless_range_loop)]
fn tile<S: Simd, const MR: usize, const NP: usize>(
    s: S,
    a: Lhs<'_>,
    row: usize,
    w: &Packed,
    first: usize,
    out: &mut Out<'_>,
) -> usize {
    let k = w.in_dim;
    let a_rows: [&[f32]; MR] =
        std::array::from_fn(|i| &a.data[(row + i) * a.stride..(row + i) * a.stride + k]);
    // Each panel as `k` rows of PANEL values: with the lengths known to be `k`, the loop
    // below indexes without bounds checks.
    let panels: [&[[f32; PANEL]]; NP] =
        std::array::from_fn(|j| &w.panel(first + j).as_chunks::<PANEL>().0[..k]);
    let mut acc = [[[s.splat(0.0); 2]; NP]; MR];
    for kk in 0..k {
        for j in 0..NP {
            let b = &panels[j][kk];
            let b0 = s.load(b);
            let b1 = s.load(&b[LANES..]);
            for i in 0..MR {
                let av = s.splat(a_rows[i][kk]);
                acc[i][j][0] = s.mul_add(av, b0, acc[i][j][0]);
                acc[i][j][1] = s.mul_add(av, b1, acc[i][j][1]);
            }
        }
    }
    let slope = s.splat(LEAKY_SLOPE);
    for (j, acc_j) in (0..NP).map(|j| (j, acc.map(|r| r[j]))) {
        let p = first + j;
        let bias = &w.bias[p * PANEL..(p + 1) * PANEL];
        let (b0, b1) = (s.load(bias), s.load(&bias[LANES..]));
        let col = p * PANEL;
        let width = (w.out_dim - col).min(PANEL);
        let full = width == PANEL;
        for (i, acc) in acc_j.iter().enumerate() {
            let dst = &mut out.c[(row + i) * out.stride + col..];
            let mut tmp = [0.0f32; PANEL];
            let mut v = *acc;
            match out.epilogue {
                Epilogue::Bias | Epilogue::BiasLeaky => {
                    v = [s.add(v[0], b0), s.add(v[1], b1)];
                    if out.epilogue == Epilogue::BiasLeaky {
                        v = [
                            s.max(v[0], s.mul(v[0], slope)),
                            s.max(v[1], s.mul(v[1], slope)),
                        ];
                    }
                }
                Epilogue::Accumulate => {
                    let old = if full {
                        [s.load(dst), s.load(&dst[LANES..])]
                    } else {
                        tmp[..width].copy_from_slice(&dst[..width]);
                        [s.load(&tmp), s.load(&tmp[LANES..])]
                    };
                    v = [s.add(v[0], old[0]), s.add(v[1], old[1])];
                }
            }
            if full {
                s.store(v[0], dst);
                s.store(v[1], &mut dst[LANES..]);
            } else {
                s.store(v[0], &mut tmp);
                s.store(v[1], &mut tmp[LANES..]);
                dst[..width].copy_from_slice(&tmp[..width]);
            }
        }
    }
    if NP == 1 {
        MR
    } else {
        NP
    }
}

/// `LANES` values of `x` from `at` (zero past its end).
#[inline(always)]
fn load_tail<S: Simd>(s: S, x: &[f32], at: usize) -> S::V {
    if at + LANES <= x.len() {
        s.load(&x[at..])
    } else {
        let mut tmp = [0.0f32; LANES];
        tmp[..x.len() - at].copy_from_slice(&x[at..]);
        s.load(&tmp)
    }
}

#[inline(always)]
fn store_tail<S: Simd>(s: S, v: S::V, x: &mut [f32], at: usize) {
    if at + LANES <= x.len() {
        s.store(v, &mut x[at..]);
    } else {
        let mut tmp = [0.0f32; LANES];
        s.store(v, &mut tmp);
        let n = x.len() - at;
        x[at..].copy_from_slice(&tmp[..n]);
    }
}

/// One GRU step for one sequence (PyTorch's gates, r z n):
/// `h = (1 - z) n + z h` with `r = σ(gi_r + gh_r)`, `z = σ(gi_z + gh_z)`,
/// `n = tanh(gi_n + r gh_n)`. `gi`, `gh` hold the three gates' `h.len()` values one after the
/// other, biases included.
#[inline(always)]
pub fn gru_gates<S: Simd>(s: S, gi: &[f32], gh: &[f32], h: &mut [f32]) {
    let hidden = h.len();
    let (gi_r, gi_z, gi_n) = (
        &gi[..hidden],
        &gi[hidden..2 * hidden],
        &gi[2 * hidden..3 * hidden],
    );
    let (gh_r, gh_z, gh_n) = (
        &gh[..hidden],
        &gh[hidden..2 * hidden],
        &gh[2 * hidden..3 * hidden],
    );
    let mut j = 0;
    while j < hidden {
        let r = s.sigmoid(s.add(load_tail(s, gi_r, j), load_tail(s, gh_r, j)));
        let z = s.sigmoid(s.add(load_tail(s, gi_z, j), load_tail(s, gh_z, j)));
        let n = s.tanh(s.mul_add(r, load_tail(s, gh_n, j), load_tail(s, gi_n, j)));
        let old = load_tail(s, h, j);
        store_tail(s, s.mul_add(z, s.sub(old, n), n), h, j);
        j += LANES;
    }
}

/// `y += x`, elementwise.
#[inline(always)]
pub fn add_assign<S: Simd>(s: S, y: &mut [f32], x: &[f32]) {
    let mut j = 0;
    while j < y.len() {
        let v = s.add(load_tail(s, y, j), load_tail(s, x, j));
        store_tail(s, v, y, j);
        j += LANES;
    }
}

/// LayerNorm over one whole `(frames, hidden)` block with per-element `gamma`, `beta`. The
/// statistics are summed in f64, as the reference does, so long blocks lose no precision.
#[inline(always)]
pub fn layer_norm<S: Simd>(s: S, block: &mut [f32], gamma: &[f32], beta: &[f32]) {
    let n = block.len() as f64;
    let mean = block.iter().map(|&v| f64::from(v)).sum::<f64>() / n;
    let var = block
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / n;
    let inv_std = s.splat((1.0 / (var + f64::from(LAYER_NORM_EPS)).sqrt()) as f32);
    let mean = s.splat(mean as f32);
    let mut j = 0;
    while j < block.len() {
        let v = s.mul(s.sub(load_tail(s, block, j), mean), inv_std);
        let v = s.mul_add(v, load_tail(s, gamma, j), load_tail(s, beta, j));
        store_tail(s, v, block, j);
        j += LANES;
    }
}

//! Dense-layer weights packed once at load for the GEMM microkernel.
//!
//! PyTorch stores `W` as `out x in` rows. The microkernel produces [`PANEL`] consecutive
//! outputs at a time and walks the inputs `k`, so it wants, for each block of [`PANEL`]
//! outputs, the `in x PANEL` transpose, contiguous: one panel streams through the cache line
//! by line while the accumulators stay in registers. Outputs past `out` are zero padded.

/// Outputs per panel: two 8-lane vectors.
pub const PANEL: usize = 16;

/// `y = W x (+ b)` with `W` packed in panels of [`PANEL`] outputs.
#[derive(Debug, Clone, PartialEq)]
pub struct Packed {
    /// Inputs (`k`).
    pub in_dim: usize,
    /// Outputs (`n`), before padding.
    pub out_dim: usize,
    /// `panels x in_dim x PANEL`.
    pub panels: Vec<f32>,
    /// `out_dim` rounded up to a whole panel; zero past `out_dim` (and all zero for no bias).
    pub bias: Vec<f32>,
}

impl Packed {
    /// Packs columns `cols` of the row-major `out_dim x row_len` matrix `weight` (a slice of a
    /// layer's inputs, e.g. the audio part of GRU-1's input), with `bias` or none.
    pub fn from_rows(
        weight: &[f32],
        out_dim: usize,
        row_len: usize,
        cols: std::ops::Range<usize>,
        bias: Option<&[f32]>,
    ) -> Self {
        debug_assert_eq!(weight.len(), out_dim * row_len);
        let in_dim = cols.len();
        let padded = out_dim.div_ceil(PANEL) * PANEL;
        let mut panels = vec![0.0; padded * in_dim];
        for o in 0..out_dim {
            let (panel, lane) = (o / PANEL, o % PANEL);
            let row = &weight[o * row_len + cols.start..o * row_len + cols.end];
            for (k, &w) in row.iter().enumerate() {
                panels[(panel * in_dim + k) * PANEL + lane] = w;
            }
        }
        let mut padded_bias = vec![0.0; padded];
        if let Some(b) = bias {
            padded_bias[..out_dim].copy_from_slice(b);
        }
        Self {
            in_dim,
            out_dim,
            panels,
            bias: padded_bias,
        }
    }

    /// Packs a whole `out_dim x in_dim` layer.
    pub fn layer(weight: &[f32], out_dim: usize, in_dim: usize, bias: &[f32]) -> Self {
        Self::from_rows(weight, out_dim, in_dim, 0..in_dim, Some(bias))
    }

    /// Stacks layers with the same inputs as one, their padded outputs side by side (part `i`
    /// starts at output `i x` its padded width), e.g. both directions of a GRU's input
    /// projection.
    pub fn concat(parts: &[Packed]) -> Self {
        let in_dim = parts.first().map_or(0, |p| p.in_dim);
        debug_assert!(parts.iter().all(|p| p.in_dim == in_dim));
        Self {
            in_dim,
            out_dim: parts.iter().map(|p| p.bias.len()).sum(),
            panels: parts
                .iter()
                .flat_map(|p| p.panels.iter().copied())
                .collect(),
            bias: parts.iter().flat_map(|p| p.bias.iter().copied()).collect(),
        }
    }

    /// Panels (padded outputs / [`PANEL`]).
    pub fn panel_count(&self) -> usize {
        self.bias.len() / PANEL
    }

    /// Panel `p`: `in_dim x PANEL` values.
    pub fn panel(&self, p: usize) -> &[f32] {
        &self.panels[p * self.in_dim * PANEL..(p + 1) * self.in_dim * PANEL]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_puts_each_weight_at_its_panel_slot() {
        let (out_dim, in_dim) = (20, 3);
        let w: Vec<f32> = (0..out_dim * in_dim).map(|i| i as f32).collect();
        let b: Vec<f32> = (0..out_dim).map(|i| -(i as f32)).collect();
        let p = Packed::layer(&w, out_dim, in_dim, &b);
        assert_eq!(p.panel_count(), 2);
        for o in 0..out_dim {
            for k in 0..in_dim {
                assert_eq!(p.panel(o / PANEL)[k * PANEL + o % PANEL], w[o * in_dim + k]);
            }
            assert_eq!(p.bias[o], b[o]);
        }
        assert!(p.panel(1)[4..PANEL].iter().all(|&v| v == 0.0));
        let part = Packed::from_rows(&w, out_dim, in_dim, 1..3, None);
        assert_eq!(part.in_dim, 2);
        assert_eq!(part.panel(0)[PANEL + 5], w[5 * in_dim + 2]);
        assert!(part.bias.iter().all(|&v| v == 0.0));
    }
}

//! The LSTM's hot loop, one time step: `gates += W_hh h`, then the cell update, compiled
//! for the best instruction set of the running CPU (AVX-512, AVX2 + FMA, or portable),
//! chosen once at load by `pulp`'s runtime dispatch, without `unsafe` in this crate.
//!
//! Why by hand: the recurrence is 180 serial 512 x 128 matrix-vector products (paper
//! rover network) and each is followed by 640 transcendental functions. A general gemv
//! re-reads the gate vector per column and libm's `exp`/`tanh` do not vectorize; here
//! the weights are repacked into row panels streamed once in order with the gates held
//! in registers, and the activations are a branch-free `exp` the compiler vectorizes.

use pulp::{Arch, Simd, WithSimd};

/// Accumulator registers per panel: 8 independent FMA chains hide the FMA latency.
const ACCUMULATORS: usize = 8;

/// `W_hh` of one layer repacked into row panels of `rows_per_panel` rows: panel `p`
/// holds rows `[p r, (p + 1) r)` of every column, column after column. Rows are padded
/// with zeros to a whole number of panels.
pub struct Panels {
    data: Vec<f32>,
    rows_per_panel: usize,
    cols: usize,
    /// Rows including the padding (the gate buffer's length).
    pub padded_rows: usize,
}

impl Panels {
    /// Repacks a column-major `rows x cols` matrix for `arch`.
    pub fn new(arch: Arch, column_major: &[f32], rows: usize, cols: usize) -> Self {
        let rows_per_panel = ACCUMULATORS * arch.dispatch(Lanes);
        let padded_rows = rows.div_ceil(rows_per_panel) * rows_per_panel;
        let mut data = vec![0.0; padded_rows * cols];
        for p in 0..padded_rows / rows_per_panel {
            for j in 0..cols {
                for r in 0..rows_per_panel {
                    let row = p * rows_per_panel + r;
                    if row < rows {
                        data[(p * cols + j) * rows_per_panel + r] = column_major[j * rows + row];
                    }
                }
            }
        }
        Self { data, rows_per_panel, cols, padded_rows }
    }
}

struct Lanes;

impl WithSimd for Lanes {
    type Output = usize;
    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> usize {
        S::F32_LANES
    }
}

/// One LSTM step for hidden size `h.len()`: `gates` (length `padded_rows`) holds the
/// input projection plus bias on entry; on exit `c` and `h` are the new cell and hidden
/// states (gate order i, f, g, o as in PyTorch).
///
/// `backward` walks the weights from the end: alternating it step by step starts each
/// step on the weights the previous one read last, still in L1 (the 256 KB of a 3 x 128
/// layer live in L2, whose bandwidth is the limit here).
pub fn lstm_step(arch: Arch, w_hh: &Panels, gates: &mut [f32], h: &mut [f32], c: &mut [f32], backward: bool) {
    arch.dispatch(Step { w_hh, gates, h, c, backward });
}

struct Step<'a> {
    w_hh: &'a Panels,
    gates: &'a mut [f32],
    h: &'a mut [f32],
    c: &'a mut [f32],
    backward: bool,
}

impl WithSimd for Step<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let Step { w_hh, gates, h, c, backward } = self;
        let rp = w_hh.rows_per_panel;
        debug_assert_eq!(rp, ACCUMULATORS * S::F32_LANES);
        debug_assert_eq!(gates.len(), w_hh.padded_rows);
        debug_assert_eq!(h.len(), w_hh.cols);
        let panels = w_hh.data.chunks_exact(rp * w_hh.cols).zip(gates.chunks_exact_mut(rp));
        if backward {
            panels.rev().for_each(|(w, g)| panel_gemv(simd, w, g, h, true));
        } else {
            panels.for_each(|(w, g)| panel_gemv(simd, w, g, h, false));
        }
        let n = h.len();
        let (i, rest) = gates.split_at(n);
        let (f, rest) = rest.split_at(n);
        let (gg, o) = rest.split_at(n);
        let (i, f, gg, o) = (&i[..n], &f[..n], &gg[..n], &o[..n]);
        for (((((h, c), &i), &f), &g), &o) in h.iter_mut().zip(c.iter_mut()).zip(i).zip(f).zip(gg).zip(o) {
            *c = sigmoid(f) * *c + sigmoid(i) * tanh(g);
            *h = sigmoid(o) * tanh(*c);
        }
    }
}

/// `g += W_panel h` with the panel's gates in registers. Everything the dispatched
/// code calls must be `#[inline(always)]` to be compiled for the chosen instruction set.
#[inline(always)]
fn panel_gemv<S: Simd>(simd: S, panel: &[f32], g: &mut [f32], h: &[f32], backward: bool) {
    let (g, _) = S::as_mut_simd_f32s(g);
    let mut acc: [S::f32s; ACCUMULATORS] = core::array::from_fn(|v| g[v]);
    let (w, _) = S::as_simd_f32s(panel);
    let columns = w.chunks_exact(ACCUMULATORS).zip(h);
    if backward {
        for (col, &hj) in columns.rev() {
            fma_column(simd, &mut acc, col, hj);
        }
    } else {
        for (col, &hj) in columns {
            fma_column(simd, &mut acc, col, hj);
        }
    }
    g.copy_from_slice(&acc);
}

#[inline(always)]
fn fma_column<S: Simd>(simd: S, acc: &mut [S::f32s; ACCUMULATORS], col: &[S::f32s], hj: f32) {
    let hj = simd.splat_f32s(hj);
    for v in 0..ACCUMULATORS {
        acc[v] = simd.mul_add_f32s(col[v], hj, acc[v]);
    }
}

/// `e^x` for f32, branch-free so that loops over it vectorize: Cody-Waite reduction
/// `x = k ln 2 + r`, `|r| <= ln 2 / 2`, a degree-6 Taylor polynomial (relative error
/// below 2e-7), and `2^k` built in the exponent bits, all in integer and float
/// operations that vectorize (no float-to-int conversion). Saturates outside [-87, 88].
#[inline(always)]
pub fn exp(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // Adding 1.5 * 2^23 rounds to an integer and leaves it in the low mantissa bits.
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let t = x * LOG2E + ROUND;
    let k = t - ROUND;
    let r = x - k * LN2_HI - k * LN2_LO;
    let p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    let k_bits = t.to_bits().wrapping_sub(ROUND.to_bits());
    p * f32::from_bits(k_bits.wrapping_add(127) << 23)
}

/// The logistic function by [`exp`].
#[inline(always)]
pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// `tanh x = 2 sigmoid(2x) - 1` (absolute error below 3e-7).
#[inline(always)]
pub fn tanh(x: f32) -> f32 {
    2.0 * sigmoid(2.0 * x) - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activations_match_libm() {
        let mut worst = (0.0f32, 0.0f32, 0.0f32);
        for k in -20_000..=20_000 {
            let x = k as f32 * 1e-3;
            worst.0 = worst.0.max(((exp(x) - x.exp()) / x.exp()).abs());
            worst.1 = worst.1.max((sigmoid(x) - 1.0 / (1.0 + (-x).exp())).abs());
            worst.2 = worst.2.max((tanh(x) - x.tanh()).abs());
        }
        assert!(worst.0 < 5e-7 && worst.1 < 3e-7 && worst.2 < 5e-7, "{worst:?}");
        assert_eq!(exp(-200.0), exp(-87.0));
        assert!(sigmoid(-200.0) >= 0.0 && sigmoid(200.0) == 1.0 && tanh(200.0) == 1.0);
    }

    #[test]
    fn lstm_step_matches_the_plain_formula() {
        let (n, cols) = (40, 40); // 160 rows: not a whole number of panels on any CPU
        let rows = 4 * n;
        let w: Vec<f32> = (0..rows * cols).map(|k| ((k * 7919 % 1000) as f32 / 1000.0 - 0.5) * 0.3).collect();
        let h0: Vec<f32> = (0..n).map(|j| (j as f32 * 0.37).sin()).collect();
        let c0: Vec<f32> = (0..n).map(|j| (j as f32 * 0.11).cos()).collect();
        let b: Vec<f32> = (0..rows).map(|r| (r as f32 * 0.05).sin()).collect();
        for arch in [Arch::new(), Arch::Scalar] {
            let panels = Panels::new(arch, &w, rows, cols);
            let mut gates = vec![0.0; panels.padded_rows];
            gates[..rows].copy_from_slice(&b);
            for backward in [false, true] {
                let mut g = gates.clone();
                let (mut h, mut c) = (h0.clone(), c0.clone());
                lstm_step(arch, &panels, &mut g, &mut h, &mut c, backward);
                for j in 0..n {
                    let g = |q: usize| b[q * n + j] + (0..cols).map(|k| w[k * rows + q * n + j] * h0[k]).sum::<f32>();
                    let s = |x: f32| 1.0 / (1.0 + (-x).exp());
                    let cj = s(g(1)) * c0[j] + s(g(0)) * g(2).tanh();
                    assert!((c[j] - cj).abs() < 1e-5, "{arch:?} c[{j}]: {} vs {cj}", c[j]);
                    assert!((h[j] - s(g(3)) * cj.tanh()).abs() < 1e-5, "{arch:?} h[{j}]");
                }
            }
        }
    }
}

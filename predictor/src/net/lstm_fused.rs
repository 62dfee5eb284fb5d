//! One LSTM layer over the whole sequence as one candle operation, forward and backward
//! through time (BPTT), for training on the CPU.
//!
//! Why: written from candle primitives, a layer is ~10 small tensors per step, each a
//! node of the autograd graph with its own allocation and pass over memory, and that
//! bookkeeping, not the arithmetic, bounds training. Here the input projections of all
//! steps are one GEMM (by faer), a step is one GEMM over the batch
//! (`gates += h W_hh^T`) and one fused pass of the gate activations and the cell update;
//! the backward pass walks the steps in reverse with one GEMM per step (`dh += dG W_hh`)
//! and gets the weight and input gradients from one GEMM each over all steps.
//!
//! Layout is time-major (`[steps, batch, ..]`) so that a step's rows are contiguous.
//! The forward pass keeps the activated gates and cell states for the backward pass in
//! a cache that the operation owns and returns to a pool when the graph is dropped, so
//! that working memory is allocated once, for the largest batch.

use super::gemm::{self, View};
use crate::infer::kernels::{sigmoid, tanh};
use candle_core::{CpuStorage, CustomOp3, Error, Layout, Result, Shape, Storage, Tensor};
use pulp::{Arch, Simd, WithSimd};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

/// What one layer's forward pass leaves for its backward pass, and the backward pass's
/// scratch; reused from batch to batch.
#[derive(Default)]
struct Cache {
    /// Activated gates `[steps, batch, 4H]`, in the order i, f, g, o; the backward pass
    /// overwrites each step's with the gradients of its pre-activations (which halves
    /// the layer's working memory, most of it in the last-level cache).
    gates: Vec<f32>,
    /// Whether `gates` holds gradients: a second backward pass over one forward pass is
    /// an error, not a wrong gradient.
    consumed: bool,
    /// Cell states `[steps, batch, H]`.
    cells: Vec<f32>,
    /// `tanh` of the cell states `[steps, batch, H]`.
    tanh_cells: Vec<f32>,
    /// The initial cell state, zeros `[batch, H]`.
    zeros: Vec<f32>,
    /// `W_hh^T` `[H, 4H]`, contiguous, copied once per batch: faer's per-step product
    /// reads it 1.15x faster than through a transposed view (docs/history/training.md). The
    /// input projection, one large product, is as fast through the view.
    w_hh_t: Vec<f32>,
    /// The input projection shared by all steps `[batch, 4H]` (input constant in time).
    proj: Vec<f32>,
    /// The gates' gradients summed over the steps `[batch, 4H]` (input constant in time).
    d_proj: Vec<f32>,
    /// Gradient of this step's hidden state `[batch, H]`.
    d_h: Vec<f32>,
    /// Gradient of this step's cell state `[batch, H]`, carried to the step before.
    d_c: Vec<f32>,
}

/// Resizes without shrinking the allocation (a smaller last batch reuses it), for a
/// buffer the caller overwrites in full: what it held is left in place, not zeroed.
fn fit(v: &mut Vec<f32>, len: usize) {
    v.resize(len, 0.0);
}

/// Resizes as [`fit`] and zeroes, for a buffer the caller accumulates into.
fn fit_zeroed(v: &mut Vec<f32>, len: usize) {
    v.clear();
    v.resize(len, 0.0);
}

/// The caches of a network's layers, shared by the operations of successive batches.
#[derive(Clone, Default)]
pub struct Workspaces(Arc<Mutex<Vec<Cache>>>);

impl Workspaces {
    fn lock(&self) -> MutexGuard<'_, Vec<Cache>> {
        // The caches are plain buffers, fully rewritten by each use: a panic elsewhere
        // while the lock was held leaves nothing inconsistent.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The weights of one layer (PyTorch's layout and gate order).
pub struct Weights<'a> {
    /// `[4H, in]`.
    pub w_ih: &'a Tensor,
    /// `[4H, H]`.
    pub w_hh: &'a Tensor,
    /// `[4H]`.
    pub bias: &'a Tensor,
}

/// `x [P, batch, in]` (`P` is 1 when the input is the same at every step, else `steps`)
/// to the hidden states `[steps, batch, H]`, with backward. CPU, f32.
pub fn layer(x: &Tensor, w: Weights<'_>, steps: usize, workspaces: &Workspaces, arch: Arch) -> Result<Tensor> {
    let op = FusedLayer { steps, arch, cache: Mutex::new(None), workspaces: workspaces.clone() };
    // One weight matrix [W_ih | W_hh]: the operation takes three arguments.
    let weights = Tensor::cat(&[w.w_ih, w.w_hh], 1)?;
    x.contiguous()?.apply_op3(&weights, &w.bias.contiguous()?, op)
}

struct FusedLayer {
    steps: usize,
    arch: Arch,
    /// Filled by the forward pass.
    cache: Mutex<Option<Cache>>,
    workspaces: Workspaces,
}

impl Drop for FusedLayer {
    fn drop(&mut self) {
        if let Some(cache) = self.cache.get_mut().unwrap_or_else(PoisonError::into_inner).take() {
            self.workspaces.lock().push(cache);
        }
    }
}

/// Sizes of one layer's problem.
#[derive(Clone, Copy)]
struct Dims {
    steps: usize,
    /// Steps of the input: 1 or `steps`.
    in_steps: usize,
    batch: usize,
    inputs: usize,
    hidden: usize,
}

impl Dims {
    /// `W_ih^T [in, 4H]` in the joint weight matrix.
    fn w_ih_t(self) -> View {
        View::rows_apart(4 * self.hidden, self.inputs, self.inputs + self.hidden).t()
    }

    /// `W_hh [4H, H]` in the joint weight matrix, from its offset `inputs`.
    fn w_hh(self) -> View {
        View::rows_apart(4 * self.hidden, self.hidden, self.inputs + self.hidden)
    }
}

impl FusedLayer {
    fn dims(&self, x: &[usize], w: &[usize], bias: &[usize]) -> Result<Dims> {
        let bad = || Error::Msg(format!("fused LSTM over {} steps: x {x:?}, weights {w:?}, bias {bias:?}", self.steps));
        let (&[in_steps, batch, inputs], &[g, cols], &[g2]) = (x, w, bias) else {
            return Err(bad());
        };
        let hidden = g / 4;
        if !g.is_multiple_of(4) || g2 != g || cols != inputs + hidden || (in_steps != 1 && in_steps != self.steps) {
            return Err(bad());
        }
        Ok(Dims { steps: self.steps, in_steps, batch, inputs, hidden })
    }

    fn lock_cache(&self) -> MutexGuard<'_, Option<Cache>> {
        self.cache.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

fn cpu_f32<'a>(s: &'a CpuStorage, l: &Layout) -> Result<&'a [f32]> {
    match (s, l.contiguous_offsets()) {
        (CpuStorage::F32(v), Some((a, b))) => v.get(a..b).ok_or_else(|| Error::Msg("fused LSTM: bad layout".into())),
        (CpuStorage::F32(_), None) => Err(Error::Msg("fused LSTM: non-contiguous input".into())),
        _ => Err(Error::Msg("fused LSTM: only f32 is supported".into())),
    }
}

fn storage_f32<'a>(s: &'a Storage, l: &Layout) -> Result<&'a [f32]> {
    match s {
        Storage::Cpu(s) => cpu_f32(s, l),
        _ => Err(Error::Msg("fused LSTM: CPU only".into())),
    }
}

impl CustomOp3 for FusedLayer {
    fn name(&self) -> &'static str {
        "fused-lstm-layer"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let d = self.dims(l1.dims(), l2.dims(), l3.dims())?;
        let (x, w, bias) = (cpu_f32(s1, l1)?, cpu_f32(s2, l2)?, cpu_f32(s3, l3)?);
        let mut cache = self.workspaces.lock().pop().unwrap_or_default();
        cache.consumed = false;
        let (b, h) = (d.batch, d.hidden);
        let (bh, bg) = (b * h, b * 4 * h);
        fit(&mut cache.gates, d.steps * bg);
        fit(&mut cache.cells, d.steps * bh);
        fit(&mut cache.tanh_cells, d.steps * bh);
        fit_zeroed(&mut cache.zeros, bh);
        let cols = d.inputs + h;
        fit(&mut cache.w_hh_t, h * 4 * h);
        // Row by row of the destination: strided reads cost less than strided writes.
        for (c, dst) in cache.w_hh_t.chunks_exact_mut(4 * h).enumerate() {
            dst.iter_mut().zip(w[d.inputs + c..].iter().step_by(cols)).for_each(|(y, &x)| *y = x);
        }
        fit(&mut cache.proj, if d.in_steps == 1 { bg } else { 0 });
        // Input projections of all steps plus bias, in one product.
        let proj = if d.in_steps == 1 { &mut cache.proj } else { &mut cache.gates };
        proj.chunks_exact_mut(4 * h).for_each(|row| row.copy_from_slice(bias));
        let rows = d.in_steps * b;
        let (p, xs) = (View::row_major(rows, 4 * h), View::row_major(rows, d.inputs));
        gemm::matmul(proj, p, true, x, xs, w, d.w_ih_t())?;
        let w_hh_t = &cache.w_hh_t;
        let mut out = vec![0.0f32; d.steps * bh];
        for t in 0..d.steps {
            let gates = &mut cache.gates[t * bg..(t + 1) * bg];
            // A shared input projection is added by the cell kernel, not copied first.
            let shared = d.in_steps == 1 && t > 0;
            if d.in_steps == 1 && t == 0 {
                gates.copy_from_slice(&cache.proj);
            }
            let (done, rest) = out.split_at_mut(t * bh);
            if t > 0 {
                let (g, hp) = (View::row_major(b, 4 * h), View::row_major(b, h));
                let w = View::row_major(h, 4 * h);
                gemm::matmul(gates, g, !shared, &done[(t - 1) * bh..], hp, w_hh_t, w)?;
            }
            let (cells_done, cells) = cache.cells.split_at_mut(t * bh);
            let c_prev = if t > 0 { &cells_done[(t - 1) * bh..] } else { &cache.zeros[..] };
            self.arch.dispatch(ForwardCells {
                hidden: h,
                add: if shared { Some(&cache.proj) } else { None },
                gates,
                c_prev,
                c: &mut cells[..bh],
                tanh_c: &mut cache.tanh_cells[t * bh..(t + 1) * bh],
                h: &mut rest[..bh],
            });
        }
        if let Some(old) = self.lock_cache().replace(cache) {
            self.workspaces.lock().push(old);
        }
        Ok((CpuStorage::F32(out), Shape::from((d.steps, b, h))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        bias: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let d = self.dims(x.dims(), w.dims(), bias.dims())?;
        let (b, h, steps, n_in) = (d.batch, d.hidden, d.steps, d.inputs);
        let (bh, bg) = (b * h, b * 4 * h);
        let grad_res = grad_res.contiguous()?;
        let (x_s, x_l) = x.storage_and_layout();
        let (w_s, w_l) = w.storage_and_layout();
        let (out_s, out_l) = res.storage_and_layout();
        let (dout_s, dout_l) = grad_res.storage_and_layout();
        let (x, w) = (storage_f32(&x_s, x_l)?, storage_f32(&w_s, w_l)?);
        let (out, d_out) = (storage_f32(&out_s, out_l)?, storage_f32(&dout_s, dout_l)?);
        let w_hh = &w[n_in..];
        let mut guard = self.lock_cache();
        let cache = guard.as_mut().ok_or_else(|| Error::Msg("fused LSTM: backward before forward".into()))?;
        if std::mem::replace(&mut cache.consumed, true) {
            return Err(Error::Msg("fused LSTM: a second backward pass over one forward pass".into()));
        }
        fit(&mut cache.d_h, bh);
        fit_zeroed(&mut cache.d_c, bh);
        for t in (0..steps).rev() {
            // `dL/dh_t` is the output's gradient plus, before the last step, what flows
            // back from step t + 1; the cell kernel adds the two.
            let d_out_t = &d_out[t * bh..(t + 1) * bh];
            // Steps after t already hold gradients, step t its activated gates.
            let (before, after) = cache.gates.split_at_mut((t + 1) * bg);
            let recurrent = t + 1 < steps;
            if recurrent {
                let (g, dh) = (View::row_major(b, 4 * h), View::row_major(b, h));
                gemm::matmul(&mut cache.d_h, dh, false, &after[..bg], g, w_hh, d.w_hh())?;
            }
            let c_prev = if t > 0 { &cache.cells[(t - 1) * bh..t * bh] } else { &cache.zeros[..] };
            self.arch.dispatch(BackwardCells {
                hidden: h,
                gates: &mut before[t * bg..],
                c_prev,
                tanh_c: &cache.tanh_cells[t * bh..(t + 1) * bh],
                d_out: d_out_t,
                d_h: if recurrent { Some(&cache.d_h) } else { None },
                d_c: &mut cache.d_c,
            });
        }
        let mut d_w = vec![0.0f32; 4 * h * (n_in + h)];
        // dW_hh = sum over steps t >= 1 of dG_t^T h_{t-1}, all steps in one product.
        if steps > 1 {
            let rows = (steps - 1) * b;
            let (dg, hp) = (View::row_major(rows, 4 * h).t(), View::row_major(rows, h));
            let dst = &mut d_w[n_in..];
            gemm::matmul(dst, d.w_hh(), false, &cache.gates[bg..], dg, &out[..rows * h], hp)?;
        }
        // The gradient of the input projections: summed over the steps that share one.
        let d_gates = &cache.gates;
        let d_proj = if d.in_steps == 1 {
            fit_zeroed(&mut cache.d_proj, bg);
            for step in d_gates.chunks_exact(bg) {
                cache.d_proj.iter_mut().zip(step).for_each(|(s, x)| *s += x);
            }
            &cache.d_proj
        } else {
            d_gates
        };
        let rows = d.in_steps * b;
        let (dp, xs) = (View::row_major(rows, 4 * h), View::row_major(rows, n_in));
        // dW_ih = dP^T x, dx = dP W_ih, d_bias = the column sums of dP.
        gemm::matmul(&mut d_w, d.w_ih_t().t(), false, d_proj, dp.t(), x, xs)?;
        let mut d_x = vec![0.0f32; rows * n_in];
        gemm::matmul(&mut d_x, xs, false, d_proj, dp, w, d.w_ih_t().t())?;
        let mut d_bias = vec![0.0f32; 4 * h];
        for row in d_proj.chunks_exact(4 * h) {
            d_bias.iter_mut().zip(row).for_each(|(s, x)| *s += x);
        }
        let dev = res.device();
        Ok((
            Some(Tensor::from_vec(d_x, (d.in_steps, b, n_in), dev)?),
            Some(Tensor::from_vec(d_w, (4 * h, n_in + h), dev)?),
            Some(Tensor::from_vec(d_bias, 4 * h, dev)?),
        ))
    }
}

/// Elements per block of the cell kernels: a multiple of every SIMD width.
const BLOCK: usize = 16;

/// A zero-padded copy of at most [`BLOCK`] elements. The kernels compute on such local
/// blocks so that the compiler, seeing no aliasing, vectorizes them.
#[inline(always)]
fn load(src: &[f32]) -> [f32; BLOCK] {
    // A whole block is a fixed-size copy, which compiles to vector moves; a slice copy
    // of run-time length is a call to `memcpy` (6% of a training thread).
    if let Ok(&a) = <&[f32; BLOCK]>::try_from(src) {
        return a;
    }
    let mut a = [0.0; BLOCK];
    a[..src.len()].copy_from_slice(src);
    a
}

/// The first `dst.len()` (at most [`BLOCK`]) elements of a block into `dst`, a whole
/// block as one fixed-size copy (see [`load`]).
#[inline(always)]
fn store(dst: &mut [f32], block: &[f32; BLOCK]) {
    match <&mut [f32; BLOCK]>::try_from(&mut *dst) {
        Ok(d) => *d = *block,
        Err(_) => dst.copy_from_slice(&block[..dst.len()]),
    }
}

/// One step's gate activations and cell update, rows of the batch one after another:
/// `gates` holds the pre-activations on entry and the activations on exit.
struct ForwardCells<'a> {
    hidden: usize,
    /// Added to the pre-activations first (`[batch, 4H]`, the input projection shared
    /// by all steps), if any.
    add: Option<&'a [f32]>,
    gates: &'a mut [f32],
    c_prev: &'a [f32],
    c: &'a mut [f32],
    tanh_c: &'a mut [f32],
    h: &'a mut [f32],
}

impl WithSimd for ForwardCells<'_> {
    type Output = ();

    /// Compiled for the dispatched instruction set.
    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let n = self.hidden;
        let rows = self.gates.chunks_exact_mut(4 * n).zip(self.c_prev.chunks_exact(n));
        let states = self.c.chunks_exact_mut(n).zip(self.tanh_c.chunks_exact_mut(n)).zip(self.h.chunks_exact_mut(n));
        for (row, ((gates, c_prev), ((c, tanh_c), h))) in rows.zip(states).enumerate() {
            let add = self.add.and_then(|a| a.get(row * 4 * n..(row + 1) * 4 * n));
            for j in (0..n).step_by(BLOCK) {
                let r = j..(j + BLOCK).min(n);
                let m = r.len();
                let (mut i, mut f) = (load(&gates[r.clone()]), load(&gates[n + j..n + j + m]));
                let (mut g, mut o) = (load(&gates[2 * n + j..2 * n + j + m]), load(&gates[3 * n + j..3 * n + j + m]));
                if let Some(add) = add {
                    for (q, block) in [&mut i, &mut f, &mut g, &mut o].into_iter().enumerate() {
                        let a = load(&add[q * n + j..q * n + j + m]);
                        (0..BLOCK).for_each(|k| block[k] += a[k]);
                    }
                }
                let cp = load(&c_prev[r.clone()]);
                let (mut cb, mut tb, mut hb) = ([0.0; BLOCK], [0.0; BLOCK], [0.0; BLOCK]);
                for k in 0..BLOCK {
                    (i[k], f[k], g[k], o[k]) = (sigmoid(i[k]), sigmoid(f[k]), tanh(g[k]), sigmoid(o[k]));
                    cb[k] = f[k] * cp[k] + i[k] * g[k];
                    tb[k] = tanh(cb[k]);
                    hb[k] = o[k] * tb[k];
                }
                for (q, block) in [i, f, g, o].iter().enumerate() {
                    store(&mut gates[q * n + j..q * n + j + m], block);
                }
                store(&mut c[r.clone()], &cb);
                store(&mut tanh_c[r.clone()], &tb);
                store(&mut h[r], &hb);
            }
        }
    }
}

/// One step of the backward pass through the cell: from `dL/dh_t` (`d_out` plus `d_h`)
/// and `dL/dc_t` carried from the step after (`d_c`, left holding `dL/dc_{t-1}`) to the
/// gradients of the pre-activation gates, written over the activated gates they come
/// from.
struct BackwardCells<'a> {
    hidden: usize,
    /// The activated gates on entry, the gradients of the pre-activations on exit.
    gates: &'a mut [f32],
    c_prev: &'a [f32],
    tanh_c: &'a [f32],
    /// `dL/dh_t` from the layer's output.
    d_out: &'a [f32],
    /// `dL/dh_t` from step t + 1, if there is one.
    d_h: Option<&'a [f32]>,
    d_c: &'a mut [f32],
}

impl WithSimd for BackwardCells<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) {
        let n = self.hidden;
        let rows = self.gates.chunks_exact_mut(4 * n);
        let cells = self.c_prev.chunks_exact(n).zip(self.tanh_c.chunks_exact(n));
        let grads = self.d_out.chunks_exact(n).zip(self.d_c.chunks_exact_mut(n));
        for (row, ((gates, (c_prev, tanh_c)), (d_out, d_c))) in rows.zip(cells).zip(grads).enumerate() {
            let d_h = self.d_h.and_then(|d| d.get(row * n..(row + 1) * n));
            for j in (0..n).step_by(BLOCK) {
                let r = j..(j + BLOCK).min(n);
                let m = r.len();
                let (i, f) = (load(&gates[r.clone()]), load(&gates[n + j..n + j + m]));
                let (g, o) = (load(&gates[2 * n + j..2 * n + j + m]), load(&gates[3 * n + j..3 * n + j + m]));
                let (cp, tc, mut dh, mut dc) = (
                    load(&c_prev[r.clone()]),
                    load(&tanh_c[r.clone()]),
                    load(&d_out[r.clone()]),
                    load(&d_c[r.clone()]),
                );
                if let Some(d_h) = d_h {
                    let from_next = load(&d_h[r.clone()]);
                    (0..BLOCK).for_each(|k| dh[k] += from_next[k]);
                }
                let mut dg = [[0.0; BLOCK]; 4];
                for k in 0..BLOCK {
                    let dck = dc[k] + dh[k] * o[k] * (1.0 - tc[k] * tc[k]);
                    dg[0][k] = dck * g[k] * i[k] * (1.0 - i[k]);
                    dg[1][k] = dck * cp[k] * f[k] * (1.0 - f[k]);
                    dg[2][k] = dck * i[k] * (1.0 - g[k] * g[k]);
                    dg[3][k] = dh[k] * tc[k] * o[k] * (1.0 - o[k]);
                    dc[k] = dck * f[k];
                }
                for (q, block) in dg.iter().enumerate() {
                    store(&mut gates[q * n + j..q * n + j + m], block);
                }
                store(&mut d_c[r], &dc);
            }
        }
    }
}

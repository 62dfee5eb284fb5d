//! Allocation-free f32 forward passes of the three networks, over preloaded weights.
//!
//! The same parameters as [`crate::net`] (names and shapes are the contract), laid out
//! for one input at a time: matrix-vector products where the sequence is inherently
//! serial (the LSTM recurrence), matrix-matrix products wherever a whole sequence is
//! known (the input projections of the upper LSTM layers, the heads, attention). Every
//! buffer is allocated when the engine is built.

use super::kernels::{Panels, lstm_step};
use super::onnx::OnnxNet;
use super::weights::Weights;
use crate::model_file::ModelError;
use crate::net::{Arch, NetShape};
use nalgebra::{DMatrix, DVector};
use pulp::Arch as Isa;
use std::path::Path;

/// Adds `b` to every column of `m`.
fn add_bias(m: &mut DMatrix<f32>, b: &DVector<f32>) {
    for mut col in m.column_iter_mut() {
        col += b;
    }
}

/// A linear layer.
struct Lin {
    w: DMatrix<f32>,
    b: DVector<f32>,
}

impl Lin {
    fn load(weights: &Weights, name: &str, inputs: usize, outputs: usize) -> Result<Self, ModelError> {
        Ok(Self {
            w: weights.matrix(&format!("{name}.weight"), outputs, inputs)?,
            b: weights.vector(&format!("{name}.bias"), outputs)?,
        })
    }

    /// `out = W x + b` for every column of `x`.
    fn apply(&self, x: &DMatrix<f32>, out: &mut DMatrix<f32>) {
        out.gemm(1.0, &self.w, x, 0.0);
        add_bias(out, &self.b);
    }
}

struct Ff {
    layers: Vec<Lin>,
    head: Lin,
    a: DVector<f32>,
    b: DVector<f32>,
    out: DVector<f32>,
}

impl Ff {
    fn load(s: &NetShape, w: &Weights) -> Result<Self, ModelError> {
        let mut layers = Vec::new();
        let mut inputs = s.inputs;
        for k in 0..s.layers {
            layers.push(Lin::load(w, &format!("ff.l{k}"), inputs, s.hidden)?);
            inputs = s.hidden;
        }
        let head = Lin::load(w, "ff.head", inputs, s.outputs())?;
        Ok(Self {
            layers,
            head,
            a: DVector::zeros(s.hidden.max(s.inputs)),
            b: DVector::zeros(s.hidden),
            out: DVector::zeros(s.outputs()),
        })
    }

    fn forward(&mut self, x: &[f32], out: &mut [f32]) {
        let n_in = x.len();
        self.a.rows_mut(0, n_in).copy_from_slice(x);
        let mut width = n_in;
        for layer in &self.layers {
            self.b.copy_from(&layer.b);
            self.b.gemv(1.0, &layer.w, &self.a.rows(0, width), 1.0);
            self.b.apply(|v| *v = v.max(0.0));
            width = self.b.len();
            self.a.rows_mut(0, width).copy_from(&self.b);
        }
        self.out.copy_from(&self.head.b);
        self.out.gemv(1.0, &self.head.w, &self.a.rows(0, width), 1.0);
        out.copy_from_slice(self.out.as_slice());
    }
}

struct LstmLayer {
    w_ih: DMatrix<f32>,
    w_hh: Panels,
    bias: DVector<f32>,
}

struct Lstm {
    layers: Vec<LstmLayer>,
    head: Lin,
    isa: Isa,
    /// Input projections of the current layer, `[4H, T]`.
    proj: DMatrix<f32>,
    /// The first layer's projection, the same at every step.
    first: DVector<f32>,
    /// Outputs of the previous and current layers, `[H, T]`.
    prev: DMatrix<f32>,
    seq: DMatrix<f32>,
    /// `4H` gate pre-activations, padded to whole panels.
    gates: Vec<f32>,
    h: DVector<f32>,
    c: DVector<f32>,
    input: DVector<f32>,
    out: DMatrix<f32>,
}

impl Lstm {
    fn load(s: &NetShape, w: &Weights) -> Result<Self, ModelError> {
        let h = s.hidden;
        let isa = Isa::new();
        let mut layers = Vec::new();
        for k in 0..s.layers {
            let inputs = if k == 0 { s.inputs } else { h };
            let w_hh = w.matrix(&format!("lstm.l{k}.w_hh"), 4 * h, h)?;
            layers.push(LstmLayer {
                w_ih: w.matrix(&format!("lstm.l{k}.w_ih"), 4 * h, inputs)?,
                w_hh: Panels::new(isa, w_hh.as_slice(), 4 * h, h),
                bias: w.vector(&format!("lstm.l{k}.bias"), 4 * h)?,
            });
        }
        let padded = layers.first().map_or(4 * h, |l| l.w_hh.padded_rows);
        Ok(Self {
            layers,
            head: Lin::load(w, "lstm.head", h, s.width)?,
            isa,
            proj: DMatrix::zeros(4 * h, s.steps),
            first: DVector::zeros(4 * h),
            prev: DMatrix::zeros(h, s.steps),
            seq: DMatrix::zeros(h, s.steps),
            gates: vec![0.0; padded],
            h: DVector::zeros(h),
            c: DVector::zeros(h),
            input: DVector::zeros(s.inputs),
            out: DMatrix::zeros(s.width, s.steps),
        })
    }

    fn forward(&mut self, x: &[f32], out: &mut [f32]) {
        let steps = self.seq.ncols();
        let rows = self.first.len();
        for (k, layer) in self.layers.iter().enumerate() {
            if k == 0 {
                // theta at every step: one projection for the whole sequence.
                self.input.copy_from_slice(x);
                self.first.copy_from(&layer.bias);
                self.first.gemv(1.0, &layer.w_ih, &self.input, 1.0);
            } else {
                self.proj.gemm(1.0, &layer.w_ih, &self.prev, 0.0);
                add_bias(&mut self.proj, &layer.bias);
            }
            self.h.fill(0.0);
            self.c.fill(0.0);
            for t in 0..steps {
                let input =
                    if k == 0 { self.first.as_slice() } else { &self.proj.as_slice()[t * rows..(t + 1) * rows] };
                self.gates[..rows].copy_from_slice(input);
                lstm_step(
                    self.isa,
                    &layer.w_hh,
                    &mut self.gates,
                    self.h.as_mut_slice(),
                    self.c.as_mut_slice(),
                    t % 2 == 1,
                );
                self.seq.set_column(t, &self.h);
            }
            std::mem::swap(&mut self.prev, &mut self.seq);
        }
        self.head.apply(&self.prev, &mut self.out);
        out.copy_from_slice(self.out.as_slice());
    }
}

struct TfLayer {
    q: Lin,
    k: Lin,
    v: Lin,
    o: Lin,
    norm1: (DVector<f32>, DVector<f32>),
    ff1: Lin,
    ff2: Lin,
    norm2: (DVector<f32>, DVector<f32>),
}

struct Transformer {
    embed: Lin,
    position: DMatrix<f32>,
    layers: Vec<TfLayer>,
    head: Lin,
    heads: usize,
    x: DMatrix<f32>,
    q: DMatrix<f32>,
    k: DMatrix<f32>,
    v: DMatrix<f32>,
    a: DMatrix<f32>,
    scores: DMatrix<f32>,
    tmp: DMatrix<f32>,
    f1: DMatrix<f32>,
    e: DVector<f32>,
    input: DVector<f32>,
    /// The head's outputs, `[plans * width, T]`: plan `k`'s rows `k * width ..`.
    out: DMatrix<f32>,
    width: usize,
}

/// In-place layer norm of every column of `x` (eps 1e-5).
fn layer_norm(x: &mut DMatrix<f32>, alpha: &DVector<f32>, beta: &DVector<f32>) {
    let d = x.nrows() as f32;
    for mut col in x.column_iter_mut() {
        let mean = col.sum() / d;
        col.add_scalar_mut(-mean);
        let var = col.norm_squared() / d;
        let inv = 1.0 / (var + 1e-5).sqrt();
        for (j, v) in col.iter_mut().enumerate() {
            *v = *v * inv * alpha[j] + beta[j];
        }
    }
}

impl Transformer {
    fn load(s: &NetShape, w: &Weights) -> Result<Self, ModelError> {
        let d = s.hidden;
        let t = s.steps;
        let mut layers = Vec::new();
        for k in 0..s.layers {
            let n = |x: &str| format!("transformer.l{k}.{x}");
            let norm = |x: &str| -> Result<_, ModelError> {
                Ok((w.vector(&format!("{}.alpha", n(x)), d)?, w.vector(&format!("{}.beta", n(x)), d)?))
            };
            layers.push(TfLayer {
                q: Lin::load(w, &n("q"), d, d)?,
                k: Lin::load(w, &n("k"), d, d)?,
                v: Lin::load(w, &n("v"), d, d)?,
                o: Lin::load(w, &n("o"), d, d)?,
                norm1: norm("norm1")?,
                ff1: Lin::load(w, &n("ff1"), d, 4 * d)?,
                ff2: Lin::load(w, &n("ff2"), 4 * d, d)?,
                norm2: norm("norm2")?,
            });
        }
        // positional_encoding is [T, d] row-major: column t of a [d, T] matrix.
        let pe = crate::net::positional_encoding(t, d);
        Ok(Self {
            embed: Lin::load(w, "transformer.embed", s.inputs, d)?,
            position: DMatrix::from_column_slice(d, t, &pe),
            layers,
            head: Lin::load(w, "transformer.head", d, s.plans * s.width)?,
            heads: s.heads,
            x: DMatrix::zeros(d, t),
            q: DMatrix::zeros(d, t),
            k: DMatrix::zeros(d, t),
            v: DMatrix::zeros(d, t),
            a: DMatrix::zeros(d, t),
            scores: DMatrix::zeros(t, t),
            tmp: DMatrix::zeros(d, t),
            f1: DMatrix::zeros(4 * d, t),
            e: DVector::zeros(d),
            input: DVector::zeros(s.inputs),
            out: DMatrix::zeros(s.plans * s.width, t),
            width: s.width,
        })
    }

    fn forward(&mut self, x: &[f32], out: &mut [f32]) {
        let d = self.x.nrows();
        let dh = d / self.heads;
        let scale = 1.0 / (dh as f32).sqrt();
        self.input.copy_from_slice(x);
        self.e.copy_from(&self.embed.b);
        self.e.gemv(1.0, &self.embed.w, &self.input, 1.0);
        self.x.copy_from(&self.position);
        for mut col in self.x.column_iter_mut() {
            col += &self.e;
        }
        for layer in &self.layers {
            layer.q.apply(&self.x, &mut self.q);
            layer.k.apply(&self.x, &mut self.k);
            layer.v.apply(&self.x, &mut self.v);
            for h in 0..self.heads {
                let (qh, kh, vh) = (self.q.rows(h * dh, dh), self.k.rows(h * dh, dh), self.v.rows(h * dh, dh));
                // scores[j, i] = k_j . q_i / sqrt(dh); softmax over the keys j.
                self.scores.gemm_tr(scale, &kh, &qh, 0.0);
                for mut col in self.scores.column_iter_mut() {
                    let m = col.max();
                    col.apply(|s| *s = (*s - m).exp());
                    let sum = col.sum();
                    col /= sum;
                }
                self.a.rows_mut(h * dh, dh).gemm(1.0, &vh, &self.scores, 0.0);
            }
            layer.o.apply(&self.a, &mut self.tmp);
            self.x += &self.tmp;
            layer_norm(&mut self.x, &layer.norm1.0, &layer.norm1.1);
            layer.ff1.apply(&self.x, &mut self.f1);
            self.f1.apply(|v| *v = v.max(0.0));
            layer.ff2.apply(&self.f1, &mut self.tmp);
            self.x += &self.tmp;
            layer_norm(&mut self.x, &layer.norm2.0, &layer.norm2.1);
        }
        self.head.apply(&self.x, &mut self.out);
        // Plan-major: plan k's step t is rows k * width.. of column t.
        let (w, steps) = (self.width, self.out.ncols());
        for (k, block) in out.chunks_mut(steps * w).enumerate() {
            for (t, step) in block.chunks_mut(w).enumerate() {
                step.copy_from_slice(&self.out.column(t).as_slice()[k * w..(k + 1) * w]);
            }
        }
    }
}

enum Kind {
    Ff(Box<Ff>),
    Lstm(Box<Lstm>),
    Transformer(Box<Transformer>),
    Onnx(Box<OnnxNet>),
}

/// One of the three built-in forward passes with its weights and buffers, or an ONNX
/// network run by tract.
pub struct Engine(Kind);

impl Engine {
    /// Loads the weights of a built-in network of `shape` (an [`Arch::Onnx`] one has
    /// none: [`Engine::onnx`]).
    pub fn load(shape: &NetShape, weights: &Weights) -> Result<Self, ModelError> {
        Ok(Engine(match shape.arch {
            Arch::Ff => Kind::Ff(Box::new(Ff::load(shape, weights)?)),
            Arch::Lstm if shape.plans != 1 => return Err(weights.refuse("an lstm has one plan")),
            Arch::Lstm => Kind::Lstm(Box::new(Lstm::load(shape, weights)?)),
            Arch::Transformer => Kind::Transformer(Box::new(Transformer::load(shape, weights)?)),
            Arch::Onnx => {
                return Err(weights.refuse("an onnx network has no safetensors weights (its JSON names its file)"));
            }
        }))
    }

    /// Loads the ONNX network `path` for a model of `shape` (its `inputs`, `steps` and
    /// `width`), refusing in one line a file that does not fit.
    pub fn onnx(path: &Path, shape: &NetShape) -> Result<Self, ModelError> {
        Ok(Engine(Kind::Onnx(Box::new(OnnxNet::load(path, shape)?))))
    }

    /// Normalized theta (`inputs` numbers) to the `plans * steps * width` outputs
    /// ([`NetShape::outputs`]: plan-major, each plan step-major).
    pub fn forward(&mut self, x: &[f32], out: &mut [f32]) {
        match &mut self.0 {
            Kind::Ff(e) => e.forward(x, out),
            Kind::Lstm(e) => e.forward(x, out),
            Kind::Transformer(e) => e.forward(x, out),
            Kind::Onnx(e) => e.forward(x, out),
        }
    }
}

//! Stacked LSTM with theta fed at every step (PyTorch gate order i, f, g, o), and a
//! linear head applied to every step's hidden state.

use super::NetShape;
use super::params::{Linear, Params};
use candle_core::{D, Result, Tensor};
use candle_nn::ops::sigmoid;

struct Layer {
    /// `[4H, in]`.
    w_ih: Tensor,
    /// `[4H, H]`.
    w_hh: Tensor,
    /// `[4H]` (PyTorch's `b_ih + b_hh`).
    bias: Tensor,
}

/// `lstm.l{k}.{w_ih, w_hh, bias}` and `lstm.head`.
pub struct Lstm {
    layers: Vec<Layer>,
    head: Linear,
    steps: usize,
    hidden: usize,
    width: usize,
}

impl Lstm {
    /// A new network.
    pub fn new(shape: NetShape, params: &mut Params) -> Result<Self> {
        let h = shape.hidden;
        let bound = 1.0 / (h as f64).sqrt();
        let mut layers = Vec::new();
        for k in 0..shape.layers {
            let inputs = if k == 0 { shape.inputs } else { h };
            layers.push(Layer {
                w_ih: params.uniform(&format!("lstm.l{k}.w_ih"), &[4 * h, inputs], bound)?,
                w_hh: params.uniform(&format!("lstm.l{k}.w_hh"), &[4 * h, h], bound)?,
                bias: params.uniform(&format!("lstm.l{k}.bias"), &[4 * h], bound)?,
            });
        }
        let head = Linear::new(params, "lstm.head", h, shape.width)?;
        Ok(Self { layers, head, steps: shape.steps, hidden: h, width: shape.width })
    }

    /// `[batch, inputs]` to `[batch, steps * width]`.
    pub fn forward(&self, theta: &Tensor) -> Result<Tensor> {
        let batch = theta.dim(0)?;
        let h = self.hidden;
        // Input projections: constant over time for the first layer (theta at every
        // step), one matrix product over the whole sequence for the others.
        let mut projected: Vec<Tensor> = {
            let p = theta.matmul(&self.layers[0].w_ih.t()?)?.broadcast_add(&self.layers[0].bias)?;
            vec![p; self.steps]
        };
        let mut outputs = Vec::new();
        for (k, layer) in self.layers.iter().enumerate() {
            if k > 0 {
                let seq = Tensor::stack(&outputs, 1)?.reshape((batch * self.steps, h))?;
                let p =
                    seq.matmul(&layer.w_ih.t()?)?.broadcast_add(&layer.bias)?.reshape((batch, self.steps, 4 * h))?;
                projected = (0..self.steps).map(|t| p.narrow(1, t, 1)?.squeeze(1)).collect::<Result<_>>()?;
            }
            let mut hs = Tensor::zeros((batch, h), theta.dtype(), theta.device())?;
            let mut cs = hs.clone();
            outputs.clear();
            for x in &projected {
                let gates = (x + hs.matmul(&layer.w_hh.t()?)?)?;
                let chunks = gates.chunk(4, D::Minus1)?;
                let (i, f, g, o) =
                    (sigmoid(&chunks[0])?, sigmoid(&chunks[1])?, chunks[2].tanh()?, sigmoid(&chunks[3])?);
                cs = ((f * &cs)? + (i * g)?)?;
                hs = (o * cs.tanh()?)?;
                outputs.push(hs.clone());
            }
        }
        let seq = Tensor::stack(&outputs, 1)?;
        self.head.forward(&seq)?.reshape((batch, self.steps * self.width))
    }
}

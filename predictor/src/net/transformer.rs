//! Transformer encoder: one token per control step (the embedded theta plus a
//! sinusoidal positional encoding), post-norm layers as PyTorch's default, a linear
//! head per token (`plans * width` outputs: every plan's numbers of that step).

use super::params::{Linear, Params};
use super::{NetShape, positional_encoding};
use candle_core::{D, Result, Tensor};
use candle_nn::ops::{layer_norm_slow, softmax};

struct Norm {
    alpha: Tensor,
    beta: Tensor,
}

impl Norm {
    fn new(params: &mut Params, name: &str, d: usize) -> Result<Self> {
        Ok(Self {
            alpha: params.constant(&format!("{name}.alpha"), &[d], 1.0)?,
            beta: params.constant(&format!("{name}.beta"), &[d], 0.0)?,
        })
    }

    fn forward(&self, x: &Tensor) -> Result<Tensor> {
        layer_norm_slow(x, &self.alpha, &self.beta, 1e-5)
    }
}

struct Layer {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    norm1: Norm,
    ff1: Linear,
    ff2: Linear,
    norm2: Norm,
}

/// `transformer.embed`, `transformer.l{k}.{q,k,v,o,norm1,ff1,ff2,norm2}`,
/// `transformer.head`.
pub struct Transformer {
    embed: Linear,
    position: Tensor,
    layers: Vec<Layer>,
    head: Linear,
    steps: usize,
    d: usize,
    heads: usize,
    width: usize,
    plans: usize,
}

impl Transformer {
    /// A new network (feedforward width 4 d).
    pub fn new(shape: NetShape, params: &mut Params) -> Result<Self> {
        let d = shape.hidden;
        let embed = Linear::new(params, "transformer.embed", shape.inputs, d)?;
        let position = Tensor::from_vec(positional_encoding(shape.steps, d), (shape.steps, d), params.device())?;
        let mut layers = Vec::new();
        for k in 0..shape.layers {
            let n = |s: &str| format!("transformer.l{k}.{s}");
            layers.push(Layer {
                q: Linear::new(params, &n("q"), d, d)?,
                k: Linear::new(params, &n("k"), d, d)?,
                v: Linear::new(params, &n("v"), d, d)?,
                o: Linear::new(params, &n("o"), d, d)?,
                norm1: Norm::new(params, &n("norm1"), d)?,
                ff1: Linear::new(params, &n("ff1"), d, 4 * d)?,
                ff2: Linear::new(params, &n("ff2"), 4 * d, d)?,
                norm2: Norm::new(params, &n("norm2"), d)?,
            });
        }
        let head = Linear::new(params, "transformer.head", d, shape.plans * shape.width)?;
        let (steps, heads, width, plans) = (shape.steps, shape.heads, shape.width, shape.plans);
        Ok(Self { embed, position, layers, head, steps, d, heads, width, plans })
    }

    /// `[batch, inputs]` to `[batch, plans * steps * width]` (plan-major).
    pub fn forward(&self, theta: &Tensor) -> Result<Tensor> {
        let batch = theta.dim(0)?;
        let (t, d, nh) = (self.steps, self.d, self.heads);
        let dh = d / nh;
        let e = self.embed.forward(theta)?.unsqueeze(1)?; // [B, 1, d]
        let mut x = e.broadcast_add(&self.position.unsqueeze(0)?)?; // [B, T, d]
        let split = |y: Tensor| y.reshape((batch, t, nh, dh))?.transpose(1, 2)?.contiguous(); // [B, h, T, dh]
        for layer in &self.layers {
            let q = split(layer.q.forward(&x)?)?;
            let k = split(layer.k.forward(&x)?)?;
            let v = split(layer.v.forward(&x)?)?;
            let scores = (q.matmul(&k.transpose(2, 3)?.contiguous()?)? / (dh as f64).sqrt())?;
            let attn = softmax(&scores, D::Minus1)?.matmul(&v)?; // [B, h, T, dh]
            let attn = attn.transpose(1, 2)?.contiguous()?.reshape((batch, t, d))?;
            x = layer.norm1.forward(&(x + layer.o.forward(&attn)?)?)?;
            let ff = layer.ff2.forward(&layer.ff1.forward(&x)?.relu()?)?;
            x = layer.norm2.forward(&(x + ff)?)?;
        }
        let (k, w) = (self.plans, self.width);
        // [B, T, K * W] -> [B, K, T, W]: each plan's block step-major, as one plan's is.
        let y = self.head.forward(&x)?.reshape((batch, t, k, w))?.transpose(1, 2)?.contiguous()?;
        y.reshape((batch, k * t * w))
    }
}

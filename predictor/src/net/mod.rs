//! The three TOAST networks in candle, for training.
//!
//! candle 0.11 is pinned because it trains the rover LSTM fastest on a CPU of the
//! candidates measured (0.78 s per step at batch 64, against 1.9 s for burn 0.20),
//! reads and writes safetensors, and has a CUDA backend behind this crate's `cuda`
//! feature. Its pitfalls are avoided here: weights come from our own seeded generator
//! (its CPU device cannot be seeded), the layers are written from differentiable
//! primitives (`ops::sigmoid`, `ops::softmax`, `ops::layer_norm_slow`; the fused
//! `LayerNorm`, `softmax_last_dim` and `sdpa` have no backward), and a test checks that
//! every parameter receives a gradient. On the CPU an LSTM layer is one fused operation
//! with its own backward pass ([`lstm_fused`]): candle's autograd over the per-step
//! primitives, not the arithmetic, bounded LSTM training; the primitives stay as the
//! reference it is tested against and as the GPU path.
//!
//! Parameter names and shapes are the contract with the real-time inference in
//! [`crate::infer`], which loads the same safetensors file. The shapes are always
//! built; the candle networks only with the `train` feature (the default), so that
//! the pipeline's predictor builds without candle.

#[cfg(feature = "train")]
mod ff;
#[cfg(feature = "train")]
mod gemm;
#[cfg(feature = "train")]
mod lstm;
#[cfg(feature = "train")]
mod lstm_fused;
#[cfg(feature = "train")]
mod params;
#[cfg(feature = "train")]
mod transformer;

#[cfg(feature = "train")]
pub use params::Params;

#[cfg(feature = "train")]
use candle_core::{Result, Tensor};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Arch {
    /// LSTM, theta fed at every step (the paper's rover network).
    Lstm,
    /// Feedforward (the paper's appendix baseline).
    Ff,
    /// Transformer encoder, one token per control step (the paper's PDG network).
    Transformer,
    /// A network of one's own in an ONNX file (the model's `onnx`), run by tract: served,
    /// never trained here (docs/onnx.md).
    Onnx,
}

impl Arch {
    /// Every architecture this crate trains (not [`Arch::Onnx`]).
    pub const ALL: [Arch; 3] = [Arch::Lstm, Arch::Ff, Arch::Transformer];

    /// Its name on the command line and in model names.
    pub fn name(self) -> &'static str {
        match self {
            Arch::Lstm => "lstm",
            Arch::Ff => "ff",
            Arch::Transformer => "transformer",
            Arch::Onnx => "onnx",
        }
    }
}

impl fmt::Display for Arch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Arch {
    type Err = String;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Arch::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| format!("unknown architecture `{s}` (known: lstm, ff, transformer)"))
    }
}

/// The largest hidden size a network may have: an LSTM layer of 4096 holds 64M weights
/// (256 MB in f32), and the inference engines size their buffers from it (`4 * hidden`).
pub const MAX_HIDDEN: usize = 4096;
/// The most layers a network may have.
pub const MAX_LAYERS: usize = 64;
/// The most plans (output heads) a network may have.
pub const MAX_PLANS: usize = 16;

/// Sizes of a network. An ONNX network gives only `arch`, `inputs`, `steps`, `width` and
/// `plans` (the others default to 0 and are not read; `plans` to 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NetShape {
    /// The architecture.
    pub arch: Arch,
    /// Inputs: the length of theta.
    pub inputs: usize,
    /// Control steps (sequence length).
    pub steps: usize,
    /// Outputs per step.
    pub width: usize,
    /// Hidden size (d_model for the transformer).
    #[serde(default)]
    pub hidden: usize,
    /// Layers.
    #[serde(default)]
    pub layers: usize,
    /// Attention heads (transformer only).
    #[serde(default)]
    pub heads: usize,
    /// Plans: output heads, each a whole prediction (MISO's K heads, trained
    /// winner-takes-all, so that each can take one of an instance's optima). 1 by
    /// default; the feedforward and the transformer train more.
    #[serde(default = "one_plan", skip_serializing_if = "is_one_plan")]
    pub plans: usize,
}

fn one_plan() -> usize {
    1
}

fn is_one_plan(plans: &usize) -> bool {
    *plans == 1
}

impl NetShape {
    /// The paper's sizes: 3 layers of 128, 4 heads.
    pub fn paper(arch: Arch, inputs: usize, steps: usize, width: usize) -> Self {
        Self { arch, inputs, steps, width, hidden: 128, layers: 3, heads: 4, plans: 1 }
    }

    /// Outputs of one plan: `steps * width`, step-major.
    pub fn plan_outputs(&self) -> usize {
        self.steps * self.width
    }

    /// All outputs: [`plans`](Self::plans) blocks of [`plan_outputs`](Self::plan_outputs),
    /// plan-major. The sizes must have passed [`crate::model_file::ModelFile::check`] (or
    /// come from a layout), which refuses products that overflow.
    pub fn outputs(&self) -> usize {
        self.plans * self.plan_outputs()
    }
}

/// The sinusoidal positional encoding `[steps, d]` (Vaswani et al.).
pub fn positional_encoding(steps: usize, d: usize) -> Vec<f32> {
    let mut pe = vec![0.0f32; steps * d];
    for t in 0..steps {
        for i in 0..d / 2 {
            let angle = t as f64 / 10000f64.powf(2.0 * i as f64 / d as f64);
            pe[t * d + 2 * i] = angle.sin() as f32;
            pe[t * d + 2 * i + 1] = angle.cos() as f32;
        }
    }
    pe
}

/// A network: normalized theta `[batch, inputs]` to outputs `[batch, plans * steps *
/// width]` (plan-major, each plan step-major).
#[cfg(feature = "train")]
pub enum Network {
    /// Feedforward.
    Ff(ff::Ff),
    /// LSTM.
    Lstm(lstm::Lstm),
    /// Transformer encoder.
    Transformer(transformer::Transformer),
}

#[cfg(feature = "train")]
impl Network {
    /// A new network with weights drawn from `params`' seeded generator.
    pub fn new(shape: NetShape, params: &mut Params) -> Result<Self> {
        Ok(match shape.arch {
            Arch::Ff => Network::Ff(ff::Ff::new(shape, params)?),
            Arch::Lstm if shape.plans != 1 => {
                return Err(candle_core::Error::Msg(
                    "several plans are built for the ff and the transformer, not the lstm".into(),
                ));
            }
            Arch::Lstm => Network::Lstm(lstm::Lstm::new(shape, params)?),
            Arch::Transformer => Network::Transformer(transformer::Transformer::new(shape, params)?),
            Arch::Onnx => return Err(candle_core::Error::Msg("an ONNX network is not trained here".into())),
        })
    }

    /// The forward pass.
    pub fn forward(&self, theta: &Tensor) -> Result<Tensor> {
        match self {
            Network::Ff(n) => n.forward(theta),
            Network::Lstm(n) => n.forward(theta),
            Network::Transformer(n) => n.forward(theta),
        }
    }
}

#[cfg(all(test, feature = "train"))]
mod tests {
    use super::*;
    use candle_core::Device;

    #[test]
    fn every_parameter_receives_a_gradient() {
        let dev = Device::Cpu;
        for arch in Arch::ALL {
            let plans = if arch == Arch::Lstm { 1 } else { 2 };
            let shape = NetShape { arch, inputs: 5, steps: 4, width: 3, hidden: 8, layers: 2, heads: 2, plans };
            let mut params = Params::new(&dev, 7);
            let net = Network::new(shape, &mut params).unwrap();
            let theta = Tensor::from_vec((0..10).map(|i| i as f32 / 10.0).collect::<Vec<_>>(), (2, 5), &dev).unwrap();
            let out = net.forward(&theta).unwrap();
            let n = 12 * plans;
            assert_eq!(out.dims(), &[2, n]);
            // A loss that depends on every output, with weights that differ per output.
            let w = Tensor::from_vec((0..2 * n).map(|i| (i as f32 * 0.37).sin()).collect::<Vec<_>>(), (2, n), &dev)
                .unwrap();
            let loss = (out * w).unwrap().sqr().unwrap().sum_all().unwrap();
            let grads = loss.backward().unwrap();
            for (name, var) in params.named() {
                let g = grads.get(var.as_tensor()).unwrap_or_else(|| panic!("{arch}: no gradient for {name}"));
                let norm = g.sqr().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
                assert!(norm > 0.0 && norm.is_finite(), "{arch}: zero gradient for {name}");
            }
        }
    }

    #[test]
    fn initialization_is_seeded() {
        let dev = Device::Cpu;
        let shape =
            NetShape { arch: Arch::Lstm, inputs: 3, steps: 2, width: 2, hidden: 4, layers: 1, heads: 1, plans: 1 };
        let (mut a, mut b, mut c) = (Params::new(&dev, 1), Params::new(&dev, 1), Params::new(&dev, 2));
        Network::new(shape, &mut a).unwrap();
        Network::new(shape, &mut b).unwrap();
        Network::new(shape, &mut c).unwrap();
        let v = |p: &Params| p.named()[0].1.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(v(&a), v(&b));
        assert_ne!(v(&a), v(&c));
    }
}

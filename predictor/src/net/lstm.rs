//! Stacked LSTM with theta fed at every step (PyTorch gate order i, f, g, o), and a
//! linear head applied to every step's hidden state.
//!
//! On the CPU each layer is one fused operation ([`super::lstm_fused`]); elsewhere, and
//! as the reference the fused layer is tested against, the layers are composed from
//! candle primitives.

use super::NetShape;
use super::lstm_fused::{self, Weights, Workspaces};
use super::params::{Linear, Params};
use candle_core::{D, DType, Error, Result, Tensor};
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
    workspaces: Workspaces,
    arch: pulp::Arch,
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
        let (workspaces, arch) = (Workspaces::default(), pulp::Arch::new());
        Ok(Self { layers, head, steps: shape.steps, hidden: h, width: shape.width, workspaces, arch })
    }

    /// `[batch, inputs]` to `[batch, steps * width]`.
    pub fn forward(&self, theta: &Tensor) -> Result<Tensor> {
        if theta.device().is_cpu() && theta.dtype() == DType::F32 {
            self.forward_fused(theta)
        } else {
            self.forward_composed(theta)
        }
    }

    /// [`Self::forward`] by the fused layers, time-major inside.
    fn forward_fused(&self, theta: &Tensor) -> Result<Tensor> {
        let (batch, steps) = (theta.dim(0)?, self.steps);
        if self.layers.is_empty() {
            return Err(Error::Msg("an LSTM needs a layer".into()));
        }
        // Theta at every step: one input for all steps.
        let mut seq = theta.reshape((1, batch, theta.dim(1)?))?;
        for layer in &self.layers {
            let w = Weights { w_ih: &layer.w_ih, w_hh: &layer.w_hh, bias: &layer.bias };
            seq = lstm_fused::layer(&seq, w, steps, &self.workspaces, self.arch)?;
        }
        self.head.forward(&seq)?.transpose(0, 1)?.contiguous()?.reshape((batch, steps * self.width))
    }

    /// [`Self::forward`] composed from candle primitives, step by step.
    pub(super) fn forward_composed(&self, theta: &Tensor) -> Result<Tensor> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    fn network(inputs: usize, steps: usize, layers: usize) -> (Lstm, Params) {
        network_of(inputs, steps, layers, 8)
    }

    fn network_of(inputs: usize, steps: usize, layers: usize, hidden: usize) -> (Lstm, Params) {
        let shape =
            NetShape { arch: super::super::Arch::Lstm, inputs, steps, width: 3, hidden, layers, heads: 1, plans: 1 };
        let mut params = Params::new(&Device::Cpu, 11);
        let net = Lstm::new(shape, &mut params).unwrap();
        (net, params)
    }

    fn theta(batch: usize, inputs: usize, phase: f32) -> Tensor {
        let v: Vec<f32> = (0..batch * inputs).map(|k| (k as f32 * 0.91 + phase).sin()).collect();
        Tensor::from_vec(v, (batch, inputs), &Device::Cpu).unwrap()
    }

    /// A loss that weighs every output differently and is not linear in them.
    fn loss(out: &Tensor) -> Tensor {
        let n = out.elem_count();
        let w: Vec<f32> = (0..n).map(|k| (k as f32 * 0.37).cos()).collect();
        let w = Tensor::from_vec(w, out.dims(), out.device()).unwrap();
        ((out * &w).unwrap() + out.sqr().unwrap()).unwrap().sum_all().unwrap()
    }

    fn flat(t: &Tensor) -> Vec<f32> {
        t.flatten_all().unwrap().to_vec1().unwrap()
    }

    /// `max |a - b| / max |b|`.
    fn relative(a: &[f32], b: &[f32]) -> f32 {
        let scale = b.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs())) / scale.max(f32::MIN_POSITIVE)
    }

    fn gradients(params: &Params, out: &Tensor) -> Vec<(String, Vec<f32>)> {
        let grads = loss(out).backward().unwrap();
        params.named().iter().map(|(n, v)| (n.clone(), flat(grads.get(v.as_tensor()).unwrap()))).collect()
    }

    #[test]
    fn fused_layers_match_the_composed_ones() {
        let mut worst = (0.0f32, 0.0f32);
        // Hidden 8 is less than one block of the cell kernels, 20 one whole block and
        // a partial one.
        for (steps, layers, hidden) in [(4, 2, 8), (1, 1, 8), (6, 3, 8), (5, 2, 20)] {
            let (net, params) = network_of(5, steps, layers, hidden);
            // Batch sizes that shrink and grow the reused workspaces.
            for batch in [3, 2, 4] {
                let x = theta(batch, 5, steps as f32);
                let (fused, composed) = (net.forward_fused(&x).unwrap(), net.forward_composed(&x).unwrap());
                assert_eq!(fused.dims(), composed.dims());
                let e = relative(&flat(&fused), &flat(&composed));
                assert!(
                    e < 1e-5,
                    "steps {steps} layers {layers} hidden {hidden} batch {batch}: outputs differ by {e:e}"
                );
                worst.0 = worst.0.max(e);
                for ((name, gf), (_, gc)) in gradients(&params, &fused).iter().zip(gradients(&params, &composed)) {
                    let e = relative(gf, &gc);
                    assert!(
                        e < 1e-5,
                        "steps {steps} layers {layers} hidden {hidden} batch {batch}: {name} differs by {e:e}"
                    );
                    worst.1 = worst.1.max(e);
                }
            }
        }
        println!("fused vs composed, worst relative difference: outputs {:e}, gradients {:e}", worst.0, worst.1);
    }

    #[test]
    fn backward_uses_its_own_forward_pass() {
        // A second forward pass (another batch shape) before the first one's backward.
        let (net, params) = network(5, 4, 2);
        let (a, b) = (theta(3, 5, 0.0), theta(2, 5, 1.0));
        let first = net.forward_fused(&a).unwrap();
        let _second = net.forward_fused(&b).unwrap();
        let composed = net.forward_composed(&a).unwrap();
        for ((name, gf), (_, gc)) in gradients(&params, &first).iter().zip(gradients(&params, &composed)) {
            assert!(relative(gf, &gc) < 1e-5, "{name}");
        }
    }

    #[test]
    fn a_second_backward_pass_is_an_error() {
        // The backward pass overwrites the activations it reads with gradients.
        let (net, _params) = network(5, 4, 2);
        let out = net.forward_fused(&theta(3, 5, 0.0)).unwrap();
        assert!(loss(&out).backward().is_ok());
        let again = loss(&out).backward();
        assert!(again.is_err_and(|e| e.to_string().contains("second backward pass")));
    }

    #[test]
    fn reused_workspaces_give_the_fresh_results() {
        // The caches are not zeroed between batches: a smaller batch after a larger one,
        // and the larger one again, must see nothing of what the last one left.
        let (net, params) = network(5, 4, 2);
        for (rows, shift) in [(3, 0.0), (2, 1.0), (3, 2.0)] {
            let x = theta(rows, 5, shift);
            let (fused, composed) = (net.forward_fused(&x).unwrap(), net.forward_composed(&x).unwrap());
            assert!(relative(&flat(&fused), &flat(&composed)) < 1e-5, "outputs of batch {rows}");
            for ((name, gf), (_, gc)) in gradients(&params, &fused).iter().zip(gradients(&params, &composed)) {
                assert!(relative(gf, &gc) < 1e-5, "{name} of batch {rows}");
            }
        }
    }

    #[test]
    fn fused_gradients_match_finite_differences() {
        let (net, params) = network(5, 4, 2);
        let x = theta(3, 5, 0.5);
        let analytic = gradients(&params, &net.forward_fused(&x).unwrap());
        let value = || f64::from(loss(&net.forward_fused(&x).unwrap()).to_scalar::<f32>().unwrap());
        let eps = 1e-2f32;
        let mut worst = 0.0f64;
        for ((name, var), (_, g)) in params.named().iter().zip(&analytic) {
            let original = flat(var.as_tensor());
            let dims = var.as_tensor().dims().to_vec();
            for k in [0, original.len() / 2, original.len() - 1] {
                let at = |delta: f32| {
                    let mut v = original.clone();
                    v[k] += delta;
                    var.set(&Tensor::from_vec(v, dims.as_slice(), &Device::Cpu).unwrap()).unwrap();
                    value()
                };
                let fd = (at(eps) - at(-eps)) / (2.0 * f64::from(eps));
                let err = (fd - f64::from(g[k])).abs() / (1.0 + fd.abs());
                assert!(err < 2e-3, "{name}[{k}]: finite difference {fd}, gradient {}", g[k]);
                worst = worst.max(err);
            }
            var.set(&Tensor::from_vec(original, dims.as_slice(), &Device::Cpu).unwrap()).unwrap();
        }
        println!("fused vs finite differences, worst error {worst:e}");
    }
}

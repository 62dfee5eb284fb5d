//! Named, seeded, trainable parameters.

use candle_core::{DType, Device, Result, Tensor, Var};
use std::collections::HashMap;
use toast_planner::Sampler;

/// The trainable tensors of a network, by name, drawn from a seeded generator.
pub struct Params {
    device: Device,
    rng: Sampler,
    vars: Vec<(String, Var)>,
}

impl Params {
    /// Parameters on `device`, initialized from `seed`.
    pub fn new(device: &Device, seed: u64) -> Self {
        Self { device: device.clone(), rng: Sampler::for_sample(seed, 0x1417), vars: Vec::new() }
    }

    /// A new `shape` tensor uniform in `[-bound, bound]` (PyTorch's default for linear and
    /// recurrent layers uses `bound = 1 / sqrt(fan_in)`).
    pub fn uniform(&mut self, name: &str, shape: &[usize], bound: f64) -> Result<Tensor> {
        let n: usize = shape.iter().product();
        let data: Vec<f32> = (0..n).map(|_| self.rng.uniform(-bound, bound) as f32).collect();
        self.add(name, Tensor::from_vec(data, shape, &self.device)?)
    }

    /// A new `shape` tensor filled with `value`.
    pub fn constant(&mut self, name: &str, shape: &[usize], value: f32) -> Result<Tensor> {
        let t = (Tensor::ones(shape, DType::F32, &self.device)? * f64::from(value))?;
        self.add(name, t)
    }

    fn add(&mut self, name: &str, t: Tensor) -> Result<Tensor> {
        let var = Var::from_tensor(&t)?;
        let tensor = var.as_tensor().clone();
        self.vars.push((name.to_string(), var));
        Ok(tensor)
    }

    /// The trainable variables, for the optimizer.
    pub fn vars(&self) -> Vec<Var> {
        self.vars.iter().map(|(_, v)| v.clone()).collect()
    }

    /// Names and variables.
    pub fn named(&self) -> &[(String, Var)] {
        &self.vars
    }

    /// A copy of the current values, by name (for checkpoints).
    pub fn snapshot(&self) -> Result<HashMap<String, Tensor>> {
        self.vars.iter().map(|(n, v)| Ok((n.clone(), v.as_tensor().copy()?))).collect()
    }

    /// Overwrites the values with a snapshot.
    pub fn restore(&self, snapshot: &HashMap<String, Tensor>) -> Result<()> {
        for (n, v) in &self.vars {
            if let Some(t) = snapshot.get(n) {
                v.set(t)?;
            }
        }
        Ok(())
    }

    /// The device.
    pub fn device(&self) -> &Device {
        &self.device
    }
}

/// A linear layer `y = x W^T + b` with `W: [out, in]`.
pub struct Linear {
    pub(crate) weight: Tensor,
    pub(crate) bias: Tensor,
}

impl Linear {
    /// `name.weight` and `name.bias`, PyTorch-initialized.
    pub fn new(params: &mut Params, name: &str, inputs: usize, outputs: usize) -> Result<Self> {
        let bound = 1.0 / (inputs as f64).sqrt();
        Ok(Self {
            weight: params.uniform(&format!("{name}.weight"), &[outputs, inputs], bound)?,
            bias: params.uniform(&format!("{name}.bias"), &[outputs], bound)?,
        })
    }

    /// `x [.., in]` to `[.., out]`.
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let dims = x.dims().to_vec();
        let inputs = dims[dims.len() - 1];
        let rows: usize = dims[..dims.len() - 1].iter().product();
        let y = x.reshape((rows, inputs))?.matmul(&self.weight.t()?)?.broadcast_add(&self.bias)?;
        let mut out = dims;
        let last = out.len() - 1;
        out[last] = self.weight.dim(0)?;
        y.reshape(out)
    }
}

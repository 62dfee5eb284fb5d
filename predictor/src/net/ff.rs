//! Feedforward network: `layers` hidden layers with ReLU, then a linear head (one block
//! of outputs per plan).

use super::NetShape;
use super::params::{Linear, Params};
use candle_core::{Result, Tensor};

/// `ff.l{k}` hidden layers and the `ff.head`.
pub struct Ff {
    hidden: Vec<Linear>,
    head: Linear,
}

impl Ff {
    /// A new network.
    pub fn new(shape: NetShape, params: &mut Params) -> Result<Self> {
        let mut hidden = Vec::new();
        let mut inputs = shape.inputs;
        for k in 0..shape.layers {
            hidden.push(Linear::new(params, &format!("ff.l{k}"), inputs, shape.hidden)?);
            inputs = shape.hidden;
        }
        let head = Linear::new(params, "ff.head", inputs, shape.outputs())?;
        Ok(Self { hidden, head })
    }

    /// `[batch, inputs]` to `[batch, plans * steps * width]`.
    pub fn forward(&self, theta: &Tensor) -> Result<Tensor> {
        let mut x = theta.clone();
        for layer in &self.hidden {
            x = layer.forward(&x)?.relu()?;
        }
        self.head.forward(&x)
    }
}

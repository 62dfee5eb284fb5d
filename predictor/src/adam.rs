//! Adam whose state can be saved and restored, for training checkpoints.
//!
//! The arithmetic is candle-nn 0.11's `AdamW` with zero weight decay, operation for
//! operation (`AdamW` keeps its moments private, so a resumed run could not continue
//! it): a network trained with this optimizer gets the weights `AdamW` gave it, bit for
//! bit (tested below).

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};

/// Adam's settings: those of `candle_nn::ParamsAdamW` without weight decay.
#[derive(Debug, Clone, Copy)]
pub struct AdamSettings {
    /// Learning rate.
    pub lr: f64,
    /// Decay of the first moment.
    pub beta1: f64,
    /// Decay of the second moment.
    pub beta2: f64,
    /// Added to the root of the second moment.
    pub eps: f64,
}

impl AdamSettings {
    /// candle's defaults (PyTorch's) with learning rate `lr`.
    pub fn with_lr(lr: f64) -> Self {
        Self { lr, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// One trainable variable and its two moments.
struct Slot {
    var: Var,
    m: Var,
    v: Var,
}

/// The optimizer: the variables it steps, their moments and the step count.
pub struct Adam {
    slots: Vec<Slot>,
    step_t: usize,
    settings: AdamSettings,
}

/// Adam's state: the step count and both moments of every variable, in the order of
/// the variables given to [`Adam::new`].
pub struct AdamState {
    /// Steps taken.
    pub step_t: usize,
    /// First moments.
    pub m: Vec<Tensor>,
    /// Second moments.
    pub v: Vec<Tensor>,
}

impl Adam {
    /// Adam over `vars` (floating-point ones; others are left alone, as candle does),
    /// with zero moments.
    pub fn new(vars: Vec<Var>, settings: AdamSettings) -> Result<Self> {
        let slots = vars
            .into_iter()
            .filter(|var| var.dtype().is_float())
            .map(|var| {
                let m = Var::zeros(var.shape(), var.dtype(), var.device())?;
                let v = Var::zeros(var.shape(), var.dtype(), var.device())?;
                Ok(Slot { var, m, v })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { slots, step_t: 0, settings })
    }

    /// Sets the learning rate of the next steps.
    pub fn set_learning_rate(&mut self, lr: f64) {
        self.settings.lr = lr;
    }

    /// One step along `grads` (variables without a gradient keep their values and
    /// moments).
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step_t += 1;
        let AdamSettings { lr, beta1, beta2, eps } = self.settings;
        let scale_m = 1f64 / (1f64 - beta1.powi(self.step_t as i32));
        let scale_v = 1f64 / (1f64 - beta2.powi(self.step_t as i32));
        for s in &self.slots {
            let Some(g) = grads.get(&s.var) else { continue };
            let next_m = ((s.m.as_tensor() * beta1)? + (g * (1.0 - beta1))?)?;
            let next_v = ((s.v.as_tensor() * beta2)? + (g.sqr()? * (1.0 - beta2))?)?;
            let m_hat = (&next_m * scale_m)?;
            let v_hat = (&next_v * scale_v)?;
            let adjusted = (m_hat / (v_hat.sqrt()? + eps)?)?;
            let next = (s.var.as_tensor() - (adjusted * lr)?)?;
            s.m.set(&next_m)?;
            s.v.set(&next_v)?;
            s.var.set(&next)?;
        }
        Ok(())
    }

    /// A copy of the state.
    pub fn state(&self) -> Result<AdamState> {
        Ok(AdamState {
            step_t: self.step_t,
            m: self.slots.iter().map(|s| s.m.as_tensor().copy()).collect::<Result<_>>()?,
            v: self.slots.iter().map(|s| s.v.as_tensor().copy()).collect::<Result<_>>()?,
        })
    }

    /// Continues from `state` (of an optimizer over variables of the same shapes, in
    /// the same order); refuses one that does not fit.
    pub fn restore(&mut self, state: &AdamState) -> std::result::Result<(), String> {
        if state.m.len() != self.slots.len() || state.v.len() != self.slots.len() {
            return Err(format!("{} moments for {} variables", state.m.len(), self.slots.len()));
        }
        for (k, s) in self.slots.iter().enumerate() {
            for (t, target) in [(&state.m[k], &s.m), (&state.v[k], &s.v)] {
                if t.dims() != target.dims() || t.dtype() != target.dtype() {
                    return Err(format!(
                        "a moment of shape {:?} for a variable of shape {:?}",
                        t.dims(),
                        target.dims()
                    ));
                }
                target.set(t).map_err(|e| e.to_string())?;
            }
        }
        self.step_t = state.step_t;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;
    use candle_nn::optim::{AdamW, Optimizer, ParamsAdamW};

    /// Gradients of `sum((x - c)^2 * k)` at the variable's value.
    fn grads(x: &Var, k: f64) -> GradStore {
        let c = Tensor::new(&[0.5f32, -1.0, 2.0], &Device::Cpu).unwrap();
        ((x.as_tensor() - c).unwrap().sqr().unwrap() * k).unwrap().sum_all().unwrap().backward().unwrap()
    }

    fn values(x: &Var) -> Vec<f32> {
        x.as_tensor().to_vec1::<f32>().unwrap()
    }

    #[test]
    fn steps_like_candles_adamw_bit_for_bit_and_resumes_from_its_state() {
        let start = Tensor::new(&[3.0f32, 4.0, -2.0], &Device::Cpu).unwrap();
        let (a, b) = (Var::from_tensor(&start).unwrap(), Var::from_tensor(&start).unwrap());
        let mut ours = Adam::new(vec![a.clone()], AdamSettings::with_lr(0.1)).unwrap();
        let p = ParamsAdamW { lr: 0.1, weight_decay: 0.0, ..ParamsAdamW::default() };
        let mut theirs = AdamW::new(vec![b.clone()], p).unwrap();
        for step in 0..5 {
            let k = 1.0 + step as f64;
            ours.step(&grads(&a, k)).unwrap();
            theirs.step(&grads(&b, k)).unwrap();
            assert_eq!(values(&a), values(&b), "step {step}");
        }
        // A second optimizer restored from the first's state continues as it would have.
        let c = Var::from_tensor(a.as_tensor()).unwrap();
        let mut resumed = Adam::new(vec![c.clone()], AdamSettings::with_lr(0.1)).unwrap();
        resumed.restore(&ours.state().unwrap()).unwrap();
        for k in [2.0, 0.5] {
            ours.step(&grads(&a, k)).unwrap();
            resumed.step(&grads(&c, k)).unwrap();
        }
        assert_eq!(values(&a), values(&c));
        // A state of other shapes is refused.
        let d = Var::from_tensor(&Tensor::new(&[1.0f32], &Device::Cpu).unwrap()).unwrap();
        let mut other = Adam::new(vec![d], AdamSettings::with_lr(0.1)).unwrap();
        assert!(other.restore(&ours.state().unwrap()).is_err());
    }
}

//! Clipping of a batch's gradient against the running mean of the gradient norms.
//!
//! Why relative: the losses' scales differ by orders of magnitude between problems and
//! between the MSE and Lagrangian terms, so no absolute norm bound fits them all. A
//! batch whose gradient is many times the recent ones is what a clip is for: with Adam
//! such a batch moves every weight by about three learning rates at once.

use candle_core::backprop::GradStore;
use candle_core::{Result, Var};

/// Scales a gradient down to at most `factor` times the running mean of the earlier
/// batches' gradient norms (an exponential mean; the first batch sets it unclipped).
pub struct GradClip {
    vars: Vec<Var>,
    factor: f64,
    mean: Option<f64>,
    clipped: usize,
}

/// Weight of the newest batch in the running mean: about the last hundred batches.
const MEAN_WEIGHT: f64 = 0.01;

impl GradClip {
    /// Clips the gradients of `vars` at `factor` (at least 1) times their running mean norm.
    pub fn new(vars: Vec<Var>, factor: f64) -> Self {
        Self { vars, factor, mean: None, clipped: 0 }
    }

    /// The Euclidean norm of the gradients of all variables (those without one count 0).
    pub fn norm(&self, grads: &GradStore) -> Result<f64> {
        let mut sum = 0.0f64;
        for v in &self.vars {
            if let Some(g) = grads.get(v.as_tensor()) {
                sum += f64::from(g.sqr()?.sum_all()?.to_dtype(candle_core::DType::F32)?.to_scalar::<f32>()?);
            }
        }
        Ok(sum.sqrt())
    }

    /// Clips `grads` in place; true when it scaled them. A non-finite norm is left to
    /// the optimizer (and the loss's own checks) untouched.
    pub fn apply(&mut self, grads: &mut GradStore) -> Result<bool> {
        let norm = self.norm(grads)?;
        if !norm.is_finite() {
            return Ok(false);
        }
        let Some(mean) = self.mean else {
            self.mean = Some(norm);
            return Ok(false);
        };
        let bound = self.factor * mean;
        let clip = norm > bound && norm > 0.0;
        if clip {
            let scale = bound / norm;
            for v in &self.vars {
                if let Some(g) = grads.get(v.as_tensor()) {
                    let scaled = g.affine(scale, 0.0)?;
                    grads.insert(v.as_tensor(), scaled);
                }
            }
            self.clipped += 1;
        }
        // The mean follows the gradients as applied, so a spike does not raise the bound.
        self.mean = Some((1.0 - MEAN_WEIGHT) * mean + MEAN_WEIGHT * norm.min(bound));
        Ok(clip)
    }

    /// Batches clipped so far.
    pub fn clipped(&self) -> usize {
        self.clipped
    }

    /// What it has learnt so far: the running mean norm (none before the first batch)
    /// and the batches clipped, for a checkpoint.
    pub fn state(&self) -> (Option<f64>, usize) {
        (self.mean, self.clipped)
    }

    /// Continues from a [`GradClip::state`].
    pub fn restore(&mut self, (mean, clipped): (Option<f64>, usize)) {
        self.mean = mean;
        self.clipped = clipped;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Tensor};

    /// The gradient of sum(k * x^2 / 2) is k * x.
    fn grads_of(x: &Var, k: f64) -> GradStore {
        (x.as_tensor().sqr().unwrap().affine(k / 2.0, 0.0).unwrap()).sum_all().unwrap().backward().unwrap()
    }

    #[test]
    fn a_spike_is_scaled_to_the_bound_and_ordinary_batches_are_not() {
        let x = Var::from_tensor(&Tensor::new(&[3.0f32, 4.0], &Device::Cpu).unwrap()).unwrap();
        let mut clip = GradClip::new(vec![x.clone()], 2.0);
        // First batch: norm 5, sets the mean.
        let mut g = grads_of(&x, 1.0);
        assert!(!clip.apply(&mut g).unwrap());
        // Within 2x of the mean: untouched.
        let mut g = grads_of(&x, 1.5);
        assert!(!clip.apply(&mut g).unwrap());
        assert!((clip.norm(&g).unwrap() - 7.5).abs() < 1e-5);
        // Ten times the mean: scaled down to twice the mean (5.025 after the second batch).
        let mut g = grads_of(&x, 10.0);
        assert!(clip.apply(&mut g).unwrap());
        let expected = 2.0 * (0.99 * 5.0 + 0.01 * 7.5);
        assert!((clip.norm(&g).unwrap() - expected).abs() < 1e-4, "{}", clip.norm(&g).unwrap());
        // The direction is kept.
        let v = g.get(x.as_tensor()).unwrap().to_vec1::<f32>().unwrap();
        assert!((f64::from(v[0] / v[1]) - 0.75).abs() < 1e-6);
        assert_eq!(clip.clipped(), 1);
    }
}

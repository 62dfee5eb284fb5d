//! What the plant adds to the planner's dynamics: process noise. Everything
//! problem-specific (goal, arrival, safe command, the scale of each state) is asked of
//! the problem ([`toast_planner::Ocp`]).

use toast_planner::Sampler;

/// The plant's disturbances.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    /// Standard deviation of the additive Gaussian noise on every state, per step, as a
    /// fraction of the state's typical scale ([`toast_planner::Ocp::state_scale`]; 0:
    /// none).
    pub noise: f64,
}

impl Plant {
    /// Adds the process noise to `z`, state `i` scaled by `scale[i]`.
    pub fn disturb(&self, rng: &mut Sampler, scale: &[f64], z: &mut [f64]) {
        if self.noise == 0.0 {
            return;
        }
        for (z, s) in z.iter_mut().zip(scale) {
            // Box-Muller from two uniforms.
            let (a, b) = (rng.uniform(f64::MIN_POSITIVE, 1.0), rng.uniform(0.0, 1.0));
            *z += self.noise * s * (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
        }
    }
}

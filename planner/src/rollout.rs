//! Controls to states: the rollout the predictor and the losses use.

use crate::nlp::euler_step;
use crate::sparsity::MAX_ROWS;
use crate::{Nlp, Ocp};

impl<P: Ocp> Nlp<P> {
    /// Makes `w` dynamically feasible from its own controls: clips every `u_t` to its
    /// bounds, sets `z_0 = z_init(theta)` and propagates `z_{t+1} = z_t + dt F(z_t, u_t)`
    /// with the same Euler step as the dynamics rows. States are not clipped (SPEC).
    pub fn rollout_in_place(&self, w: &mut [f64]) {
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        let layout = self.layout();
        let (lower, upper) = self.w_bounds();
        w[layout.states(0)].copy_from_slice(self.problem().initial_state(self.theta()));
        for t in 0..layout.intervals() {
            for j in layout.controls(t) {
                w[j] = w[j].clamp(lower[j], upper[j]);
            }
            let (head, tail) = w.split_at_mut(layout.state(t + 1));
            let z = &head[layout.states(t)];
            let u = &head[layout.controls(t)];
            euler_step(self.problem(), self.dt(), z, u, self.theta(), &mut tail[..layout.nx]);
        }
    }

    /// Writes into `w` the rollout of `controls` (`(N - 1) nu` numbers, `u_0` first).
    pub fn rollout(&self, controls: &[f64], w: &mut [f64]) {
        let layout = self.layout();
        assert_eq!(controls.len(), layout.intervals() * layout.nu, "controls have the wrong length");
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        for (t, u) in controls.chunks_exact(layout.nu).enumerate() {
            w[layout.controls(t)].copy_from_slice(u);
        }
        self.rollout_in_place(w);
    }
}

impl<P: Ocp> Nlp<P> {
    /// Reverse-mode derivative of [`rollout`](Nlp::rollout): given the rolled-out `w`
    /// (clipped controls and their states), the unclipped `controls` it came from, and
    /// the gradient `grad_w` of some loss with respect to all of `w`, writes the gradient
    /// with respect to `controls` (a vector-Jacobian product back through time with the
    /// exact step Jacobians; zero where a control was clipped).
    pub fn rollout_vjp(&self, w: &[f64], controls: &[f64], grad_w: &[f64], grad_controls: &mut [f64]) {
        let layout = self.layout();
        let (nx, nu) = (layout.nx, layout.nu);
        assert_eq!(w.len(), self.n_w(), "w has the wrong length");
        assert_eq!(grad_w.len(), self.n_w(), "grad_w has the wrong length");
        assert_eq!(controls.len(), layout.intervals() * nu, "controls have the wrong length");
        assert_eq!(grad_controls.len(), controls.len(), "grad_controls has the wrong length");
        let (lower, upper) = self.w_bounds();
        let mut adj = [0.0; MAX_ROWS];
        adj[..nx].copy_from_slice(&grad_w[layout.states(layout.nodes - 1)]);
        let mut a = [0.0; MAX_ROWS * MAX_ROWS];
        let mut b = [0.0; MAX_ROWS * MAX_ROWS];
        let mut next = [0.0; MAX_ROWS];
        for t in (0..layout.intervals()).rev() {
            let zr = layout.states(t);
            let ur = layout.controls(t);
            self.step_jacobians(&w[zr.clone()], &w[ur.clone()], &mut a[..nx * nx], &mut b[..nx * nu]);
            for k in 0..nu {
                let j = ur.start + k;
                let raw = controls[t * nu + k];
                let g = grad_w[j] + (0..nx).map(|r| b[r * nu + k] * adj[r]).sum::<f64>();
                grad_controls[t * nu + k] = if raw < lower[j] || raw > upper[j] { 0.0 } else { g };
            }
            for (c, n) in next[..nx].iter_mut().enumerate() {
                *n = grad_w[zr.start + c] + (0..nx).map(|r| a[r * nx + c] * adj[r]).sum::<f64>();
            }
            adj[..nx].copy_from_slice(&next[..nx]);
        }
    }
}

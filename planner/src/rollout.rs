//! Controls to states: the rollout the predictor and the losses use.

use crate::nlp::euler_step;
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

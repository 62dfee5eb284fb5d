//! The classic MPC warm start: the previous cycle's primal-dual solution advanced by one
//! node, the last node repeated. The baseline a learned warm start has to beat.

use crate::{Nlp, Ocp};

impl<P: Ocp> Nlp<P> {
    /// Shifts `(w, lambda, nu)` of the previous cycle by one node into the `out_*`
    /// buffers: states, controls, bound multipliers and every per-node constraint
    /// multiplier of node `t` take the values of node `t + 1`; the last node (the last
    /// control interval, the last node of each block) keeps its own. The initial-state
    /// rows keep their multipliers (they bind `z_0` whatever the state).
    pub fn shift(
        &self,
        w: &[f64],
        lambda: &[f64],
        nu: &[f64],
        out_w: &mut [f64],
        out_lambda: &mut [f64],
        out_nu: &mut [f64],
    ) {
        let l = self.layout();
        for (src, dst) in [(w, &mut *out_w), (nu, &mut *out_nu)] {
            for t in 0..l.nodes {
                let from = (t + 1).min(l.nodes - 1);
                dst[l.states(t)].copy_from_slice(&src[l.states(from)]);
                if t + 1 < l.nodes {
                    let from = (t + 1).min(l.nodes - 2);
                    dst[l.controls(t)].copy_from_slice(&src[l.controls(from)]);
                }
            }
        }
        for b in self.blocks() {
            let nodes = b.nodes.len();
            for k in 0..nodes {
                let from = (k + 1).min(nodes - 1);
                let (dst, src) = (b.row_offset + k * b.rows, b.row_offset + from * b.rows);
                out_lambda[dst..dst + b.rows].copy_from_slice(&lambda[src..src + b.rows]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{Nlp, Pdg};

    #[test]
    fn shift_moves_every_node_one_step_earlier() {
        let nlp = Nlp::new(Pdg::default()).unwrap();
        let l = nlp.layout();
        let w: Vec<f64> = (0..nlp.n_w()).map(|i| i as f64).collect();
        let lambda: Vec<f64> = (0..nlp.n_g()).map(|i| i as f64).collect();
        let nu: Vec<f64> = w.iter().map(|v| -v).collect();
        let (mut sw, mut sl, mut sn) = (vec![0.0; nlp.n_w()], vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
        nlp.shift(&w, &lambda, &nu, &mut sw, &mut sl, &mut sn);
        assert_eq!(sw[l.states(0)], w[l.states(1)]);
        assert_eq!(sw[l.controls(3)], w[l.controls(4)]);
        assert_eq!(sw[l.states(l.nodes - 1)], w[l.states(l.nodes - 1)]);
        assert_eq!(sw[l.controls(l.nodes - 2)], w[l.controls(l.nodes - 2)]);
        assert_eq!(sn[l.states(2)], nu[l.states(3)]);
        for b in nlp.blocks() {
            let n = b.nodes.len();
            let row = |k: usize| b.row_offset + k * b.rows;
            assert_eq!(sl[row(0)], lambda[row(1.min(n - 1))], "{}", b.name);
            assert_eq!(sl[row(n - 1)], lambda[row(n - 1)], "{}", b.name);
        }
        let mut seen = sl.clone();
        seen.sort_by(f64::total_cmp);
        seen.dedup();
        assert!(seen.len() > nlp.n_g() / 2, "rows come from their own block");
    }
}

//! Where each predicted number sits: the fixed map between a network's per-step outputs
//! and the SPEC layout of controls, `lambda` and `nu`.

use serde::{Deserialize, Serialize};
use toast_planner::{Nlp, Ocp};

/// The map from prediction vectors to network outputs.
///
/// A prediction is one vector `p = (u_0, ..., u_{N-2}, lambda, nu)` of length
/// [`n_pred`](OutputMap::n_pred): the controls (SPEC order), then every multiplier in
/// SPEC section 4 order. Networks emit `steps` blocks of `width` numbers, one per
/// control interval; element `k` of `p` is output number `slot[k]` of the flattened
/// `[steps, width]` array. Step `s` carries `u_s`, the rows of `lambda` at node `s`
/// (initial-state rows at step 0, dynamics rows of interval `s`, path rows at node
/// `s`, and everything at the last node on the last step), and the bound multipliers of
/// `z_s` and `u_s` (and of `z_{N-1}` on the last step). Unused slots are ignored.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutputMap {
    /// Control intervals `N - 1`.
    pub steps: usize,
    /// Outputs per step.
    pub width: usize,
    /// Controls per interval.
    pub nu: usize,
    /// Length of lambda.
    pub n_g: usize,
    /// Length of nu (and w).
    pub n_w: usize,
    /// For each element of a prediction vector, its flat output index.
    pub slot: Vec<usize>,
}

impl OutputMap {
    /// The map for an NLP.
    pub fn new<P: Ocp>(nlp: &Nlp<P>) -> Self {
        let layout = nlp.layout();
        let steps = layout.intervals();
        let step_of_node = |t: usize| t.min(steps - 1);
        let mut lambda_step = vec![0; nlp.n_g()];
        for b in nlp.blocks() {
            for (i, t) in b.nodes.clone().enumerate() {
                for r in 0..b.rows {
                    lambda_step[b.row_offset + i * b.rows + r] = step_of_node(t);
                }
            }
        }
        let stride = layout.nx + layout.nu;
        let nu_step: Vec<usize> = (0..nlp.n_w()).map(|j| step_of_node(j / stride)).collect();
        let count = |of: &[usize]| {
            let mut c = vec![0; steps];
            for &s in of {
                c[s] += 1;
            }
            c
        };
        let (lambda_count, nu_count) = (count(&lambda_step), count(&nu_step));
        let lambda_width = lambda_count.iter().copied().max().unwrap_or(0);
        let nu_width = nu_count.iter().copied().max().unwrap_or(0);
        let width = layout.nu + lambda_width + nu_width;
        let mut slot = Vec::with_capacity(steps * layout.nu + nlp.n_g() + nlp.n_w());
        for s in 0..steps {
            for k in 0..layout.nu {
                slot.push(s * width + k);
            }
        }
        let mut next = vec![0; steps];
        for &s in &lambda_step {
            slot.push(s * width + layout.nu + next[s]);
            next[s] += 1;
        }
        next.fill(0);
        for &s in &nu_step {
            slot.push(s * width + layout.nu + lambda_width + next[s]);
            next[s] += 1;
        }
        Self { steps, width, nu: layout.nu, n_g: nlp.n_g(), n_w: nlp.n_w(), slot }
    }

    /// The sign each element of a prediction vector must have to be dual feasible: `1.0`
    /// for the multiplier of a one-sided upper bound or row (`>= 0` in IPOPT's
    /// convention), `-1.0` for a one-sided lower one, `0.0` for controls and for the
    /// multipliers of equalities and two-sided rows and bounds, which take either sign.
    pub fn dual_signs<P: Ocp>(&self, nlp: &Nlp<P>) -> Vec<f64> {
        let sign = |lower: f64, upper: f64| match (lower.is_finite(), upper.is_finite()) {
            (false, true) => 1.0,
            (true, false) => -1.0,
            _ => 0.0,
        };
        let (gl, gu) = nlp.g_bounds();
        let (wl, wu) = nlp.w_bounds();
        let mut signs = vec![0.0; self.n_controls()];
        signs.extend((0..self.n_g).map(|i| sign(gl[i], gu[i])));
        signs.extend((0..self.n_w).map(|j| sign(wl[j], wu[j])));
        signs
    }

    /// Projects a prediction onto its dual-feasible signs ([`dual_signs`](Self::dual_signs)).
    pub fn project_signs(p: &mut [f64], signs: &[f64]) {
        for (x, &s) in p.iter_mut().zip(signs) {
            if s * *x < 0.0 {
                *x = 0.0;
            }
        }
    }

    /// Length of a prediction vector.
    pub fn n_pred(&self) -> usize {
        self.slot.len()
    }

    /// Number of controls in a prediction vector. Of a map read from a file, only once
    /// [`ModelFile::check`](crate::model_file::ModelFile::check) has passed it: the
    /// product is not checked here.
    pub fn n_controls(&self) -> usize {
        self.steps * self.nu
    }

    /// Outputs of a network: `steps * width` (of a map read from a file, checked as
    /// [`n_controls`](Self::n_controls) is).
    pub fn n_outputs(&self) -> usize {
        self.steps * self.width
    }

    /// The parts `(controls, lambda, nu)` of a prediction vector.
    pub fn split<'a>(&self, p: &'a [f64]) -> (&'a [f64], &'a [f64], &'a [f64]) {
        let (u, rest) = p.split_at(self.n_controls());
        let (lambda, nu) = rest.split_at(self.n_g);
        (u, lambda, nu)
    }

    /// The prediction-vector part of an optimum `(w, lambda, nu)`: its controls, then the
    /// multipliers.
    pub fn target(&self, controls: impl Iterator<Item = f64>, lambda: &[f64], nu: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.extend(controls);
        out.extend_from_slice(lambda);
        out.extend_from_slice(nu);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;
    use toast_planner::{Pdg, Rover};

    fn check<P: Ocp>(problem: P) {
        let nlp = Nlp::new(problem).unwrap();
        let m = OutputMap::new(&nlp);
        let layout = nlp.layout();
        assert_eq!(m.n_pred(), layout.intervals() * layout.nu + nlp.n_g() + nlp.n_w());
        // Every element has its own output slot, inside the output array.
        let slots: HashSet<usize> = m.slot.iter().copied().collect();
        assert_eq!(slots.len(), m.n_pred());
        assert!(m.slot.iter().all(|&s| s < m.n_outputs()));
        // Controls of step s are the first outputs of step s.
        for s in 0..m.steps {
            for k in 0..m.nu {
                assert_eq!(m.slot[s * m.nu + k], s * m.width + k);
            }
        }
        // Dynamics rows of interval t sit on step t; the last node's rows on the last step.
        let dynamics = &nlp.blocks()[1];
        for t in [0, m.steps / 2, m.steps - 1] {
            let row = dynamics.row_offset + t * dynamics.rows;
            assert_eq!(m.slot[m.n_controls() + row] / m.width, t);
        }
        let last_row = nlp.n_g() - 1;
        assert_eq!(m.slot[m.n_controls() + last_row] / m.width, m.steps - 1);
        // nu of z_{N-1} on the last step, nu of u_0 on step 0.
        let nu0 = m.n_controls() + nlp.n_g();
        assert_eq!(m.slot[nu0 + layout.control(0)] / m.width, 0);
        assert_eq!(m.slot[nu0 + nlp.n_w() - 1] / m.width, m.steps - 1);
    }

    #[test]
    fn index_map_is_a_fixed_injection() {
        check(Rover::default());
        check(Pdg::default());
        let rover = OutputMap::new(&Nlp::new(Rover::default()).unwrap());
        assert_eq!((rover.steps, rover.width), (60, 2 + 19 + 14));
    }
}

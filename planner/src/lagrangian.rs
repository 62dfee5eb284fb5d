//! The Lagrangian of `SPEC.md` section 1, used by the TOAST losses and the KKT checks.

use crate::{Nlp, Ocp, Scratch};

/// The constant a multiplier's term is measured from: the upper bound for a
/// nonnegative multiplier, the lower bound otherwise (`b_i`, `c_j` of the SPEC).
#[inline]
fn active_bound(multiplier: f64, lower: f64, upper: f64) -> f64 {
    if multiplier >= 0.0 { upper } else { lower }
}

impl<P: Ocp> Nlp<P> {
    /// `L(w, lambda, nu) = f(w) + sum_i lambda_i (g_i(w) - b_i) + sum_j nu_j (w_j - c_j)`,
    /// with `b_i = g_U,i` if `lambda_i >= 0` else `g_L,i`, `c_j` likewise from the
    /// simple bounds; a term whose chosen bound is infinite contributes nothing. At a
    /// KKT point `L = f` by complementarity.
    pub fn lagrangian(&self, w: &[f64], lambda: &[f64], nu: &[f64], scratch: &mut Scratch) -> f64 {
        assert_eq!(lambda.len(), self.n_g(), "lambda has the wrong length");
        assert_eq!(nu.len(), self.n_w(), "nu has the wrong length");
        let mut l = self.objective(w);
        self.constraints(w, &mut scratch.g);
        let (g_lower, g_upper) = self.g_bounds();
        for i in 0..self.n_g() {
            let b = active_bound(lambda[i], g_lower[i], g_upper[i]);
            if b.is_finite() {
                l += lambda[i] * (scratch.g[i] - b);
            }
        }
        let (w_lower, w_upper) = self.w_bounds();
        for j in 0..self.n_w() {
            let c = active_bound(nu[j], w_lower[j], w_upper[j]);
            if c.is_finite() {
                l += nu[j] * (w[j] - c);
            }
        }
        l
    }

    /// `grad_w L = grad f + J_g^T lambda + nu`: the stationarity residual of the KKT
    /// conditions in IPOPT's sign convention (zero at an optimum).
    pub fn lagrangian_gradient(&self, w: &[f64], lambda: &[f64], nu: &[f64], scratch: &mut Scratch, out: &mut [f64]) {
        assert_eq!(lambda.len(), self.n_g(), "lambda has the wrong length");
        assert_eq!(nu.len(), self.n_w(), "nu has the wrong length");
        self.objective_gradient(w, out);
        self.jacobian_values(w, &mut scratch.jac);
        let (rows, cols) = self.jacobian_structure();
        for ((&r, &c), &v) in rows.iter().zip(cols).zip(&scratch.jac) {
            out[c] += v * lambda[r];
        }
        for (o, &n) in out.iter_mut().zip(nu) {
            *o += n;
        }
    }
}

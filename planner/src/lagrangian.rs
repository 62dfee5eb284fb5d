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

impl<P: Ocp> Nlp<P> {
    /// The exact gradient of [`lagrangian`](Nlp::lagrangian) with respect to `w`,
    /// `lambda` and `nu` (what the `lagrangian` losses differentiate): `dL/dlambda_i =
    /// g_i(w) - b_i`, `dL/dnu_j = w_j - c_j` and `dL/dw = grad f + sum_i lambda_i grad
    /// g_i + nu`, where every term whose chosen bound is infinite is left out, as in `L`
    /// itself. (`b`, `c` switch with the multiplier's sign: exact everywhere but at zero.
    /// SPEC's `grad_w L`, the stationarity residual, is
    /// [`lagrangian_gradient`](Nlp::lagrangian_gradient), which keeps every term.)
    #[allow(clippy::too_many_arguments)]
    pub fn lagrangian_derivatives(
        &self,
        w: &[f64],
        lambda: &[f64],
        nu: &[f64],
        scratch: &mut Scratch,
        d_w: &mut [f64],
        d_lambda: &mut [f64],
        d_nu: &mut [f64],
    ) {
        self.constraints(w, &mut scratch.g);
        let (g_lower, g_upper) = self.g_bounds();
        for i in 0..self.n_g() {
            let b = active_bound(lambda[i], g_lower[i], g_upper[i]);
            d_lambda[i] = if b.is_finite() { scratch.g[i] - b } else { 0.0 };
        }
        self.objective_gradient(w, d_w);
        self.jacobian_values(w, &mut scratch.jac);
        let (rows, cols) = self.jacobian_structure();
        for ((&r, &c), &v) in rows.iter().zip(cols).zip(&scratch.jac) {
            if active_bound(lambda[r], g_lower[r], g_upper[r]).is_finite() {
                d_w[c] += v * lambda[r];
            }
        }
        let (w_lower, w_upper) = self.w_bounds();
        for j in 0..self.n_w() {
            let c = active_bound(nu[j], w_lower[j], w_upper[j]);
            if c.is_finite() {
                d_nu[j] = w[j] - c;
                d_w[j] += nu[j];
            } else {
                d_nu[j] = 0.0;
            }
        }
    }

    /// `H v` with `H` the Hessian of `sigma f + lambda^T g` at `w` (for the gradient of
    /// `|grad_w L|^2` in the `lagrangian-grad` loss).
    pub fn hessian_vector_product(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        v: &[f64],
        scratch: &mut Scratch,
        out: &mut [f64],
    ) {
        self.hessian_values(w, sigma, lambda, &mut scratch.hess);
        out.fill(0.0);
        let (rows, cols) = self.hessian_structure();
        for ((&r, &c), &h) in rows.iter().zip(cols).zip(&scratch.hess) {
            out[r] += h * v[c];
            if r != c {
                out[c] += h * v[r];
            }
        }
    }

    /// `J v` with `J` the constraint Jacobian at `w`.
    pub fn jacobian_vector_product(&self, w: &[f64], v: &[f64], scratch: &mut Scratch, out: &mut [f64]) {
        self.jacobian_values(w, &mut scratch.jac);
        out.fill(0.0);
        let (rows, cols) = self.jacobian_structure();
        for ((&r, &c), &j) in rows.iter().zip(cols).zip(&scratch.jac) {
            out[r] += j * v[c];
        }
    }
}

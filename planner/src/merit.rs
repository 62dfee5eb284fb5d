//! The merit of a warm start: how far a primal-dual guess is from a KKT point of the
//! instance it is meant for, measured as IPOPT measures its own iterates, so that a
//! predictor can rank candidate warm starts before the solver sees any of them.

use crate::{Nlp, Ocp, Scratch};

/// IPOPT's `s_max`: multipliers larger on average than this scale the dual and
/// complementarity errors down (IPOPT's default, 100).
const S_MAX: f64 = 100.0;

/// The three parts of IPOPT's optimality error `E_0` at a point (its eq. (5) with the
/// barrier parameter at zero): what the solve has to drive below its tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Merit {
    /// Largest violation of any row (initial state and dynamics included) or bound, in
    /// the rows' own units.
    pub primal: f64,
    /// Largest `|grad f + J^T lambda + nu|` entry, or multiplier of a one-sided row or
    /// bound with the wrong sign, divided by IPOPT's `s_d`.
    pub dual: f64,
    /// Largest `|m_k (value_k - b_k)|` over the multipliers `m_k` and their bounds
    /// `b_k` (the one the sign points at), divided by IPOPT's `s_c`.
    pub complementarity: f64,
}

impl Merit {
    /// `E_0 = max(primal, dual, complementarity)`: lower is closer to a KKT point; NaN
    /// anywhere makes it infinite, so a broken candidate is never chosen.
    pub fn value(&self) -> f64 {
        let parts = [self.primal, self.dual, self.complementarity];
        if parts.iter().any(|x| x.is_nan()) { f64::INFINITY } else { parts.into_iter().fold(0.0, f64::max) }
    }
}

/// The part of a multiplier `m` on a row or bound with value `x` in `[lower, upper]`:
/// `(wrong sign, |m (x - b)|)`, `b` the bound its sign points at (IPOPT's convention:
/// `m >= 0` on an upper bound). A multiplier pointing at an infinite bound has the
/// wrong sign.
#[inline]
fn pair(m: f64, x: f64, lower: f64, upper: f64) -> (f64, f64) {
    if lower == upper {
        return (0.0, 0.0);
    }
    let b = if m >= 0.0 { upper } else { lower };
    if b.is_finite() { (0.0, (m * (x - b)).abs()) } else { (m.abs(), 0.0) }
}

impl<P: Ocp> Nlp<P> {
    /// The [`Merit`] of `(w, lambda, nu)` at the current `theta`. `residual` (length
    /// `n_w`) is working memory. No allocation.
    pub fn merit(&self, w: &[f64], lambda: &[f64], nu: &[f64], scratch: &mut Scratch, residual: &mut [f64]) -> Merit {
        let (n_w, n_g) = (self.n_w(), self.n_g());
        self.lagrangian_gradient(w, lambda, nu, scratch, residual);
        let (g_lower, g_upper) = self.g_bounds();
        let (w_lower, w_upper) = self.w_bounds();
        self.constraints(w, &mut scratch.g);
        let excess = |x: f64, l: f64, u: f64| (l - x).max(x - u).max(0.0);
        let mut m = Merit::default();
        let (mut wrong, mut compl) = (0.0_f64, 0.0_f64);
        for i in 0..n_g {
            let g = scratch.g[i];
            m.primal = m.primal.max(excess(g, g_lower[i], g_upper[i]));
            let (bad, c) = pair(lambda[i], g, g_lower[i], g_upper[i]);
            (wrong, compl) = (wrong.max(bad), compl.max(c));
        }
        for j in 0..n_w {
            m.primal = m.primal.max(excess(w[j], w_lower[j], w_upper[j]));
            let (bad, c) = pair(nu[j], w[j], w_lower[j], w_upper[j]);
            (wrong, compl) = (wrong.max(bad), compl.max(c));
        }
        let sum_lambda: f64 = lambda.iter().map(|x| x.abs()).sum();
        let sum_nu: f64 = nu.iter().map(|x| x.abs()).sum();
        let s_d = S_MAX.max((sum_lambda + sum_nu) / (n_g + n_w) as f64) / S_MAX;
        let s_c = S_MAX.max(sum_nu / n_w as f64) / S_MAX;
        let stationarity = residual.iter().fold(0.0_f64, |a, x| a.max(x.abs()));
        m.dual = stationarity.max(wrong) / s_d;
        m.complementarity = compl / s_c;
        // A NaN anywhere must not hide behind `max`.
        if w.iter().chain(lambda).chain(nu).any(|x| !x.is_finite()) {
            m.primal = f64::NAN;
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use crate::{Nlp, Ocp, Rover, Sampler};

    #[test]
    fn the_merit_grows_with_the_distance_from_a_kkt_point_and_refuses_nan() {
        let mut nlp = Nlp::new(Rover::default()).unwrap();
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(1, 0));
        nlp.set_theta(&theta).unwrap();
        let (mut scratch, mut r) = (nlp.scratch(), vec![0.0; nlp.n_w()]);
        let mut w = vec![0.0; nlp.n_w()];
        nlp.cold_start(&mut w);
        let (lambda, nu) = (vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
        let cold = nlp.merit(&w, &lambda, &nu, &mut scratch, &mut r);
        // The cold start meets the initial state and the goal but not the dynamics.
        assert!(cold.primal > 0.0 && cold.value().is_finite());
        let mut far = w.clone();
        for x in far.iter_mut().step_by(7) {
            *x += 1.0;
        }
        assert!(nlp.merit(&far, &lambda, &nu, &mut scratch, &mut r).primal > cold.primal);
        // A multiplier of the wrong sign on a one-sided row is dual infeasibility.
        let mut bad = lambda.clone();
        let row = nlp.blocks().iter().find(|b| b.name == "obstacles").unwrap().row_offset;
        bad[row] = -5.0;
        assert!(nlp.merit(&w, &bad, &nu, &mut scratch, &mut r).dual >= 5.0 / 1.0 - 1e-12);
        far[3] = f64::NAN;
        assert_eq!(nlp.merit(&far, &lambda, &nu, &mut scratch, &mut r).value(), f64::INFINITY);
    }
}

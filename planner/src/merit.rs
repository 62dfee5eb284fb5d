//! The merit of a warm start: how far a primal-dual guess is from a KKT point of the
//! instance it is meant for, measured as IPOPT measures its own iterates, so that a
//! predictor can rank candidate warm starts before the solver sees any of them.

use toast_kkt::{KktSettings, KktSolver, Triplets};

use crate::{Nlp, Ocp, Scratch};

/// IPOPT's `s_max`: multipliers larger on average than this scale the dual and
/// complementarity errors down (IPOPT's default, 100).
const S_MAX: f64 = 100.0;

/// The three parts of IPOPT's optimality error `E_0` at a point (its eq. (5) with the
/// barrier parameter at zero), what the solve has to drive below its tolerance, and
/// the dual part that IPOPT's first step cannot remove.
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
    /// [`dual`](Self::dual) after the equality rows' multipliers are moved to their
    /// least-squares best for this `w`: the stationarity error that a change of those
    /// multipliers cannot remove. The residual is linear in the multipliers, so IPOPT's
    /// first Newton step removes the rest; a network's costates can be poor while its
    /// primal is good, and this part does not count that against it.
    pub dual_corrected: f64,
}

impl Merit {
    /// `max(primal, dual_corrected, complementarity)`: IPOPT's `E_0` with the dual part
    /// that its first step cannot remove; lower is closer to a KKT point. NaN anywhere
    /// makes it infinite, so a broken candidate is never chosen. (With `dual` instead,
    /// the costates an LSTM predicts poorly hid its better primal after a new goal:
    /// docs/history/closed-loop.md.)
    pub fn value(&self) -> f64 {
        let parts = [self.primal, self.dual_corrected, self.complementarity];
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

/// Working memory of [`Nlp::merit`], made once per NLP by [`Nlp::merit_work`].
pub struct MeritWork {
    residual: Vec<f64>,
    correction: Option<Correction>,
}

impl std::fmt::Debug for MeritWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MeritWork")
            .field("n_w", &self.residual.len())
            .field("multiplier_rows", &self.correction.as_ref().map(|c| c.n_e))
            .finish()
    }
}

/// The least-squares change of the equality rows' multipliers: `min_d |r + J_E^T d|_2`
/// is the augmented system `[I J_E^T; J_E 0] [y; -d] = [r; 0]`, quasi-definite, so
/// toast-kkt's LDL^T without pivoting factors it (its structure analyzed once per
/// process); `y` is the residual left. Its factorizations count in toast-kkt's
/// process-wide counters, which a solve reads as the difference around itself: a merit
/// computed on another thread during a solve would show in that solve's KKT figures
/// (the callers compute merits between solves or in processes without IPOPT).
struct Correction {
    solver: KktSolver,
    /// Position in the NLP's Jacobian entries of each equality-row entry, in the order
    /// of the augmented system's triplets after its `n_w + n_e` diagonal ones.
    entries: Vec<usize>,
    values: Vec<f64>,
    rhs: Vec<f64>,
    n_w: usize,
    n_e: usize,
}

impl Correction {
    fn new<P: Ocp>(nlp: &Nlp<P>) -> Option<Self> {
        let (n_w, (lower, upper)) = (nlp.n_w(), nlp.g_bounds());
        let mut compact = vec![usize::MAX; nlp.n_g()];
        let mut n_e = 0;
        for (i, c) in compact.iter_mut().enumerate() {
            if lower[i] == upper[i] {
                (*c, n_e) = (n_e, n_e + 1);
            }
        }
        let (rows, cols) = nlp.jacobian_structure();
        let entries: Vec<usize> = (0..rows.len()).filter(|&k| compact[rows[k]] != usize::MAX).collect();
        let index = |x: usize| i32::try_from(x).ok();
        let (mut t_rows, mut t_cols) = (Vec::new(), Vec::new());
        for k in 0..n_w + n_e {
            t_rows.push(index(k)?);
            t_cols.push(index(k)?);
        }
        for &k in &entries {
            t_rows.push(index(n_w + compact[rows[k]])?);
            t_cols.push(index(cols[k])?);
        }
        // A ranking needs a few digits, not IPOPT's accuracy: no refinement of the
        // regularized solve (1e-10 on the multiplier rows), accepted to 1e-6.
        let settings = KktSettings { refinement_steps: 0, singular_residual: 1e-6, ..KktSettings::default() };
        let mut solver = KktSolver::new(settings);
        solver.analyze(Triplets { dim: n_w + n_e, rows: &t_rows, cols: &t_cols, base: 0 }).ok()?;
        let mut values = vec![0.0; t_rows.len()];
        values[..n_w].fill(1.0);
        Some(Self { solver, entries, values, rhs: vec![0.0; n_w + n_e], n_w, n_e })
    }

    /// `|y|_inf` for the Jacobian values `jac` and the residual `r`; `None` where the
    /// system is singular (equality rows that are not independent at this `w`).
    fn residual_left(&mut self, jac: &[f64], r: &[f64]) -> Option<f64> {
        let first = self.n_w + self.n_e;
        for (v, &k) in self.values[first..].iter_mut().zip(&self.entries) {
            *v = jac[k];
        }
        self.solver.factor(&self.values, self.n_e).ok()?;
        self.rhs[..self.n_w].copy_from_slice(r);
        self.rhs[self.n_w..].fill(0.0);
        self.solver.solve(&mut self.rhs).ok()?;
        Some(self.rhs[..self.n_w].iter().fold(0.0_f64, |a, x| a.max(x.abs())))
    }
}

impl<P: Ocp> Nlp<P> {
    /// Working memory for [`merit`](Self::merit) on this NLP (analyzes the structure of
    /// its multiplier correction).
    pub fn merit_work(&self) -> MeritWork {
        MeritWork { residual: vec![0.0; self.n_w()], correction: Correction::new(self) }
    }

    /// The [`Merit`] of `(w, lambda, nu)` at the current `theta`. `work` comes from
    /// [`merit_work`](Self::merit_work) of an NLP of the same problem. No allocation.
    pub fn merit(&self, w: &[f64], lambda: &[f64], nu: &[f64], scratch: &mut Scratch, work: &mut MeritWork) -> Merit {
        let (n_w, n_g) = (self.n_w(), self.n_g());
        let residual = &mut work.residual[..];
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
        // Where the correction cannot be solved, the error stands as it is.
        let corrected = work.correction.as_mut().and_then(|c| c.residual_left(&scratch.jac, residual));
        m.dual_corrected = corrected.unwrap_or(stationarity).max(wrong) / s_d;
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
    use super::MeritWork;
    use crate::{Nlp, Ocp, Rover, Sampler, Scratch};

    /// The rover NLP at sample `seed` of the sampler, its working memory and cold start.
    fn rover_at(seed: u64) -> (Nlp<Rover>, Scratch, MeritWork, Vec<f64>) {
        let mut nlp = Nlp::new(Rover::default()).unwrap();
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(seed, 0));
        nlp.set_theta(&theta).unwrap();
        let mut w = vec![0.0; nlp.n_w()];
        nlp.cold_start(&mut w);
        let (scratch, work) = (nlp.scratch(), nlp.merit_work());
        (nlp, scratch, work, w)
    }

    #[test]
    fn the_merit_grows_with_the_distance_from_a_kkt_point_and_refuses_nan() {
        let (nlp, mut scratch, mut r, w) = rover_at(1);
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

    #[test]
    fn the_corrected_dual_ignores_the_equality_multipliers_but_not_the_others() {
        let (nlp, mut scratch, mut r, mut w) = rover_at(2);
        nlp.rollout_in_place(&mut w);
        let nu = vec![0.0; nlp.n_w()];
        let (lower, upper) = nlp.g_bounds();
        let base = vec![0.0; nlp.n_g()];
        let zero = nlp.merit(&w, &base, &nu, &mut scratch, &mut r);
        // Equality multipliers of any size: the stationarity error grows, its corrected
        // part stays (to a few digits: the solve is not refined).
        let mut costates = base.clone();
        let mut sampler = Sampler::for_sample(3, 0);
        for i in (0..nlp.n_g()).filter(|&i| lower[i] == upper[i]) {
            costates[i] = sampler.uniform(-25.0, 25.0);
        }
        let m = nlp.merit(&w, &costates, &nu, &mut scratch, &mut r);
        assert!(m.dual > 10.0 * zero.dual, "{} against {}", m.dual, zero.dual);
        assert!(
            (m.dual_corrected - zero.dual_corrected).abs() <= 1e-4 * zero.dual_corrected.max(1e-6),
            "{} against {}",
            m.dual_corrected,
            zero.dual_corrected
        );
        assert!(zero.dual_corrected <= zero.dual);
        // A multiplier on an inequality row is not corrected away.
        let mut bound = base.clone();
        let row = nlp.blocks().iter().find(|b| b.name == "obstacles").unwrap().row_offset;
        bound[row] = -5.0;
        assert!(nlp.merit(&w, &bound, &nu, &mut scratch, &mut r).dual_corrected >= 5.0 - 1e-12);
    }
}

//! Violation and KKT metrics of `SPEC.md` section 7.

use crate::nlp::BlockKind;
use crate::{Nlp, Ocp, Scratch};

/// A constraint counts as violated beyond this magnitude (SPEC section 7).
pub const VIOLATION_TOLERANCE: f64 = 1e-6;

/// Constraint satisfaction of a primal point, initial-state and dynamics rows excluded
/// (a rollout meets them by construction).
///
/// Each general row counts once (a two-sided row too), and so does each variable with at
/// least one finite bound. Magnitudes are in the units of the rows as written in the
/// SPEC (so the normalized speed and thrust rows of PDG are dimensionless).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Violations {
    /// Constraints checked.
    pub checked: usize,
    /// Constraints violated by more than [`VIOLATION_TOLERANCE`].
    pub violated: usize,
    /// Sum of all violation magnitudes (the AD of the paper's tables).
    pub total: f64,
    /// Largest violation magnitude.
    pub max: f64,
}

impl Violations {
    /// Share of constraints violated, in percent (the CV of the paper's tables).
    pub fn percent(&self) -> f64 {
        if self.checked == 0 { 0.0 } else { 100.0 * self.violated as f64 / self.checked as f64 }
    }

    fn add(&mut self, value: f64, lower: f64, upper: f64) {
        self.checked += 1;
        let v = (lower - value).max(value - upper).max(0.0);
        let v = if v.is_nan() { f64::INFINITY } else { v };
        if v > VIOLATION_TOLERANCE {
            self.violated += 1;
        }
        self.total += v;
        self.max = self.max.max(v);
    }
}

/// Multipliers of one-sided inequalities with the wrong sign (IPOPT convention:
/// `lambda >= 0` on an upper bound, `<= 0` on a lower bound). Equalities and two-sided
/// rows and bounds may take either sign and are not counted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DualSignReport {
    /// One-sided inequality multipliers checked.
    pub checked: usize,
    /// Of those, with the wrong sign.
    pub wrong: usize,
}

impl DualSignReport {
    /// Share with the wrong sign, in percent.
    pub fn percent(&self) -> f64 {
        if self.checked == 0 { 0.0 } else { 100.0 * self.wrong as f64 / self.checked as f64 }
    }

    fn add(&mut self, multiplier: f64, lower: f64, upper: f64) {
        match (lower.is_finite(), upper.is_finite()) {
            (true, false) => {
                self.checked += 1;
                // NaN counts as wrong.
                self.wrong += usize::from(multiplier > 0.0 || multiplier.is_nan());
            }
            (false, true) => {
                self.checked += 1;
                self.wrong += usize::from(multiplier < 0.0 || multiplier.is_nan());
            }
            _ => {}
        }
    }
}

/// How far a primal-dual point is from satisfying the KKT conditions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KktReport {
    /// `max_j |grad f + J^T lambda + nu|_j`, divided by the largest magnitude of the
    /// three terms (at least 1).
    pub stationarity: f64,
    /// Largest violation of any row (dynamics included) or bound.
    pub primal: f64,
    /// `|L(w, lambda, nu) - f(w)|`, zero by complementarity, divided by
    /// `max(1, |f|) + K + sum_k |m_k| max(1, |b_k|)` over the `K` terms of `L` with a
    /// finite bound `b_k` and multiplier `m_k`. At an IPOPT optimum each term
    /// `m_k (value_k - b_k)` is at most about `tol` (an inactive pair sits at the final
    /// barrier parameter) plus `|m_k|` times IPOPT's bound relaxation
    /// `bound_relax_factor * max(1, |b_k|)` (an active pair may end anywhere in that
    /// margin): this ratio is then about 1e-8 at most.
    pub lagrangian_gap: f64,
}

/// The largest [`KktReport::lagrangian_gap`] of an IPOPT optimum at `tol` 1e-8 with the
/// default `bound_relax_factor` 1e-8.
pub const LAGRANGIAN_GAP_TOLERANCE: f64 = 2e-8;

impl<P: Ocp> Nlp<P> {
    /// Constraint satisfaction of `w` (SPEC section 7).
    pub fn violations(&self, w: &[f64], scratch: &mut Scratch) -> Violations {
        self.constraints(w, &mut scratch.g);
        let (g_lower, g_upper) = self.g_bounds();
        let mut v = Violations::default();
        for block in self.blocks() {
            if matches!(block.kind, BlockKind::InitialState | BlockKind::Dynamics) {
                continue;
            }
            for i in block.row_range() {
                v.add(scratch.g[i], g_lower[i], g_upper[i]);
            }
        }
        let (w_lower, w_upper) = self.w_bounds();
        for j in 0..self.n_w() {
            if w_lower[j].is_finite() || w_upper[j].is_finite() {
                v.add(w[j], w_lower[j], w_upper[j]);
            }
        }
        v
    }

    /// The constraint violation of `w`, whose rows are `g` (`g(w)`, the
    /// [`constraints`](Nlp::constraints) of `w` at this NLP's `theta`): the largest amount
    /// by which any row leaves its bounds, `max_i max(g_L,i - g_i, g_i - g_U,i, 0)`, or any
    /// variable its bounds, `max_j max(w_L,j - w_j, w_j - w_U,j, 0)`, in the units of the
    /// rows and variables as the problem writes them (unscaled; initial-state and dynamics
    /// rows included; an infinite bound is never left). Zero for a feasible point; a row or
    /// variable that is NaN makes it infinite. What a solve stopped by its budget compares
    /// with the problem's [`iterate_tolerance`](crate::Mission::iterate_tolerance). No
    /// allocation.
    ///
    /// # Panics
    /// If `w` or `g` is not of the NLP's length.
    pub fn constraint_violation(&self, w: &[f64], g: &[f64]) -> f64 {
        assert!(w.len() == self.n_w() && g.len() == self.n_g(), "w or g is not of this NLP's length");
        let excess = |x: f64, l: f64, u: f64| {
            let v = (l - x).max(x - u);
            // `max` drops a NaN operand, and an infinite value minus an infinite bound
            // is NaN: a row or variable not finite is caught here.
            if x.is_finite() { v.max(0.0) } else { f64::INFINITY }
        };
        let (g_lower, g_upper) = self.g_bounds();
        let (w_lower, w_upper) = self.w_bounds();
        let rows = g.iter().zip(g_lower.iter().zip(g_upper)).map(|(&x, (&l, &u))| excess(x, l, u));
        let vars = w.iter().zip(w_lower.iter().zip(w_upper)).map(|(&x, (&l, &u))| excess(x, l, u));
        rows.chain(vars).fold(0.0, f64::max)
    }

    /// The violation of [`constraint_violation`](Self::constraint_violation) within which
    /// a solve stopped by its budget answers with its iterate: the problem's
    /// [`Mission::iterate_tolerance`](crate::Mission::iterate_tolerance), or for a
    /// problem without a mission its default, [`ITERATE_TOLERANCE`](crate::ITERATE_TOLERANCE).
    pub fn iterate_tolerance(&self) -> f64 {
        self.problem().mission().map_or(crate::ITERATE_TOLERANCE, |m| m.iterate_tolerance())
    }

    /// Multipliers of one-sided inequalities (rows and bounds) with the wrong sign.
    pub fn dual_signs(&self, lambda: &[f64], nu: &[f64]) -> DualSignReport {
        let mut report = DualSignReport::default();
        let (g_lower, g_upper) = self.g_bounds();
        for i in 0..self.n_g() {
            report.add(lambda[i], g_lower[i], g_upper[i]);
        }
        let (w_lower, w_upper) = self.w_bounds();
        for j in 0..self.n_w() {
            report.add(nu[j], w_lower[j], w_upper[j]);
        }
        report
    }

    /// Stationarity, primal feasibility and the Lagrangian identity at `(w, lambda, nu)`.
    pub fn kkt(&self, w: &[f64], lambda: &[f64], nu: &[f64], scratch: &mut Scratch) -> KktReport {
        let n_w = self.n_w();
        let mut residual = vec![0.0; n_w];
        self.lagrangian_gradient(w, lambda, nu, scratch, &mut residual);
        // Size of the terms: |grad f|, |J^T lambda| and |nu|.
        self.objective_gradient(w, &mut scratch.grad);
        let mut jt_lambda = vec![0.0; n_w];
        let (rows, cols) = self.jacobian_structure();
        for ((&r, &c), &v) in rows.iter().zip(cols).zip(&scratch.jac) {
            jt_lambda[c] += v * lambda[r];
        }
        let scale = scratch.grad.iter().chain(&jt_lambda).chain(nu).fold(1.0_f64, |m, x| m.max(x.abs()));
        let stationarity = residual.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / scale;

        self.constraints(w, &mut scratch.g);
        let primal = self.constraint_violation(w, &scratch.g);
        let (g_lower, g_upper) = self.g_bounds();
        let (w_lower, w_upper) = self.w_bounds();

        let f = self.objective(w);
        let l = self.lagrangian(w, lambda, nu, scratch);
        // One plus the multiplier's weight for each term of L with a finite bound.
        let weight = |m: f64, lower: f64, upper: f64| {
            let b = if m >= 0.0 { upper } else { lower };
            if b.is_finite() { 1.0 + m.abs() * b.abs().max(1.0) } else { 0.0 }
        };
        let scale = f.abs().max(1.0)
            + (0..self.n_g()).map(|i| weight(lambda[i], g_lower[i], g_upper[i])).sum::<f64>()
            + (0..n_w).map(|j| weight(nu[j], w_lower[j], w_upper[j])).sum::<f64>();
        KktReport { stationarity, primal, lagrangian_gap: (l - f).abs() / scale }
    }
}

#[cfg(test)]
mod tests {
    use crate::{Nlp, Ocp, Rover, Sampler};

    #[test]
    fn the_constraint_violation_is_the_largest_excess_of_any_row_or_variable_bound() {
        let mut nlp = Nlp::new(Rover::default()).unwrap();
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(3, 0));
        nlp.set_theta(&theta).unwrap();
        // A point inside every bound, with rows inside theirs: no violation.
        let ((wl, wu), (gl, gu)) = (nlp.w_bounds(), nlp.g_bounds());
        let inside = |l: f64, u: f64| match (l.is_finite(), u.is_finite()) {
            (true, true) => 0.5 * (l + u),
            (true, false) => l + 1.0,
            (false, true) => u - 1.0,
            (false, false) => 0.25,
        };
        let mut w: Vec<f64> = wl.iter().zip(wu).map(|(&l, &u)| inside(l, u)).collect();
        let mut g: Vec<f64> = gl.iter().zip(gu).map(|(&l, &u)| inside(l, u)).collect();
        assert_eq!(nlp.constraint_violation(&w, &g), 0.0);
        // The largest excess counts, of a row or of a variable, on either side.
        let row = gl.iter().position(|l| l.is_finite()).unwrap();
        g[row] = gl[row] - 0.25;
        let var = wu.iter().position(|u| u.is_finite()).unwrap();
        w[var] = wu[var] + 0.75;
        assert_eq!(nlp.constraint_violation(&w, &g), 0.75);
        g[row] = gl[row] - 2.0;
        assert_eq!(nlp.constraint_violation(&w, &g), 2.0);
        // A free row is never violated; a row or variable not finite is infinitely so.
        if let Some(free) = (0..g.len()).find(|&i| gl[i] == f64::NEG_INFINITY && gu[i] == f64::INFINITY) {
            g[free] = 1e300;
            assert_eq!(nlp.constraint_violation(&w, &g), 2.0);
        }
        for bad in [f64::NAN, f64::INFINITY] {
            let mut g2 = g.clone();
            g2[row + 1] = bad;
            assert_eq!(nlp.constraint_violation(&w, &g2), f64::INFINITY);
            let mut w2 = w.clone();
            w2[0] = bad;
            assert_eq!(nlp.constraint_violation(&w2, &g), f64::INFINITY);
        }
        // The cold start's rows, evaluated: the same number as the KKT report's primal part.
        let mut cold = vec![0.0; nlp.n_w()];
        nlp.cold_start(&mut cold);
        let mut rows = vec![0.0; nlp.n_g()];
        nlp.constraints(&cold, &mut rows);
        let v = nlp.constraint_violation(&cold, &rows);
        let mut scratch = nlp.scratch();
        let zeros = (vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
        assert!(v > 0.0 && v == nlp.kkt(&cold, &zeros.0, &zeros.1, &mut scratch).primal, "{v}");
        assert_eq!(nlp.iterate_tolerance(), crate::ITERATE_TOLERANCE);
    }
}

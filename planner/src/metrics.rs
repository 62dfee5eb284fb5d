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
        let (g_lower, g_upper) = self.g_bounds();
        let (w_lower, w_upper) = self.w_bounds();
        let excess = |x: f64, l: f64, u: f64| (l - x).max(x - u).max(0.0);
        let primal = (0..self.n_g())
            .map(|i| excess(scratch.g[i], g_lower[i], g_upper[i]))
            .chain((0..n_w).map(|j| excess(w[j], w_lower[j], w_upper[j])))
            .fold(0.0_f64, f64::max);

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

//! The elastic problem: the rows of the blocks a problem lets the closed loop soften
//! ([`Mission::soft_blocks`]) each get a slack variable with an exact L1 penalty, so a
//! real-time solve of an instance without a feasible plan ends at the plan of least
//! weighted violation instead of in IPOPT's restoration phase proving infeasibility.
//!
//! A row `g_i(w) <= u_i` becomes `g_i(w) - s <= u_i`, a row `g_i(w) >= l_i` becomes
//! `g_i(w) + s >= l_i` (an equality or a two-sided row gets both), `s >= 0`, and the
//! objective gains `weight * s`. IPOPT sees the slack as `y = s / c` with
//! `c = min(1, GRADIENT_SCALE / weight)`: the objective's gradient then stays within
//! IPOPT's `nlp_scaling_max_gradient` (100), so a large weight does not scale the whole
//! objective down, and a feasible instance is scaled as the hard problem is.
//! With no soft block there is no slack, and every function here is the identity.

use std::ops::Range;
use toast_planner::{Nlp, Ocp, SoftBlock};

/// IPOPT's default `nlp_scaling_max_gradient`: the slack variables' cost gradient is kept
/// at or below it.
const GRADIENT_SCALE: f64 = 100.0;

/// Why a problem's soft blocks cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ElasticError {
    /// A soft block names no block of the problem.
    #[error("{problem}: soft block `{block}` is not one of its constraint blocks ({known})")]
    UnknownBlock {
        /// Problem name.
        problem: &'static str,
        /// The name given.
        block: &'static str,
        /// The problem's blocks.
        known: String,
    },
    /// A weight is not finite and positive.
    #[error("{problem}: soft block `{block}` has weight {weight}; it must be finite and > 0")]
    BadWeight {
        /// Problem name.
        problem: &'static str,
        /// The block.
        block: &'static str,
        /// The weight given.
        weight: f64,
    },
}

/// The slack variables of an elastic problem, after the NLP's `n_w` variables.
#[derive(Debug, Clone, Default)]
pub(crate) struct Slacks {
    /// The NLP's variables: slack `k` is IPOPT's variable `n_w + k`.
    n_w: usize,
    /// The row of `g` each slack enters.
    row: Vec<usize>,
    /// Its coefficient in that row: `-c` for an upper bound, `+c` for a lower one.
    coefficient: Vec<f64>,
    /// Its objective gradient, `weight * c`.
    cost: Vec<f64>,
    /// The rows of the soft blocks.
    soft_rows: Vec<Range<usize>>,
}

impl Slacks {
    /// The slacks of `nlp`'s problem's soft blocks where `elastic`; none otherwise.
    pub fn new<P: Ocp>(nlp: &Nlp<P>, elastic: bool) -> Result<Self, ElasticError> {
        let mut slacks = Self { n_w: nlp.n_w(), ..Self::default() };
        let soft = match nlp.problem().mission() {
            Some(m) if elastic => m.soft_blocks(),
            _ => return Ok(slacks),
        };
        let problem = nlp.problem().name();
        let (lower, upper) = nlp.g_bounds();
        for SoftBlock { block, weight } in soft {
            let Some(info) = nlp.blocks().iter().find(|b| b.name == block) else {
                let known = nlp.blocks().iter().map(|b| b.name).collect::<Vec<_>>().join(", ");
                return Err(ElasticError::UnknownBlock { problem, block, known });
            };
            if !(weight.is_finite() && weight > 0.0) {
                return Err(ElasticError::BadWeight { problem, block, weight });
            }
            let c = (GRADIENT_SCALE / weight).min(1.0);
            for i in info.row_range() {
                // IPOPT's `nlp_upper_bound_inf`, `nlp_lower_bound_inf`.
                for (finite, sign) in [(upper[i] < 1e19, -1.0), (lower[i] > -1e19, 1.0)] {
                    if finite {
                        slacks.row.push(i);
                        slacks.coefficient.push(sign * c);
                        slacks.cost.push(weight * c);
                    }
                }
            }
            slacks.soft_rows.push(info.row_range());
        }
        Ok(slacks)
    }

    /// Number of slack variables.
    pub fn len(&self) -> usize {
        self.row.len()
    }

    /// IPOPT's variables: the NLP's and the slacks.
    pub fn n_x(&self) -> usize {
        self.n_w + self.len()
    }

    /// The penalty of the slacks of `x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        self.cost.iter().zip(&x[self.n_w..]).map(|(c, y)| c * y).sum()
    }

    /// The slacks' part of the objective gradient, into `grad[n_w..]`.
    pub fn gradient(&self, grad: &mut [f64]) {
        grad[self.n_w..].copy_from_slice(&self.cost);
    }

    /// Adds the slacks of `x` to the rows `g` (the NLP's rows at `x[..n_w]`).
    pub fn add_to_rows(&self, x: &[f64], g: &mut [f64]) {
        for ((&i, &a), &y) in self.row.iter().zip(&self.coefficient).zip(&x[self.n_w..]) {
            g[i] += a * y;
        }
    }

    /// Takes the slacks of `x` out of the rows `g` again: the NLP's rows at `x[..n_w]`.
    pub fn remove_from_rows(&self, x: &[f64], g: &mut [f64]) {
        for ((&i, &a), &y) in self.row.iter().zip(&self.coefficient).zip(&x[self.n_w..]) {
            g[i] -= a * y;
        }
    }

    /// The slacks' Jacobian entries, after the NLP's: row and column.
    pub fn jacobian_structure(&self, rows: &mut [i32], cols: &mut [i32]) {
        for (k, (&i, (r, c))) in self.row.iter().zip(rows.iter_mut().zip(cols.iter_mut())).enumerate() {
            // Sizes were checked to fit an i32 when IPOPT asked for them.
            (*r, *c) = (i as i32, (self.n_w + k) as i32);
        }
    }

    /// The slacks' Jacobian values (constant), after the NLP's.
    pub fn jacobian_values(&self, values: &mut [f64]) {
        values.copy_from_slice(&self.coefficient);
    }

    /// The slacks' bounds, `[0, inf)`, into `x_l[n_w..]`, `x_u[n_w..]`.
    pub fn bounds(&self, x_l: &mut [f64], x_u: &mut [f64]) {
        x_l[self.n_w..].fill(0.0);
        x_u[self.n_w..].fill(f64::INFINITY);
    }

    /// A start for the slacks of `x` from its primal part, whose NLP rows are `g`: each
    /// slack just large enough for its row (zero where the row holds), and its bound
    /// multiplier in `z_l` from the row's multiplier in `lambda` as stationarity in the
    /// slack asks (`weight + sign * lambda_i`, at least zero).
    pub fn start<P: Ocp>(&self, nlp: &Nlp<P>, g: &[f64], lambda: &[f64], x: &mut [f64], z_l: &mut [f64]) {
        let (lower, upper) = nlp.g_bounds();
        let slacks = x[self.n_w..].iter_mut().zip(&mut z_l[self.n_w..]);
        for (k, (y, z)) in slacks.enumerate() {
            let (i, a) = (self.row[k], self.coefficient[k]);
            let need = if a < 0.0 { g[i] - upper[i] } else { lower[i] - g[i] };
            *y = if need.is_finite() { need.max(0.0) / a.abs() } else { 0.0 };
            let m = if lambda[i].is_finite() { lambda[i] } else { 0.0 };
            *z = (self.cost[k] + a * m).max(0.0);
        }
    }

    /// The largest excess over their bounds of the soft blocks' rows in `g` (the NLP's
    /// rows): how far a plan violates what it was allowed to. Zero without soft blocks.
    pub fn softened<P: Ocp>(&self, nlp: &Nlp<P>, g: &[f64]) -> f64 {
        let (lower, upper) = nlp.g_bounds();
        let excess = |i: usize| {
            let v = (lower[i] - g[i]).max(g[i] - upper[i]);
            if g[i].is_finite() { v.max(0.0) } else { f64::INFINITY }
        };
        self.soft_rows.iter().flat_map(|r| r.clone()).map(excess).fold(0.0, f64::max)
    }
}

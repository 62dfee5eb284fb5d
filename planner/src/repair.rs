//! Warm-start repair: a few Gauss-Newton corrections of predicted controls so that their
//! rollout meets the problem's own constraints (terminal conditions, obstacle
//! clearances) that it misses.
//!
//! A learned control sequence is nearly right, but its rollout drifts: the rover ends
//! 0.1-0.4 m from its goal, a few nodes graze an obstacle. An interior-point method
//! started at a tiny barrier parameter from such a point spends many iterations
//! restoring feasibility. Shooting correction (the differential correction of
//! trajectory design) removes most of it before IPOPT starts: linearize the violated
//! rows and state bounds through the rollout, take the least-norm control change that
//! zeroes them, keep it if the violation dropped. Dynamics stay exact (every iterate is
//! a rollout). The state bounds (speed, mass, altitude) are corrected too: a repair of
//! the rows alone pushes the rollout through them. Measured on powered descent (100 test
//! instances, 3 steps): warm iterations 19.0 -> 15.7, rows alone or with the bounds
//! alike (the bounds lower the remaining violation, not the iterations); on the rover it
//! gains nothing. Also here, the dual floor ([`Nlp::floor_active_duals`]), which helps
//! the rover.

use crate::nlp::Scratch;
use crate::{BlockKind, Nlp, Ocp};

/// The most Gauss-Newton repair steps a predictor takes (a file or flag asking for more
/// is refused: each step is a sparse solve on the critical path).
pub const MAX_REPAIR_STEPS: usize = 50;

/// Most rows corrected at once (the most violated first).
pub const MAX_REPAIR_ROWS: usize = 24;

/// Least multiplier magnitude of an inequality row or state bound that a predicted
/// point meets or nearly meets (within [`ACTIVE_TOL`]). A network predicts exact zeros
/// for constraints inactive at its optimum, but its rollout may still touch them; IPOPT
/// then starts that slack `warm_start_bound_push` (1e-9) from its bound with a 1e-9
/// multiplier, and the first Newton step of the barrier problem (`mu` = 1e-6) moves it
/// by `mu / z`, about 1e3: the fraction-to-boundary rule cuts the step to nothing and
/// the first iterations are lost (seen in IPOPT's log as `||d||` of 1e3 with step 1e-5).
pub const DUAL_FLOOR: f64 = 1e-2;

/// Distance to a bound, in the row's units, under which [`DUAL_FLOOR`] applies.
pub const ACTIVE_TOL: f64 = 1e-3;

/// Buffers of [`Nlp::repair`], allocated once.
#[derive(Debug, Clone)]
pub struct RepairWork {
    /// Jacobian entries of each row: `entries[row_start[r]..row_start[r + 1]]`.
    row_start: Vec<usize>,
    entries: Vec<usize>,
    jac: Vec<f64>,
    grad_w: Vec<f64>,
    /// Row `k` of the linearization `d g_rows / d controls`.
    j: Vec<f64>,
    gram: Vec<f64>,
    y: Vec<f64>,
    /// Violated rows and bounds, `(item, residual)` (see `violated_rows`).
    rows: Vec<(usize, f64)>,
    trial_u: Vec<f64>,
    trial_w: Vec<f64>,
}

impl RepairWork {
    /// Buffers for `nlp`.
    pub fn new<P: Ocp>(nlp: &Nlp<P>) -> Self {
        let (rows, _) = nlp.jacobian_structure();
        let mut row_start = vec![0; nlp.n_g() + 1];
        for &r in rows {
            row_start[r + 1] += 1;
        }
        for r in 0..nlp.n_g() {
            row_start[r + 1] += row_start[r];
        }
        let mut fill = row_start.clone();
        let mut entries = vec![0; rows.len()];
        for (k, &r) in rows.iter().enumerate() {
            entries[fill[r]] = k;
            fill[r] += 1;
        }
        let n_u = nlp.layout().intervals() * nlp.layout().nu;
        Self {
            row_start,
            entries,
            jac: vec![0.0; rows.len()],
            grad_w: vec![0.0; nlp.n_w()],
            j: vec![0.0; MAX_REPAIR_ROWS * n_u],
            gram: vec![0.0; MAX_REPAIR_ROWS * MAX_REPAIR_ROWS],
            y: vec![0.0; MAX_REPAIR_ROWS],
            rows: Vec::with_capacity(nlp.n_g()),
            trial_u: vec![0.0; n_u],
            trial_w: vec![0.0; nlp.n_w()],
        }
    }
}

/// In-place Cholesky solve of the `n x n` SPD system `a y = b` (row-major `a`).
/// Returns false if `a` is not positive definite.
fn cholesky_solve(a: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let s = b[i] - (0..i).map(|k| a[i * n + k] * b[k]).sum::<f64>();
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let s = b[i] - (i + 1..n).map(|k| a[k * n + i] * b[k]).sum::<f64>();
        b[i] = s / a[i * n + i];
    }
    true
}

impl<P: Ocp> Nlp<P> {
    /// Calls `f(item, value, lo, hi)` for what the repair and the dual floor act on: the
    /// problem's own rows (`item` = row `i < n_g`, value `g[i]`; not the initial-state
    /// and dynamics rows, which a rollout meets) and the state bounds of nodes 1..N-1
    /// (`item` = `n_g + j`, value `w[j]`; node 0 is `z_init`, controls are clipped).
    fn for_each_own_item(&self, g: &[f64], w: &[f64], mut f: impl FnMut(usize, f64, f64, f64)) {
        let (lo, hi) = self.g_bounds();
        for block in self.blocks() {
            if matches!(block.kind, BlockKind::InitialState | BlockKind::Dynamics) {
                continue;
            }
            for i in block.row_range() {
                f(i, g[i], lo[i], hi[i]);
            }
        }
        let (w_lo, w_hi) = self.w_bounds();
        let layout = self.layout();
        for t in 1..layout.nodes {
            for j in layout.states(t) {
                f(self.n_g() + j, w[j], w_lo[j], w_hi[j]);
            }
        }
    }

    /// Signed violations at `w` of the problem's own rows and state bounds
    /// (`for_each_own_item`), into `rows` as `(item, residual)`, the residual the
    /// distance past the violated bound. Returns the sum of squares.
    fn violated_rows(&self, w: &[f64], scratch: &mut Scratch, rows: &mut Vec<(usize, f64)>) -> f64 {
        let past = |v: f64, lo: f64, hi: f64| {
            if v > hi {
                v - hi
            } else if v < lo {
                v - lo
            } else {
                0.0
            }
        };
        self.constraints(w, &mut scratch.g);
        rows.clear();
        self.for_each_own_item(&scratch.g, w, |item, v, lo, hi| {
            let r = past(v, lo, hi);
            if r != 0.0 {
                rows.push((item, r));
            }
        });
        rows.iter().map(|(_, r)| r * r).sum()
    }

    /// Corrects `controls` by at most `iterations` Gauss-Newton steps so that their
    /// rollout `w` violates the problem's own constraint rows and state bounds less
    /// (module docs). On entry `w` is the rollout of `controls`; on exit both hold the
    /// repaired point.
    /// Returns the sum of squared row violations after the repair. No allocation.
    pub fn repair(
        &self,
        controls: &mut [f64],
        w: &mut [f64],
        iterations: usize,
        scratch: &mut Scratch,
        work: &mut RepairWork,
    ) -> f64 {
        let n_u = controls.len();
        let layout = self.layout();
        let (_, cols) = self.jacobian_structure();
        let n_g = self.n_g();
        let mut rows = std::mem::take(&mut work.rows);
        let mut merit = self.violated_rows(w, scratch, &mut rows);
        for _ in 0..iterations {
            if rows.is_empty() {
                break;
            }
            // The most violated rows first, at most MAX_REPAIR_ROWS.
            rows.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
            let m = rows.len().min(MAX_REPAIR_ROWS);
            self.jacobian_values(w, &mut work.jac);
            for (k, &(row, _)) in rows[..m].iter().enumerate() {
                work.grad_w.fill(0.0);
                if row < n_g {
                    for &e in &work.entries[work.row_start[row]..work.row_start[row + 1]] {
                        work.grad_w[cols[e]] += work.jac[e];
                    }
                } else {
                    work.grad_w[row - n_g] = 1.0;
                }
                self.rollout_vjp(w, controls, &work.grad_w, &mut work.j[k * n_u..(k + 1) * n_u]);
            }
            // Least-norm step: du = -J^T (J J^T + eps I)^-1 r.
            for a in 0..m {
                for b in 0..=a {
                    let dot: f64 = work.j[a * n_u..(a + 1) * n_u]
                        .iter()
                        .zip(&work.j[b * n_u..(b + 1) * n_u])
                        .map(|(x, y)| x * y)
                        .sum();
                    work.gram[a * m + b] = dot;
                    work.gram[b * m + a] = dot;
                }
            }
            let trace = (0..m).map(|a| work.gram[a * m + a]).sum::<f64>() / m as f64;
            for (a, &(_, residual)) in rows[..m].iter().enumerate() {
                work.gram[a * m + a] += 1e-8 * trace.max(1e-12);
                work.y[a] = residual;
            }
            if !cholesky_solve(&mut work.gram[..m * m], m, &mut work.y[..m]) {
                break;
            }
            // Backtrack until the violation drops; stop if it never does.
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..4 {
                for (i, u) in work.trial_u.iter_mut().enumerate() {
                    let du: f64 = (0..m).map(|a| work.j[a * n_u + i] * work.y[a]).sum();
                    *u = controls[i] - step * du;
                }
                self.rollout(&work.trial_u, &mut work.trial_w);
                // Keep the controls clipped, as the rollout used them.
                for t in 0..layout.intervals() {
                    for (k, j) in layout.controls(t).enumerate() {
                        work.trial_u[t * layout.nu + k] = work.trial_w[j];
                    }
                }
                let trial = self.violated_rows(&work.trial_w, scratch, &mut rows);
                if trial < merit {
                    merit = trial;
                    controls.copy_from_slice(&work.trial_u);
                    w.copy_from_slice(&work.trial_w);
                    accepted = true;
                    break;
                }
                step *= 0.5;
            }
            if !accepted {
                self.violated_rows(w, scratch, &mut rows);
                break;
            }
        }
        work.rows = rows;
        merit
    }

    /// Gives every inequality row and state bound that `w` meets within [`ACTIVE_TOL`]
    /// (or violates) a multiplier of at least [`DUAL_FLOOR`] on the side it touches
    /// (`lambda >= floor` at an upper bound, `<= -floor` at a lower; `nu` likewise), so
    /// that no slack starts near zero with a near-zero multiplier. Returns how many
    /// multipliers it raised.
    pub fn floor_active_duals(&self, w: &[f64], lambda: &mut [f64], nu: &mut [f64], scratch: &mut Scratch) -> usize {
        let mut raised = 0;
        let mut floor = |v: f64, lo: f64, hi: f64, m: &mut f64| {
            if lo >= hi {
                return;
            }
            if hi - v < ACTIVE_TOL && hi - v <= v - lo && *m < DUAL_FLOOR {
                *m = DUAL_FLOOR;
                raised += 1;
            } else if v - lo < ACTIVE_TOL && v - lo < hi - v && *m > -DUAL_FLOOR {
                *m = -DUAL_FLOOR;
                raised += 1;
            }
        };
        self.constraints(w, &mut scratch.g);
        let n_g = self.n_g();
        self.for_each_own_item(&scratch.g, w, |item, v, lo, hi| {
            let m = if item < n_g { &mut lambda[item] } else { &mut nu[item - n_g] };
            floor(v, lo, hi, m);
        });
        raised
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Rover, Sampler};

    #[test]
    fn cholesky_solves_a_small_system() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, 2, &mut b));
        // [4 2; 2 3] y = [2 1] -> y = [0.5, 0]
        assert!((b[0] - 0.5).abs() < 1e-12 && b[1].abs() < 1e-12);
    }

    #[test]
    fn repair_brings_a_drifting_rollout_to_the_goal() {
        let mut nlp = Nlp::new(Rover::default()).unwrap();
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(11, 0));
        nlp.set_theta(&theta).unwrap();
        let layout = nlp.layout();
        // Zero controls: the rover rolls straight on at its initial speed, far off the goal.
        let mut controls = vec![0.0; layout.intervals() * layout.nu];
        let mut w = vec![0.0; nlp.n_w()];
        nlp.rollout(&controls, &mut w);
        let mut scratch = nlp.scratch();
        let mut work = RepairWork::new(&nlp);
        let mut rows = Vec::new();
        let before = nlp.violated_rows(&w, &mut scratch, &mut rows);
        let after = nlp.repair(&mut controls, &mut w, 8, &mut scratch, &mut work);
        assert!(after < 1e-3 * before, "violation {before} -> {after}");
        // Still an exact rollout of the repaired controls.
        let mut check = vec![0.0; nlp.n_w()];
        nlp.rollout(&controls, &mut check);
        assert_eq!(check, w);
    }

    /// Worst excess of the rollout's speed over its bounds.
    fn speed_excess(nlp: &Nlp<Rover>, w: &[f64]) -> f64 {
        let (lo, hi) = nlp.w_bounds();
        let layout = nlp.layout();
        (1..layout.nodes)
            .map(|t| layout.state(t) + 4)
            .map(|j| (w[j] - hi[j]).max(lo[j] - w[j]).max(0.0))
            .fold(0.0, f64::max)
    }

    #[test]
    fn repair_pulls_the_states_back_inside_their_bounds() {
        let mut nlp = Nlp::new(Rover::default()).unwrap();
        let theta = nlp.problem().sample_theta(&mut Sampler::for_sample(12, 0));
        nlp.set_theta(&theta).unwrap();
        let layout = nlp.layout();
        // Full throttle: the speed runs far past its 0.2778 m/s bound.
        let mut controls = vec![0.0; layout.intervals() * layout.nu];
        for t in 0..layout.intervals() {
            controls[t * layout.nu + 1] = 0.3;
        }
        let mut w = vec![0.0; nlp.n_w()];
        nlp.rollout(&controls, &mut w);
        let before = speed_excess(&nlp, &w);
        assert!(before > 1.0, "the test needs a violated speed bound, got {before}");
        let mut scratch = nlp.scratch();
        let mut work = RepairWork::new(&nlp);
        nlp.repair(&mut controls, &mut w, 8, &mut scratch, &mut work);
        let after = speed_excess(&nlp, &w);
        assert!(after < 1e-2 * before, "speed excess {before} -> {after}");
    }

    #[test]
    fn the_dual_floor_raises_exactly_the_touched_rows() {
        let mut nlp = Nlp::new(Rover::default()).unwrap();
        let mut theta = nlp.problem().sample_theta(&mut Sampler::for_sample(13, 0));
        // The first obstacle sits on node 10 of the zero-control rollout.
        let layout = nlp.layout();
        nlp.set_theta(&theta).unwrap();
        let mut w = vec![0.0; nlp.n_w()];
        nlp.rollout(&vec![0.0; layout.intervals() * layout.nu], &mut w);
        let node = layout.state(10);
        theta[9] = w[node];
        theta[10] = w[node + 1];
        nlp.set_theta(&theta).unwrap();
        let mut scratch = nlp.scratch();
        let (mut lambda, mut nu) = (vec![0.0; nlp.n_g()], vec![0.0; nlp.n_w()]);
        let raised = nlp.floor_active_duals(&w, &mut lambda, &mut nu, &mut scratch);
        nlp.constraints(&w, &mut scratch.g);
        let (_, hi) = nlp.g_bounds();
        let obstacles = nlp.blocks().iter().find(|b| b.name == "obstacles").unwrap().row_range();
        let mut touched = 0;
        for i in obstacles {
            if scratch.g[i] > hi[i] - ACTIVE_TOL {
                touched += 1;
                assert_eq!(lambda[i], DUAL_FLOOR, "row {i} at g = {}", scratch.g[i]);
            } else {
                assert_eq!(lambda[i], 0.0, "row {i} is not touched");
            }
        }
        assert!(touched > 0, "the obstacle must touch the rollout");
        assert!(raised >= touched);
        // A multiplier already above the floor is kept.
        let row = (0..nlp.n_g()).find(|&i| lambda[i] == DUAL_FLOOR).unwrap();
        lambda[row] = 3.0;
        nlp.floor_active_duals(&w, &mut lambda, &mut nu, &mut scratch);
        assert_eq!(lambda[row], 3.0);
    }
}

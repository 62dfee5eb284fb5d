//! Relabeling a dataset with a model's warm starts.
//!
//! The rover's cold starts (a straight line with zero multipliers) often end in a poor
//! local optimum: on its test split, warm starts from a trained network converge to an
//! optimum of lower cost than the cold solve's in well over half of the instances.
//! Labels that jump between local optima for neighbouring `theta` are noise no network
//! can fit, and a network fit to their average predicts a point far from any of them.
//! Relabeling re-solves every solved record from the model's warm start and keeps the
//! lower-cost of the two optima, so the next model learns one consistent family of
//! optima, nearer to where its warm starts converge.
//!
//! Each record is relabeled on its own, so a pass can be split over the chunks of a
//! dataset and over its shards (`toast-lab relabel --shard i/n`): the labels are those
//! of one pass over the whole dataset.

use std::path::Path;
use toast_planner::Ocp;
use toast_planner::dataset::{DatasetMeta, Records};
use toast_predictor::infer::Predictor;
use toast_solver::{SolveStatus, Solver, SolverOptions, WarmStart};

/// When a label is replaced, as recorded in `dataset.json`.
pub const RULE: &str = "every record the dataset solved (Solve_Succeeded) is solved again from the model's warm start \
                        with the dataset's IPOPT options; the label (w, lambda, nu, cost, status, iterations, time) \
                        becomes that solve's when it succeeds with a cost lower by more than 1e-9 (1 + |cost|)";

/// What relabeling some records found (added up over the chunks of a pass).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Tally {
    /// Records re-solved (those the dataset solved).
    pub tried: u64,
    /// Labels replaced.
    pub improved: u64,
    /// Warm solves that did not succeed (their records keep the old label).
    pub warm_failed: u64,
    /// Sum of the re-solved records' costs before.
    pub cost_before: f64,
    /// And after.
    pub cost_after: f64,
}

impl Tally {
    /// Adds `other` in.
    pub fn add(&mut self, other: &Tally) {
        self.tried += other.tried;
        self.improved += other.improved;
        self.warm_failed += other.warm_failed;
        self.cost_before += other.cost_before;
        self.cost_after += other.cost_after;
    }

    /// Mean cost of the re-solved records before and after.
    pub fn mean_cost(&self) -> (f64, f64) {
        let n = self.tried.max(1) as f64;
        (self.cost_before / n, self.cost_after / n)
    }

    /// What an earlier run found in `relabeled`, its relabeling of `source` (the same
    /// records): a replaced label is one whose cost changed (a replacement lowers it).
    /// Its failed warm solves are not known: they left the labels as they were.
    pub fn of_relabeled(source: &Records, relabeled: &Records) -> Tally {
        let solved = SolveStatus::SolveSucceeded.code();
        let mut t = Tally::default();
        for k in (0..source.len()).filter(|&k| source.status[k] == solved) {
            t.tried += 1;
            t.improved += u64::from(relabeled.cost[k].to_bits() != source.cost[k].to_bits());
            t.cost_before += source.cost[k];
            t.cost_after += relabeled.cost[k];
        }
        t
    }
}

/// A model's predictor and a solver with a dataset's IPOPT options: what relabels
/// records.
pub struct Relabeler<P: Ocp + Clone + 'static> {
    predictor: Predictor<P>,
    solver: Solver<P>,
}

impl<P: Ocp + Clone + 'static> Relabeler<P> {
    /// The model at `stem`, for records of the dataset `meta` (refused unless they are
    /// of the model's problem), solved with `solver`.
    pub fn new(problem: P, stem: &Path, meta: &DatasetMeta, solver: SolverOptions) -> Result<Self, String> {
        let predictor = Predictor::load(stem, problem.clone()).map_err(|e| e.to_string())?;
        if !predictor.model.fits(meta) {
            return Err(format!("the dataset is not one of the model's {} problem", predictor.model.problem));
        }
        let solver = Solver::new(problem, solver).map_err(|e| e.to_string())?;
        Ok(Self { predictor, solver })
    }

    /// Applies `c`'s overrides to the model's warm-start conditioning.
    pub fn condition(&mut self, c: toast_predictor::infer::Conditioning) {
        self.predictor.condition(c);
    }

    /// Re-solves every solved record of `records` from the model's warm start and keeps
    /// the better optimum ([`RULE`]); `progress()` after each solve. The records with
    /// the improved labels in place, and what was found.
    pub fn relabel(&mut self, records: &Records, mut progress: impl FnMut()) -> Result<(Records, Tally), String> {
        let solved = SolveStatus::SolveSucceeded.code();
        let mut out = records.clone();
        let mut t = Tally::default();
        let (n_w, n_g) = (out.n_w, out.n_g);
        for k in (0..records.len()).filter(|&k| records.status[k] == solved) {
            // theta from the untouched source: `out` is written below.
            let theta = records.theta_of(k);
            self.predictor.predict(theta).map_err(|e| format!("sample {}: {e}", records.index[k]))?;
            let warm = WarmStart { w: &self.predictor.w, lambda: &self.predictor.lambda, nu: &self.predictor.nu };
            let s = self.solver.solve_warm(theta, warm).map_err(|e| format!("sample {}: {e}", records.index[k]))?;
            let old = out.cost[k];
            t.tried += 1;
            t.cost_before += old;
            if s.status != SolveStatus::SolveSucceeded {
                t.warm_failed += 1;
            } else if s.cost < old - 1e-9 * (1.0 + old.abs()) {
                t.improved += 1;
                out.w[k * n_w..(k + 1) * n_w].copy_from_slice(&s.w);
                out.nu[k * n_w..(k + 1) * n_w].copy_from_slice(&s.nu);
                out.lambda[k * n_g..(k + 1) * n_g].copy_from_slice(&s.lambda);
                out.cost[k] = s.cost;
                out.iterations[k] = s.iterations as u64;
                out.solve_time_s[k] = s.solve_time.as_secs_f64();
                out.status[k] = s.status.code();
            }
            t.cost_after += out.cost[k];
            progress();
        }
        Ok((out, t))
    }
}

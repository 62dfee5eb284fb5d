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

use std::path::Path;
use toast_planner::Ocp;
use toast_planner::dataset::{Dataset, Records};
use toast_predictor::infer::Predictor;
use toast_solver::{SolveStatus, Solver, SolverOptions, WarmStart};

/// When a label is replaced, as recorded in `dataset.json`.
pub const RULE: &str = "every record the dataset solved (Solve_Succeeded) is solved again from the model's warm start \
                        with the dataset's IPOPT options; the label (w, lambda, nu, cost, status, iterations, time) \
                        becomes that solve's when it succeeds with a cost lower by more than 1e-9 (1 + |cost|)";

/// What a relabeling pass found.
#[derive(Debug, Clone)]
pub struct Relabeled {
    /// The records, with the improved labels in place.
    pub records: Records,
    /// Records re-solved.
    pub tried: u64,
    /// Labels replaced.
    pub improved: u64,
    /// Warm solves that did not succeed (their records keep the old label).
    pub warm_failed: u64,
    /// Mean cost of the re-solved records before and after.
    pub mean_cost: (f64, f64),
}

/// Re-solves every solved record of `dataset` from the warm start of the model at
/// `stem` and keeps the better optimum ([`RULE`]); `progress(done, total)` after each.
pub fn relabel<P: Ocp + Clone + 'static>(
    problem: P,
    stem: &Path,
    dataset: &Dataset,
    solver: SolverOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<Relabeled, String> {
    let mut predictor = Predictor::load(stem, problem.clone()).map_err(|e| e.to_string())?;
    if !predictor.model.fits(&dataset.meta) {
        return Err(format!("the dataset is not one of the model's {} problem", predictor.model.problem));
    }
    let mut solver = Solver::new(problem, solver).map_err(|e| e.to_string())?;
    let solved = SolveStatus::SolveSucceeded.code();
    let mut records = dataset.records.clone();
    let todo: Vec<usize> = (0..records.len()).filter(|&k| records.status[k] == solved).collect();
    let (mut improved, mut warm_failed) = (0, 0);
    let (mut before, mut after) = (0.0, 0.0);
    let (n_w, n_g) = (records.n_w, records.n_g);
    for (done, &k) in todo.iter().enumerate() {
        // theta from the untouched source: `records` is written below.
        let theta = dataset.records.theta_of(k);
        predictor.predict(theta).map_err(|e| format!("sample {}: {e}", records.index[k]))?;
        let warm = WarmStart { w: &predictor.w, lambda: &predictor.lambda, nu: &predictor.nu };
        let s = solver.solve_warm(theta, warm).map_err(|e| format!("sample {}: {e}", records.index[k]))?;
        let old = records.cost[k];
        before += old;
        if s.status != SolveStatus::SolveSucceeded {
            warm_failed += 1;
        } else if s.cost < old - 1e-9 * (1.0 + old.abs()) {
            improved += 1;
            records.w[k * n_w..(k + 1) * n_w].copy_from_slice(&s.w);
            records.nu[k * n_w..(k + 1) * n_w].copy_from_slice(&s.nu);
            records.lambda[k * n_g..(k + 1) * n_g].copy_from_slice(&s.lambda);
            records.cost[k] = s.cost;
            records.iterations[k] = s.iterations as u64;
            records.solve_time_s[k] = s.solve_time.as_secs_f64();
            records.status[k] = s.status.code();
        }
        after += records.cost[k];
        progress(done + 1, todo.len());
    }
    let n = todo.len().max(1) as f64;
    Ok(Relabeled { records, tried: todo.len() as u64, improved, warm_failed, mean_cost: (before / n, after / n) })
}

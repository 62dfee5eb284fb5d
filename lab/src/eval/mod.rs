//! Evaluation of a trained model on the test split of a dataset (SPEC section 7): the
//! quality of its predictions before any solve, and, if asked, what they do for IPOPT
//! against the cold start. What `toast-lab eval` and `compare` print and plot.
//!
//! * [`report`]: the JSON figures and their Markdown tables.
//! * [`paper`]: the paper's published numbers, to print beside ours.
//! * [`sensitivity`]: the loss-sensitivity study of the paper's Fig. 3.

pub mod paper;
pub mod report;
pub mod sensitivity;

use report::{Dist, EvalReport, Example, PredictionSummary, SampleResult, SolveRecord, SolveStats, SolveSummary};
use std::path::Path;
use std::time::Instant;
use toast_planner::dataset::Dataset;
use toast_planner::{Nlp, Ocp};
use toast_predictor::infer::{Conditioning, Predictor};
use toast_solver::{Solver, SolverOptions, WarmStart};

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Also solve every test instance cold and warm.
    pub solve: bool,
    /// Evaluate at most this many test samples (the first, in index order).
    pub max_samples: Option<usize>,
    /// IPOPT settings of both solves.
    pub solver: SolverOptions,
    /// Trajectories kept for the figures.
    pub examples: usize,
    /// Overrides of the model's warm-start conditioning.
    pub conditioning: Conditioning,
}

/// Min-max ranges of every state and control component over the test optima: the
/// normalized units of the state and control MSE, the same for every model.
struct Units {
    state: Vec<f64>,
    control: Vec<f64>,
}

impl Units {
    fn fit<P: Ocp>(nlp: &Nlp<P>, optima: &[&[f64]]) -> Self {
        let l = nlp.layout();
        let range = |width: usize, pick: &dyn Fn(&[f64], usize) -> Vec<f64>| -> Vec<f64> {
            let mut lo = vec![f64::INFINITY; width];
            let mut hi = vec![f64::NEG_INFINITY; width];
            for w in optima {
                let nodes = if width == l.nx { l.nodes } else { l.intervals() };
                for t in 0..nodes {
                    for (i, x) in pick(w, t).into_iter().enumerate() {
                        lo[i] = lo[i].min(x);
                        hi[i] = hi[i].max(x);
                    }
                }
            }
            lo.iter().zip(&hi).map(|(a, b)| if b - a > 1e-12 { b - a } else { 1.0 }).collect()
        };
        Units {
            state: range(l.nx, &|w, t| w[l.states(t)].to_vec()),
            control: range(l.nu, &|w, t| w[l.controls(t)].to_vec()),
        }
    }

    /// Mean squared normalized error of the states and of the controls.
    fn mse<P: Ocp>(&self, nlp: &Nlp<P>, w: &[f64], star: &[f64]) -> (f64, f64) {
        let l = nlp.layout();
        let mut s = 0.0;
        for t in 0..l.nodes {
            for (i, j) in l.states(t).enumerate() {
                s += ((w[j] - star[j]) / self.state[i]).powi(2);
            }
        }
        let mut c = 0.0;
        for t in 0..l.intervals() {
            for (i, j) in l.controls(t).enumerate() {
                c += ((w[j] - star[j]) / self.control[i]).powi(2);
            }
        }
        (s / (l.nodes * l.nx) as f64, c / (l.intervals() * l.nu).max(1) as f64)
    }
}

/// `sum |m (value - b)|` over the one-sided inequality rows and finite bounds, `b` the
/// bound the multiplier's sign selects: zero at a KKT point.
fn complementarity<P: Ocp>(nlp: &Nlp<P>, w: &[f64], lambda: &[f64], nu: &[f64], g: &mut [f64]) -> f64 {
    nlp.constraints(w, g);
    let term = |m: f64, x: f64, lo: f64, hi: f64| {
        if lo == hi {
            return 0.0; // equality: no complementarity
        }
        let b = if m >= 0.0 { hi } else { lo };
        if b.is_finite() { (m * (x - b)).abs() } else { 0.0 }
    };
    let (gl, gu) = nlp.g_bounds();
    let (wl, wu) = nlp.w_bounds();
    (0..nlp.n_g()).map(|i| term(lambda[i], g[i], gl[i], gu[i])).sum::<f64>()
        + (0..nlp.n_w()).map(|j| term(nu[j], w[j], wl[j], wu[j])).sum::<f64>()
}

fn record(s: &toast_solver::Solution) -> SolveRecord {
    SolveRecord {
        status: s.status.name().into(),
        success: s.status.is_success(),
        iterations: s.iterations,
        time_ms: s.solve_time.as_secs_f64() * 1e3,
        cost: s.cost,
    }
}

/// Evaluates the model at `stem` on the test split of `dataset`, calling `progress(done,
/// total)` after every sample.
pub fn evaluate<P: Ocp + Clone + 'static>(
    problem: P,
    stem: &Path,
    dataset: &Dataset,
    dataset_dir: &Path,
    o: &EvalOptions,
    mut progress: impl FnMut(usize, usize),
) -> Result<EvalReport, String> {
    let mut predictor = Predictor::load(stem, problem.clone()).map_err(|e| e.to_string())?;
    predictor.condition(o.conditioning);
    let model = predictor.model.clone();
    if !model.fits(&dataset.meta) {
        return Err(format!("{} is not a dataset of the model's {} problem", dataset_dir.display(), model.problem));
    }
    let (_, mut test) = dataset.solved_split();
    if let Some(m) = o.max_samples {
        test.truncate(m);
    }
    if test.is_empty() {
        return Err(format!("{} has no solved test samples", dataset_dir.display()));
    }
    let r = &dataset.records;
    let mut nlp = Nlp::new(problem.clone()).map_err(|e| e.to_string())?;
    let optima: Vec<&[f64]> = test.iter().map(|&k| r.w_of(k)).collect();
    let units = Units::fit(&nlp, &optima);
    let mut solver =
        if o.solve { Some(Solver::new(problem, o.solver.clone()).map_err(|e| e.to_string())?) } else { None };
    let mut scratch = nlp.scratch();
    let mut g = vec![0.0; nlp.n_g()];
    let mut samples = Vec::with_capacity(test.len());
    let mut examples = Vec::new();
    let mut predict_ms = Vec::with_capacity(test.len());
    for (done, &k) in test.iter().enumerate() {
        let theta = r.theta_of(k);
        let started = Instant::now();
        predictor.predict(theta).map_err(|e| format!("test sample {}: {e}", r.index[k]))?;
        predict_ms.push(started.elapsed().as_secs_f64() * 1e3);
        nlp.set_theta(theta).map_err(|e| e.to_string())?;
        let (w, lambda, nu) = (&predictor.w, &predictor.lambda, &predictor.nu);
        let v = nlp.violations(w, &mut scratch);
        let (mse_state, mse_control) = units.mse(&nlp, w, r.w_of(k));
        let mut sample = SampleResult {
            index: r.index[k],
            cv_percent: v.percent(),
            ad: v.total,
            mse_state,
            mse_control,
            dual_sign_percent: nlp.dual_signs(lambda, nu).percent(),
            cost_diff: nlp.objective(w) - r.cost[k],
            complementarity: complementarity(&nlp, w, lambda, nu, &mut g),
            cold: None,
            warm: None,
        };
        let mut converged = None;
        if let Some(solver) = solver.as_mut() {
            let cold = solver.solve_cold(theta).map_err(|e| e.to_string())?;
            sample.cold = Some(record(cold));
            let warm = solver
                .solve_warm(theta, WarmStart { w, lambda, nu })
                .map_err(|e| format!("test sample {}: {e}", r.index[k]))?;
            sample.warm = Some(record(warm));
            converged = Some(warm.w.clone());
        }
        if examples.len() < o.examples {
            let mut cold = vec![0.0; nlp.n_w()];
            nlp.cold_start(&mut cold);
            examples.push(Example {
                index: r.index[k],
                theta: theta.to_vec(),
                cold,
                predicted: w.clone(),
                optimum: r.w_of(k).to_vec(),
                converged,
            });
        }
        samples.push(sample);
        progress(done + 1, test.len());
    }
    let mean = |f: &dyn Fn(&SampleResult) -> f64| samples.iter().map(f).sum::<f64>() / samples.len() as f64;
    let ad = Dist::of(samples.iter().map(|s| s.ad).collect());
    let cost = Dist::of(samples.iter().map(|s| s.cost_diff).collect());
    let prediction = PredictionSummary {
        cv_percent: mean(&|s| s.cv_percent),
        ad_mean: ad.mean,
        ad_std: ad.std,
        mse_state: mean(&|s| s.mse_state),
        mse_control: mean(&|s| s.mse_control),
        dual_sign_percent: mean(&|s| s.dual_sign_percent),
        cost_diff_mean: cost.mean,
        cost_diff_std: cost.std,
        complementarity_mean: mean(&|s| s.complementarity),
        predict_ms: Dist::of(predict_ms),
    };
    let solve = o.solve.then(|| SolveSummary::of(&samples));
    Ok(EvalReport {
        format: report::EVAL_FORMAT.into(),
        model: model.name.clone(),
        problem: model.problem.clone(),
        arch: model.net.arch.name().into(),
        loss: model.loss.kind.name().into(),
        frame: model.frame,
        repair: predictor.repair,
        floor_duals: predictor.floor_duals,
        training_samples: model.training.train_samples,
        epochs: model.training.epochs,
        dataset: dataset_dir.to_path_buf(),
        test_samples: samples.len(),
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        solver: o.solver.clone(),
        prediction,
        solve,
        samples,
        examples,
    })
}

impl SolveSummary {
    fn of(samples: &[SampleResult]) -> Self {
        let pairs: Vec<(&SolveRecord, &SolveRecord)> =
            samples.iter().filter_map(|s| Some((s.cold.as_ref()?, s.warm.as_ref()?))).collect();
        let stats = |cold: bool| {
            let chosen: Vec<&SolveRecord> = pairs.iter().map(|p| if cold { p.0 } else { p.1 }).collect();
            SolveStats {
                success_percent: 100.0 * chosen.iter().filter(|r| r.success).count() as f64
                    / chosen.len().max(1) as f64,
                iterations: Dist::of(chosen.iter().map(|r| r.iterations as f64).collect()),
                time_ms: Dist::of(chosen.iter().map(|r| r.time_ms).collect()),
            }
        };
        let cold = stats(true);
        let warm = stats(false);
        // Cost gap only where both converged: a failed solve has no optimum to compare.
        let gaps: Vec<f64> =
            pairs.iter().filter(|(c, w)| c.success && w.success).map(|(c, w)| w.cost - c.cost).collect();
        let lower = gaps.iter().filter(|g| **g < -1e-9).count();
        let higher = gaps.iter().filter(|g| **g > 1e-9).count();
        SolveSummary {
            time_reduction_percent: 100.0 * (1.0 - warm.time_ms.mean / cold.time_ms.mean),
            iteration_reduction_percent: 100.0 * (1.0 - warm.iterations.mean / cold.iterations.mean),
            cost_gap: Dist::of(gaps.clone()),
            warm_lower_cost: lower,
            warm_higher_cost: higher,
            cold,
            warm,
        }
    }
}

//! The figures of an evaluation (`eval.json`) and their Markdown tables, laid out like
//! the paper's Tables 4-6.

use serde::{Deserialize, Serialize};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use toast_shared::stats::{PERCENTILE_METHOD, quantile, sorted};
use toast_solver::SolverOptions;

/// Format tag of evaluation files.
pub const EVAL_FORMAT: &str = "toast-rt eval 1";

/// Mean, spread and percentiles of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dist {
    /// Mean.
    pub mean: f64,
    /// Standard deviation (population).
    pub std: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile ([`PERCENTILE_METHOD`]).
    pub p90: f64,
    /// 99th percentile ([`PERCENTILE_METHOD`]).
    pub p99: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Dist {
    /// The figures of `values` (all NaN when empty).
    pub fn of(values: Vec<f64>) -> Self {
        if values.is_empty() {
            let n = f64::NAN;
            return Dist { mean: n, std: n, median: n, p90: n, p99: n, min: n, max: n };
        }
        let values = sorted(values);
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let q = |p: f64| quantile(&values, p);
        Dist { mean, std, median: q(0.5), p90: q(0.9), p99: q(0.99), min: values[0], max: values[n - 1] }
    }
}

/// Prediction quality before any solve (SPEC section 7), averaged over the test samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionSummary {
    /// CV: share of constraints and bounds violated by more than 1e-6, %.
    pub cv_percent: f64,
    /// AD: mean of the summed violation magnitudes.
    pub ad_mean: f64,
    /// AD: its standard deviation.
    pub ad_std: f64,
    /// State MSE in min-max units of the test optima.
    pub mse_state: f64,
    /// Control MSE in the same units.
    pub mse_control: f64,
    /// Inequality multipliers with the wrong sign, %.
    pub dual_sign_percent: f64,
    /// Mean of `f(w_hat) - f(w*)`.
    pub cost_diff_mean: f64,
    /// Its standard deviation.
    pub cost_diff_std: f64,
    /// Mean of `sum |m (value - bound)|` over inequalities.
    pub complementarity_mean: f64,
    /// Wall time of one prediction (network and rollout), ms.
    pub predict_ms: Dist,
}

/// One solve of one instance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveRecord {
    /// IPOPT's status.
    pub status: String,
    /// Whether it is a success (solved or solved to acceptable level).
    pub success: bool,
    /// IPOPT iterations.
    pub iterations: usize,
    /// Wall time of the IPOPT call, ms.
    pub time_ms: f64,
    /// Final cost.
    pub cost: f64,
}

/// Cold or warm solves over the test samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveStats {
    /// Successful solves, %.
    pub success_percent: f64,
    /// Iterations.
    pub iterations: Dist,
    /// IPOPT wall time, ms.
    pub time_ms: Dist,
}

/// Cold against warm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolveSummary {
    /// From the problem's cold start (SPEC).
    pub cold: SolveStats,
    /// From the model's prediction.
    pub warm: SolveStats,
    /// `100 (1 - mean(t_warm) / mean(t_cold))`: the paper's "reduction in mean runtime".
    pub time_reduction_percent: f64,
    /// The same for iterations.
    pub iteration_reduction_percent: f64,
    /// `f(warm optimum) - f(cold optimum)` where both succeeded (signed: local optima).
    pub cost_gap: Dist,
    /// Instances whose warm optimum is cheaper than the cold one (by more than 1e-9).
    pub warm_lower_cost: usize,
    /// Instances whose warm optimum is dearer.
    pub warm_higher_cost: usize,
}

/// The figures of one test sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleResult {
    /// Dataset sample index.
    pub index: u64,
    /// CV of the prediction, %.
    pub cv_percent: f64,
    /// AD of the prediction.
    pub ad: f64,
    /// State MSE (normalized).
    pub mse_state: f64,
    /// Control MSE (normalized).
    pub mse_control: f64,
    /// Wrong-sign inequality multipliers, %.
    pub dual_sign_percent: f64,
    /// `f(w_hat) - f(w*)`.
    pub cost_diff: f64,
    /// Complementarity of the prediction.
    pub complementarity: f64,
    /// Cold solve, with `--solve`.
    pub cold: Option<SolveRecord>,
    /// Warm solve from the prediction, with `--solve`.
    pub warm: Option<SolveRecord>,
}

/// Trajectories of one test instance, for the figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Example {
    /// Dataset sample index.
    pub index: u64,
    /// Its parameters.
    pub theta: Vec<f64>,
    /// The SPEC cold start (PDG: the straight line).
    pub cold: Vec<f64>,
    /// The model's warm start.
    pub predicted: Vec<f64>,
    /// The dataset's optimum.
    pub optimum: Vec<f64>,
    /// Where IPOPT converged from the prediction, with `--solve`.
    pub converged: Option<Vec<f64>>,
}

/// Everything `toast-lab eval` measured (its `eval.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// [`EVAL_FORMAT`].
    pub format: String,
    /// Model name.
    pub model: String,
    /// Problem.
    pub problem: String,
    /// Network architecture.
    pub arch: String,
    /// Training loss.
    pub loss: String,
    /// Whether the model sees canonical frames.
    pub frame: bool,
    /// Repair steps applied after the rollout.
    #[serde(default)]
    pub repair: usize,
    /// Whether the multipliers of touched constraints were raised to a floor.
    #[serde(default)]
    pub floor_duals: bool,
    /// Training samples the model used.
    pub training_samples: usize,
    /// Epochs it trained.
    pub epochs: usize,
    /// The dataset evaluated on.
    pub dataset: PathBuf,
    /// Test samples evaluated.
    pub test_samples: usize,
    /// Cores this process could use (solve times depend on it).
    pub cores: usize,
    /// IPOPT settings of the solves.
    pub solver: SolverOptions,
    /// Prediction quality.
    pub prediction: PredictionSummary,
    /// Cold against warm, with `--solve`.
    pub solve: Option<SolveSummary>,
    /// Every sample.
    pub samples: Vec<SampleResult>,
    /// A few trajectories.
    pub examples: Vec<Example>,
}

impl EvalReport {
    /// Reads an `eval.json`.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let report: EvalReport =
            serde_json::from_str(&text).map_err(|e| format!("{}: not an evaluation file: {e}", path.display()))?;
        if report.format != EVAL_FORMAT {
            return Err(format!("{}: format {:?}, expected {EVAL_FORMAT:?}", path.display(), report.format));
        }
        Ok(report)
    }

    /// The Markdown report: the paper's table layout, then the solves.
    pub fn markdown(&self) -> String {
        let p = &self.prediction;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "# {} on {} ({} test samples{}, {} repair steps{})\n",
            self.model,
            self.dataset.display(),
            self.test_samples,
            if self.frame { ", canonical frame" } else { "" },
            self.repair,
            if self.floor_duals { ", dual floor" } else { "" }
        );
        let _ = writeln!(s, "| Loss | Metric | {} |\n|---|---|---|", arch_title(&self.arch));
        let _ = writeln!(
            s,
            "| {} | CV (%) / AD | {:.2} / {} +- {} |",
            self.loss,
            p.cv_percent,
            num(p.ad_mean),
            num(p.ad_std)
        );
        let _ = writeln!(s, "| | MSE (State / Control) | {} / {} |", num(p.mse_state), num(p.mse_control));
        let _ = writeln!(s, "| | dual sign violations (%) | {:.2} |", p.dual_sign_percent);
        let _ = writeln!(
            s,
            "| | cost difference f(w_hat) - f(w*) | {} +- {} |",
            num(p.cost_diff_mean),
            num(p.cost_diff_std)
        );
        let _ = writeln!(s, "| | complementarity | {} |", num(p.complementarity_mean));
        let _ = writeln!(
            s,
            "| | prediction time (ms, mean / p99) | {:.3} / {:.3} |\n",
            p.predict_ms.mean, p.predict_ms.p99
        );
        if let Some(v) = &self.solve {
            let _ = writeln!(s, "IPOPT on {} core(s), cold start (SPEC) against the prediction:\n", self.cores);
            let _ = writeln!(
                s,
                "| start | success (%) | iterations mean / median / p90 / p99 | time ms mean / median / p90 / p99 |"
            );
            let _ = writeln!(s, "|---|---|---|---|");
            for (name, st) in [("cold", &v.cold), ("warm", &v.warm)] {
                let (i, t) = (&st.iterations, &st.time_ms);
                let _ = writeln!(
                    s,
                    "| {name} | {:.1} | {:.1} / {:.0} / {:.0} / {:.0} | {:.1} / {:.1} / {:.1} / {:.1} |",
                    st.success_percent, i.mean, i.median, i.p90, i.p99, t.mean, t.median, t.p90, t.p99
                );
            }
            let _ = writeln!(
                s,
                "\nReduction against cold: mean time {:.1}%, mean iterations {:.1}%. Cost gap of the warm optimum \
                 (warm - cold, where both converged): mean {}, median {}; cheaper {} / dearer {} instances.",
                v.time_reduction_percent,
                v.iteration_reduction_percent,
                num(v.cost_gap.mean),
                num(v.cost_gap.median),
                v.warm_lower_cost,
                v.warm_higher_cost
            );
            let _ = writeln!(s, "\nPercentiles: {PERCENTILE_METHOD}.");
        }
        s
    }
}

/// The paper's column title of an architecture.
pub fn arch_title(arch: &str) -> &'static str {
    match arch {
        "lstm" => "LSTM",
        "ff" => "Feedforward",
        "transformer" => "Transformer",
        _ => "network",
    }
}

/// A number in 4 significant digits, scientific when far from 1.
pub fn num(x: f64) -> String {
    if x == 0.0 || (1e-3..1e4).contains(&x.abs()) { format!("{x:.4}") } else { format!("{x:.3e}") }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dist_by_the_shared_percentile() {
        let d = Dist::of((1..=101).map(f64::from).collect());
        assert_eq!((d.median, d.p90, d.p99, d.min, d.max), (51.0, 91.0, 100.0, 1.0, 101.0));
        let d = Dist::of((1..=100).map(f64::from).collect());
        assert!((d.median - 50.5).abs() < 1e-12 && (d.p90 - 90.1).abs() < 1e-9);
        assert!((d.mean - 50.5).abs() < 1e-12);
        assert!(Dist::of(vec![]).mean.is_nan());
    }
}

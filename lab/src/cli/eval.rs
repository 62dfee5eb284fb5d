//! `toast-lab eval`.

use super::{Failure, Outcome};
use crate::eval::report::EvalReport;
use crate::eval::{EvalOptions, evaluate};
use crate::figures;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use toast_planner::dataset::Dataset;
use toast_planner::{Layout, PlanView, Problem, ProblemSettings, ProblemTask, Registry};
use toast_solver::SolverOptions;

/// Evaluate a model on the test split of a dataset (SPEC section 7).
///
/// Prediction quality before any solve: CV (% of constraints and bounds violated), AD
/// (summed violation, mean +- std), state / control MSE in min-max units of the test
/// optima, wrong-sign inequality multipliers, cost difference f(w_hat) - f(w*) and the
/// complementarity of the prediction. With --solve, every test instance is also solved
/// by IPOPT from the SPEC cold start and from the prediction (SPEC warm settings):
/// success, iterations and time (mean / median / p90 / p99), the mean-time reduction
/// 1 - mean(t_warm)/mean(t_cold), and the signed cost gap of the warm optimum.
///
/// Writes OUT/eval.json (every figure and sample), OUT/eval.md (the paper's table
/// layout) and the figures (OUT/trajectories.png, OUT/cost-vs-cv.png and, with --solve,
/// OUT/solve-times.png); prints the Markdown. Times depend on the machine: run on the
/// cores you report (the JSON records how many this process could use).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem: reads MODEL.json and MODEL.safetensors.
    #[arg(long)]
    model: PathBuf,
    /// Dataset directory (from `toast-solver dataset`); its test split is evaluated.
    #[arg(long)]
    data: PathBuf,
    /// Also solve every test instance cold and warm with IPOPT.
    #[arg(long)]
    solve: bool,
    /// Output directory (default: MODEL.eval next to the model).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Evaluate at most this many test samples (the first by index).
    #[arg(long)]
    max_samples: Option<usize>,
    /// Test instances drawn in the trajectory figure.
    #[arg(long, default_value_t = 3)]
    examples: usize,
    /// Initial barrier parameter of the warm solves (the SPEC's 1e-6 when absent).
    #[arg(long)]
    mu_init: Option<f64>,
    /// Linear solver of IPOPT's KKT systems: faer (toast-rt's, the default where this
    /// build has it) or mumps.
    #[arg(long, value_name = "NAME", default_value = toast_solver::DEFAULT_LINEAR_SOLVER,
          value_parser = clap::builder::PossibleValuesParser::new(toast_solver::LINEAR_SOLVERS))]
    linear_solver: String,
    /// Overrides of the model's warm-start conditioning.
    #[command(flatten)]
    conditioning: toast_predictor::cli::ConditioningArgs,
}

struct Run<'a> {
    args: &'a Args,
    dataset: Dataset,
    out: PathBuf,
}

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let a = self.args;
        let layout = problem.layout();
        let viewer = problem.clone();
        let mut solver = SolverOptions { linear_solver: a.linear_solver.clone(), ..SolverOptions::default() };
        if let Some(mu) = a.mu_init {
            solver.warm.mu_init = mu;
        }
        solver.validate().map_err(Failure::input)?;
        let options = EvalOptions {
            solve: a.solve,
            max_samples: a.max_samples,
            solver,
            examples: a.examples,
            conditioning: a.conditioning.get(),
        };
        let bar = progress_bar(if a.solve { "solve" } else { "predict" });
        let report = evaluate(problem, &a.model, &self.dataset, &a.data, &options, |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .map_err(Failure::input)?;
        bar.finish_and_clear();
        let views: Vec<PlanView> = report.examples.iter().filter_map(|x| viewer.plan_view(&x.theta)).collect();
        write_outputs(&report, &layout, &views, &self.out)?;
        toast_shared::out!("{}", report.markdown())?;
        eprintln!("eval: wrote {}", self.out.display());
        Ok(())
    }
}

/// A progress bar on a terminal, nothing otherwise.
pub fn progress_bar(what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    if let Ok(style) =
        ProgressStyle::with_template(&format!("{what} [{{bar:30}}] {{pos}}/{{len}} {{elapsed}} (eta {{eta}})"))
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// eval.json, eval.md and the figures of one model (a folder or file the system refuses:
/// [`Failure::output`]; a figure not drawn: internal).
fn write_outputs(report: &EvalReport, layout: &Layout, views: &[PlanView], out: &Path) -> Outcome {
    std::fs::create_dir_all(out).map_err(|e| Failure::output(format!("{}: {e}", out.display())))?;
    toast_planner::files::write_json(&out.join("eval.json"), report).map_err(Failure::output)?;
    std::fs::write(out.join("eval.md"), report.markdown())
        .map_err(|e| Failure::output(format!("{}: {e}", out.display())))?;
    let title = format!("{}: warm starts on the test split", report.model);
    if !views.is_empty() && views.len() == report.examples.len() {
        let series = vec![(report.loss.clone(), report.examples.clone())];
        figures::trajectories(&series, views, layout, &title, &out.join("trajectories.png"))
            .map_err(Failure::internal)?;
    }
    let points = report.samples.iter().map(|s| (s.cv_percent, s.cost_diff)).collect();
    figures::cost_vs_violation(&[(report.loss.clone(), points)], &title, &out.join("cost-vs-cv.png"))
        .map_err(Failure::internal)?;
    if report.solve.is_some() {
        let cold = report.samples.iter().filter_map(|s| s.cold.as_ref().map(|c| c.time_ms)).collect();
        let warm = report.samples.iter().filter_map(|s| s.warm.as_ref().map(|c| c.time_ms)).collect();
        let series = [("cold start".to_string(), cold), (report.loss.clone(), warm)];
        figures::solve_time_distributions(&series, &title, &out.join("solve-times.png")).map_err(Failure::internal)?;
    }
    Ok(())
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if args.max_samples == Some(0) {
        return Err(Failure::input("--max-samples must be positive"));
    }
    let dataset = Dataset::open(&args.data).map_err(Failure::input)?;
    let (problem, settings) = (dataset.meta.settings.problem.clone(), dataset.meta.settings.problem_settings.clone());
    let out = args.out.clone().unwrap_or_else(|| args.model.with_extension("eval"));
    R::run(&problem, &settings, Run { args: &args, dataset, out })
        .map_err(|e| Failure::input(format!("{}: {e}", args.data.display())))?
}

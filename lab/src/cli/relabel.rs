//! `toast-lab relabel`.

use super::eval::progress_bar;
use super::{Failure, Outcome};
use crate::relabel::{RULE, relabel};
use std::path::PathBuf;
use toast_planner::dataset::{Dataset, Relabeling};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_solver::SolverOptions;

/// Re-solve a dataset from a model's warm starts and keep the better optima as labels.
///
/// The SPEC cold start often ends in a poor local optimum: on the rover, warm starts
/// from a trained network reach a lower cost than the cold solve on most test
/// instances, and labels that jump between local optima are noise to the next network.
/// Every record the dataset solved is solved again from MODEL's prediction with the
/// dataset's own IPOPT options; its label (w, lambda, nu, cost, status, iterations,
/// time) becomes that solve's where it succeeds with a lower cost. Writes a new dataset
/// OUT with the same samples, split and chunks (DATA is left as it is); OUT/dataset.json
/// records the model and how many labels changed. Train the next model on OUT.
///
/// One process, one solve at a time (MUMPS is not thread-safe): about 26 ms per rover
/// record, 3 minutes for the paper-size set. The records are written when every solve
/// is done.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem whose predictions warm-start the solves (MODEL.json, MODEL.safetensors).
    #[arg(long)]
    model: PathBuf,
    /// Dataset directory to relabel (from `toast-solver dataset` or an earlier relabel).
    #[arg(long)]
    data: PathBuf,
    /// Directory of the relabeled dataset; must not hold a dataset yet.
    #[arg(long)]
    out: PathBuf,
}

struct Run<'a> {
    args: &'a Args,
    dataset: Dataset,
}

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let a = self.args;
        let mut dataset = self.dataset;
        let solver: SolverOptions = serde_json::from_value(dataset.meta.settings.solver.clone())
            .map_err(|e| Failure::input(format!("{}: IPOPT options: {e}", a.data.display())))?;
        let bar = progress_bar("relabel");
        let found = relabel(problem, &a.model, &dataset, solver, |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        })
        .map_err(|e| Failure::input(format!("{}: {e}", a.data.display())))?;
        bar.finish_and_clear();
        dataset.records = found.records;
        dataset.meta.relabeled.push(Relabeling {
            model: a.model.display().to_string(),
            rule: RULE.into(),
            tried: found.tried,
            improved: found.improved,
            code_version: format!("toast-predictor {}", env!("CARGO_PKG_VERSION")),
        });
        dataset.save(&a.out).map_err(Failure::internal)?;
        toast_planner::dataset::copy_instance_list(&a.data, &a.out).map_err(Failure::internal)?;
        println!(
            "relabel: {} of {} solved records got a lower-cost optimum ({} warm solves failed and kept their label); \
             mean cost {:.6} -> {:.6}; wrote {}",
            found.improved,
            found.tried,
            found.warm_failed,
            found.mean_cost.0,
            found.mean_cost.1,
            a.out.display()
        );
        Ok(())
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if args.out.join("dataset.json").exists() {
        return Err(Failure::input(format!("{} already holds a dataset; choose another --out", args.out.display())));
    }
    let dataset = Dataset::open(&args.data).map_err(Failure::input)?;
    if dataset.missing_chunks > 0 {
        return Err(Failure::input(format!(
            "{}: unfinished dataset ({} chunks missing); finish it with `toast-solver dataset` first",
            args.data.display(),
            dataset.missing_chunks
        )));
    }
    let (problem, settings) = (dataset.meta.settings.problem.clone(), dataset.meta.settings.problem_settings.clone());
    R::run(&problem, &settings, Run { args: &args, dataset })
        .map_err(|e| Failure::input(format!("{}: {e}", args.data.display())))?
}

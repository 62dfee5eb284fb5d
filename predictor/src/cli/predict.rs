//! `toast-predictor predict`.

use super::{Failure, Outcome};
use crate::infer::Predictor;
use std::path::PathBuf;
use std::time::Instant;
use toast_planner::files::{SolutionFile, read_instance, write_json};
use toast_planner::{Nlp, Problem, ProblemSettings, ProblemTask, Registry};

/// Predict a warm start for one instance and print it as a solution JSON (SPEC.md
/// section 5): w is the rollout of the predicted controls, lambda and nu the predicted
/// multipliers, status "Predicted", iterations 0, solve_time_s the prediction's wall
/// time. Usable as `toast-solver solve --warm`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem: reads MODEL.json and MODEL.safetensors (an ONNX model: MODEL.json and
    /// the .onnx file it names; docs/onnx.md).
    #[arg(long)]
    model: PathBuf,
    /// Instance file.
    #[arg(long)]
    instance: PathBuf,
    /// Also write the prediction to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Overrides of the model's warm-start conditioning.
    #[command(flatten)]
    conditioning: super::ConditioningArgs,
}

struct Predict<'a> {
    args: &'a Args,
    theta: Vec<f64>,
}

impl ProblemTask for Predict<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let a = self.args;
        // The cost of the prediction, in the world frame (the predictor's NLP holds the
        // network's frame).
        let mut world = Nlp::new(problem.clone()).map_err(Failure::internal)?;
        let mut predictor = Predictor::load(&a.model, problem).map_err(Failure::input)?;
        predictor.condition(a.conditioning.get());
        let started = Instant::now();
        predictor.predict(&self.theta).map_err(|e| Failure::input(format!("{}: {e}", a.instance.display())))?;
        let elapsed = started.elapsed().as_secs_f64();
        world.set_theta(&self.theta).map_err(Failure::internal)?;
        let file = SolutionFile {
            status: "Predicted".into(),
            cost: world.objective(&predictor.w),
            iterations: 0,
            solve_time_s: elapsed,
            w: predictor.w.clone(),
            lambda: predictor.lambda.clone(),
            nu: predictor.nu.clone(),
        };
        if let Some(out) = &a.out {
            write_json(out, &file).map_err(Failure::output)?;
        }
        toast_shared::outln!("{}", serde_json::to_string(&file).map_err(Failure::internal)?)
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    let inst = read_instance(&args.instance).map_err(Failure::input)?;
    R::run(&inst.problem, &inst.settings, Predict { args: &args, theta: inst.theta })
        .map_err(|e| Failure::input(format!("{}: {e}", args.instance.display())))?
}

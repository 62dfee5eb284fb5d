//! `toast-lab candidates`.

use super::eval::progress_bar;
use super::{Failure, Outcome};
use crate::candidates::{Follow, StudyOptions, markdown, study};
use std::path::PathBuf;
use toast_planner::{EventSchedule, Problem, ProblemSettings, ProblemTask, Registry};
use toast_predictor::infer::Predictor;
use toast_predictor::model_file::{ModelFile, model_paths};
use toast_shared::cli::SetArgs;
use toast_simulator::starts::read_starts;
use toast_solver::SolverOptions;

/// Validate the selecting predictor's merit in closed loop, without processes.
///
/// Runs the simulator's closed loop in this process with scenario events; every cycle,
/// each candidate warm start of `toast-predictor serve --select` (the model's
/// prediction, the shifted last trajectory, its shifted controls rolled out from the new
/// state, and for the lander the last trajectory re-timed) is solved by IPOPT, and so is
/// the SPEC cold start. Reports the rank
/// correlation of the merit with the iterations, how often the selected candidate was
/// the best, when it was worse than the shift, the merit's cost, and the mean
/// iterations of each policy on steady, event, start and near-goal cycles (every policy
/// on the same instances). The loop follows the selected candidate's solution, or with
/// --follow network the network's, as the model alone would drive it. Writes OUT/candidates.jsonl (every cycle),
/// OUT/candidates.json and OUT/candidates.md. Choose settings on a seed of your own,
/// not on the seed of the runs you report.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Model stem (MODEL.json + MODEL.safetensors).
    #[arg(long)]
    model: PathBuf,
    /// Scenarios.
    #[arg(long, default_value_t = 6)]
    scenarios: u32,
    /// Cycles per scenario at most.
    #[arg(long, default_value_t = 40)]
    cycles: u32,
    /// Scenario seed (the default, 1, is not the seed of the A/B runs, 0).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Scenario events, as `toast-simulator run --events`.
    #[arg(long, default_value = "none")]
    events: EventSchedule,
    /// Process noise, as `toast-simulator run --noise`.
    #[arg(long, default_value_t = 0.0)]
    noise: f64,
    /// Scenario starts, as `toast-simulator run --starts` (default: sample i of --seed).
    #[arg(long)]
    starts: Option<PathBuf>,
    /// The problem's settings (default: the model's).
    #[command(flatten)]
    set: SetArgs,
    /// IPOPT's iteration limit per solve (a hopeless candidate costs this much).
    #[arg(long, default_value_t = 500)]
    max_iter: u32,
    /// Linear solver of IPOPT's KKT systems: faer (toast-rt's, the default where this
    /// build has it) or mumps.
    #[arg(long, value_name = "NAME", default_value = toast_solver::DEFAULT_LINEAR_SOLVER,
          value_parser = clap::builder::PossibleValuesParser::new(toast_solver::LINEAR_SOLVERS))]
    linear_solver: String,
    /// Whose solution the loop follows: the selected candidate's or the network's.
    #[arg(long, value_enum, default_value = "selected")]
    follow: Follow,
    /// Output directory (default: MODEL.candidates next to the model).
    #[arg(long)]
    out: Option<PathBuf>,
}

struct Run<'a>(&'a Args, PathBuf);

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let (a, out) = (self.0, &self.1);
        let model = Predictor::load(&a.model, problem.clone()).map_err(Failure::input)?;
        let opts = StudyOptions {
            scenarios: a.scenarios,
            cycles: a.cycles,
            seed: a.seed,
            events: a.events.clone(),
            noise: a.noise,
            follow: a.follow,
            starts: match &a.starts {
                Some(dir) => read_starts(dir, problem.name(), a.scenarios).map_err(Failure::input)?,
                None => Vec::new(),
            },
        };
        let solver =
            SolverOptions { max_iter: a.max_iter, linear_solver: a.linear_solver.clone(), ..SolverOptions::default() };
        solver.validate().map_err(Failure::input)?;
        let bar = progress_bar("cycles");
        bar.set_length(u64::from(a.scenarios) * u64::from(a.cycles));
        let (cycles, report) =
            study(problem, settings, model, solver, &opts, |n| bar.inc(u64::from(n))).map_err(Failure::input)?;
        bar.finish_and_clear();
        std::fs::create_dir_all(out).map_err(|e| Failure::output(format!("{}: {e}", out.display())))?;
        let mut lines = String::new();
        for c in &cycles {
            lines += &serde_json::to_string(c).map_err(Failure::internal)?;
            lines.push('\n');
        }
        let write = |name: &str, text: String| {
            let path = out.join(name);
            std::fs::write(&path, text).map_err(|e| Failure::output(format!("{}: {e}", path.display())))
        };
        write("candidates.jsonl", lines)?;
        write("candidates.json", serde_json::to_string_pretty(&report).map_err(Failure::internal)? + "\n")?;
        let what = format!(
            "{}, {} scenarios x <= {} cycles, seed {}, events {}, noise {}, the loop following the {}",
            a.model.display(),
            a.scenarios,
            a.cycles,
            a.seed,
            a.events,
            a.noise,
            match a.follow {
                Follow::Selected => "selected candidate",
                Follow::Network => "network",
            }
        );
        let md = markdown(&report, &what);
        write("candidates.md", md.clone())?;
        toast_shared::out!("{md}")?;
        eprintln!("candidates: wrote {}", out.display());
        Ok(())
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    if !(args.noise.is_finite() && args.noise >= 0.0) {
        return Err(Failure::input("--noise must be non-negative"));
    }
    let json = model_paths(&args.model).0;
    let file = ModelFile::read(&json).map_err(Failure::input)?;
    let given =
        toast_planner::ProblemSettings::parse(&args.set.set).map_err(|e| Failure::input(format!("--set: {e}")))?;
    let settings = file.problem_settings.overridden_by(&given);
    let out = args.out.clone().unwrap_or_else(|| args.model.with_extension("candidates"));
    R::run(&file.problem, &settings, Run(&args, out)).map_err(Failure::input)?
}

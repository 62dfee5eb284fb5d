//! `toast-solver sample`: instance files drawn from a problem's distribution.

use super::{Failure, Outcome};
use crate::{Solver, SolverOptions};
use std::path::PathBuf;
use toast_planner::files::{InstanceFile, write_json};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry, Sampler};
use toast_shared::cli::SetArgs;

/// Draw problem instances (each problem's SPEC section) and write one JSON file each,
/// with the problem's settings.
///
/// Instance i of seed S is a pure function of (S, i): the same command always writes the
/// same files. Files are named <problem>-s<seed>-<i>.json. With --feasible, draws are
/// taken in order and kept only where IPOPT's SPEC cold solve converges, until --count
/// are kept (the closed loop's scenario starts: many raw PDG draws are infeasible).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem (`toast-solver problems` lists them).
    #[arg(long)]
    problem: String,
    /// Seed of the sampling.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Number of instances.
    #[arg(long)]
    count: u64,
    /// First sample index (to continue a set).
    #[arg(long, default_value_t = 0)]
    first: u64,
    /// Output directory (created if missing).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    set: SetArgs,
    /// Keep only draws whose SPEC cold solve converges (at most 100 draws per kept one).
    #[arg(long)]
    feasible: bool,
}

struct Write<'a>(&'a Args);

impl ProblemTask for Write<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let a = self.0;
        std::fs::create_dir_all(&a.out).map_err(|e| Failure::output(format!("{}: {e}", a.out.display())))?;
        let mut solver = if a.feasible {
            Some(Solver::new(problem.clone(), SolverOptions::default()).map_err(Failure::internal)?)
        } else {
            None
        };
        let (mut kept, mut i) = (0, a.first);
        let limit = a.first.saturating_add(a.count.saturating_mul(100));
        while kept < a.count && i < limit {
            let theta = problem.sample_theta(&mut Sampler::for_sample(a.seed, i));
            let keep = match &mut solver {
                Some(s) => s.solve_cold(&theta).map_err(Failure::internal)?.status.is_success(),
                None => true,
            };
            if keep {
                let file = InstanceFile { problem: problem.name().into(), theta, settings: settings.clone() };
                let path = a.out.join(format!("{}-s{}-{i:05}.json", problem.name(), a.seed));
                write_json(&path, &file).map_err(Failure::output)?;
                kept += 1;
            }
            i += 1;
        }
        let tried = i - a.first;
        let how = if a.feasible { format!(", the feasible ones of {tried} draws") } else { String::new() };
        eprintln!("wrote {kept} {} instances (seed {}{how}) to {}", problem.name(), a.seed, a.out.display());
        if kept < a.count {
            return Err(Failure::internal(format!("only {kept} of {tried} draws were feasible")));
        }
        Ok(())
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    let given = super::given(&args.set)?;
    R::run(&args.problem, &given, Write(&args)).map_err(super::problem_failure)?
}

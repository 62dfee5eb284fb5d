//! `toast-solver sample`: instance files drawn from a problem's distribution.

use super::{Failure, Outcome, parse_problem};
use std::path::PathBuf;
use toast_planner::files::{InstanceFile, write_json};
use toast_planner::{Ocp, ProblemKind, ProblemTask, Sampler};
use toast_solver::{Solver, SolverOptions};

/// Draw problem instances (SPEC.md sections 2-3) and write one JSON file each.
///
/// Instance i of seed S is a pure function of (S, i): the same command always writes the
/// same files. Files are named <problem>-s<seed>-<i>.json. With --feasible, draws are
/// taken in order and kept only where IPOPT's SPEC cold solve converges, until --count
/// are kept (the closed loop's scenario starts: many raw PDG draws are infeasible).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem: rover or pdg.
    #[arg(long, value_parser = parse_problem)]
    problem: ProblemKind,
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
    /// Rover obstacle clearance radius r_dist, m (SPEC default 0.075).
    #[arg(long)]
    r_dist: Option<f64>,
    /// Keep only draws whose SPEC cold solve converges (at most 100 draws per kept one).
    #[arg(long)]
    feasible: bool,
}

struct Write<'a>(&'a Args);

impl ProblemTask for Write<'_> {
    type Output = Outcome;

    fn run<P: Ocp + Clone + 'static>(self, problem: P) -> Outcome {
        let a = self.0;
        std::fs::create_dir_all(&a.out).map_err(|e| Failure::internal(format!("{}: {e}", a.out.display())))?;
        let r_dist = match a.problem {
            ProblemKind::Rover => Some(a.r_dist.unwrap_or(toast_planner::RoverParams::default().r_dist)),
            ProblemKind::Pdg => None,
        };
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
                let file = InstanceFile { problem: problem.name().into(), theta, r_dist };
                let path = a.out.join(format!("{}-s{}-{i:05}.json", problem.name(), a.seed));
                write_json(&path, &file).map_err(Failure::internal)?;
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
pub fn run(args: Args) -> Outcome {
    args.problem.run(args.r_dist, Write(&args)).map_err(|e| Failure::input(format!("--r-dist: {e}")))?
}

//! `toast-solver sample`: instance files drawn from a problem's distribution.

use super::{Failure, Outcome, parse_problem};
use std::path::PathBuf;
use toast_planner::files::{InstanceFile, write_json};
use toast_planner::{Ocp, ProblemKind, ProblemTask, Sampler};

/// Draw problem instances (SPEC.md sections 2-3) and write one JSON file each.
///
/// Instance i of seed S is a pure function of (S, i): the same command always writes the
/// same files. Files are named <problem>-s<seed>-<i>.json.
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
        for i in a.first..a.first + a.count {
            let theta = problem.sample_theta(&mut Sampler::for_sample(a.seed, i));
            let file = InstanceFile { problem: problem.name().into(), theta, r_dist };
            let path = a.out.join(format!("{}-s{}-{i:05}.json", problem.name(), a.seed));
            write_json(&path, &file).map_err(Failure::internal)?;
        }
        eprintln!("wrote {} {} instances (seed {}) to {}", a.count, problem.name(), a.seed, a.out.display());
        Ok(())
    }
}

/// Runs the command.
pub fn run(args: Args) -> Outcome {
    args.problem.run(args.r_dist, Write(&args)).map_err(|e| Failure::input(format!("--r-dist: {e}")))?
}

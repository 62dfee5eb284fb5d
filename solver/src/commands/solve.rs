//! `toast-solver solve`: one instance, cold or warm-started, to a solution file.

use super::{Failure, IpoptArgs, Outcome};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use toast_planner::files::{InstanceFile, read_instance, read_solution, write_json};
use toast_planner::{Ocp, ProblemKind, ProblemTask};
use toast_solver::{SolveError, Solver, WarmStart};

/// Solve one instance file and print its solution JSON (SPEC.md section 5) on stdout.
///
/// solve_time_s is the wall time inside IPOPT (derivative evaluations included). With
/// --warm, IPOPT starts from the given solution's w, lambda and nu with the SPEC's
/// warm-start settings. Exit 0 whatever IPOPT's status, 2 for bad input.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Instance file: {"problem": "rover"|"pdg", "theta": [...], "r_dist": ...}.
    #[arg(long)]
    instance: PathBuf,
    /// Warm start: a solution file of the same problem (its w, lambda and nu).
    #[arg(long)]
    warm: Option<PathBuf>,
    /// Also write the solution JSON to this file.
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    ipopt: IpoptArgs,
}

/// Checks the parts of an instance file that do not depend on the problem's size.
pub fn check_instance(path: &Path, inst: &InstanceFile) -> Result<ProblemKind, Failure> {
    let kind: ProblemKind = inst.problem.parse().map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
    match kind.check(inst.r_dist) {
        Err(e) => Err(Failure::input(format!("{}: {e}", path.display()))),
        Ok(()) => Ok(kind),
    }
}

struct Solve<'a> {
    args: &'a Args,
    theta: Vec<f64>,
}

impl ProblemTask for Solve<'_> {
    type Output = Outcome;

    fn run<P: Ocp + Clone + 'static>(self, problem: P) -> Outcome {
        let args = self.args;
        let mut options = args.ipopt.options();
        if args.warm.is_none() {
            options.cold_mu_init = args.ipopt.mu_init.or(args.ipopt.cold_mu_init);
        }
        let mut solver = Solver::new(problem, options).map_err(Failure::internal)?;
        let instance = args.instance.display();
        solver.nlp().check_theta(&self.theta).map_err(|e| Failure::input(format!("{instance}: {e}")))?;
        let solution = match &args.warm {
            // Theta was checked above: what is left is internal.
            None => solver.solve_cold(&self.theta).map_err(Failure::internal)?,
            Some(path) => {
                let warm = read_solution(path).map_err(Failure::input)?;
                let start = WarmStart { w: &warm.w, lambda: &warm.lambda, nu: &warm.nu };
                solver.solve_warm(&self.theta, start).map_err(|e| match e {
                    SolveError::WarmLength { .. } | SolveError::WarmNonFinite { .. } => {
                        Failure::input(format!("{}: {e}", path.display()))
                    }
                    other => Failure::internal(other),
                })?
            }
        };
        let file = solution.to_file();
        if let Some(out) = &args.out {
            write_json(out, &file).map_err(Failure::internal)?;
        }
        let json = serde_json::to_string(&file).map_err(Failure::internal)?;
        println!("{json}");
        if std::io::stderr().is_terminal() {
            eprintln!(
                "{}: {} in {} iterations, {:.2} ms, cost {:.6e}",
                instance,
                file.status,
                file.iterations,
                file.solve_time_s * 1e3,
                file.cost
            );
        }
        Ok(())
    }
}

/// Runs the command.
pub fn run(args: Args) -> Outcome {
    let inst = read_instance(&args.instance).map_err(Failure::input)?;
    let kind = check_instance(&args.instance, &inst)?;
    args.ipopt.options().validate().map_err(Failure::input)?;
    kind.run(inst.r_dist, Solve { args: &args, theta: inst.theta }).map_err(Failure::input)?
}

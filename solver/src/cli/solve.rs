//! `toast-solver solve`: one instance, cold or warm-started, to a solution file; or a
//! list of them in one process.

use super::{Failure, IpoptArgs, Outcome};
use crate::{Solver, WarmStart};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use toast_planner::files::{InstanceFile, SolutionFile, read_instance, read_solution, write_json};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};

/// Solve one instance file and print its solution JSON (SPEC.md section 5) on stdout.
///
/// solve_time_s is the wall time inside IPOPT (derivative evaluations included). With
/// --warm, IPOPT starts from the given solution's w, lambda and nu with the SPEC's
/// warm-start settings. Exit 0 whatever IPOPT's status, 2 for bad input.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Instance file: {"problem": NAME, "theta": [...]} and the problem's settings
    /// (e.g. "r_dist": 0.075 for the rover).
    #[arg(long, required_unless_present = "batch", conflicts_with = "batch")]
    instance: Option<PathBuf>,
    /// Warm start: a solution file of the same problem (its w, lambda and nu).
    #[arg(long, requires = "instance")]
    warm: Option<PathBuf>,
    /// Also write the solution JSON to this file.
    #[arg(long, requires = "instance")]
    out: Option<PathBuf>,
    /// Solve a list in one process instead: a JSON-lines file whose lines are
    /// {"instance": PATH} or {"instance": PATH, "warm": PATH}, one problem and settings
    /// throughout; prints one solution JSON per line, in the list's order. One IPOPT
    /// solves them all, as `serve` does, so the KKT analysis and the process's start are
    /// paid once (a fresh process per rover solve pays about 2.6 ms more IPOPT time).
    /// Every line is read and checked before the first solve. --mu-init applies to the
    /// warm solves, --cold-mu-init to the cold ones.
    #[arg(long, value_name = "FILE")]
    batch: Option<PathBuf>,
    #[command(flatten)]
    ipopt: IpoptArgs,
}

/// One solve of a run: the instance's theta and, if warm, the start and its file.
struct Item {
    /// The instance file, for messages.
    path: PathBuf,
    theta: Vec<f64>,
    warm: Option<(PathBuf, SolutionFile)>,
}

struct Solve<'a> {
    args: &'a Args,
    items: Vec<Item>,
}

impl ProblemTask for Solve<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, _: &ProblemSettings) -> Outcome {
        let args = self.args;
        let mut options = args.ipopt.options();
        if args.batch.is_none() && args.warm.is_none() {
            // One cold solve: --mu-init is its barrier start.
            options.cold_mu_init = args.ipopt.mu_init.or(args.ipopt.cold_mu_init);
        }
        let mut solver = Solver::new(problem, options).map_err(super::solver_failure)?;
        for item in &self.items {
            let instance = item.path.display();
            solver.nlp().check_theta(&item.theta).map_err(|e| Failure::input(format!("{instance}: {e}")))?;
            if let Some((path, warm)) = &item.warm {
                solver.check_warm(start(warm)).map_err(|e| Failure::input(format!("{}: {e}", path.display())))?;
            }
        }
        let mut stdout = std::io::stdout().lock();
        for item in &self.items {
            let solution = match &item.warm {
                // Theta and the warm start were checked above: what is left is internal.
                None => solver.solve_cold(&item.theta).map_err(Failure::internal)?,
                Some((_, warm)) => solver.solve_warm(&item.theta, start(warm)).map_err(Failure::internal)?,
            };
            let file = solution.to_file();
            if let Some(out) = &args.out {
                write_json(out, &file).map_err(Failure::output)?;
            }
            let json = serde_json::to_string(&file).map_err(Failure::internal)?;
            // Line by line, so that a reader of a long batch sees each result as it lands.
            writeln!(stdout, "{json}")
                .and_then(|()| stdout.flush())
                .map_err(|e| Failure::output(format!("stdout: {e}")))?;
            if std::io::stderr().is_terminal() {
                eprintln!(
                    "{}: {} in {} iterations, {:.2} ms, cost {:.6e}",
                    item.path.display(),
                    file.status,
                    file.iterations,
                    file.solve_time_s * 1e3,
                    file.cost
                );
            }
        }
        Ok(())
    }
}

/// A solution file's primal-dual point as a warm start.
fn start(warm: &SolutionFile) -> WarmStart<'_> {
    WarmStart { w: &warm.w, lambda: &warm.lambda, nu: &warm.nu }
}

/// One line of a `--batch` list.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct BatchLine {
    instance: PathBuf,
    #[serde(default)]
    warm: Option<PathBuf>,
}

/// The instances of a `--batch` list, every file read and checked, and their problem
/// (name and settings).
fn read_batch(list: &Path) -> Result<(String, ProblemSettings, Vec<Item>), Failure> {
    let text = std::fs::read_to_string(list).map_err(|e| Failure::input(format!("{}: {e}", list.display())))?;
    let mut problem: Option<(String, ProblemSettings, PathBuf)> = None;
    let mut items = Vec::new();
    for (k, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let at = |e: &dyn std::fmt::Display| Failure::input(format!("{} line {}: {e}", list.display(), k + 1));
        let entry: BatchLine = serde_json::from_str(line).map_err(|e| at(&e))?;
        let inst = read_instance(&entry.instance).map_err(|e| at(&e))?;
        match &problem {
            None => problem = Some((inst.problem.clone(), inst.settings.clone(), entry.instance.clone())),
            Some((first, settings, path)) if (first, settings) != (&inst.problem, &inst.settings) => {
                return Err(at(&format!(
                    "{} is {} (settings {}) but {} is {first} (settings {settings}): a batch solves one problem",
                    entry.instance.display(),
                    inst.problem,
                    inst.settings,
                    path.display()
                )));
            }
            Some(_) => {}
        }
        let warm = match entry.warm {
            None => None,
            Some(path) => {
                let solution = read_solution(&path).map_err(|e| at(&e))?;
                Some((path, solution))
            }
        };
        items.push(Item { path: entry.instance, theta: inst.theta, warm });
    }
    let (name, settings, _) =
        problem.ok_or_else(|| Failure::input(format!("{}: no instance in the list", list.display())))?;
    Ok((name, settings, items))
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    args.ipopt.options().validate().map_err(Failure::input)?;
    let (name, settings, items, first) = match (&args.batch, &args.instance) {
        (Some(list), _) => {
            let (name, settings, items) = read_batch(list)?;
            (name, settings, items, list.clone())
        }
        (None, Some(path)) => {
            let inst: InstanceFile = read_instance(path).map_err(Failure::input)?;
            let warm = match &args.warm {
                None => None,
                Some(w) => Some((w.clone(), read_solution(w).map_err(Failure::input)?)),
            };
            let items = vec![Item { path: path.clone(), theta: inst.theta, warm }];
            (inst.problem, inst.settings, items, path.clone())
        }
        (None, None) => return Err(Failure::input("give --instance or --batch")),
    };
    R::run(&name, &settings, Solve { args: &args, items })
        .map_err(|e| Failure::input(format!("{}: {e}", first.display())))?
}

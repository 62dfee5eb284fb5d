//! `toast-lab check`.

use super::{Failure, Outcome};
use crate::check::{CheckOptions, Verdict, check};
use toast_planner::{Problem, ProblemSettings, ProblemTask, Registry};
use toast_shared::cli::SetArgs;
use toast_shared::outln;
use toast_solver::SolverOptions;

/// Run the checklist of a new problem (docs/your-problem.md) and print PASS, FAIL or SKIP
/// for each check:
///
/// sizes: it transcribes, its names fit its layout, its bounds are ordered, and each of
/// the --count samples is a finite theta of its length with a finite cold start (the
/// sizes printed as `toast-solver problems` prints them: compare them with yours);
/// cold: at least --min-cold-success of the samples converge from the cold start;
/// warm: each converged sample, warm-started from its own optimum, converges again in at
/// most --max-warm-iterations; mumps: with MUMPS each sample converges or fails as with
/// the default linear solver (faer); derivatives: the exact gradient, Jacobian and
/// Hessian match central finite differences (`toast_planner::check::derivatives`, which
/// a test of your crate calls in one line).
///
/// Exits 0 when every check passes (or is skipped), 1 when one fails, 2 on bad input (an
/// unknown problem, a setting the problem refuses).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Problem (`toast-solver problems` lists them).
    #[arg(long)]
    problem: String,
    /// Instances sampled (sample i of --seed, as `toast-solver bench` draws them).
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    count: u64,
    /// Their sampling seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The share of the samples that must converge from the cold start (0 to 1).
    #[arg(long, default_value_t = 0.5, value_parser = parse_share)]
    min_cold_success: f64,
    /// The most IPOPT iterations a solve warm-started from its own optimum may take (the
    /// rover takes 0-1, the lander 2: IPOPT moves a warm start off its active bounds).
    #[arg(long, default_value_t = 2)]
    max_warm_iterations: usize,
    #[command(flatten)]
    set: SetArgs,
}

fn parse_share(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (0.0..=1.0).contains(&v) => Ok(v),
        _ => Err(format!("`{s}` is not a share between 0 and 1")),
    }
}

struct Run<'a>(&'a Args);

impl ProblemTask for Run<'_> {
    type Output = Outcome;

    fn run<P: Problem>(self, problem: P, settings: &ProblemSettings) -> Outcome {
        let a = self.0;
        let options = CheckOptions {
            count: a.count,
            seed: a.seed,
            min_cold_success: a.min_cold_success,
            max_warm_iterations: a.max_warm_iterations,
            solver: SolverOptions::default(),
        };
        options.solver.validate().map_err(Failure::internal)?;
        outln!(
            "toast-lab check: {} (settings {settings}), {} samples of seed {}",
            problem.name(),
            options.count,
            options.seed
        )?;
        // Each item as it is done; the first output error stops the printing and ends
        // the command once the checks are over.
        let mut printed: Outcome = Ok(());
        let items = check(problem, &options, |item| {
            if printed.is_ok() {
                printed = outln!("{item}");
            }
        });
        printed?;
        let failed: Vec<&str> = items.iter().filter(|i| i.verdict == Verdict::Fail).map(|i| i.name).collect();
        let passed = items.iter().filter(|i| i.verdict == Verdict::Pass).count();
        if failed.is_empty() {
            outln!("check: {passed} of {} checks passed", items.len())
        } else {
            Err(Failure::internal(format!("{} of {} checks failed: {}", failed.len(), items.len(), failed.join(", "))))
        }
    }
}

/// Runs the command.
pub fn run<R: Registry>(args: Args) -> Outcome {
    let given = ProblemSettings::parse(&args.set.set).map_err(|e| Failure::input(format!("--set: {e}")))?;
    R::run(&args.problem, &given, Run(&args)).map_err(Failure::input)?
}
